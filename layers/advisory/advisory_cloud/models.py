"""Pure mappings between the wire models and DynamoDB items (docs/ARCHITECTURE.md tables).

Items are in the low-level AttributeValue form (``{"S": ...}``, ``{"N": ...}``) that the boto3
*client* speaks, so neither side ever sees ``Decimal``: numbers are written as their shortest
round-trip decimal text and read back with ``float``/``int``. The simulation client reuses these
functions, so a CV, the driver and the handlers agree on one item layout.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from decimal import Decimal
from typing import Any

from pydantic import TypeAdapter

from advisory.messages import BSM, Advisory, IntersectionMap, PlanPhase
from advisory.tiles import tile_key

AttributeValue = dict[str, Any]
Item = dict[str, AttributeValue]

# DynamoDB numbers must lie in 1e-130..9.99e125 in magnitude; physics never gets near either end,
# but a denormal accel of 1e-300 would make the whole batch fail, so flush it to zero.
_TINY = 1e-100

_PLAN = TypeAdapter(tuple[PlanPhase, ...])


def num(value: float | int) -> AttributeValue:
    """A DynamoDB ``N`` value, exact for ints, shortest round trip for floats."""
    if isinstance(value, bool):
        raise TypeError("bool is not a number")
    if isinstance(value, int):
        return {"N": str(value)}
    if not math.isfinite(value):
        raise ValueError(f"DynamoDB cannot store {value!r}")
    if abs(value) < _TINY:
        return {"N": "0"}
    return {"N": format(Decimal(repr(value)), "f")}


def s(value: str) -> AttributeValue:
    return {"S": value}


def get_float(item: Mapping[str, AttributeValue], name: str) -> float:
    """Read an ``N`` attribute as float; KeyError/ValueError/TypeError when absent or not N."""
    return float(item[name]["N"])


def get_int(item: Mapping[str, AttributeValue], name: str) -> int:
    return int(Decimal(item[name]["N"]))


def get_str(item: Mapping[str, AttributeValue], name: str) -> str:
    value = item[name]["S"]
    if not isinstance(value, str):
        raise TypeError(f"{name} is not a string")
    return value


# --- TrajectoryTable: tile (S) + vehicle_id (S) ------------------------------------------------


def bsm_to_item(bsm: BSM, tile_size_m: float, ttl_s: float) -> Item:
    """Trajectory item of a BSM; ``ttl`` = BSM time + ttl_s (epoch s, the sender's clock)."""
    return {
        "tile": s(tile_key(bsm.x, bsm.y, tile_size_m)),
        "vehicle_id": s(bsm.vehicle_id),
        "ts": num(bsm.timestamp),
        "x": num(bsm.x),
        "y": num(bsm.y),
        "speed": num(bsm.speed),
        "heading_deg": num(bsm.heading_deg),
        "accel": num(bsm.accel),
        "length": num(bsm.length),
        "ttl": num(math.ceil(bsm.timestamp + ttl_s)),
    }


def item_to_bsm(item: Mapping[str, AttributeValue]) -> BSM:
    """BSM of a trajectory item; raises (KeyError, TypeError, ValueError) if the item is invalid."""
    return BSM(
        vehicle_id=get_str(item, "vehicle_id"),
        timestamp=get_float(item, "ts"),
        x=get_float(item, "x"),
        y=get_float(item, "y"),
        speed=get_float(item, "speed"),
        heading_deg=get_float(item, "heading_deg"),
        accel=get_float(item, "accel"),
        length=get_float(item, "length") if "length" in item else 5.0,
    )


# --- AdvisoryTable: vehicle_id (S) + tick (N) ---------------------------------------------------


def advisory_to_item(advisory: Advisory, written_at: float, ttl: int) -> Item:
    """Advisory item; ``written_at`` is the writer's wall clock, ``ttl`` epoch s."""
    return {
        "vehicle_id": s(advisory.vehicle_id),
        "tick": num(advisory.tick),
        "speed": num(advisory.speed),
        "role": s(advisory.role.value),
        "platoon_id": s(advisory.platoon_id),
        "signal_id": s(advisory.signal_id),
        "issued_at": num(advisory.issued_at),
        "valid_until": num(advisory.valid_until),
        "status": s(advisory.status.value),
        "horizon_s": num(advisory.horizon_s),
        "written_at": num(written_at),
        "ttl": num(ttl),
    }


def item_to_advisory(item: Mapping[str, AttributeValue]) -> Advisory:
    return Advisory.model_validate(
        {
            "vehicle_id": get_str(item, "vehicle_id"),
            "speed": get_float(item, "speed"),
            "role": get_str(item, "role"),
            "platoon_id": get_str(item, "platoon_id"),
            "signal_id": get_str(item, "signal_id"),
            "tick": get_int(item, "tick"),
            "issued_at": get_float(item, "issued_at"),
            "valid_until": get_float(item, "valid_until"),
            "status": get_str(item, "status"),
            **({"horizon_s": get_float(item, "horizon_s")} if "horizon_s" in item else {}),
        }
    )


# --- IntersectionTable: signal_id (S) -----------------------------------------------------------


def intersection_to_item(
    imap: IntersectionMap, plan: tuple[PlanPhase, ...], updated_at: float
) -> Item:
    return {
        "signal_id": s(imap.signal_id),
        "map": s(imap.model_dump_json()),
        "plan": s(json.dumps([p.model_dump(mode="json") for p in plan])),
        "updated_at": num(updated_at),
    }


def item_to_intersection(
    item: Mapping[str, AttributeValue],
) -> tuple[IntersectionMap, tuple[PlanPhase, ...]]:
    imap = IntersectionMap.model_validate_json(get_str(item, "map"))
    plan = _PLAN.validate_json(get_str(item, "plan")) if "plan" in item else ()
    return imap, plan


def cap_speed_limits(imap: IntersectionMap, cap: float | None) -> IntersectionMap:
    """The MAP with every approach's speed limit capped at the corridor S_max."""
    if cap is None or all(a.speed_limit <= cap for a in imap.approaches):
        return imap
    approaches = tuple(
        a.model_copy(update={"speed_limit": min(a.speed_limit, cap)}) for a in imap.approaches
    )
    return imap.model_copy(update={"approaches": approaches})


# --- SignalHistoryTable: signal_id (S) + sk (S) -------------------------------------------------
# One tick = the assigner's row (sk = zero-padded tick) + one completion row per optimizer
# (sk = tick#platoon): every writer owns its item, so no two writes ever touch the same one.

TICK_SK_DIGITS = 15  # epoch ms has 13 digits: lexicographic order == numeric order


def tick_sort_key(tick: int) -> str:
    """Sort key of the assigner's row of a tick."""
    if tick < 0:
        raise ValueError(f"negative tick {tick}")
    return f"{tick:0{TICK_SK_DIGITS}d}"


def completion_sort_key(tick: int, platoon_id: str) -> str:
    """Sort key of an optimizer's completion row (sorts right after its tick's row)."""
    return f"{tick_sort_key(tick)}#{platoon_id}"


def distances_value(distances: Mapping[str, float]) -> AttributeValue:
    return {"M": {vid: num(d) for vid, d in distances.items()}}

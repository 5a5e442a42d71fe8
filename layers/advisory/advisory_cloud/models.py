"""Pure mappings between the wire models and DynamoDB items (docs/ARCHITECTURE.md tables).

Items are in the low-level AttributeValue form (``{"S": ...}``, ``{"N": ...}``) that the boto3
*client* speaks, so neither side ever sees ``Decimal``: numbers are written as their shortest
round-trip decimal text and read back with ``float``/``int``. The simulation client reuses these
functions, so a CV, the driver and the handlers agree on one item layout.

Payload attributes: only keys and what DynamoDB itself reads (key conditions, TTL) are typed
attributes; the rest of a BSM or an advisory is one compact JSON string (a list in a fixed field
order). Nothing ever filters or projects on those fields, and one S attribute is smaller (fewer
attribute names: less item size, RCU/WCU) and cheaper to (de)serialize than a dozen N/S values.
JSON floats are ``repr`` text, so every value round-trips exactly.

Readers (``item_to_*``, ``get_*``) raise only ``ValueError`` for an item that does not map to its
model: ``CorruptItemError`` (missing or mistyped attribute, payload too long, too deeply nested
or not the expected JSON) or pydantic's ``ValidationError`` (values the model rejects). Any
writer of a table can plant such an item; a reader skips or rejects that item, it never fails
on it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from decimal import Decimal
from typing import Any

from pydantic import TypeAdapter

from advisory.intersection_map import Approach, IntersectionMap
from advisory.messages import BSM, Advisory, PlanPhase
from advisory.tiles import tile_key

AttributeValue = dict[str, Any]
Item = dict[str, AttributeValue]

# DynamoDB numbers must lie in 1e-130..9.99e125 in magnitude; physics never gets near either end,
# but a denormal accel of 1e-300 would make the whole batch fail, so flush it to zero.
_TINY = 1e-100

_PLAN = TypeAdapter(tuple[PlanPhase, ...])

# A BSM or advisory payload is ~100-200 characters; anything much longer is not one.
MAX_PAYLOAD_CHARS = 4096


class CorruptItemError(ValueError):
    """A stored item that does not map to its model."""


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


def _attr(item: Mapping[str, AttributeValue], name: str, kind: str) -> Any:
    try:
        value = item[name][kind]
    except (KeyError, TypeError, IndexError) as err:
        raise CorruptItemError(f"{name} is missing or not of type {kind}") from err
    if not isinstance(value, str):
        raise CorruptItemError(f"{name} is not a {kind} value")
    return value


def get_float(item: Mapping[str, AttributeValue], name: str) -> float:
    """Read an ``N`` attribute as a finite float; CorruptItemError when absent, not N or not
    finite."""
    text = _attr(item, name, "N")
    try:
        value = float(text)
    except ValueError as err:
        raise CorruptItemError(f"{name} is not a number") from err
    if not math.isfinite(value):
        raise CorruptItemError(f"{name} is not finite")
    return value


def get_int(item: Mapping[str, AttributeValue], name: str) -> int:
    """Read an ``N`` attribute as an int (DynamoDB bounds it to 38 digits)."""
    try:
        return int(Decimal(_attr(item, name, "N")))
    except ArithmeticError as err:  # decimal.InvalidOperation, inf/nan
        raise CorruptItemError(f"{name} is not an integer") from err


def get_str(item: Mapping[str, AttributeValue], name: str) -> str:
    value: str = _attr(item, name, "S")
    return value


def loads_json(text: str, what: str, max_chars: int) -> Any:
    """JSON of a payload attribute, ``CorruptItemError`` if longer than ``max_chars``, not JSON
    or nested past the interpreter's recursion limit."""
    if len(text) > max_chars:
        raise CorruptItemError(f"{what} is {len(text)} characters, more than {max_chars}")
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as err:
        raise CorruptItemError(f"{what} is not JSON: {str(err)[:200]}") from err


# --- TrajectoryTable: vehicle_id (S); NearbyIndex: tb (S) + vehicle_id (S) ---------------------


# TrajectoryBucketS's default (template.yaml; test_template checks they agree). 30 s: a
# vehicle's KEYS_ONLY index entry moves (2 write units) once per 30 s instead of every 5 s, and
# the 4 s age window mostly falls in one bucket (docs/COST.md, "Trajectory buckets").
DEFAULT_TRAJECTORY_BUCKET_S = 30.0


def trajectory_bucket(timestamp: float, bucket_s: float) -> int:
    """Time bucket of a BSM (epoch s // TrajectoryBucketS)."""
    return math.floor(timestamp / bucket_s)


def location_key(tile: str, bucket: int) -> str:
    """``tb``, the NearbyIndex partition: a map tile in one time bucket."""
    return f"{tile}#{bucket}"


def location_keys(
    tiles: Sequence[str], start: float, end: float, bucket_s: float
) -> tuple[str, ...]:
    """The ``tb`` partitions of ``tiles`` for every bucket overlapping [start, end] (epoch s)."""
    if end < start:
        raise ValueError(f"empty window [{start}, {end}]")
    first, last = trajectory_bucket(start, bucket_s), trajectory_bucket(end, bucket_s)
    return tuple(location_key(t, b) for t in tiles for b in range(first, last + 1))


# Field order of the ``bsm`` payload (a JSON list); append new fields at the end only.
BSM_PAYLOAD = ("x", "y", "speed", "heading_deg", "accel", "length")


def _dumps(values: list[Any]) -> str:
    """Compact JSON; NaN/inf raise ValueError (the models reject them anyway)."""
    return json.dumps(values, separators=(",", ":"), allow_nan=False)


def _payload(
    item: Mapping[str, AttributeValue], name: str, fields: tuple[str, ...]
) -> dict[str, Any]:
    """The named JSON-list payload as a field -> value dict; CorruptItemError if it is not
    such a list of scalars."""
    values = loads_json(get_str(item, name), name, MAX_PAYLOAD_CHARS)
    if not isinstance(values, list) or len(values) != len(fields):
        raise CorruptItemError(f"{name} is not a list of {len(fields)} values")
    if any(isinstance(v, list | dict) for v in values):
        raise CorruptItemError(f"{name} holds a nested value")
    return dict(zip(fields, values, strict=True))


def bsm_to_item(bsm: BSM, tile_size_m: float, bucket_s: float) -> Item:
    """The vehicle's trajectory item (its newest BSM), filed under its tile and time bucket."""
    tile = tile_key(bsm.x, bsm.y, tile_size_m)
    return {
        "vehicle_id": s(bsm.vehicle_id),
        "tb": s(location_key(tile, trajectory_bucket(bsm.timestamp, bucket_s))),
        "ts": num(bsm.timestamp),
        "bsm": s(_dumps([getattr(bsm, f) for f in BSM_PAYLOAD])),
    }


def item_to_bsm(item: Mapping[str, AttributeValue]) -> BSM:
    """BSM of a trajectory item; ValueError if the item is invalid (module docstring)."""
    return BSM.model_validate(
        {
            "vehicle_id": get_str(item, "vehicle_id"),
            "timestamp": get_float(item, "ts"),
            **_payload(item, "bsm", BSM_PAYLOAD),
        }
    )


# --- AdvisoryTable: vehicle_id (S) + tick (N) ---------------------------------------------------


# Field order of the ``adv`` payload (a JSON list); ``written_at`` is the writer's wall clock.
ADVISORY_PAYLOAD = (
    "speed",
    "role",
    "platoon_id",
    "signal_id",
    "issued_at",
    "valid_until",
    "status",
    "horizon_s",
    "written_at",
)


def advisory_to_item(advisory: Advisory, written_at: float, ttl: int) -> Item:
    """Advisory item; ``written_at`` is the writer's wall clock, ``ttl`` epoch s."""
    fields = advisory.model_dump(mode="json")
    fields["written_at"] = written_at
    return {
        "vehicle_id": s(advisory.vehicle_id),
        "tick": num(advisory.tick),
        "ttl": num(ttl),
        "adv": s(_dumps([fields[f] for f in ADVISORY_PAYLOAD])),
    }


def item_to_advisory(item: Mapping[str, AttributeValue]) -> Advisory:
    """Advisory of an item; ValueError if the item is invalid (module docstring)."""
    fields = _payload(item, "adv", ADVISORY_PAYLOAD)
    del fields["written_at"]
    return Advisory.model_validate(
        {"vehicle_id": get_str(item, "vehicle_id"), "tick": get_int(item, "tick"), **fields}
    )


def advisory_written_at(item: Mapping[str, AttributeValue]) -> float:
    """The writer's wall clock stored with an advisory item."""
    value = _payload(item, "adv", ADVISORY_PAYLOAD)["written_at"]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CorruptItemError("written_at is not a number")
    return float(value)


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
    """MAP and plan of an item; ValueError if the item is invalid (pydantic's JSON parser bounds
    the nesting depth itself)."""
    imap = IntersectionMap.model_validate_json(get_str(item, "map"))
    plan = _PLAN.validate_json(get_str(item, "plan")) if "plan" in item else ()
    return imap, plan


def cap_speed_limits(imap: IntersectionMap, cap: float | None) -> IntersectionMap:
    """The MAP with every approach's and lane's speed limit capped at ``cap`` (None: as is)."""
    if cap is None:
        return imap

    def capped(a: Approach) -> Approach:
        lanes = tuple(
            ln.model_copy(update={"speed_limit": min(ln.speed_limit, cap)})
            if ln.speed_limit is not None and ln.speed_limit > cap
            else ln
            for ln in a.lanes
        )
        return a.model_copy(update={"speed_limit": min(a.speed_limit, cap), "lanes": lanes})

    approaches = tuple(capped(a) for a in imap.approaches)
    if approaches == imap.approaches:
        return imap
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
    """The assigner row's ``distances``: one S attribute, a JSON object vehicle -> m (a map
    attribute would cost one typed value per CV)."""
    return s(json.dumps(dict(distances), separators=(",", ":"), allow_nan=False))


def item_distances(item: Mapping[str, AttributeValue]) -> dict[str, float]:
    """vehicle -> distance (m) of an assigner row; CorruptItemError if corrupt."""
    text = get_str(item, "distances")
    doc = loads_json(text, "distances", max(len(text), 1))  # bounded by the item size
    if not isinstance(doc, dict):
        raise CorruptItemError("distances is not a JSON object")
    out: dict[str, float] = {}
    for k, v in doc.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CorruptItemError(f"distances[{k!r}] is not a finite number")
        out[str(k)] = float(v)
    return out

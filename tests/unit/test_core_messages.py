"""Malformed messages are rejected with a ValidationError that names the field."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError
from test_core_support import four_way_map, plan, spat

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, MovementState, PlatoonTask, SignalState, SPaT

GOOD_BSM: dict[str, Any] = {
    "vehicle_id": "v",
    "timestamp": 1.0,
    "x": 0.0,
    "y": 0.0,
    "speed": 3.0,
    "heading_deg": 90.0,
    "accel": 0.0,
}


def locs(err: ValidationError) -> list[tuple[Any, ...]]:
    return [tuple(e["loc"]) for e in err.errors()]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("speed", -1.0),
        ("heading_deg", 360.0),
        ("x", float("nan")),
        ("timestamp", "5"),
        ("length", 0.0),
        ("vehicle_id", ""),
    ],
)
def test_bad_bsm(field: str, value: Any) -> None:
    with pytest.raises(ValidationError) as exc:
        BSM(**{**GOOD_BSM, field: value})
    assert (field,) in locs(exc.value)


def test_bsm_unknown_field() -> None:
    with pytest.raises(ValidationError) as exc:
        BSM(**{**GOOD_BSM, "spd": 1.0})
    assert ("spd",) in locs(exc.value)


def test_bad_spat() -> None:
    good = spat().model_dump()
    bad = {**good, "movements": {**good["movements"], "main": {**good["movements"]["main"]}}}
    bad["movements"]["main"]["state"] = "X"
    with pytest.raises(ValidationError) as exc:
        SPaT.model_validate(bad)
    assert ("movements", "main", "state") in locs(exc.value)
    with pytest.raises(ValidationError, match="likely_end"):
        MovementState(state=SignalState.RED, min_end=5.0, max_end=6.0, likely_end=7.0)
    # plan naming a signal group that has no movement
    phases = [p.model_dump() for p in plan()]
    phases[1]["green_groups"] = ["side", "ped"]
    with pytest.raises(ValidationError, match="ped"):
        SPaT.model_validate({**good, "plan": phases})


def test_spat_group_unknown_to_map_is_rejected() -> None:
    imap = four_way_map()
    s = spat()
    only_main = {"main": s.movements["main"], "other": s.movements["side"]}
    phases = [plan()[0], plan()[1].model_copy(update={"green_groups": ("other",)})]
    odd = SPaT(signal_id="J1", timestamp=s.timestamp, movements=only_main, plan=tuple(phases))
    with pytest.raises(ValueError, match="side"):
        imap.check_spat(odd)


def test_bad_map() -> None:
    good = four_way_map().model_dump()
    bad = {**good, "approaches": [dict(a) for a in good["approaches"]]}
    bad["approaches"][0] = {**bad["approaches"][0], "speed_limit": 0.0}
    with pytest.raises(ValidationError) as exc:
        IntersectionMap.model_validate(bad)
    assert ("approaches", 0, "speed_limit") in locs(exc.value)
    lane = dict(good["approaches"][1]["lanes"][0])
    bad2 = {**good, "approaches": [dict(a) for a in good["approaches"]]}
    bad2["approaches"][1] = {**bad2["approaches"][1], "lanes": [{**lane, "polyline": [[0.0, 0.0]]}]}
    with pytest.raises(ValidationError) as exc:
        IntersectionMap.model_validate(bad2)
    assert ("approaches", 1, "lanes", 0, "polyline") in locs(exc.value)


def test_bad_advisory() -> None:
    good: dict[str, Any] = {
        "vehicle_id": "v",
        "speed": 5.0,
        "role": "leader",
        "platoon_id": "p",
        "signal_id": "J",
        "tick": 1,
        "issued_at": 1.0,
        "valid_until": 4.0,
        "status": "optimal",
    }
    Advisory(**good)
    for field, value in (("speed", float("inf")), ("role", "boss"), ("status", "ok"), ("tick", -1)):
        with pytest.raises(ValidationError) as exc:
            Advisory(**{**good, field: value})
        assert (field,) in locs(exc.value)
    with pytest.raises(ValidationError, match="valid_until"):
        Advisory(**{**good, "valid_until": 0.5})


def test_bad_platoon_task() -> None:
    veh = {"vehicle_id": "a", "distance": 5.0, "speed": 3.0}
    good: dict[str, Any] = {
        "signal_id": "J",
        "tick": 1,
        "platoon_id": "p",
        "lane_id": "L",
        "window": 1,
        "issued_at": 1.0,
        "valid_until": 4.0,
        "speed_limit": 15.0,
        "leader": veh,
        "leader_advisory": 10.0,
        "followers": [{**veh, "vehicle_id": "b", "distance": 20.0}],
    }
    PlatoonTask.model_validate(good)
    with pytest.raises(ValidationError) as exc:
        PlatoonTask.model_validate({**good, "followers": []})
    assert ("followers",) in locs(exc.value)
    with pytest.raises(ValidationError) as exc:
        PlatoonTask.model_validate({**good, "leader": {**veh, "distance": -1.0}})
    assert ("leader", "distance") in locs(exc.value)
    with pytest.raises(ValidationError) as exc:
        PlatoonTask.model_validate({**good, "params": {"a_brk": 1.0}})
    assert ("params", "a_brk") in locs(exc.value)
    with pytest.raises(ValidationError, match="followers"):
        PlatoonTask.model_validate({**good, "followers": [{**veh, "distance": 1.0}]})

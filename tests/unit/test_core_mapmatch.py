"""Map matching: projection onto MAP polylines, and every reason for not matching."""

from __future__ import annotations

import pytest
from test_core_support import bsm_on, four_way_map

from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.mapmatch import PreparedMap, match_vehicles
from advisory.messages import BSM, AdvisoryParams

# Hand-worked numbers below assume a 1 s MPC step and no green release.
P = AdvisoryParams(dt_s=1.0, green_release_s=0.0, platoon_split_headway_s=4.0)


def bent_map() -> IntersectionMap:
    """East for 100 m, then north for 100 m to the stop line at (100, 100)."""
    lane = Lane(lane_id="L", signal_group="g", polyline=((0.0, 0.0), (100.0, 0.0), (100.0, 100.0)))
    return IntersectionMap(
        signal_id="B", approaches=(Approach(approach_id="A", speed_limit=15.0, lanes=(lane,)),)
    )


def bsm(vid: str, x: float, y: float, heading: float) -> BSM:
    return BSM(vehicle_id=vid, timestamp=0.0, x=x, y=y, speed=5.0, heading_deg=heading, accel=0.0)


def test_distance_along_bent_polyline() -> None:
    matched, rejected = match_vehicles(
        bent_map(),
        [bsm("a", 50.0, 0.5, 90.0), bsm("b", 100.4, 40.0, 0.0), bsm("c", 101.0, -1.0, 45.0)],
        P,
    )
    assert rejected == []
    dist = {m.vehicle_id: m.distance for m in matched}
    assert dist == {"a": pytest.approx(150.0), "b": pytest.approx(60.0), "c": pytest.approx(100.0)}
    assert {m.lane_id for m in matched} == {"L"}


def test_reasons_for_not_matching() -> None:
    vehicles = [
        bsm("past", 100.0, 103.0, 0.0),
        bsm("off", 50.0, 2.2, 90.0),  # width 3.2: 1.6 + 0.5 tolerance < 2.2
        bsm("away", 50.0, 0.0, 270.0),
        bsm("across", 50.0, 0.0, 0.0),  # 90 deg to the lane
        bsm("before", -5.0, 0.0, 90.0),
        bsm("edge", 50.0, 2.0, 90.0),  # within the tolerance: matched
        bsm("turning", 50.0, 0.0, 130.0),  # 40 deg off: matched
    ]
    matched, rejected = match_vehicles(bent_map(), vehicles, P)
    assert dict(rejected) == {
        "past": "past_stop_line",
        "off": "off_lane",
        "away": "heading_away",
        "across": "heading_away",
        "before": "before_map",
    }
    assert [m.vehicle_id for m in matched] == ["edge", "turning"]


def test_tolerances_come_from_params() -> None:
    strict = P.model_copy(update={"heading_tolerance_deg": 30.0, "lateral_tolerance_m": 0.0})
    _, rejected = match_vehicles(
        bent_map(), [bsm("turning", 50.0, 0.0, 130.0), bsm("edge", 50.0, 2.0, 90.0)], strict
    )
    assert dict(rejected) == {"turning": "heading_away", "edge": "off_lane"}


def test_nearest_lane_wins_and_opposite_direction_never_matches() -> None:
    imap = four_way_map()
    pm = PreparedMap(imap)
    near0 = bsm_on(imap, "W_0", 50.0, 10.0, "x", lateral=1.5)  # 1.7 m from W_1's centre
    near1 = bsm_on(imap, "W_0", 50.0, 10.0, "y", lateral=1.7)
    wrong_way = bsm_on(imap, "W_0", 50.0, 10.0, "z", heading_offset_deg=180.0)
    matched, rejected = pm.match([near0, near1, wrong_way], P)
    assert {m.vehicle_id: m.lane_id for m in matched} == {"x": "W_0", "y": "W_1"}
    assert {m.approach_id for m in matched} == {"W"}
    assert rejected == [("z", "heading_away")]
    assert matched[0].distance == pytest.approx(50.0)


def test_front_bumper_on_the_stop_line_is_matched_at_zero() -> None:
    imap = four_way_map()
    matched, _ = match_vehicles(imap, [bsm_on(imap, "N_1", 0.0, 0.0, "q")], P)
    assert matched[0].distance == pytest.approx(0.0, abs=1e-9)
    _, rejected = match_vehicles(imap, [bsm_on(imap, "N_1", -0.5, 3.0, "p")], P)
    assert rejected == [("p", "past_stop_line")]


def test_empty_input() -> None:
    assert match_vehicles(bent_map(), [], P) == ([], [])

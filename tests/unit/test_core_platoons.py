"""Green windows (eqs 3-4 generalised), lane plans and platoon splitting (§3.2.1)."""

from __future__ import annotations

import pytest
from test_core_support import S_MAX, bsm_on, four_way_map, spat

from advisory.mapmatch import MatchedVehicle
from advisory.messages import AdvisoryParams, SignalState, SPaT
from advisory.planner import plan_intersection
from advisory.platoons import GreenWindow, form_platoons, green_windows, plan_lane

# Hand-worked numbers below assume a 1 s MPC step and no green release.
P = AdvisoryParams(dt_s=1.0, green_release_s=0.0, platoon_split_headway_s=4.0)


def windows(s: SPaT, group: str, n: int = 4) -> list[float]:
    return [x for w in green_windows(s, group, n) for x in (w.k, w.start, w.end)]


def test_green_windows_green_yellow_red() -> None:
    # cycle 90 s; main green 50, yellow 4, all-red 2; side green 28, yellow 4, all-red 2
    assert windows(spat(), "main") == pytest.approx(
        [0, 0.0, 20.0, 1, 60.0, 110.0, 2, 150.0, 200.0, 3, 240.0, 290.0]
    )
    assert windows(spat(main=(SignalState.YELLOW, 2.0)), "main", 2) == pytest.approx(
        [1, 38.0, 88.0, 2, 128.0, 178.0]
    )
    assert windows(spat(), "side", 2) == pytest.approx([1, 26.0, 54.0, 2, 116.0, 144.0])


def mv(vid: str, d: float, s: float = S_MAX) -> MatchedVehicle:
    return MatchedVehicle(vid, "A", "L", "g", d, s, 0.0, 5.0, 0.0)


WINS = (GreenWindow(0, 0.0, 5.0), GreenWindow(1, 10.0, 12.0), GreenWindow(2, 30.0, 40.0))


def test_kth_window_and_queue_push() -> None:
    lp = plan_lane([10.0, 200.0, 210.0], [S_MAX] * 3, S_MAX, WINS, P)
    assert lp.window_index == (0, 2, 2)  # the second cannot make window 1's end (12 s)
    assert lp.targets == pytest.approx((10.0 / S_MAX, 30.0, 32.0))


def test_stopped_queue_discharges_at_headway_from_green_onset() -> None:
    wins = (GreenWindow(1, 10.0, 38.0),)
    lp = plan_lane([2.0, 9.0, 16.0, 23.0], [0.0] * 4, S_MAX, wins, P)
    assert lp.targets == pytest.approx((10.0, 12.0, 14.0, 16.0))
    assert lp.window_index == (0, 0, 0, 0)


def test_vehicle_beyond_every_window_goes_to_the_last() -> None:
    lp = plan_lane([5000.0], [S_MAX], S_MAX, WINS, P)
    assert lp.window_index == (2,)
    assert lp.targets[0] == pytest.approx(5000.0 / S_MAX)


def test_splits_by_window_headway_and_size() -> None:
    vs = [mv("a", 10.0), mv("b", 20.0), mv("c", 200.0), mv("d", 210.0)]
    pls = form_platoons("J", 7, "L", "g", S_MAX, vs, WINS, P)
    assert [[v.vehicle_id for v in p.vehicles] for p in pls] == [["a", "b"], ["c", "d"]]
    assert [p.window for p in pls] == [0, 2]
    assert [p.platoon_id for p in pls] == ["J:L:7:0", "J:L:7:1"]
    assert pls[1].target_arrival_s == pytest.approx(30.0)
    # headway: same window, earliest arrivals 80 m (5.1 s) apart -> split
    big = (GreenWindow(0, 0.0, 100.0),)
    pls = form_platoons("J", 7, "L", "g", S_MAX, [mv("a", 10.0), mv("b", 90.0)], big, P)
    assert len(pls) == 2
    pls = form_platoons("J", 7, "L", "g", S_MAX, [mv("a", 10.0), mv("b", 60.0)], big, P)
    assert len(pls) == 1
    # size
    queue = [mv(f"q{i}", 2.0 + 7.0 * i, 0.0) for i in range(7)]
    small = P.model_copy(update={"max_platoon_size": 3})
    pls = form_platoons("J", 7, "L", "g", S_MAX, queue, (GreenWindow(1, 10.0, 60.0),), small)
    assert [len(p.vehicles) for p in pls] == [3, 3, 1]


def test_planner_case_i_then_case_ii_on_one_lane() -> None:
    imap = four_way_map()
    # main green 15 s more: 100 m makes it, 290 m (18.5 s) waits for the green at 55 s
    bsms = [bsm_on(imap, "E_0", d, S_MAX, f"v{int(d)}") for d in (100.0, 110.0, 290.0)]
    s = spat(main=(SignalState.GREEN, 15.0), side=(SignalState.RED, 21.0))
    plan = plan_intersection(s, imap, bsms, P)
    assert [(p.window, len(p.vehicles)) for p in plan.platoons] == [(0, 2), (1, 1)]
    assert plan.platoons[1].target_arrival_s == pytest.approx(55.0)

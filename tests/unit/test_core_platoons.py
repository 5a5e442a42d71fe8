"""Green windows (eqs 3-4 generalised), lane plans and platoon splitting (§3.2.1)."""

from __future__ import annotations

import math

import pytest
from test_core_support import S_MAX, bsm_on, four_way_map, spat

from advisory.intersection_map import Branch, IntersectionMap, Lane
from advisory.mapmatch import MatchedVehicle
from advisory.messages import AdvisoryParams, MovementEvent, MovementState, SignalState, SPaT
from advisory.planner import plan_intersection
from advisory.platoons import follow_headways, form_platoons, plan_lane
from advisory.windows import GreenWindow, green_windows, union_windows

# Hand-worked numbers below assume a 1 s MPC step, no green release, the discharge headway for
# every vehicle, no yellow and no entry buffer (each extension has its own test).
P = AdvisoryParams(
    dt_s=1.0,
    green_release_s=0.0,
    platoon_split_headway_s=4.0,
    observed_headways=False,
    yellow_stop_decel=0.0,
    entry_buffer_m=0.0,
)


def windows(s: SPaT, group: str, n: int = 4) -> list[float]:
    return [x for w in green_windows(s, group, n) for x in (w.k, w.start, w.end, w.yellow_until)]


def test_green_windows_green_yellow_red() -> None:
    # cycle 90 s; main green 50, yellow 4, all-red 2; side green 28, yellow 4, all-red 2
    assert windows(spat(), "main") == pytest.approx(
        [0, 0.0, 20.0, 24.0, 1, 60.0, 110.0, 114.0, 2, 150.0, 200.0, 204.0,
         3, 240.0, 290.0, 294.0]
    )  # fmt: skip
    # yellow now: window 0 is the yellow itself (for vehicles that can no longer stop)
    assert windows(spat(main=(SignalState.YELLOW, 2.0)), "main", 3) == pytest.approx(
        [0, 0.0, 0.0, 2.0, 1, 38.0, 88.0, 92.0, 2, 128.0, 178.0, 182.0]
    )
    assert windows(spat(), "side", 2) == pytest.approx(
        [1, 26.0, 54.0, 58.0, 2, 116.0, 144.0, 148.0]
    )


def with_events(s: SPaT, group: str, events: list[tuple[SignalState, float, float]]) -> SPaT:
    t = s.timestamp
    mv = s.movements[group].model_copy(
        update={
            "upcoming": tuple(
                MovementEvent(state=st, start=t + a, end=t + b) for st, a, b in events
            )
        }
    )
    return s.model_copy(update={"movements": {**s.movements, group: mv}})


def test_green_windows_from_upcoming_events() -> None:
    # the same plan as events: identical windows
    s = spat()
    events = [(SignalState.YELLOW, 20, 24), (SignalState.RED, 24, 60),
              (SignalState.GREEN, 60, 110), (SignalState.YELLOW, 110, 114),
              (SignalState.RED, 114, 150), (SignalState.GREEN, 150, 200)]  # fmt: skip
    ev = with_events(s, "main", events)
    assert windows(ev, "main")[:8] == pytest.approx(windows(s, "main")[:8])
    # a group green in two separate phases (Bologna-like): both greens are windows, and the
    # cycle repeats them beyond the events
    r = spat(main=(SignalState.RED, 10.0))
    ev = with_events(r, "main", [(SignalState.GREEN, 10, 20), (SignalState.RED, 20, 40),
                                 (SignalState.GREEN, 40, 60), (SignalState.RED, 60, 100),
                                 (SignalState.GREEN, 100, 110)])  # fmt: skip
    got = [x for w in green_windows(ev, "main", 5) for x in (w.k, w.start, w.end)]
    assert got == pytest.approx([1, 10, 20, 2, 40, 60, 3, 100, 110, 4, 130, 150, 5, 190, 200])
    # contiguous green events merge into one window
    ev = with_events(r, "main", [(SignalState.GREEN, 10, 20), (SignalState.GREEN, 20, 30),
                                 (SignalState.RED, 30, 100)])  # fmt: skip
    assert [(w.start, w.end) for w in green_windows(ev, "main", 1)] == [(10.0, 30.0)]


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


def test_moving_vehicles_keep_their_headway_a_queue_the_discharge_headway() -> None:
    # 20 m spacing at 14 m/s: 1.43 s (>= 1 + 7/14 = 1.5 s floor -> 1.5); standing: 2 s
    h = follow_headways([0.0, 20.0, 27.0], [14.0, 14.0, 0.0], [5.0, 5.0, 5.0], AdvisoryParams())
    assert h[1:] == pytest.approx([1.5, 2.0])


def test_free_chain_marks_only_signal_delayed_vehicles_restricted() -> None:
    wins = (GreenWindow(1, 30.0, 80.0),)
    # 100 m at S_max arrives at 6.4 s, 24 s before the green: restricted; 600 m arrives at
    # 38 s, in the green: free
    lp = plan_lane([100.0, 600.0], [S_MAX] * 2, S_MAX, wins, P)
    assert lp.restricted == (True, False)
    assert lp.targets == pytest.approx((30.0, 600.0 / S_MAX))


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
    assert [p.restricted for p in plan.platoons] == [False, True]
    assert plan.platoons[1].target_arrival_s == pytest.approx(55.0)


# --- the saturation guards (docs/TUNING.md) ---------------------------------------------------

RED_THEN_SHORT_GREENS = (GreenWindow(1, 20.0, 24.0), GreenWindow(2, 110.0, 114.0))


def test_a_vehicle_that_cannot_make_the_next_green_is_left_free() -> None:
    # window 1 holds three vehicles (2 s headways in 4 s of green); the fourth waits a cycle
    d, s = [100.0, 108.0, 116.0, 124.0], [8.0] * 4
    paper = P.model_copy(update={"free_beyond_next_green": False})
    lp = plan_lane(d, s, S_MAX, RED_THEN_SHORT_GREENS, paper)
    assert lp.window_index == (0, 0, 0, 1) and lp.restricted == (True,) * 4
    lp = plan_lane(d, s, S_MAX, RED_THEN_SHORT_GREENS, P)
    assert lp.window_index == (0, 0, 0, 1) and lp.restricted == (True, True, True, False)


def test_no_restriction_just_behind_the_upstream_junction() -> None:
    # a 300 m path: the vehicle 250 m from the stop line entered it 50 m ago
    d, s = [100.0, 250.0], [S_MAX, S_MAX]
    wins = (GreenWindow(1, 60.0, 100.0),)
    assert plan_lane(d, s, S_MAX, wins, P, entries=(300.0,)).restricted == (True, True)
    buffered = P.model_copy(update={"entry_buffer_m": 120.0})
    assert plan_lane(d, s, S_MAX, wins, buffered, entries=(300.0,)).restricted == (True, False)
    assert plan_lane(d, s, S_MAX, wins, buffered).restricted == (True, True)  # no entries


def test_no_restriction_just_past_a_junction_inside_the_lane() -> None:
    # a 500 m path through a junction 180 m from the stop line: the vehicle at 100 m entered
    # 80 m ago, the one at 250 m is 70 m upstream of the junction (not past it)
    d, s = [100.0, 250.0], [S_MAX, S_MAX]
    wins = (GreenWindow(1, 60.0, 100.0),)
    buffered = P.model_copy(update={"entry_buffer_m": 120.0})
    lp = plan_lane(d, s, S_MAX, wins, buffered, entries=(500.0, 180.0))
    assert lp.restricted == (False, True)


# --- uncertain ends (actuated signals: the controller decides within minDur..maxDur) ---------


def uncertain(s: SPaT, group: str, lo: float, likely: float, hi: float) -> SPaT:
    """``s`` with ``group``'s current state ending between lo and hi s after it."""
    t = s.timestamp
    mv = s.movements[group].model_copy(
        update={"min_end": t + lo, "likely_end": t + likely, "max_end": t + hi}
    )
    return s.model_copy(update={"movements": {**s.movements, group: mv}})


def test_uncertain_ends_span_every_green_that_may_run() -> None:
    # plan path, main green ending 5..45 s from now: window 0 runs to the latest end, window 1
    # starts at the earliest (eq 4 from the earliest end: 5 + 4 + 2 + 28 + 4 + 2)
    s = uncertain(spat(), "main", 5.0, 20.0, 45.0)
    assert windows(s, "main", 2) == pytest.approx([0, 0.0, 45.0, 49.0, 1, 45.0, 95.0, 99.0])
    # a red that may end 10 s from now: the next green starts then at the earliest
    r = uncertain(spat(), "side", 10.0, 26.0, 40.0)
    assert windows(r, "side", 1) == pytest.approx([1, 10.0, 38.0, 42.0])
    # events: each state from its earliest start (the previous earliest end) to its latest end
    t = s.timestamp
    mv = s.movements["main"].model_copy(
        update={
            "upcoming": (
                MovementEvent(state=SignalState.YELLOW, start=t + 20, end=t + 24,
                              min_end=t + 9, max_end=t + 49),
                MovementEvent(state=SignalState.RED, start=t + 24, end=t + 60,
                              min_end=t + 20, max_end=t + 100),
                MovementEvent(state=SignalState.GREEN, start=t + 60, end=t + 110,
                              min_end=t + 30, max_end=t + 150),
            )
        }
    )  # fmt: skip
    ev = s.model_copy(update={"movements": {**s.movements, "main": mv}})
    assert windows(ev, "main", 2) == pytest.approx([0, 0.0, 45.0, 49.0, 1, 20.0, 150.0, 150.0])
    # certain ends (a fixed-time signal) keep the plain windows
    assert windows(uncertain(spat(), "main", 20.0, 20.0, 20.0), "main", 2) == windows(
        spat(), "main", 2
    )


def test_advice_never_holds_a_vehicle_back_from_a_green_that_may_still_run() -> None:
    imap = four_way_map()
    # 290 m at the limit arrives 18.5 s from now. The main green's next switch is 2 s away,
    # but the controller may hold it 40 s more (an actuated green past its minimum)
    bsms = [bsm_on(imap, "E_0", 290.0, S_MAX, "v")]
    certain = spat(main=(SignalState.GREEN, 2.0), side=(SignalState.RED, 8.0))
    plan = plan_intersection(certain, imap, bsms, P)
    assert [(p.window, p.restricted) for p in plan.platoons] == [(1, True)]
    extendable = uncertain(certain, "main", 2.0, 2.0, 40.0)
    plan = plan_intersection(extendable, imap, bsms, P)
    assert [(p.window, p.restricted) for p in plan.platoons] == [(0, False)]
    # a red that may end 10 s from now (or 40): a vehicle is advised to arrive at 10 s,
    # never later than the green could come
    red = uncertain(spat(main=(SignalState.RED, 26.0)), "main", 10.0, 26.0, 40.0)
    plan = plan_intersection(red, imap, [bsm_on(imap, "E_0", 100.0, S_MAX, "v")], P)
    assert [(p.window, p.restricted) for p in plan.platoons] == [(1, True)]
    assert plan.platoons[0].target_arrival_s == pytest.approx(10.0)


# --- a lane whose movements have different signals (Lane.movement_groups) --------------------


def test_union_windows_merge_the_greens_of_a_lanes_movements() -> None:
    through = (GreenWindow(1, 20.0, 50.0, 54.0), GreenWindow(2, 110.0, 140.0, 144.0))
    lead_left = (GreenWindow(1, 10.0, 22.0, 25.0), GreenWindow(2, 100.0, 112.0, 115.0))
    got = union_windows([through, lead_left], 4)
    assert got == (GreenWindow(1, 10.0, 50.0, 54.0), GreenWindow(2, 100.0, 140.0, 144.0))
    # a movement green now makes the first window the current one (case I)
    free_right = (GreenWindow(0, 0.0, 300.0, 300.0),)
    assert union_windows([through, free_right], 4) == (GreenWindow(0, 0.0, 300.0, 300.0),)
    assert union_windows([through], 1) == through[:1]


def test_a_lane_with_a_right_turn_that_is_never_red_is_not_held() -> None:
    imap = four_way_map()
    # main red for 30 s: a vehicle 100 m out would be held for the green ...
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.GREEN, 24.0))
    bsms = [bsm_on(imap, "E_0", 100.0, S_MAX, "v")]
    plan = plan_intersection(s, imap, bsms, P)
    assert [(p.window, p.restricted) for p in plan.platoons] == [(1, True)]
    # ... unless its lane also carries a movement that is green now (its turn may be free)
    approaches = tuple(
        a.model_copy(
            update={
                "lanes": tuple(
                    ln.model_copy(update={"movement_groups": ("side",)})
                    if ln.lane_id == "E_0" else ln
                    for ln in a.lanes
                )
            }
        )
        for a in imap.approaches
    )  # fmt: skip
    shared = imap.model_copy(update={"approaches": approaches})
    plan = plan_intersection(s, shared, bsms, P)
    assert [(p.window, p.restricted) for p in plan.platoons] == [(0, False)]


def _with_branch(
    imap: IntersectionMap, lane_id: str, at_m: float, groups: tuple[str, ...]
) -> IntersectionMap:
    """The MAP with a branch (a bay towards `groups`) at_m before `lane_id`'s stop line."""

    def branched(ln: Lane) -> Lane:
        (x0, y0), (x1, y1) = ln.polyline
        f = at_m / math.dist((x0, y0), (x1, y1))
        mid = (x1 - f * (x1 - x0), y1 - f * (y1 - y0))
        return ln.model_copy(
            update={"polyline": ((x0, y0), mid, (x1, y1)),
                    "branches": (Branch(node=1, groups=groups),)}
        )  # fmt: skip

    approaches = tuple(
        a.model_copy(
            update={"lanes": tuple(branched(ln) if ln.lane_id == lane_id else ln
                                   for ln in a.lanes)}
        )
        for a in imap.approaches
    )  # fmt: skip
    return imap.model_copy(update={"approaches": approaches})


def test_upstream_of_a_branch_a_lane_is_planned_on_the_union_past_it_on_its_own() -> None:
    # main red for 30 s, side green for 24 s; E_0 branches 75 m before its stop line into a bay
    # whose movement is "side"
    imap = _with_branch(four_way_map(), "E_0", 75.0, ("side",))
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.GREEN, 24.0))
    assert imap.signal_groups == {"main", "side"}

    def platoons(*at: float) -> list[tuple[int, bool, int]]:
        bsms = [bsm_on(imap, "E_0", d, S_MAX, f"v{d:g}") for d in at]
        plan = plan_intersection(s, imap, bsms, P)
        return [(p.window, p.restricted, len(p.vehicles)) for p in plan.platoons]

    assert platoons(50.0) == [(1, True, 1)]  # past the split: it goes straight, held for main
    assert platoons(100.0) == [(0, False, 1)]  # before it: may turn on the green side movement
    # behind a held vehicle it is held too: it cannot pass it, and it would reach the bay
    # after the side green either way, so it is planned as a through vehicle, in one platoon
    assert platoons(50.0, 100.0) == [(1, True, 2)]


def test_upstream_of_a_branch_a_vehicle_is_held_where_that_keeps_the_branch_green() -> None:
    """A leading left (the bay green now, the through movement 12 s later): the vehicle before
    the split is held for the through green when the left stays green with it (permitted),
    so a vehicle bound for the bay still gets its green; when the left ends first, or may end
    first (an actuated green's earliest end), it is not."""
    imap = _with_branch(four_way_map(), "E_0", 75.0, ("left",))
    now = 1000.0

    def left(green_s: float, earliest_s: float | None = None) -> MovementState:
        end = now + green_s
        lo = end if earliest_s is None else now + earliest_s
        return MovementState(
            state=SignalState.GREEN, min_end=lo, max_end=end, likely_end=end,
            upcoming=(MovementEvent(state=SignalState.YELLOW, start=end, end=end + 4.0),
                      MovementEvent(state=SignalState.RED, start=end + 4.0, end=end + 90.0),
                      MovementEvent(state=SignalState.GREEN, start=end + 90.0,
                                    end=end + 90.0 + green_s)),
        )  # fmt: skip

    base = spat(now, main=(SignalState.RED, 12.0), side=(SignalState.GREEN, 8.0))
    bsms = [bsm_on(imap, "E_0", 100.0, S_MAX, "v")]
    for mv, expect in [(left(62.0), (1, True)), (left(10.0), (0, False)),
                       (left(62.0, earliest_s=8.0), (0, False))]:  # fmt: skip
        s = base.model_copy(update={"movements": {**base.movements, "left": mv}})
        plan = plan_intersection(s, imap, bsms, P)
        assert [(p.window, p.restricted) for p in plan.platoons] == [expect]


def test_branch_nodes_are_interior_and_increasing() -> None:
    lane = four_way_map().approaches[0].lanes[0]
    pts = (lane.polyline[0], (-50.0, -1.6), (-30.0, -1.6), lane.polyline[1])
    with pytest.raises(ValueError, match="interior"):
        Lane(lane_id="x", signal_group="main", polyline=pts,
             branches=(Branch(node=3, groups=("side",)),))  # fmt: skip
    with pytest.raises(ValueError, match="increasing"):
        Lane(lane_id="x", signal_group="main", polyline=pts,
             branches=(Branch(node=2, groups=("a",)), Branch(node=1, groups=("b",))))  # fmt: skip


def test_a_red_approach_is_planned_to_cross_after_the_onset_at_its_stopping_distance() -> None:
    # until the green comes on the driver keeps S^2 / 2b to the line, which it covers in S / 2b
    wait = P.model_copy(update={"yellow_stop_decel": 4.5})
    red = (GreenWindow(1, 30.0, 80.0),)
    lp = plan_lane([100.0], [S_MAX], S_MAX, red, wait)
    assert lp.targets == pytest.approx((30.0 + S_MAX / 9.0,))
    at_onset = wait.model_copy(update={"red_keeps_stopping_distance": False})
    assert plan_lane([100.0], [S_MAX], S_MAX, red, at_onset).targets == pytest.approx((30.0,))
    # a standing queue's head reaches the line slowly: the lag is that of its arrival speed
    head = plan_lane([2.0], [0.0], S_MAX, red, wait).targets[0]
    assert head == pytest.approx(30.0 + math.sqrt(2.0 * wait.a_acc * 2.0) / 9.0)
    # a running green has no onset to wait for
    running = (GreenWindow(0, 0.0, 40.0),)
    assert plan_lane([100.0], [S_MAX], S_MAX, running, wait).targets == pytest.approx(
        (100.0 / S_MAX,)
    )

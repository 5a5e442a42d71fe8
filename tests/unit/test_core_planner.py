"""plan_intersection end to end on the synthetic 4-approach intersection."""

from __future__ import annotations

import math

import pytest
from test_core_support import S_MAX, bsm_on, four_way_map, spat

from advisory.follower import optimize_platoon
from advisory.messages import BSM, AdvisoryParams, Role, SignalState, SolverStatus
from advisory.planner import plan_intersection, saturation_held

# Hand-worked numbers below assume a 1 s MPC step, no green release, the paper's constant
# speed approach (arrival at speed has its own tests), no entry buffer and free vehicles left
# at their own pace (free_at_limit has its own test).
PARAMS = AdvisoryParams(
    dt_s=1.0,
    green_release_s=0.0,
    platoon_split_headway_s=4.0,
    launch_accel=0.0,
    entry_buffer_m=0.0,
    free_at_limit=False,
)


def test_every_matched_vehicle_gets_exactly_one_advisory() -> None:
    imap = four_way_map()
    bsms = [bsm_on(imap, "W_0", 20.0 + 30.0 * i, 12.0, f"w{i}") for i in range(9)]
    bsms += [bsm_on(imap, "S_1", 10.0 + 9.0 * i, 0.0, f"s{i}") for i in range(4)]
    plan = plan_intersection(spat(), imap, bsms, PARAMS)
    assert {v.vehicle_id for v in plan.matched} == {b.vehicle_id for b in bsms}
    advised = [a.vehicle_id for a in plan.advisories]
    for task in plan.tasks:
        advised += [a.vehicle_id for a in optimize_platoon(task)]
    assert sorted(advised) == sorted(b.vehicle_id for b in bsms)
    restricted = [p for p in plan.platoons if p.restricted and len(p.vehicles) > 1]
    assert len(plan.tasks) == len(restricted)


def test_a_vehicle_that_passes_anyway_is_free_and_fields() -> None:
    imap = four_way_map()
    s = spat()
    plan = plan_intersection(s, imap, [bsm_on(imap, "W_0", 100.0, 15.0, "a")], PARAMS)
    (adv,) = plan.advisories
    assert adv.role is Role.LEADER and adv.status is SolverStatus.FREE
    assert adv.speed == pytest.approx(S_MAX)  # for display: FREE is no restriction
    assert adv.tick == s.tick and adv.issued_at == s.timestamp
    assert adv.valid_until == s.timestamp + PARAMS.advisory_validity_s
    assert plan.platoons[0].window == 0
    assert plan.distances() == {"a": pytest.approx(100.0)}


def test_case_ii_leader_slows_down_for_next_green() -> None:
    imap = four_way_map(length=600.0)
    # side red for 40 s more: as eq 1 plans, 480 m away needs 480/40 = 12 m/s, inside
    # [11.18, S_max]; keeping its stopping distance until the onset, it crosses S_max / 2b later
    s = spat(main=(SignalState.RED, 50.0), side=(SignalState.RED, 40.0))
    at_onset = PARAMS.model_copy(update={"red_keeps_stopping_distance": False})
    plan = plan_intersection(s, imap, [bsm_on(imap, "S_0", 480.0, 13.0, "a")], at_onset)
    (adv,) = plan.advisories
    assert adv.status is SolverStatus.OPTIMAL
    assert plan.platoons[0].window == 1 and plan.platoons[0].restricted
    assert adv.speed == pytest.approx(480.0 / 40.0)
    plan = plan_intersection(s, imap, [bsm_on(imap, "S_0", 480.0, 13.0, "a")], PARAMS)
    lag = S_MAX / (2.0 * PARAMS.yellow_stop_decel)
    assert plan.advisories[0].speed == pytest.approx(480.0 / (40.0 + lag))


def test_slow_case_i_vehicle_is_advised_the_limit_only_where_it_would_miss() -> None:
    imap = four_way_map()
    # main green 12 s more (+ 4 s yellow): at 12 m/s, 200 m takes 16.7 s (misses), at S_max
    # eq 2 reaches the line within the green -> case I, the limit; 100 m at 12 m/s: free
    s = spat(main=(SignalState.GREEN, 12.0), side=(SignalState.RED, 18.0))
    plan = plan_intersection(
        s,
        imap,
        [bsm_on(imap, "W_0", 200.0, 12.0, "far"), bsm_on(imap, "W_1", 100.0, 12.0, "near")],
        PARAMS,
    )
    status = {a.vehicle_id: a.status for a in plan.advisories}
    assert status == {"far": SolverStatus.CASE_I, "near": SolverStatus.FREE}


def test_yellow_counts_for_a_vehicle_that_cannot_stop() -> None:
    imap = four_way_map()
    # green ends in 2 s; at 15 m/s 40 m takes 2.67 s: inside v / (2 b) = 1.7 s of yellow
    s = spat(main=(SignalState.GREEN, 2.0), side=(SignalState.RED, 8.0))
    one = [bsm_on(imap, "W_0", 40.0, 15.0, "a")]
    assert plan_intersection(s, imap, one, PARAMS).platoons[0].window == 0
    no_yellow = PARAMS.model_copy(update={"yellow_stop_decel": 0.0})
    assert plan_intersection(s, imap, one, no_yellow).platoons[0].window == 1


def test_stale_future_and_duplicate_bsms() -> None:
    imap = four_way_map()
    old = bsm_on(imap, "W_0", 80.0, 10.0, "a", ts=990.0)
    new = bsm_on(imap, "W_0", 60.0, 10.0, "a", ts=999.5)
    stale = bsm_on(imap, "W_1", 60.0, 10.0, "b", ts=997.0)
    future = bsm_on(imap, "W_1", 60.0, 10.0, "c", ts=1001.5)
    plan = plan_intersection(spat(), imap, [new, old, stale, future], PARAMS)
    assert plan.distances() == {"a": pytest.approx(60.0)}
    assert {(r.vehicle_id, r.reason) for r in plan.rejected} == {("b", "stale"), ("c", "future")}


def test_spat_of_another_signal_or_missing_group_raises() -> None:
    imap = four_way_map()
    with pytest.raises(ValueError, match="signal_id"):
        plan_intersection(spat(signal_id="J9"), imap, [], PARAMS)


def test_all_advisories_finite_and_in_range_in_a_dense_scene() -> None:
    imap = four_way_map()
    bsms = []
    for lane in ("W_0", "W_1", "E_0", "S_0", "N_1"):
        bsms += [
            bsm_on(imap, lane, 3.0 + 7.5 * i, float(min(i, 14)), f"{lane}-{i}") for i in range(30)
        ]
    for s in (spat(), spat(main=(SignalState.YELLOW, 2.0)), spat(main=(SignalState.RED, 30.0))):
        plan = plan_intersection(s, imap, bsms, PARAMS)
        advs = list(plan.advisories)
        for task in plan.tasks:
            advs += optimize_platoon(task)
        assert len(advs) == len(bsms)
        for a in advs:
            assert math.isfinite(a.speed) and 0.0 <= a.speed <= S_MAX


def test_case_ii_followers_carry_their_arrival_caps() -> None:
    imap = four_way_map()
    lane = imap.approaches[0].lanes[0].lane_id
    sp = spat(main=(SignalState.RED, 30.0), side=(SignalState.GREEN, 24.0))
    bsms = [bsm_on(imap, lane, d, 15.0, f"v{i}") for i, d in enumerate((150.0, 175.0, 200.0))]
    plan = plan_intersection(sp, imap, bsms, AdvisoryParams())
    followers = [f for t in plan.tasks for f in t.followers]
    assert followers and all(t.window >= 1 for t in plan.tasks)
    for t in plan.tasks:
        for f in t.followers:
            assert f.max_speed is not None and f.max_speed <= t.speed_limit
    # the same platoon in the current green is not capped
    green = plan_intersection(spat(main=(SignalState.GREEN, 40.0)), imap, bsms, AdvisoryParams())
    assert all(f.max_speed is None for t in green.tasks for f in t.followers)


def test_no_launch_point_hold_on_a_saturated_lane() -> None:
    imap = four_way_map()
    lane = imap.approaches[0].lanes[0].lane_id
    # main red 30 s more: a leader 60 m out would reach even its launch point far too early
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.GREEN, 24.0))
    # the lane-level rule alone (a saturated intersection frees everyone: the next test)
    base = AdvisoryParams(
        entry_buffer_m=0.0, free_beyond_next_green=False, advise_unsaturated_only=False
    )
    one = [bsm_on(imap, lane, 60.0, 10.0, "lead")]
    # a queue behind it that the next green (50 s at 2 s headways) cannot clear
    queue = one + [bsm_on(imap, lane, 70.0 + 7.5 * i, 0.0, f"q{i}") for i in range(30)]

    def lead_speed(bsms: list[BSM], params: AdvisoryParams) -> float:
        plan = plan_intersection(s, imap, bsms, params)
        return next(a.speed for a in plan.advisories if a.vehicle_id == "lead")

    held = lead_speed(one, base)
    assert held < 10.0  # unsaturated: brought to a stop at its launch point
    assert lead_speed(queue, base.model_copy(update={"hold_only_unsaturated": False})) == held
    no_hold = base.model_copy(update={"red_approach_decel": 0.0})
    assert lead_speed(queue, base) == pytest.approx(lead_speed(queue, no_hold))
    assert lead_speed(queue, base) > held


def test_free_at_limit_advises_every_slow_free_vehicle_the_limit() -> None:
    imap = four_way_map()
    s = spat(main=(SignalState.GREEN, 40.0))
    alone = [bsm_on(imap, "W_0", 100.0, 10.0, "slow")]
    status = {a.vehicle_id: a.status for a in plan_intersection(s, imap, alone, PARAMS).advisories}
    assert status == {"slow": SolverStatus.FREE}  # nobody behind it: left free
    fal = PARAMS.model_copy(update={"free_at_limit": True})
    (adv,) = plan_intersection(s, imap, alone, fal).advisories
    assert adv.status is SolverStatus.CASE_I and adv.speed == pytest.approx(S_MAX)


def test_a_saturated_intersection_leaves_every_vehicle_free() -> None:
    imap = four_way_map()
    main = imap.approaches[0].lanes[0].lane_id
    side = next(a for a in imap.approaches if a.lanes[0].signal_group != "main").lanes[0]
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.RED, 20.0))
    # a vehicle on the side street the advice would slow for its next green
    lone = [bsm_on(imap, side.lane_id, 150.0, 13.0, "side")]
    # and a queue on the main street that the next green (50 s at 2 s headways) cannot clear
    queue = [bsm_on(imap, main, 20.0 + 7.5 * i, 0.0, f"q{i}") for i in range(30)]
    on = AdvisoryParams(entry_buffer_m=0.0)
    base = on.model_copy(update={"advise_unsaturated_only": False})

    def statuses(bsms: list[BSM], params: AdvisoryParams) -> dict[str, SolverStatus]:
        return {a.vehicle_id: a.status for a in plan_intersection(s, imap, bsms, params).advisories}

    assert statuses(lone, on)["side"] is not SolverStatus.FREE  # unsaturated: advised
    assert statuses(lone + queue, base)["side"] is not SolverStatus.FREE  # the rule off
    saturated = plan_intersection(s, imap, lone + queue, on)
    assert any(pl.window >= 2 for pl in saturated.platoons)
    assert not saturated.tasks
    assert {a.status for a in saturated.advisories} == {SolverStatus.FREE}
    assert len(saturated.advisories) == 31  # every vehicle still gets its (free) advisory


def test_a_saturated_intersection_stays_free_for_the_hold_after_its_queue_clears() -> None:
    imap = four_way_map()
    side = next(a for a in imap.approaches if a.lanes[0].signal_group != "main").lanes[0]
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.RED, 20.0))
    lone = [bsm_on(imap, side.lane_id, 150.0, 13.0, "side")]  # advised when nothing is saturated
    on = AdvisoryParams(entry_buffer_m=0.0)
    cycle = s.cycle_s
    assert on.saturation_hold_cycles == 1.0 and cycle > 0.0

    def status(saturated_at: float | None, params: AdvisoryParams = on) -> SolverStatus:
        plan = plan_intersection(s, imap, lone, params, saturated_at=saturated_at)
        assert not plan.saturated  # this tick alone finds no saturated lane
        (adv,) = plan.advisories
        return adv.status

    assert status(None) is not SolverStatus.FREE
    assert status(s.timestamp - 0.9 * cycle) is SolverStatus.FREE  # saturated within a cycle
    assert status(s.timestamp - 1.1 * cycle) is not SolverStatus.FREE  # the hold is over
    two = on.model_copy(update={"saturation_hold_cycles": 2.0})
    assert status(s.timestamp - 1.1 * cycle, two) is SolverStatus.FREE
    off = on.model_copy(update={"saturation_hold_cycles": 0.0})
    assert status(s.timestamp - 0.1, off) is not SolverStatus.FREE
    rule_off = on.model_copy(update={"advise_unsaturated_only": False})
    assert status(s.timestamp - 0.1, rule_off) is not SolverStatus.FREE


def test_the_hold_counts_on_the_signal_clock_not_the_send_time() -> None:
    # a simulation 8x faster than real time: 200 s of signal time in 25 s of wall clock
    imap = four_way_map()
    side = next(a for a in imap.approaches if a.lanes[0].signal_group != "main").lanes[0]
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.RED, 20.0))
    lone = [bsm_on(imap, side.lane_id, 150.0, 13.0, "side")]
    on = AdvisoryParams(entry_buffer_m=0.0)
    fast = s.model_copy(update={"signal_time_s": 200.0})
    assert fast.signal_clock == 200.0 and s.signal_clock == s.timestamp
    mark = 200.0 - 1.1 * s.cycle_s  # more than a cycle back on the signal's clock
    assert not saturation_held(fast, mark, on)
    assert saturation_held(fast, 200.0 - 0.9 * s.cycle_s, on)
    assert not saturation_held(fast, 250.0, on)  # a mark ahead of the clock: restarted
    (adv,) = plan_intersection(fast, imap, lone, on, saturated_at=mark).advisories
    assert adv.status is not SolverStatus.FREE


@pytest.mark.parametrize("epoch", [1000.0, 1797333250.0225365, 3000000000.999])
def test_a_tick_exactly_one_cycle_after_the_saturated_one_is_released_at_any_epoch(
    epoch: float,
) -> None:
    params = AdvisoryParams()
    s = spat(now=epoch)
    for step_s in (1.0, 0.1, 0.001):  # ticks one cycle apart whatever the float rounding
        start = spat(now=epoch - round(s.cycle_s / step_s) * step_s).timestamp
        assert not saturation_held(s, start, params)
        assert saturation_held(s, start + 0.001, params)


def test_a_plan_reports_whether_this_tick_found_a_saturated_lane() -> None:
    imap = four_way_map()
    main = imap.approaches[0].lanes[0].lane_id
    s = spat(main=(SignalState.RED, 30.0), side=(SignalState.RED, 20.0))
    queue = [bsm_on(imap, main, 20.0 + 7.5 * i, 0.0, f"q{i}") for i in range(30)]
    params = AdvisoryParams(entry_buffer_m=0.0)
    assert plan_intersection(s, imap, queue, params).saturated
    assert not plan_intersection(s, imap, queue[:3], params).saturated

"""Equations of §3.2 against hand-worked numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from advisory.follower import control_bounds_eq31, gaps_eq17, kept_time_gap, target_gap_eq19
from advisory.kinematics import (
    arrival_at_speed,
    clamp_reachable,
    min_time_to_intersection_eq2,
    profile_speed,
)
from advisory.leader import (
    case_ii_speed,
    leader_bounds_eq14,
    leader_delay_eq13,
    leader_speed,
    solve_leader_eq13_14,
    travel_time_eq7_10,
)
from advisory.messages import AdvisoryParams, SolverStatus
from advisory.platoons import passes_within_eq1
from advisory.windows import available_time_eq3, available_time_eq4

# Hand-worked numbers below assume a 1 s MPC step, no green release and the paper's constant
# speed approach (no arrival at speed; tested on its own below).
P = AdvisoryParams(dt_s=1.0, green_release_s=0.0, platoon_split_headway_s=4.0, launch_accel=0.0)
OFF = 4.4704


def test_eq2_accelerate_then_cruise() -> None:
    # 5 m/s more at 2.5 m/s^2: 2 s over 25 m, then 175 m at 15 m/s.
    assert float(min_time_to_intersection_eq2(200.0, 10.0, 15.0, 2.5)) == pytest.approx(
        2.0 + 175.0 / 15.0
    )


def test_eq2_line_reached_while_accelerating_and_vectorised() -> None:
    t = min_time_to_intersection_eq2([10.0, 200.0, 0.0], [0.0, 10.0, 3.0], 15.0, 2.5)
    assert t == pytest.approx([math.sqrt(50.0) / 2.5, 2.0 + 175.0 / 15.0, 0.0])


def test_eq2_speeding_vehicle_counts_as_limit() -> None:
    assert float(min_time_to_intersection_eq2(150.0, 20.0, 15.0, 2.5)) == pytest.approx(10.0)


def test_eq1_eq3_eq4() -> None:
    assert list(passes_within_eq1([3.0, 5.0, 5.1], 5.0)) == [True, True, False]
    assert available_time_eq3(12.5) == 12.5
    assert available_time_eq3(-1.0) == 0.0
    assert available_time_eq4(20.0, [28.0], [4.0, 4.0], [2.0, 2.0]) == pytest.approx(60.0)


def test_eq13_zero_at_speed_limit_and_hand_values() -> None:
    kw = {"s_l": 10.0, "d": 100.0, "s_max": 15.0, "a_acc": 2.0, "a_brk": -4.0}
    assert float(leader_delay_eq13(15.0, **kw)) == pytest.approx(0.0, abs=1e-12)
    # speeding up to 12: (d + S^2/2a)(1/12 - 1/15) + (12 - 15)/(2a) = 125/60 - 0.75
    assert float(leader_delay_eq13(12.0, **kw)) == pytest.approx(125.0 / 60.0 - 0.75)
    # braking to 8: 0.5 s braking over 4.5 m, 95.5 m at 8 m/s, minus T(15) = 7.0833 s
    assert float(leader_delay_eq13(8.0, **kw)) == pytest.approx(0.5 + 95.5 / 8.0 - 85.0 / 12.0)


def test_eq7_10_line_reached_before_target_speed() -> None:
    # 5 m from standstill at 2.5 m/s^2 toward 15 m/s: the line comes first, t = 2 s.
    assert float(travel_time_eq7_10(5.0, 15.0, 0.0, 2.5, -4.5)) == pytest.approx(2.0)
    # cannot stop before the line: 10 m at 10 m/s braking at 4.5 -> crosses during braking
    t = float(travel_time_eq7_10(10.0, 0.0, 10.0, 2.5, -4.5))
    assert 10.0 * t - 2.25 * t * t == pytest.approx(10.0)


def test_eq14_bounds_both_branches() -> None:
    lb = 15.0 - OFF
    assert leader_bounds_eq14(250.0, 20.0, 15.0, OFF) == pytest.approx((lb, 12.5))
    assert leader_bounds_eq14(400.0, 20.0, 15.0, OFF) == pytest.approx((lb, 15.0))
    assert leader_bounds_eq14(200.0, 20.0, 15.0, OFF) == pytest.approx((lb, lb))  # 10 < floor
    assert leader_bounds_eq14(5.0, 0.0, 15.0, OFF) == pytest.approx((lb, 15.0))  # t_avail <= 0


def test_leader_solution_is_the_bracket_top() -> None:
    # eq 13 decreases towards S_max, so the optimum is UB in both eq 14 branches.
    assert solve_leader_eq13_14(250.0, 12.0, 20.0, 15.0, P) == pytest.approx(12.5)
    assert solve_leader_eq13_14(200.0, 12.0, 20.0, 15.0, P) == pytest.approx(15.0 - OFF)
    # brute-force check of the piecewise minimiser on a grid
    for d, s in ((30.0, 14.0), (300.0, 2.0), (8.0, 12.0)):
        lb, ub = leader_bounds_eq14(d, 15.0, 15.646, OFF)
        grid = np.linspace(lb, ub, 2001)
        best = grid[np.argmin(leader_delay_eq13(grid, s, d, 15.646, P.a_acc, P.a_brk))]
        v = solve_leader_eq13_14(d, s, 15.0, 15.646, P)
        assert (
            float(leader_delay_eq13(v, s, d, 15.646, P.a_acc, P.a_brk))
            <= float(leader_delay_eq13(best, s, d, 15.646, P.a_acc, P.a_brk)) + 1e-12
        )


def test_leader_corner_cases() -> None:
    # case I: S_max, then the physical clamp (only +2.6 m/s in one step)
    speed, status = leader_speed(50.0, 5.0, 15.0, 0, 10.0, P)
    assert speed == pytest.approx(7.6) and status is SolverStatus.CASE_I
    # stopped leader at a red line: eq 14 floor 10.5 -> reachable clamp 2.6 ...
    no_cap = P.model_copy(update={"red_approach_decel": 0.0})
    assert leader_speed(5.0, 0.0, 15.0, 1, 30.0, no_cap)[0] == pytest.approx(2.6)
    # ... and the early-arrival cap sqrt(2 b d) applies when it binds inside the clamp
    assert leader_speed(10.0, 8.0, 15.0, 1, 30.0, no_cap)[0] == pytest.approx(15.0 - OFF)
    assert leader_speed(10.0, 8.0, 15.0, 1, 30.0, P)[0] == pytest.approx(math.sqrt(40.0))
    assert leader_speed(0.0, 0.0, 15.0, 1, 30.0, P)[0] == pytest.approx(0.0)
    # green about to start (t_avail <= 0): UB = S_max
    assert leader_speed(40.0, 14.0, 15.0, 1, 0.0, P)[0] == pytest.approx(15.0)


def test_reachable_clamp_never_above_the_limit() -> None:
    assert float(clamp_reachable(15.0, 0.0, 15.0, 2.6, -4.5, 1.0)) == pytest.approx(2.6)
    assert float(clamp_reachable(0.0, 12.0, 15.0, 2.6, -4.5, 1.0)) == pytest.approx(7.5)
    # 10 m/s over the limit: the advisory is the limit, never above it
    assert float(clamp_reachable(25.0, 25.0, 15.0, 2.6, -4.5, 1.0)) == pytest.approx(15.0)


def test_eq17_eq19_eq31() -> None:
    assert gaps_eq17([0.0, 30.0, 40.0], [5.0, 4.0, 5.0]) == pytest.approx([25.0, 6.0])
    assert target_gap_eq19([10.0, 0.0], 2.0, 2.0) == pytest.approx([22.0, 2.0])
    lo, hi = control_bounds_eq31([10.0, 1.0, 20.0], 15.0, 2.6, -4.5, 1.0)
    # 20 m/s with an arrival cap at 15: eq 31 is empty; braking at a_Brk (u = 20 - 2.25) wins
    assert lo == pytest.approx([7.75, 0.5, 17.75])
    assert hi == pytest.approx([11.3, 2.3, 17.75])
    # ... but when 15 is the speed limit itself, the limit wins: u = (20 + 15) / 2
    lo, hi = control_bounds_eq31([10.0, 20.0], 15.0, 2.6, -4.5, 1.0, limit=15.0)
    assert lo == pytest.approx([7.75, 17.5]) and hi == pytest.approx([11.3, 17.5])


def test_kept_time_gap_between_floor_and_t_g() -> None:
    # gaps 14, 30, 6 m at 10 m/s (g_stand 2): kept 1.2 s, 2.8 s -> T_g 2, 0.4 s -> floor 1
    t = kept_time_gap([14.0, 30.0, 6.0, 5.0], [10.0, 10.0, 10.0, 0.0], 2.0, 1.0, 2.0)
    assert t == pytest.approx([1.2, 2.0, 1.0, 2.0])
    # min_time_gap_s >= T_g: the paper's constant time gap
    assert kept_time_gap([14.0], [10.0], 2.0, 2.0, 2.0) == pytest.approx([2.0])


def test_arrival_at_speed_profile_reaches_the_line_on_time_at_full_speed() -> None:
    # 300 m in 30 s at 1.5 m/s^2 to 15.646: S t + (v - S)^2 / 2a = d
    s, t1 = arrival_at_speed(300.0, 30.0, 15.646, 1.5)
    assert s * 30.0 + (15.646 - s) ** 2 / 3.0 == pytest.approx(300.0)
    assert t1 == pytest.approx(30.0 - (15.646 - s) / 1.5)
    assert profile_speed(s, t1, 15.646, 1.5, 0.0) == s
    assert profile_speed(s, t1, 15.646, 1.5, 30.0) == pytest.approx(15.646)
    # early enough at full speed: no slowing; no time at all: full speed
    assert arrival_at_speed(600.0, 30.0, 15.646, 1.5) == (15.646, 30.0)
    assert arrival_at_speed(10.0, 0.0, 15.646, 1.5)[0] == 15.646
    # too close to accelerate to full speed: accelerate throughout, S = d/t - a t/2
    s, t1 = arrival_at_speed(30.0, 5.0, 15.646, 1.5)
    assert (s, t1) == pytest.approx((30.0 / 5.0 - 3.75, 0.0))
    # must stand first: standing start sqrt(2 d / a) before the target time
    s, t1 = arrival_at_speed(12.0, 20.0, 15.646, 1.5)
    assert (s, t1) == pytest.approx((0.0, 20.0 - 4.0))


def test_case_ii_speed_with_arrival_at_speed() -> None:
    params = AdvisoryParams(dt_s=1.0, green_release_s=0.0)
    s_max = 15.646
    floor = s_max - OFF
    # 400 m, green in 30 s: cruise part of the profile (12.7 m/s) is eq 14's bound
    cruise, _ = arrival_at_speed(400.0, 30.0, s_max, params.launch_accel)
    assert case_ii_speed(400.0, 14.0, s_max, 30.0, params, leader=True) == pytest.approx(cruise)
    # 200 m, green in 40 s: even the floor is too early, so the leader approaches so as to
    # stop at its launch point (where the profile's acceleration starts) -- here still the floor
    assert case_ii_speed(200.0, 11.0, s_max, 40.0, params, leader=True) == pytest.approx(floor)
    # ... and once it is there, it waits (0) until the launch; followers may not crawl either
    assert case_ii_speed(80.0, 0.0, s_max, 30.0, params, leader=True) == pytest.approx(0.0)
    # launch: 6 s before the target, 27 m away -> accelerate along the profile
    assert case_ii_speed(27.0, 0.0, s_max, 6.0, params, leader=True) > 1.0


def test_green_release_advises_s_max_just_before_the_green() -> None:
    params = AdvisoryParams(dt_s=3.0, green_release_s=1.5)
    # stopped at the line, green in 1 s: no cap that would hold the queue at the onset
    speed, status = leader_speed(1.0, 0.0, 15.0, 1, 1.0, params)
    assert speed == pytest.approx(min(15.0, 0.0 + 2.6 * 3.0))
    assert status is SolverStatus.OPTIMAL
    # green in 10 s: the comfortable-stop cap still applies
    slow, _ = leader_speed(1.0, 0.0, 15.0, 1, 10.0, params)
    assert slow < 3.0

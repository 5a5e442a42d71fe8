"""Synthetic messages: the one set of builders shared by tests, fuzzing and benchmarks.

A cross intersection centred at (cx, 0) in the reference corridor's layout (DESIGN §6): main
street along x, two lanes per direction at y = -1.6/-4.8 (eastbound) and 1.6/4.8 (westbound),
35 mph; cross street along y, one lane per direction, 25 mph; stop lines 10 m from the centre.
Its two-phase plan (main 50/4/2, side 28/4/2), SPaTs with the main street red for a while
(case II: platoons form), and CVs approaching in platoons.

tests/fixtures/cv_fixtures.py builds signal J1 (and the events/ files) from these,
cvadvisory.cloud.bench its corridor of N signals, tests/fuzz its valid inputs; the platoon
tasks (random and QP-stressing) feed the QP property tests and ``cvadvisory bench core``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.messages import (
    BSM,
    AdvisoryParams,
    MovementState,
    PlanPhase,
    PlatoonTask,
    SignalState,
    SPaT,
    VehicleState,
)

MPH = 0.44704
MAIN_MPS = 35 * MPH
SIDE_MPS = 25 * MPH
STOP_M = 10.0  # stop line to the intersection centre
SIDE_LEN_M = 290.0  # cross-street approach length
SPACING_M = 600.0  # between the signals of a corridor
MAIN_LANES_Y = (("EB_0", -1.6), ("EB_1", -4.8), ("WB_0", 1.6), ("WB_1", 4.8))


def cross_map(signal_id: str, cx: float, main_len_m: float) -> IntersectionMap:
    """The cross intersection at (cx, 0) with main-street approaches ``main_len_m`` long."""
    west, east = cx - STOP_M - main_len_m, cx + STOP_M + main_len_m
    side = STOP_M + SIDE_LEN_M

    def lane(lid: str, group: str, a: tuple[float, float], b: tuple[float, float]) -> Lane:
        return Lane(lane_id=lid, signal_group=group, polyline=(a, b))

    return IntersectionMap(
        signal_id=signal_id,
        approaches=(
            Approach(
                approach_id="EB",
                speed_limit=MAIN_MPS,
                lanes=(
                    lane("EB_0", "main", (west, -1.6), (cx - STOP_M, -1.6)),
                    lane("EB_1", "main", (west, -4.8), (cx - STOP_M, -4.8)),
                ),
            ),
            Approach(
                approach_id="WB",
                speed_limit=MAIN_MPS,
                lanes=(
                    lane("WB_0", "main", (east, 1.6), (cx + STOP_M, 1.6)),
                    lane("WB_1", "main", (east, 4.8), (cx + STOP_M, 4.8)),
                ),
            ),
            Approach(
                approach_id="NB",
                speed_limit=SIDE_MPS,
                lanes=(lane("NB_0", "side", (cx + 1.6, -side), (cx + 1.6, -STOP_M)),),
            ),
            Approach(
                approach_id="SB",
                speed_limit=SIDE_MPS,
                lanes=(lane("SB_0", "side", (cx - 1.6, side), (cx - 1.6, STOP_M)),),
            ),
        ),
    )


def two_phase_plan() -> tuple[PlanPhase, ...]:
    """DESIGN §6: cycle 90 s, main 50/4/2, side 28/4/2."""
    return (
        PlanPhase(green_groups=("main",), green_s=50.0, yellow_s=4.0, all_red_s=2.0),
        PlanPhase(green_groups=("side",), green_s=28.0, yellow_s=4.0, all_red_s=2.0),
    )


def red_main_spat(
    signal_id: str,
    timestamp: float,
    main_red_left_s: float = 10.0,
    plan: tuple[PlanPhase, ...] | None = None,
) -> SPaT:
    """Main street red for ``main_red_left_s`` more seconds (side green, then yellow + all-red)."""
    main_end = timestamp + main_red_left_s
    side_end = max(timestamp, main_end - 6.0)  # side yellow 4 s + all-red 2 s
    return SPaT(
        signal_id=signal_id,
        timestamp=timestamp,
        movements={
            "main": MovementState(
                state=SignalState.RED, min_end=main_end, max_end=main_end, likely_end=main_end
            ),
            "side": MovementState(
                state=SignalState.GREEN if side_end > timestamp else SignalState.YELLOW,
                min_end=side_end,
                max_end=side_end,
                likely_end=side_end,
            ),
        },
        plan=plan or two_phase_plan(),
    )


def platoon_bsms(
    maps: Sequence[IntersectionMap],
    t: float,
    cvs_per_signal: int,
    advance_m: float = 0.0,
    centres: Sequence[float] | None = None,
) -> list[BSM]:
    """CVs on the four main-street lanes of each map (the i-th map centred at ``centres[i]``,
    by default a corridor spaced ``SPACING_M``), in platoons of 4 (25 m gaps) with 120 m between
    platoons, reported 0.2 s before ``t``; ``advance_m`` moves everybody toward the stop line."""
    out: list[BSM] = []
    for k, m in enumerate(maps):
        cx = centres[k] if centres is not None else SPACING_M * (k + 1)
        for i in range(cvs_per_signal):
            lane = i % 4
            j = i // 4  # rank on the lane
            dist = max(5.0, 40.0 + (j % 4) * 25.0 + (j // 4) * 120.0 - advance_m)
            eb = lane < 2
            y = MAIN_LANES_Y[lane][1]
            x = cx - STOP_M - dist if eb else cx + STOP_M + dist
            out.append(
                BSM(
                    vehicle_id=f"{m.signal_id}_cv{i}",
                    timestamp=t - 0.2,
                    x=x,
                    y=y,
                    speed=14.0 + (i % 3) * 0.5,
                    heading_deg=90.0 if eb else 270.0,
                    accel=0.0,
                )
            )
    return out


def random_task(n_followers: int, rng: np.random.Generator) -> PlatoonTask:
    d = float(rng.uniform(0.0, 50.0))
    speeds = rng.uniform(0.0, MAIN_MPS, n_followers + 1)
    states = []
    for i in range(n_followers + 1):
        states.append(VehicleState(vehicle_id=f"v{i}", distance=d, speed=float(speeds[i])))
        d += 5.0 + float(rng.uniform(1.0, 40.0))
    lead_adv = float(np.clip(speeds[0] + rng.uniform(-4.5, 2.6), 0.0, MAIN_MPS))
    return PlatoonTask(
        signal_id="B1",
        tick=1,
        platoon_id="B1:p",
        lane_id="W_0",
        window=1,
        issued_at=1.0,
        valid_until=4.0,
        speed_limit=MAIN_MPS,
        leader=states[0],
        leader_advisory=lead_adv,
        followers=tuple(states[1:]),
    )


def hard_platoon_task(
    rng: np.random.Generator,
    n_followers: int,
    *,
    max_speed: float = 20.0,
    gaps: tuple[float, float] = (2.0, 80.0),
    cap_share: float = 0.3,
    s_max: float = MAIN_MPS,
) -> PlatoonTask:
    """A platoon drawn to stress the follower QP: speeds 0..max_speed (some above the limit),
    bumper gaps in ``gaps`` (many below the CTG target, so often infeasible), a planned-arrival
    cap on ``cap_share`` of the followers (anywhere in 0..max_speed, often far below the
    speed), the leader's advisory anywhere it can reach in one MPC step."""
    p = AdvisoryParams()
    d = float(rng.uniform(0.0, 50.0))
    states = []
    for i in range(n_followers + 1):
        length = float(rng.uniform(4.0, 7.0))
        cap = float(rng.uniform(0.0, max_speed)) if i and rng.random() < cap_share else None
        speed = float(rng.uniform(0.0, max_speed))
        states.append(
            VehicleState(vehicle_id=f"v{i}", distance=d, speed=speed, length=length, max_speed=cap)
        )
        d += length + float(rng.uniform(*gaps))
    lead = states[0]
    lead_adv = float(
        np.clip(
            lead.speed + rng.uniform(p.a_brk * p.dt_s, p.a_acc * p.dt_s),
            max(0.0, lead.speed + p.a_brk * p.dt_s),
            max(s_max, lead.speed + p.a_brk * p.dt_s),
        )
    )
    return PlatoonTask(
        signal_id="B1",
        tick=1,
        platoon_id="B1:p",
        lane_id="W_0",
        window=int(rng.integers(0, 3)),
        issued_at=1.0,
        valid_until=4.0,
        speed_limit=s_max,
        leader=lead,
        leader_advisory=lead_adv,
        followers=tuple(states[1:]),
    )

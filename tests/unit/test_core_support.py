"""Synthetic 4-approach intersection, SPaT and BSM builders shared by the core tests (no tests)."""

from __future__ import annotations

import math

from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.messages import BSM, MovementState, PlanPhase, SignalState, SPaT

S_MAX = 15.646  # 35 mph
APPROACH_LEN = 300.0


def four_way_map(signal_id: str = "J1", length: float = APPROACH_LEN) -> IntersectionMap:
    """Stop lines 10 m from the centre; 2 lanes per approach, lane centres 1.6 m / 4.8 m off."""
    approaches = []
    # (approach id, signal group, unit travel direction)
    specs = [
        ("W", "main", (1.0, 0.0)),
        ("E", "main", (-1.0, 0.0)),
        ("S", "side", (0.0, 1.0)),
        ("N", "side", (0.0, -1.0)),
    ]
    for aid, group, (ux, uy) in specs:
        lanes = []
        for k, off in enumerate((1.6, 4.8)):
            # right-hand traffic: offset to the right of the travel direction
            rx, ry = uy, -ux
            end = (-10.0 * ux + off * rx, -10.0 * uy + off * ry)
            start = (end[0] - length * ux, end[1] - length * uy)
            lanes.append(Lane(lane_id=f"{aid}_{k}", signal_group=group, polyline=(start, end)))
        approaches.append(Approach(approach_id=aid, speed_limit=S_MAX, lanes=tuple(lanes)))
    return IntersectionMap(signal_id=signal_id, approaches=tuple(approaches))


def plan() -> tuple[PlanPhase, ...]:
    return (
        PlanPhase(green_groups=("main",), green_s=50.0, yellow_s=4.0, all_red_s=2.0),
        PlanPhase(green_groups=("side",), green_s=28.0, yellow_s=4.0, all_red_s=2.0),
    )


def spat(
    now: float = 1000.0,
    main: tuple[SignalState, float] = (SignalState.GREEN, 20.0),
    side: tuple[SignalState, float] = (SignalState.RED, 26.0),
    signal_id: str = "J1",
) -> SPaT:
    """SPaT at ``now``; each group given as (state, seconds until that state ends)."""

    def mv(state: SignalState, rem: float) -> MovementState:
        t = now + rem
        return MovementState(state=state, min_end=t, max_end=t, likely_end=t)

    return SPaT(
        signal_id=signal_id,
        timestamp=now,
        movements={"main": mv(*main), "side": mv(*side)},
        plan=plan(),
    )


def bsm_on(
    imap: IntersectionMap,
    lane_id: str,
    distance: float,
    speed: float,
    vid: str,
    ts: float = 1000.0,
    lateral: float = 0.0,
    heading_offset_deg: float = 0.0,
) -> BSM:
    """BSM whose front bumper lies ``distance`` before the stop line of a straight lane."""
    lane = next(ln for a in imap.approaches for ln in a.lanes if ln.lane_id == lane_id)
    (x0, y0), (x1, y1) = lane.polyline[-2], lane.polyline[-1]
    seg = math.dist((x0, y0), (x1, y1))
    ux, uy = (x1 - x0) / seg, (y1 - y0) / seg
    x = x1 - distance * ux + lateral * uy
    y = y1 - distance * uy - lateral * ux
    heading = (math.degrees(math.atan2(ux, uy)) + heading_offset_deg) % 360.0
    return BSM(
        vehicle_id=vid,
        timestamp=ts,
        x=x,
        y=y,
        speed=speed,
        heading_deg=heading,
        accel=0.0,
        length=5.0,
    )

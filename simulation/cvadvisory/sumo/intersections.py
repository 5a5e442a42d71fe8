"""Intersection MAP and timing plans derived from a SUMO network and its signal programs.

MAP (per traffic light): one approach per incoming edge of the signal's controlled links, one
lane per incoming lane; the lane polyline is SUMO's lane shape (it ends at the stop line), the
signal group is the link index (as str) of the lane's straight connection (or its first one when
none goes straight), the approach speed limit is the lane speed.

Plan: the program's phases folded into `PlanPhase`s; a phase with any green ('G'/'g') starts a
plan phase, the non-green phases after it are its yellow (a 'y'/'Y' in the state) or all-red time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import sumolib

from advisory.messages import Approach, IntersectionMap, Lane, PlanPhase, SignalState

_GREEN = frozenset("Gg")
_YELLOW = frozenset("yY")


def link_class(ch: str) -> SignalState:
    """SAE J2735 class of one SUMO link state character."""
    if ch in _GREEN or ch in "oO":  # off/blinking: no signal restriction, treat as permitted
        return SignalState.GREEN
    if ch in _YELLOW:
        return SignalState.YELLOW
    return SignalState.RED  # r, s (right-on-red counts as stop), u (red-yellow)


@dataclass(frozen=True)
class ProgramPhase:
    state: str
    duration: float
    min_dur: float
    max_dur: float


def green_links(phases: Sequence[ProgramPhase]) -> set[int]:
    """Link indices green in at least one phase: the signal groups a SPaT can describe."""
    return {i for p in phases for i, ch in enumerate(p.state) if ch in _GREEN}


def plan_from_phases(phases: Sequence[ProgramPhase]) -> tuple[PlanPhase, ...]:
    """Fold a SUMO program into plan phases (cycle order, starting at the first green phase)."""
    starts = [i for i, p in enumerate(phases) if any(ch in _GREEN for ch in p.state)]
    if not starts:
        raise ValueError("the signal program has no green phase")
    n = len(phases)
    rotated = [phases[(starts[0] + k) % n] for k in range(n)]
    plan: list[PlanPhase] = []
    greens: tuple[str, ...] = ()
    green_s = yellow_s = all_red_s = 0.0

    def flush() -> None:
        if greens:
            plan.append(
                PlanPhase(
                    green_groups=greens, green_s=green_s, yellow_s=yellow_s, all_red_s=all_red_s
                )
            )

    for p in rotated:
        g = tuple(str(i) for i, ch in enumerate(p.state) if ch in _GREEN)
        if g:
            flush()
            greens, green_s, yellow_s, all_red_s = g, float(p.duration), 0.0, 0.0
        elif any(ch in _YELLOW for ch in p.state):
            yellow_s += float(p.duration)
        else:
            all_red_s += float(p.duration)
    flush()
    return tuple(plan)


def _lane_group(lane: sumolib.net.lane.Lane, tls_id: str) -> str | None:
    conns = [c for c in lane.getOutgoing() if c.getTLSID() == tls_id and c.getTLLinkIndex() >= 0]
    if not conns:
        return None
    straight = [c for c in conns if c.getDirection() == "s"]
    return str((straight or conns)[0].getTLLinkIndex())


def maps_from_net(
    net: sumolib.net.Net | Path | str, usable_groups: dict[str, set[str]] | None = None
) -> list[IntersectionMap]:
    """One MAP per traffic light of the net.

    usable_groups (signal id -> groups the running program ever shows green) drops lanes whose
    group is never green, since no SPaT could describe them.
    """
    if not isinstance(net, sumolib.net.Net):
        net = sumolib.net.readNet(str(net), withInternal=False)
    maps: list[IntersectionMap] = []
    for tls in sorted(net.getTrafficLights(), key=lambda t: t.getID()):
        tls_id = tls.getID()
        by_edge: dict[str, list[Lane]] = {}
        speed: dict[str, float] = {}
        seen: set[str] = set()
        for in_lane, _out_lane, _idx in tls.getConnections():
            lane_id = in_lane.getID()
            if lane_id in seen:
                continue
            seen.add(lane_id)
            group = _lane_group(in_lane, tls_id)
            if group is None:
                continue
            if usable_groups is not None and group not in usable_groups.get(tls_id, set()):
                continue
            edge_id = in_lane.getEdge().getID()
            by_edge.setdefault(edge_id, []).append(
                Lane(
                    lane_id=lane_id,
                    signal_group=group,
                    polyline=tuple((float(x), float(y)) for x, y in in_lane.getShape()),
                    width=float(min(max(in_lane.getWidth(), 0.1), 10.0)),
                )
            )
            speed[edge_id] = max(speed.get(edge_id, 0.0), float(in_lane.getSpeed()))
        approaches = tuple(
            Approach(
                approach_id=edge_id,
                speed_limit=speed[edge_id],
                lanes=tuple(sorted(lanes, key=lambda ln: ln.lane_id)),
            )
            for edge_id, lanes in sorted(by_edge.items())
        )
        if approaches:
            maps.append(IntersectionMap(signal_id=tls_id, approaches=approaches))
    return maps


def approach_length(imap: IntersectionMap) -> float:
    """Longest approach lane of the MAP (m): the range within which CVs are advised."""
    return max(
        sum(math.dist(a, b) for a, b in zip(ln.polyline, ln.polyline[1:], strict=False))
        for ap in imap.approaches
        for ln in ap.lanes
    )

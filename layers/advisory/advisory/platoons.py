"""CV platoon identification (paper §3.2.1, eqs 1-4) generalised to the k-th green window.

Green windows of a signal group, in seconds after the SPaT timestamp:
- window 0 (case I) exists only when the group is green: [0, t_remain] (eq 3);
- window 1 (case II) starts at eq 4 generalised: t_remain of the current interval plus every
  interval of the cycle until the group's phase is green again (the other phases' green, all
  yellows and all-reds). For a red group the SPaT's ``likely_end`` already is the green onset
  (J2735: the time the current movement state ends), so it is used directly;
- window k >= 2 repeats window 1 every cycle (``SPaT.cycle_s``), up to
  ``params.max_green_windows`` windows in total.
A group served by several phases uses the first phase that serves it for the plan intervals.

Lane planning, nearest vehicle first (every matched CV gets a window and a target arrival):
  a_j = max(eq 2 earliest arrival, a_{j-1} + discharge_headway_s, start of the window),
placed in the first window (never earlier than its predecessor's) whose end a_j still meets,
i.e. eq 1 with the target arrival in place of the free-flow minimum. A vehicle that meets no
window end is put in the last window with its a_j (it is still advised).

Platoon splits: a lane's ordered vehicles start a new platoon when (a) the window changes,
(b) the difference of eq 2 earliest arrivals to the predecessor exceeds
``platoon_split_headway_s`` (a free-flow time headway; it stays small inside a stopped queue,
unlike a distance/speed headway), or (c) the platoon already holds ``max_platoon_size`` vehicles
(leader included). The leader is the platoon's first (nearest) vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import min_time_to_intersection_eq2
from .mapmatch import MatchedVehicle
from .messages import AdvisoryParams, SignalState, SPaT


@dataclass(frozen=True, slots=True)
class GreenWindow:
    """k = 0 current green (case I), k >= 1 the k-th next green; seconds after the SPaT time."""

    k: int
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class Platoon:
    platoon_id: str
    lane_id: str
    signal_group: str
    window: int
    vehicles: tuple[MatchedVehicle, ...]  # leader first
    speed_limit: float
    target_arrival_s: float  # leader's target arrival, s after the SPaT timestamp (t_avail)
    arrival_targets_s: tuple[float, ...] = ()  # every vehicle's target arrival, same order

    @property
    def leader(self) -> MatchedVehicle:
        return self.vehicles[0]

    @property
    def followers(self) -> tuple[MatchedVehicle, ...]:
        return self.vehicles[1:]


def passes_within_eq1(min_time: ArrayLike, t_avail: ArrayLike) -> NDArray[np.bool_]:
    """Eq 1: a vehicle belongs to the window when min t_int(k) <= t_avail(k)."""
    out: NDArray[np.bool_] = np.asarray(min_time, dtype=np.float64) <= np.asarray(
        t_avail, dtype=np.float64
    )
    return out


def available_time_eq3(t_remain: float) -> float:
    """Eq 3: case I available time is the remaining green, t_avail = t_remain."""
    return max(t_remain, 0.0)


def available_time_eq4(
    t_remain: float,
    other_greens: Sequence[float],
    yellows: Sequence[float],
    all_reds: Sequence[float],
) -> float:
    """Eq 4: case II available time t_remain + sum t_G + sum t_Y + sum t_AR (to next green)."""
    return (
        max(t_remain, 0.0) + float(sum(other_greens)) + float(sum(yellows)) + float(sum(all_reds))
    )


def green_windows(spat: SPaT, group: str, max_windows: int) -> tuple[GreenWindow, ...]:
    """Green windows of ``group`` relative to ``spat.timestamp`` (see the module docstring)."""
    mv = spat.movements[group]
    t_remain = max(mv.likely_end - spat.timestamp, 0.0)
    own = next(i for i, p in enumerate(spat.plan) if group in p.green_groups)
    phase = spat.plan[own]
    others = [p for i, p in enumerate(spat.plan) if i != own]
    other_greens = [p.green_s for p in others]
    other_yellows = [p.yellow_s for p in others]
    other_ars = [p.all_red_s for p in others]
    windows: list[GreenWindow] = []
    if mv.state is SignalState.GREEN:
        windows.append(GreenWindow(0, 0.0, available_time_eq3(t_remain)))
        first = available_time_eq4(
            t_remain, other_greens, [phase.yellow_s, *other_yellows], [phase.all_red_s, *other_ars]
        )
    elif mv.state is SignalState.YELLOW:
        first = available_time_eq4(
            t_remain, other_greens, other_yellows, [phase.all_red_s, *other_ars]
        )
    else:
        first = t_remain
    cycle = spat.cycle_s
    k = 1
    while len(windows) < max_windows:
        start = first + (k - 1) * cycle
        windows.append(GreenWindow(k, start, start + phase.green_s))
        k += 1
    return tuple(windows)


@dataclass(frozen=True, slots=True)
class LanePlan:
    """Per-vehicle plan of one lane, nearest first."""

    window_index: tuple[int, ...]  # index into the windows tuple
    targets: tuple[float, ...]
    earliest: tuple[float, ...]


def plan_lane(
    distances: ArrayLike,
    speeds: ArrayLike,
    s_max: float,
    windows: Sequence[GreenWindow],
    params: AdvisoryParams,
) -> LanePlan:
    """Target arrival and window of each vehicle of one lane, given nearest first."""
    eta = min_time_to_intersection_eq2(distances, speeds, s_max, params.a_acc)
    h = params.discharge_headway_s
    w_idx: list[int] = []
    targets: list[float] = []
    w = 0
    prev = -np.inf
    last = len(windows) - 1
    for e in eta.tolist():
        while True:
            a = max(e, prev + h, windows[w].start)
            if w == last or bool(passes_within_eq1(a, windows[w].end)):
                break
            w += 1
        w_idx.append(w)
        targets.append(a)
        prev = a
    return LanePlan(tuple(w_idx), tuple(targets), tuple(eta.tolist()))


def form_platoons(
    signal_id: str,
    tick: int,
    lane_id: str,
    signal_group: str,
    speed_limit: float,
    vehicles: Sequence[MatchedVehicle],
    windows: Sequence[GreenWindow],
    params: AdvisoryParams,
) -> tuple[Platoon, ...]:
    """Split one lane's vehicles (any order; sorted here nearest first) into platoons."""
    if not vehicles:
        return ()
    ordered = sorted(vehicles, key=lambda v: (v.distance, v.vehicle_id))
    lp = plan_lane(
        [v.distance for v in ordered], [v.speed for v in ordered], speed_limit, windows, params
    )
    groups: list[list[int]] = []
    for j in range(len(ordered)):
        new = (
            j == 0
            or lp.window_index[j] != lp.window_index[j - 1]
            or lp.earliest[j] - lp.earliest[j - 1] > params.platoon_split_headway_s
            or len(groups[-1]) >= params.max_platoon_size
        )
        if new:
            groups.append([j])
        else:
            groups[-1].append(j)
    out: list[Platoon] = []
    for n, g in enumerate(groups):
        out.append(
            Platoon(
                platoon_id=f"{signal_id}:{lane_id}:{tick}:{n}",
                lane_id=lane_id,
                signal_group=signal_group,
                window=windows[lp.window_index[g[0]]].k,
                vehicles=tuple(ordered[j] for j in g),
                speed_limit=speed_limit,
                target_arrival_s=lp.targets[g[0]],
                arrival_targets_s=tuple(lp.targets[j] for j in g),
            )
        )
    return tuple(out)

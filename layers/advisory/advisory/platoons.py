"""CV platoon identification (paper §3.2.1, eqs 1-2) over the green windows of windows.py.

Lane planning, nearest vehicle first (every matched CV gets a window and a target arrival):
  e_j = eq 2 earliest arrival (cruise speed max(S_max, S_j) with observed_speed_arrivals),
  a_j = max(e_j, a_{j-1} + discharge_headway_s, start of the window + onset_lag),
placed in the first window (never earlier than its predecessor's) whose deadline a_j still meets,
i.e. eq 1 with the target arrival in place of the free-flow minimum. The deadline is the green's
end, except in window 0: a vehicle arriving at speed v drives on in the yellow when it cannot
stop at ``yellow_stop_decel`` b, i.e. up to v / (2 b) after the green's end (within the yellow).
Later windows never plan a yellow crossing. A vehicle that meets no deadline is put in the last
window with its a_j (it is still advised). Upstream of a branch (a turn bay with its own phase)
a vehicle may be planned on the union with the bay's greens instead (``plan_lane``).

Free vehicles: c_j = max(e_j, c_{j-1} + discharge_headway_s) is the arrival without any signal
(free flow behind its predecessors). A vehicle with a_j <= c_j + ``free_slack_s`` passes in its
window as it would without advice, so it is left free (no cap); only the others are restricted.

Platoon splits: a lane's ordered vehicles start a new platoon when (a) the window changes,
(b) the difference of eq 2 earliest arrivals to the predecessor exceeds
``platoon_split_headway_s`` (a free-flow time headway; it stays small inside a stopped queue,
unlike a distance/speed headway), (c) the platoon already holds ``max_platoon_size`` vehicles
(leader included), (d) free and restricted vehicles meet, or (e) the two are planned on
different windows (across a branch, ``plan_lane``). The leader is the platoon's first (nearest)
vehicle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import min_time_to_intersection_eq2
from .mapmatch import MatchedVehicle
from .messages import AdvisoryParams
from .windows import GreenWindow

_EPS_S = 1e-6
_CRAWL_MPS = 0.1  # below this a vehicle is standing: no own cruise speed to extrapolate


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
    restricted: bool = True  # False: every vehicle passes as it would unadvised (status FREE)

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


@dataclass(frozen=True, slots=True)
class Upstream:
    """The windows of a lane's vehicles upstream of one of its branches (``LaneInfo.branches``).

    windows: the union of the lane's and every branch's greens up to this one (a vehicle there
    may still take any of them); branch: this branch's own greens.
    """

    distance: float  # of the branch node from the stop line, m
    windows: tuple[GreenWindow, ...]
    branch: tuple[GreenWindow, ...]


@dataclass(frozen=True, slots=True)
class LanePlan:
    """Per-vehicle plan of one lane, nearest first."""

    window_index: tuple[int, ...]  # index into the windows tuple
    targets: tuple[float, ...]
    earliest: tuple[float, ...]
    unsignalised: tuple[float, ...] = ()  # c_j: arrival without any signal
    restricted: tuple[bool, ...] = ()
    stage: tuple[int, ...] = ()  # which windows each vehicle is planned on: 0 the lane's own,
    # i >= 1 the i-th ``upstream`` entry


def expected_cruise_speed(
    speeds: ArrayLike, s_max: float, params: AdvisoryParams
) -> NDArray[np.float64]:
    """Cruise speed of eq 2 per vehicle: S_max, or the observed speed when above it."""
    s = np.asarray(speeds, dtype=np.float64)
    if params.observed_speed_arrivals:
        out: NDArray[np.float64] = np.maximum(s, s_max)
        return out
    return np.full_like(s, s_max)


def yellow_deadline(window: GreenWindow, arrival_speed: float, params: AdvisoryParams) -> float:
    """Latest arrival that still passes in ``window``: its green's end, or in window 0 the
    part of the yellow in which a vehicle at ``arrival_speed`` can no longer stop at
    ``params.yellow_stop_decel`` (it covers its stopping distance v^2 / 2b in v / 2b)."""
    b = params.yellow_stop_decel
    if window.k != 0 or b <= 0.0:
        return window.end
    return min(window.yellow_until, max(window.end, 0.0) + arrival_speed / (2.0 * b))


def follow_headways(
    distances: ArrayLike, speeds: ArrayLike, lengths: ArrayLike, params: AdvisoryParams
) -> NDArray[np.float64]:
    """Headway at the stop line of each vehicle behind its predecessor (the first: unused).

    A queue discharges at ``discharge_headway_s``; a vehicle already moving behind its
    predecessor keeps its present time headway (front-to-front spacing / speed), but never less
    than min_time_gap_s + (l_pred + g_stand) / S, and never more than the discharge headway.
    """
    d = np.asarray(distances, dtype=np.float64)
    s = np.maximum(np.asarray(speeds, dtype=np.float64), _CRAWL_MPS)
    ln = np.asarray(lengths, dtype=np.float64)
    h = params.discharge_headway_s
    out = np.full(d.shape, h)
    if d.shape[0] > 1:
        spacing = d[1:] - d[:-1]
        floor = params.min_time_gap_s + (ln[:-1] + params.standstill_gap_m) / s[1:]
        out[1:] = np.clip(spacing / s[1:], np.minimum(floor, h), h)
    return out


def plan_lane(
    distances: ArrayLike,
    speeds: ArrayLike,
    s_max: float,
    windows: Sequence[GreenWindow],
    params: AdvisoryParams,
    lengths: ArrayLike | None = None,
    entries: Sequence[float] = (),
    upstream: Sequence[Upstream] = (),
) -> LanePlan:
    """Target arrival and window of each vehicle of one lane, given nearest first.

    entries: distances (m) from the stop line where traffic enters the lane (its upstream end
    and the junctions inside it, ``LaneInfo.entries``); a vehicle less than
    ``entry_buffer_m`` past one is never restricted.
    upstream: in increasing distance; a vehicle farther than an entry's distance (upstream of
    a branch) is planned on the lane's own windows when its arrival there still lies in the
    green of every branch that its arrival on the union (``Upstream.windows``) uses, i.e. when
    holding it for the lane's own movement costs no vehicle bound for a branch its green;
    otherwise on the union. Its first candidate window is the one in which its predecessor
    arrives, or the next.
    """
    d = np.asarray(distances, dtype=np.float64)
    s = np.asarray(speeds, dtype=np.float64)
    ln = np.full(d.shape, 5.0) if lengths is None else np.asarray(lengths, dtype=np.float64)
    cruise = expected_cruise_speed(s, s_max, params)
    eta = min_time_to_intersection_eq2(d, s, cruise, params.a_acc)
    v_arr = np.minimum(cruise, np.sqrt(np.minimum(s, cruise) ** 2 + 2.0 * params.a_acc * d))
    heads = (
        follow_headways(d, s, ln, params)
        if params.observed_headways
        else np.full(d.shape, params.discharge_headway_s)
    )
    own = np.where(s > _CRAWL_MPS, d / np.maximum(s, _CRAWL_MPS), np.inf)
    sets = [tuple(windows), *(u.windows for u in upstream)]
    w_idx: list[int] = []
    stages: list[int] = []
    targets: list[float] = []
    free: list[float] = []
    restricted: list[bool] = []
    w = stage = 0
    prev = prev_free = prev_own = -np.inf

    def first(st: int, w_prev: int) -> int:
        """Set `st`'s first candidate: the predecessor's window, or the next."""
        if st == stage:
            return w_prev
        ws = sets[st]
        return next((i for i, x in enumerate(ws) if x.yellow_until >= prev - _EPS_S), len(ws) - 1)

    for j in range(d.shape[0]):
        e, hj, va = float(eta[j]), float(heads[j]), float(v_arr[j])
        now = sum(float(d[j]) > u.distance for u in upstream)
        pick, w_prev = 0, w
        w, a = _place(sets[0], first(0, w_prev), max(e, prev + hj), va, params)
        if now:
            wu, au = _place(sets[now], first(now, w_prev), max(e, prev + hj), va, params)
            if not all(_keeps_green(u.branch, au, a, va, params) for u in upstream[:now]):
                pick, w, a = now, wu, au
        stage, windows = pick, sets[pick]
        c = max(e, prev_free + hj)
        if windows[w].k == 0:
            # case I: free when it makes the green at its own speed behind the vehicles ahead
            # (at theirs when free, as advised otherwise); else it is advised the limit.
            own_arrival = max(float(own[j]), prev_own + hj)
            deadline = yellow_deadline(windows[w], min(va, float(s[j])), params)
            limited = not own_arrival <= deadline
            prev_own = a if limited else own_arrival
        else:
            limited = a > c + params.free_slack_s
            prev_own = a if limited else c
        if params.free_beyond_next_green and windows[w].k >= 2:
            limited = False
        if any(0.0 <= e - float(d[j]) < params.entry_buffer_m for e in entries):
            limited = False
        restricted.append(limited or not params.free_vehicles)
        w_idx.append(w)
        stages.append(stage)
        targets.append(a)
        free.append(c)
        prev, prev_free = a, c
    return LanePlan(tuple(w_idx), tuple(targets), tuple(eta.tolist()), tuple(free),
                    tuple(restricted), tuple(stages))  # fmt: skip


def onset_lag(window: GreenWindow, arrival_speed: float, params: AdvisoryParams) -> float:
    """How long after a future green's onset a vehicle arriving at ``arrival_speed`` can cross
    (``red_keeps_stopping_distance``): until the light changes the driver keeps the distance in
    which it can still stop at ``params.yellow_stop_decel`` b, v^2 / 2b, which it covers in
    v / 2b (yellow_deadline's rule at the other end of the green). 0 for a running green."""
    b = params.yellow_stop_decel
    if window.start <= 0.0 or b <= 0.0 or not params.red_keeps_stopping_distance:
        return 0.0
    return arrival_speed / (2.0 * b)


def _place(
    windows: Sequence[GreenWindow], w: int, earliest: float, va: float, params: AdvisoryParams
) -> tuple[int, float]:
    """The first window from `w` on whose deadline the arrival max(earliest, its start) meets
    (eq 1; the last window when none does), and that arrival."""
    last = len(windows) - 1
    while True:
        a = max(earliest, windows[w].start + onset_lag(windows[w], va, params))
        if w == last or bool(passes_within_eq1(a, yellow_deadline(windows[w], va, params))):
            return w, a
        w += 1


def _keeps_green(
    branch: Sequence[GreenWindow], on_union: float, on_own: float, va: float,
    params: AdvisoryParams,
) -> bool:  # fmt: skip
    """Whether arriving at `on_own` instead of `on_union` surely keeps a vehicle bound for the
    branch in the branch's green that `on_union` lies in (True when it lies in none; False
    when the controller may still end that green early, an actuated one)."""
    for win in branch:
        deadline = yellow_deadline(win, va, params)
        if win.start - _EPS_S <= on_union <= deadline + _EPS_S:
            return win.surely_until >= win.end - _EPS_S and on_own <= deadline + _EPS_S
    return True


def form_platoons(
    signal_id: str,
    tick: int,
    lane_id: str,
    signal_group: str,
    speed_limit: float,
    vehicles: Sequence[MatchedVehicle],
    windows: Sequence[GreenWindow],
    params: AdvisoryParams,
    entries: Sequence[float] = (),
    upstream: Sequence[Upstream] = (),
) -> tuple[Platoon, ...]:
    """Split one lane's vehicles (any order; sorted here nearest first) into platoons
    (``upstream``: see ``plan_lane``)."""
    if not vehicles:
        return ()
    ordered = sorted(vehicles, key=lambda v: (v.distance, v.vehicle_id))
    lp = plan_lane(
        [v.distance for v in ordered],
        [v.speed for v in ordered],
        speed_limit,
        windows,
        params,
        [v.length for v in ordered],
        entries,
        upstream,
    )
    sets = [tuple(windows), *(u.windows for u in upstream)]
    groups: list[list[int]] = []
    for j in range(len(ordered)):
        new = (
            j == 0
            or lp.window_index[j] != lp.window_index[j - 1]
            or lp.stage[j] != lp.stage[j - 1]
            or lp.earliest[j] - lp.earliest[j - 1] > params.platoon_split_headway_s
            or len(groups[-1]) >= params.max_platoon_size
            or lp.restricted[j] != lp.restricted[j - 1]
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
                window=sets[lp.stage[g[0]]][lp.window_index[g[0]]].k,
                vehicles=tuple(ordered[j] for j in g),
                speed_limit=speed_limit,
                target_arrival_s=lp.targets[g[0]],
                arrival_targets_s=tuple(lp.targets[j] for j in g),
                restricted=lp.restricted[g[0]],
            )
        )
    return tuple(out)

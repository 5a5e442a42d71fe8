"""Green windows of a signal group (paper §3.2.1, eqs 3-4 generalised to the k-th green).

Green windows of a signal group, in seconds after the SPaT timestamp, each with the end of the
yellow that follows its green:
- window 0 (case I) exists while the group is green, [0, t_remain] (eq 3), or yellow, [0, 0]
  (the yellow itself, for vehicles that can no longer stop);
- from the SPaT's upcoming movement events when it carries them (J2735 MovementEventList,
  exact for multi-phase programs whose group is green in several phases): every later green
  (contiguous green events merged), and beyond the events the last cycle's greens repeated
  every ``SPaT.cycle_s``;
- otherwise from the plan: window 1 (case II) starts at eq 4 generalised, t_remain of the current
  interval plus every interval of the cycle until the group's phase is green again (the other
  phases' green, all yellows and all-reds); for a red group the SPaT's ``likely_end`` already is
  the green onset, so it is used directly; window k >= 2 repeats window 1 every cycle. A group
  served by several phases uses the first phase that serves it.
Up to ``params.max_green_windows`` windows in total.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .messages import MovementState, SignalState, SPaT

_EPS_S = 1e-6


@dataclass(frozen=True, slots=True)
class GreenWindow:
    """k = 0 current green (case I), k >= 1 the k-th next green; seconds after the SPaT time.

    ``yellow_end``: end of the yellow after this green (None: no yellow, = end).
    ``sure_end``: the earliest the green may end where the controller still decides it
    (actuated; None: at ``end``).
    """

    k: int
    start: float
    end: float
    yellow_end: float | None = None
    sure_end: float | None = None

    @property
    def yellow_until(self) -> float:
        return self.end if self.yellow_end is None else max(self.yellow_end, self.end)

    @property
    def surely_until(self) -> float:
        return self.end if self.sure_end is None else min(self.sure_end, self.end)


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
    if mv.upcoming:
        return _windows_from_events(spat, mv, max_windows)
    return _windows_from_plan(spat, group, mv, max_windows)


def _windows_from_plan(
    spat: SPaT, group: str, mv: MovementState, max_windows: int
) -> tuple[GreenWindow, ...]:
    t_remain = max(mv.max_end - spat.timestamp, 0.0)  # the green may last that long
    t_next = max(mv.min_end - spat.timestamp, 0.0)  # the next green may start that soon
    own = next(i for i, p in enumerate(spat.plan) if group in p.green_groups)
    phase = spat.plan[own]
    others = [p for i, p in enumerate(spat.plan) if i != own]
    other_greens = [p.green_s for p in others]
    other_yellows = [p.yellow_s for p in others]
    other_ars = [p.all_red_s for p in others]
    windows: list[GreenWindow] = []
    if mv.state is SignalState.GREEN:
        green_end = available_time_eq3(t_remain)
        windows.append(GreenWindow(0, 0.0, green_end, green_end + phase.yellow_s,
                                   None if t_next >= green_end else t_next))  # fmt: skip
        first = available_time_eq4(
            t_next, other_greens, [phase.yellow_s, *other_yellows], [phase.all_red_s, *other_ars]
        )
    elif mv.state is SignalState.YELLOW:
        windows.append(GreenWindow(0, 0.0, 0.0, t_remain))
        first = available_time_eq4(
            t_next, other_greens, other_yellows, [phase.all_red_s, *other_ars]
        )
    else:
        first = t_next
    cycle = spat.cycle_s
    k = 1
    while len(windows) < max_windows:
        start = first + (k - 1) * cycle
        windows.append(GreenWindow(k, start, start + phase.green_s, start + phase.green_s
                                   + phase.yellow_s))  # fmt: skip
        k += 1
    return tuple(windows)


def _windows_from_events(
    spat: SPaT, mv: MovementState, max_windows: int
) -> tuple[GreenWindow, ...]:
    """Windows from the current state and its upcoming events (absolute -> relative times).

    Where the controller still decides the ends (actuated phases), each state is taken from
    its earliest start (the previous state's earliest end) to its latest end: advice never
    holds a vehicle back for a green that may still be running or may come sooner.
    """
    t0 = spat.timestamp
    lo, hi = max(mv.min_end, t0), max(mv.max_end, t0)
    # (state, starts when the previous state ends, earliest start, earliest end, latest end)
    events = [(mv.state, False, t0, lo, hi)]
    prev_end = mv.likely_end
    for e in mv.upcoming:
        start_lo, lo, hi = lo, max(e.earliest_end, lo), max(e.latest_end, hi)
        events.append((e.state, e.start <= prev_end + _EPS_S, start_lo, lo, hi))
        prev_end = e.end
    greens: list[list[float]] = []  # [start, end, yellow_end, sure_end] relative to t0
    current: int | None = None  # index into greens of the current green (window 0)
    prev_state: SignalState | None = None
    for i, (state, contiguous, start, end_lo, end) in enumerate(events):
        if state is SignalState.GREEN:
            if greens and prev_state is SignalState.GREEN and contiguous:
                greens[-1][1] = greens[-1][2] = end - t0  # contiguous greens: one window
                greens[-1][3] = end_lo - t0
            else:
                greens.append([start - t0, end - t0, end - t0, end_lo - t0])
                if i == 0:
                    current = 0
        elif state is SignalState.YELLOW:
            if greens and prev_state is SignalState.GREEN:
                greens[-1][2] = end - t0
            elif i == 0:  # yellow now: window 0 is the yellow itself
                greens.append([0.0, 0.0, end - t0, 0.0])
                current = 0
        prev_state = state
    windows: list[GreenWindow] = []
    k = 0 if current is not None else 1
    for g in greens:
        windows.append(GreenWindow(k, g[0], g[1], g[2], None if g[3] >= g[1] else g[3]))
        k += 1
    later = [g for i, g in enumerate(greens) if i != current]
    cycle = spat.cycle_s
    if later and cycle > 0.0:
        pattern = [g for g in later if g[0] < later[0][0] + cycle - _EPS_S]
        n = 1
        while len(windows) < max_windows:
            for g in pattern:
                start = g[0] + n * cycle
                if start > windows[-1].start + _EPS_S and len(windows) < max_windows:
                    sure = None if g[3] >= g[1] else g[3] + n * cycle
                    windows.append(GreenWindow(k, start, g[1] + n * cycle, g[2] + n * cycle,
                                               sure))  # fmt: skip
                    k += 1
            n += 1
    return tuple(windows[:max_windows])


def union_windows(
    per_group: Sequence[Sequence[GreenWindow]], max_windows: int
) -> tuple[GreenWindow, ...]:
    """The windows in which any of several groups is green (a lane whose movements have
    different signals, the vehicle's own not known): overlapping windows merge, the yellow
    after a merged green being the latest; the first is window 0 when some group is green
    now."""
    if len(per_group) == 1:
        return tuple(per_group[0][:max_windows])
    merged: list[list[float]] = []  # [start, end, yellow_until, surely_until]
    current = False
    for w in sorted((w for ws in per_group for w in ws), key=lambda w: w.start):
        current = current or w.k == 0
        if merged and w.start <= merged[-1][1] + _EPS_S:
            merged[-1][1] = max(merged[-1][1], w.end)
            merged[-1][2] = max(merged[-1][2], w.yellow_until)
            merged[-1][3] = max(merged[-1][3], w.surely_until)
        else:
            merged.append([w.start, w.end, w.yellow_until, w.surely_until])
    k0 = 0 if current else 1
    return tuple(
        GreenWindow(k0 + i, start, end, yellow, None if sure >= end else sure)
        for i, (start, end, yellow, sure) in enumerate(merged[:max_windows])
    )

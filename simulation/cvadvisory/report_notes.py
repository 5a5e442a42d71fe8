"""The warnings a study report prints beside its tables: runs that teleported vehicles, runs
whose cloud finished too few signal ticks within their budget, and runs in which vehicles drove
other routes than under `none`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .report import RunData

BUDGET_NOTE_BELOW = 0.95  # a run whose cloud finished fewer of its signal ticks in time is named


def _named(hit: Sequence[tuple[str, str, int, int]]) -> str:
    """Runs named in order, each with its count: "cloud low seed 2 (3), ..."."""
    return ", ".join(f"{c} {g} seed {s} ({n})" for c, g, s, n in sorted(hit))


def teleport_note(runs: Sequence[RunData]) -> str:
    """A warning naming the runs in which SUMO teleported vehicles, or "" when none did."""
    hit = [(r.controller, r.group, r.seed, r.teleports) for r in runs if r.teleports]
    if not hit:
        return ""
    names = _named(hit)
    return (
        f"**{len(hit)} of {len(runs)} runs had teleports** (SUMO removes a vehicle stuck past "
        f"its time-to-teleport, or collided, and puts it further on): {names}. Their means "
        "include a gridlock; compare those seeds with care."
    )


def budget_note(runs: Sequence[RunData]) -> str:
    """A warning naming the runs in which fewer than 95 % of the signal ticks completed within
    their budget, or "" when none did."""
    hit = [r for r in runs if r.ticks and r.ticks_complete < BUDGET_NOTE_BELOW * r.ticks]
    if not hit:
        return ""
    names = ", ".join(
        f"{r.controller} {r.group} seed {r.seed} ({100.0 * r.ticks_complete / r.ticks:.0f} %, "
        f"{r.meta.get('transport', 'transport not recorded')})"
        for r in sorted(hit, key=lambda r: (r.controller, r.group, r.seed))
    )
    return (
        f"**{len(hit)} of {len(runs)} runs completed fewer than "
        f"{100.0 * BUDGET_NOTE_BELOW:.0f} % of their signal ticks within budget**: {names}. "
        "Table 2's timings cover only the ticks that completed; the others' advice came late "
        "or not at all. On `local` and `inproc` that is usually the machine: every CV's own "
        "requests and the whole cloud share its cores (README, Bologna through the local cloud)."
    )


def rerouted(run: RunData, base: RunData) -> int:
    """How many of the vehicles both runs finished entered on another route in `run`."""
    return sum(1 for vid, r in run.routes.items() if base.routes.get(vid, r) != r)


def route_note(runs: Sequence[RunData]) -> str:
    """A warning naming the runs in which vehicles drove other routes than under `none` on the
    same seed, or "" when none did (or no run records routes)."""
    base = {(r.scenario, r.group, r.seed): r for r in runs if r.controller == "none"}
    pairs = [(r, b) for r in runs if r.controller != "none"
             if (b := base.get((r.scenario, r.group, r.seed))) is not None]  # fmt: skip
    hit = [(r.controller, r.group, r.seed, n) for r, b in pairs if (n := rerouted(r, b))]
    if not hit:
        return ""
    names = _named(hit)
    return (
        f"**In {len(hit)} of {len(pairs)} runs measured vehicles drove other routes than `none`'s "
        f"on the same seed** (SUMO routes trips and from/to flows when they enter, on the "
        f"current travel times, so a controller that changes traffic can change routes): "
        f"{names}. Those seeds compare route choice too: one vehicle sent another way can "
        "block a lane (`scripts/edge_times.py` shows where)."
    )

"""Study report: summary.json, Tables 2 and 3 (markdown), box plots like Figs. 6 and 7.

A run directory holds run.json, cv.csv, ticks.csv and signals.csv (see sumo/driver.py).
Means are per CV over the measured CVs that finished; reductions are relative to `none` on the
seeds both controllers ran, positive = better; group "mean" averages the groups. SUMO's
teleports (a vehicle stuck past its time-to-teleport, or collided) are counted per run: a run
with them compares a gridlock, not only the advice, and the report says so.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .report_notes import budget_note, route_note, teleport_note
from .stats import percentile

MEASURES = {  # summary key -> cv.csv column
    "stopped_delay_s": "stopped_delay_s",
    "travel_time_s": "travel_time_s",
    "time_loss_s": "time_loss_s",
    "tit_s2": "tit_s2",
    "fuel_g": "fuel_g",
}
REDUCTIONS = {
    "stopped_delay": "stopped_delay_s",
    "travel_time": "travel_time_s",
    "time_loss": "time_loss_s",
    "tit": "tit_s2",
}
TABLE3 = {**REDUCTIONS, "fuel": "fuel_g"}
GROUP_ORDER = ("low", "medium", "high", "custom")
CONTROLLER_ORDER = ("none", "none-obey", "sumo-glosa", "cloud")
MEAN = "mean"


@dataclass
class RunData:
    controller: str
    group: str
    seed: int
    scenario: str
    cvs: list[dict[str, float]]  # finished measured CVs: column -> value
    processing_ms: list[float] = field(default_factory=list)
    e2e_ms: list[float] = field(default_factory=list)
    # signal ticks (signals.csv rows) and those the cloud finished within the tick's budget:
    # processing_ms covers only the complete ones, so their share says what it leaves out
    ticks: int = 0
    ticks_complete: int = 0
    meta: dict[str, Any] = field(default_factory=dict)
    teleports: int = 0  # of all vehicles in the run
    unfinished: int = 0  # measured CVs still en route at the run's end
    routes: dict[str, str] = field(default_factory=dict)  # finished CV -> its route's key


_MISSING = ("", "None", "nan")  # a CSV cell with no value


def _floats(path: Path, column: str) -> list[float]:
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return [
            float(v) for row in csv.DictReader(fh) if (v := row.get(column, "")) not in _MISSING
        ]


def _signal_ticks(path: Path) -> tuple[list[float], int, int]:
    """A run's signals.csv in one read: the complete ticks' processing times, the number of
    ticks and of complete ones; nothing without one."""
    if not path.exists():
        return [], 0, 0
    processing: list[float] = []
    ticks = complete = 0
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            ticks += 1
            complete += row.get("complete") == "1"
            if (v := row.get("processing_ms", "")) not in _MISSING:
                processing.append(float(v))
    return processing, ticks, complete


def load_run(directory: Path) -> RunData:
    meta = json.loads((directory / "run.json").read_text())
    cvs: list[dict[str, float]] = []
    routes: dict[str, str] = {}
    unfinished = 0
    with (directory / "cv.csv").open(newline="") as fh:
        for row in csv.DictReader(fh):
            if row.get("finished") == "1":
                # records written before a measure existed lack its column: NaN, not a crash
                cvs.append({c: float(row.get(c) or "nan") for c in MEASURES.values()})
                if route := row.get("route", ""):
                    routes[row.get("vehicle_id", "")] = route
            else:
                unfinished += 1
    processing, ticks, complete = _signal_ticks(directory / "signals.csv")
    return RunData(
        controller=str(meta["controller"]),
        group=str(meta["group"]),
        seed=int(meta["seed"]),
        scenario=str(meta.get("scenario", "")),
        cvs=cvs,
        processing_ms=processing,
        e2e_ms=_floats(directory / "ticks.csv", "e2e_ms"),
        ticks=ticks,
        ticks_complete=complete,
        meta=meta,
        teleports=int(meta.get("teleports", 0)),
        unfinished=unfinished,
        routes=routes,
    )


def find_runs(root: Path) -> list[RunData]:
    return [load_run(p.parent) for p in sorted(root.rglob("run.json"))]


def _mean(xs: Sequence[float]) -> float:
    vals = [x for x in xs if math.isfinite(x)]
    return float(statistics.fmean(vals)) if vals else math.nan


def _p95(xs: Sequence[float]) -> float | None:
    return percentile(xs, 0.95) if xs else None


def _complete_pct(rs: Sequence[RunData]) -> float | None:
    """Share of the runs' signal ticks the cloud finished within their budget (%)."""
    ticks = sum(r.ticks for r in rs)
    return 100.0 * sum(r.ticks_complete for r in rs) / ticks if ticks else None


def _pooled(runs: Iterable[RunData], column: str) -> float:
    return _mean([cv[column] for r in runs for cv in r.cvs])


def reduction_pct(base: float, value: float) -> float:
    """100 (base - value) / base; 0 when the baseline is 0 or undefined (nothing to reduce)."""
    if not math.isfinite(base) or not math.isfinite(value) or base == 0.0:
        return 0.0
    return 100.0 * (base - value) / base


def _controllers(runs: Iterable[RunData]) -> list[str]:
    cs = {r.controller for r in runs}
    order = {c: i for i, c in enumerate(CONTROLLER_ORDER)}
    return sorted(cs, key=lambda c: (order.get(c, len(order)), c))


def _groups(runs: Iterable[RunData]) -> list[str]:
    gs = {r.group for r in runs}
    return sorted(gs, key=lambda g: (GROUP_ORDER.index(g) if g in GROUP_ORDER else 99, g))


def _clean(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else round(x, 6)


def summarize(runs: Sequence[RunData], scenario: str | None = None) -> dict[str, Any]:
    """The summary.json document (schema in docs/STUDY.md)."""
    groups = _groups(runs)
    controllers = _controllers(runs)
    by: dict[tuple[str, str], list[RunData]] = {}
    for r in runs:
        by.setdefault((r.controller, r.group), []).append(r)
    out_c: dict[str, dict[str, dict[str, Any]]] = {}
    for c in controllers:
        per: dict[str, dict[str, Any]] = {}
        for g in groups:
            rs = by.get((c, g), [])
            if not rs:
                continue
            entry: dict[str, Any] = {"runs": len(rs), "cvs": sum(len(r.cvs) for r in rs)}
            entry.update(_counts(rs))
            for key, col in MEASURES.items():
                entry[key] = _clean(_pooled(rs, col))
            entry["processing_ms_p95"] = _clean(_p95([x for r in rs for x in r.processing_ms]))
            entry["e2e_ms_p95"] = _clean(_p95([x for r in rs for x in r.e2e_ms]))
            entry["ticks_complete_pct"] = _complete_pct(rs)
            per[g] = entry
        if per:
            mean: dict[str, Any] = {
                key: sum(e[key] for e in per.values()) for key in ("runs", "cvs", *COUNTS)
            }
            for key in (*MEASURES, "processing_ms_p95", "e2e_ms_p95", "ticks_complete_pct"):
                vals = [e[key] for e in per.values() if e[key] is not None]
                mean[key] = _clean(float(statistics.fmean(vals))) if vals else None
            per[MEAN] = mean
        out_c[c] = per
    reductions: dict[str, dict[str, dict[str, float]]] = {}
    for c in controllers:
        if c == "none":
            continue
        red: dict[str, dict[str, float]] = {}
        for g in groups:
            base, ours = _paired(by.get(("none", g), []), by.get((c, g), []))
            if not base:
                continue
            red[g] = {
                name: round(reduction_pct(_pooled(base, col), _pooled(ours, col)), 6)
                for name, col in REDUCTIONS.items()
            }
        if red:
            red[MEAN] = {
                name: round(float(statistics.fmean(r[name] for r in red.values())), 6)
                for name in REDUCTIONS
            }
        reductions[c] = red
    name = scenario or (runs[0].scenario if runs else "")
    return {"scenario": name, "controllers": out_c, "reductions_pct": reductions}


COUNTS = ("unfinished", "teleports", "runs_teleported")


def _counts(runs: Sequence[RunData]) -> dict[str, int]:
    return {
        "unfinished": sum(r.unfinished for r in runs),
        "teleports": sum(r.teleports for r in runs),
        "runs_teleported": sum(1 for r in runs if r.teleports),
    }


def _paired(base: list[RunData], ours: list[RunData]) -> tuple[list[RunData], list[RunData]]:
    seeds = {r.seed for r in base} & {r.seed for r in ours}
    return [r for r in base if r.seed in seeds], [r for r in ours if r.seed in seeds]


def seed_reductions(
    runs: Sequence[RunData], controller: str, group: str, column: str
) -> list[float]:
    """Per-seed reduction (%) of `controller` vs `none`: the seed-to-seed spread of Table 3."""
    base = {r.seed: r for r in runs if r.controller == "none" and r.group == group}
    out: list[float] = []
    for r in runs:
        if r.controller == controller and r.group == group and r.seed in base:
            out.append(reduction_pct(_pooled([base[r.seed]], column), _pooled([r], column)))
    return out


def _fmt(x: float | None, nd: int = 1) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def table2(runs: Sequence[RunData]) -> str:
    """Processing time and end-to-end delay (ms) per density: mean and p95, over the ticks
    that completed; and the share of signal ticks that did."""
    groups = [g for g in _groups(runs)]
    # a run whose ticks all missed their budget has no timings, but its row must show it
    timed = sorted({r.controller for r in runs if r.processing_ms or r.e2e_ms or r.ticks})
    lines = ["| controller | measure | " + " | ".join(groups) + " | average |"]
    lines.append("|" + "---|" * (len(groups) + 3))
    for c in timed:
        for label, attr in (("processing time", "processing_ms"), ("end-to-end delay", "e2e_ms")):
            for stat in ("mean", "p95"):
                vals: list[float | None] = []
                for g in groups:
                    xs = [
                        x
                        for r in runs
                        if r.controller == c and r.group == g
                        for x in getattr(r, attr)
                    ]
                    vals.append((_mean(xs) if xs else None) if stat == "mean" else _p95(xs))
                known = [v for v in vals if v is not None]
                avg = float(statistics.fmean(known)) if known else None
                cells = " | ".join(_fmt(v) for v in vals)
                lines.append(f"| {c} | {label} {stat} (ms) | {cells} | {_fmt(avg)} |")
        shares = [_complete_pct([r for r in runs if r.controller == c and r.group == g])
                  for g in groups]  # fmt: skip
        known_shares = [v for v in shares if v is not None]
        avg_share = float(statistics.fmean(known_shares)) if known_shares else None
        cells = " | ".join(_fmt(v) for v in shares)
        lines.append(
            f"| {c} | signal ticks complete within budget (%) | {cells} | {_fmt(avg_share)} |"
        )
    if not timed:
        lines.append("| – | no cloud runs | " + " | ".join("–" for _ in groups) + " | – |")
    return "\n".join(lines)


def table3(runs: Sequence[RunData], summary: dict[str, Any]) -> str:
    """Reductions (%) vs `none` per density and averaged, mean ± seed-to-seed sd."""
    groups = _groups(runs)
    lines = ["| controller | reduction in | " + " | ".join(groups) + " | average |"]
    lines.append("|" + "---|" * (len(groups) + 3))
    for c in [c for c in _controllers(runs) if c != "none"]:
        for name, col in TABLE3.items():
            cells: list[str] = []
            means: list[float] = []
            for g in groups:
                base, ours = _paired(
                    [r for r in runs if r.controller == "none" and r.group == g],
                    [r for r in runs if r.controller == c and r.group == g],
                )
                if not base:
                    cells.append("–")
                    continue
                m = reduction_pct(_pooled(base, col), _pooled(ours, col))
                means.append(m)
                per_seed = seed_reductions(runs, c, g, col)
                sd = statistics.stdev(per_seed) if len(per_seed) > 1 else 0.0
                cells.append(f"{m:.1f} ± {sd:.1f}")
            avg = f"{statistics.fmean(means):.1f}" if means else "–"
            lines.append(f"| {c} | {name} | " + " | ".join(cells) + f" | {avg} |")
    return "\n".join(lines)


def plots(runs: Sequence[RunData], outdir: Path) -> list[Path]:
    """fig6_delays.png (processing, end-to-end; cloud runs only) and fig7_moes.png."""
    import matplotlib

    matplotlib.use("Agg")
    from .plots import fig6, fig7

    groups = _groups(runs)
    scenario = runs[0].scenario if runs else ""
    written: list[Path] = []
    if any(r.processing_ms or r.e2e_ms for r in runs):
        written.append(fig6(runs, groups, scenario, outdir / "fig6_delays.png"))
    written.append(fig7(runs, groups, _controllers(runs), scenario, outdir / "fig7_moes.png"))
    return written


def write_report(runs: Sequence[RunData], outdir: Path, *, figures: bool = True) -> str:
    """summary.json, report.md and the figures in `outdir`; returns the markdown."""
    outdir.mkdir(parents=True, exist_ok=True)
    summary = summarize(runs)
    (outdir / "summary.json").write_text(json.dumps(summary, indent=2))
    md = [
        f"# Study report — {summary['scenario']}",
        "",
        f"Runs: {len(runs)}; means per CV over the measured CVs that finished.",
        "",
        "## Table 2 — processing time and end-to-end delay (ms)",
        "",
        table2(runs),
        "",
        *([note, ""] if (note := budget_note(runs)) else []),
        "## Table 3 — reduction vs `none` (%; mean ± seed-to-seed sd)",
        "",
        table3(runs, summary),
        "",
        *([note, ""] if (note := teleport_note(runs)) else []),
        *([note, ""] if (note := route_note(runs)) else []),
        "## Per-CV means",
        "",
        _means_table(summary),
        "",
    ]
    if figures and runs:
        for p in plots(runs, outdir):
            md.append(f"![{p.stem}]({p.name})")
    text = "\n".join(md) + "\n"
    (outdir / "report.md").write_text(text)
    return text


def _means_table(summary: dict[str, Any]) -> str:
    lines = [
        "| controller | group | runs | CVs | stopped delay (s) | travel time (s) "
        "| time loss (s) | TIT (s²) | fuel (g) | unfinished | teleports |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, per in summary["controllers"].items():
        for g, e in per.items():
            lines.append(
                f"| {c} | {g} | {e['runs']} | {e['cvs']} | {_fmt(e['stopped_delay_s'], 2)} | "
                f"{_fmt(e['travel_time_s'], 2)} | {_fmt(e['time_loss_s'], 2)} | "
                f"{_fmt(e['tit_s2'], 3)} | {_fmt(e['fuel_g'], 1)} | {e['unfinished']} | "
                f"{e['teleports']} |"
            )
    return "\n".join(lines)

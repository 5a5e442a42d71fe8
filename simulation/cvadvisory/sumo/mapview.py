"""`cvadvisory map`: the MAPs a scenario gets, as a per-signal summary, a plot and files.

The signal groups a MAP lane may use are those the running program shows green, so the
programs come from SUMO itself (started on the scenario's configuration, no step simulated).
"""

from __future__ import annotations

import csv
import json
import statistics
from collections.abc import Sequence
from pathlib import Path

import sumolib

from advisory.intersection_map import IntersectionMap

from .glosa import MPH
from .maps import DEFAULT_RANGE_M, PathInfo, branch_points, maps_for_programs
from .runfiles import prepare_run_files
from .scenario import Scenario
from .v2x import SignalProgram


def running_signals(
    scenario: Scenario, workdir: Path
) -> tuple[dict[str, SignalProgram], dict[str, str]]:
    """The program each traffic light runs at the scenario's begin (libsumo), and the signals
    whose controller type gives no SPaT timing (programs.read_signals)."""
    import libsumo

    from .programs import read_signals

    files = prepare_run_files(scenario, workdir)
    libsumo.start(
        [sumolib.checkBinary("sumo"), "-c", str(files.sumocfg), "--no-step-log", "true",
         "--no-warnings", "true", "--duration-log.disable", "true"]
    )  # fmt: skip
    try:
        return read_signals(libsumo)
    finally:
        libsumo.close()


def running_programs(scenario: Scenario, workdir: Path) -> dict[str, SignalProgram]:
    return running_signals(scenario, workdir)[0]


def scenario_maps(
    scenario: Scenario, workdir: Path, range_m: float = DEFAULT_RANGE_M
) -> tuple[sumolib.net.Net, list[IntersectionMap], list[PathInfo]]:
    return _maps(scenario, running_programs(scenario, workdir), range_m)


def _maps(
    scenario: Scenario, programs: dict[str, SignalProgram], range_m: float
) -> tuple[sumolib.net.Net, list[IntersectionMap], list[PathInfo]]:
    net = sumolib.net.readNet(str(scenario.net), withInternal=True)
    maps, infos = maps_for_programs(net, programs, range_m)
    return net, maps, infos


def _span(values: Sequence[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.0f}" if round(lo) == round(hi) else f"{lo:.0f}-{hi:.0f}"


def summary(maps: Sequence[IntersectionMap], infos: Sequence[PathInfo], range_m: float) -> str:
    """Per signal: approaches, lanes, path lengths, groups, limits and where paths start."""
    lines = [f"{len(maps)} signals, advisory range {range_m:.0f} m"]
    by_signal: dict[str, list[PathInfo]] = {}
    for p in infos:
        by_signal.setdefault(p.signal_id, []).append(p)
    for imap in maps:
        paths = by_signal.get(imap.signal_id, [])
        lengths = [p.length_m for p in paths]
        lines.append(
            f"signal {imap.signal_id}: {len(imap.approaches)} approaches, {len(paths)} lanes, "
            f"paths {_span(lengths)} m (median {statistics.median(lengths):.0f})"
        )
        for ap in imap.approaches:
            ps = [p for p in paths if p.approach_id == ap.approach_id]
            starts = ",".join(sorted({p.start for p in ps}))
            groups = ",".join(p.signal_group for p in ps)
            limits = sorted({round(p.speed_limit, 2) for p in ps})
            limit = "/".join(f"{v:.1f} m/s ({v / MPH:.0f} mph)" for v in limits)
            lines.append(
                f"  {ap.approach_id:<16} lanes {len(ps)}  groups {groups:<12} "
                f"length {_span([p.length_m for p in ps]):>9} m  limit {limit}  "
                f"starts at {starts}"
            )
            for ln in ap.lanes:
                for at, bay in branch_points(ln):
                    lines.append(
                        f"    {ln.lane_id}: also groups {','.join(bay)} upstream of "
                        f"{at:.0f} m (a bay with its own phase branches off)"
                    )
    return "\n".join(lines)


def plot(net: sumolib.net.Net, maps: Sequence[IntersectionMap], path: Path, title: str) -> Path:
    """The approaches (one colour per signal, stop lines marked) over the net's lanes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (x0, y0), (x1, y1) = net.getBBoxXY()
    aspect = (y1 - y0) / max(x1 - x0, 1.0)
    fig, ax = plt.subplots(figsize=(11, min(max(11 * aspect, 3.5), 11)))
    for edge in net.getEdges(withInternal=False):
        for lane in edge.getLanes():
            xs, ys = zip(*lane.getShape(), strict=True)
            ax.plot(xs, ys, color="0.85", linewidth=0.8, zorder=1)
    cmap = plt.get_cmap("tab10" if len(maps) <= 10 else "tab20")
    for i, imap in enumerate(maps):
        color = cmap(i % cmap.N)
        for ap in imap.approaches:
            for ln in ap.lanes:
                xs, ys = zip(*ln.polyline, strict=True)
                ax.plot(xs, ys, color=color, linewidth=1.6, zorder=2)
                ax.plot(xs[-1], ys[-1], marker="|", color="black", markersize=6, zorder=3)
        x, y = net.getTLS(imap.signal_id).getConnections()[0][0].getShape()[-1]
        ax.annotate(imap.signal_id, (x, y), fontsize=9, fontweight="bold", color=color, zorder=4)
        ax.plot([], [], color=color, label=f"{imap.signal_id} ({len(imap.approaches)} approaches)")
    ax.legend(loc="best", fontsize=8, title="signal", title_fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def write_map_outputs(
    scenario: Scenario, out: Path, range_m: float = DEFAULT_RANGE_M
) -> tuple[str, list[Path]]:
    """Summary text and the files written: map.png, maps.json (the MAPs), paths.csv."""
    programs, untimed = running_signals(scenario, out / "sumo")
    net, maps, infos = _maps(scenario, programs, range_m)
    text = summary(maps, infos, range_m)
    for sid, why in sorted(untimed.items()):
        text += f"\nsignal {sid}: {why}: not advised"
    png = plot(net, maps, out / "map.png", f"{scenario.name}: MAP approaches ({range_m:.0f} m)")
    maps_json = out / "maps.json"
    maps_json.write_text(json.dumps([m.model_dump(mode="json") for m in maps], indent=1))
    paths_csv = out / "paths.csv"
    with paths_csv.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["signal_id", "approach_id", "lane_id", "signal_group", "length_m", "speed_limit",
             "start", "lanes"]
        )  # fmt: skip
        for p in infos:
            w.writerow(
                [p.signal_id, p.approach_id, p.lane_id, p.signal_group, round(p.length_m, 2),
                 p.speed_limit, p.start, " ".join(p.lanes)]
            )  # fmt: skip
    return text, [png, maps_json, paths_csv]

"""Developer tool: per-flow means of two controllers' runs (who gains, who loses).

Reads the run directories that ``tune_direct.py`` leaves in its output folder (it prints the
path; ``<scenario>_<group>_<seed>_<controller>/cv.csv``) and, for every group and flow (a
vehicle id up to its last '.', SUMO's ``<flow id>.<n>``), the finished CVs of both controllers
on the same seeds, prints their mean stopped delay, travel time and time loss:

    .venv/bin/python scripts/flow_times.py /tmp/cvadvisory-tune-XXXX corridor [--a none --b cloud]
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

FIELDS = (("stopped", "stopped_delay_s"), ("travel", "travel_time_s"), ("loss", "time_loss_s"))


def finished(run: Path) -> dict[str, dict[str, str]]:
    with (run / "cv.csv").open() as fh:
        return {r["vehicle_id"]: r for r in csv.DictReader(fh) if r["finished"] == "1"}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, help="tune_direct.py's output folder")
    ap.add_argument("scenario")
    ap.add_argument("--a", default="none")
    ap.add_argument("--b", default="cloud")
    args = ap.parse_args(argv)
    # (group, flow) -> field -> (a values, b values), over the vehicles both runs finished
    acc: dict[tuple[str, str], dict[str, tuple[list[float], list[float]]]] = defaultdict(
        lambda: {f: ([], []) for f, _ in FIELDS}
    )
    seeds: dict[str, set[int]] = defaultdict(set)
    for run_b in sorted(args.runs.glob(f"{args.scenario}_*_*_{args.b}")):
        group, seed = run_b.name[len(args.scenario) + 1 :].rsplit("_", 2)[:2]
        run_a = run_b.with_name(f"{args.scenario}_{group}_{seed}_{args.a}")
        if not (run_a / "cv.csv").exists() or not (run_b / "cv.csv").exists():
            continue
        seeds[group].add(int(seed))
        a, b = finished(run_a), finished(run_b)
        for vid in a.keys() & b.keys():
            cell = acc[(group, vid.rsplit(".", 1)[0])]
            for name, col in FIELDS:
                cell[name][0].append(float(a[vid][col]))
                cell[name][1].append(float(b[vid][col]))
    if not acc:
        print(f"no {args.a}/{args.b} pairs of {args.scenario} in {args.runs}", file=sys.stderr)
        return 1
    print(f"{'group':8s} {'flow':14s} {'n':>5s}  " + "  ".join(f"{n:>17s}" for n, _ in FIELDS))
    for (group, flow), cell in sorted(acc.items()):
        cols = [
            f"{statistics.fmean(a):7.1f} -> {statistics.fmean(b):6.1f}" for a, b in cell.values()
        ]
        n = len(cell["travel"][0])
        print(f"{group:8s} {flow:14s} {n:5d}  " + "  ".join(cols))
    print("seeds: " + ", ".join(f"{g} {sorted(s)}" for g, s in sorted(seeds.items())))
    print(f"(each cell: {args.a} -> {args.b}, s per vehicle)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

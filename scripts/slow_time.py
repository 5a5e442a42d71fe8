"""Developer tool: time per CV spent below a few speeds, per controller (is a stop turned into a
crawl?). Stopped delay counts speed < 0.1 m/s only; a controller that had vehicles creep at
0.3 m/s instead would cut it without cutting the delay. This prints, per group and controller,
the mean time per measured CV below 0.1, 0.5, 1, 2 and 5 m/s from the runs' fcd.xml
(``tune_direct.py --fcd`` writes one per run; CVs are the vehicles of its cv.csv):

    .venv/bin/python scripts/slow_time.py /tmp/cvadvisory-tune-XXXX corridor
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

BELOW = (0.1, 0.5, 1.0, 2.0, 5.0)  # m/s


def slow_time(run: Path) -> list[float]:
    """Mean time per measured CV (s) below each speed of BELOW."""
    with (run / "cv.csv").open() as fh:
        cvs = {r["vehicle_id"] for r in csv.DictReader(fh)}
    step = None
    last = None
    seconds = [0.0] * len(BELOW)
    for _, el in ET.iterparse(run / "fcd.xml"):
        if el.tag == "timestep":
            t = float(el.get("time", "0"))
            step = t - last if last is not None and step is None else step
            last = t
            el.clear()
        elif el.tag == "vehicle" and el.get("id") in cvs:
            v = float(el.get("speed", "nan"))
            for i, b in enumerate(BELOW):
                seconds[i] += float(v < b)
    return [x * (step or 0.0) / max(1, len(cvs)) for x in seconds]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, help="tune_direct.py's output folder (run with --fcd)")
    ap.add_argument("scenario")
    args = ap.parse_args(argv)
    table: dict[tuple[str, str], list[list[float]]] = defaultdict(list)
    for run in sorted(args.runs.glob(f"{args.scenario}_*_*_*")):
        if (run / "fcd.xml").exists() and (run / "cv.csv").exists():
            group, _seed, controller = run.name[len(args.scenario) + 1 :].rsplit("_", 2)
            table[(group, controller)].append(slow_time(run))
    if not table:
        print(f"no runs of {args.scenario} with fcd.xml in {args.runs}", file=sys.stderr)
        return 1
    print(
        f"{'group':8s} {'controller':11s} {'runs':>4s}  " + "  ".join(f"<{b:g} m/s" for b in BELOW)
    )
    for (group, controller), runs in sorted(table.items()):
        means = [statistics.fmean(r[i] for r in runs) for i in range(len(BELOW))]
        print(
            f"{group:8s} {controller:11s} {len(runs):4d}  " + "  ".join(f"{m:7.1f}s" for m in means)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

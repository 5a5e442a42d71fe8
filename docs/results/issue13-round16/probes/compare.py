"""Per run: a probe's travel-time and stopped-delay reductions vs `none` beside the shipped
command's, from probe JSON lines and the tune_direct run folders holding `none` and `cloud` of
the same scenario, group and seed (default: every /tmp/cvadvisory-tune-* folder).

    python compare.py PROBE.jsonl [RUNS_DIR ...]
"""

import csv
import glob
import json
import statistics
import sys
from pathlib import Path

KEYS = ("stopped_delay_s", "travel_time_s", "time_loss_s", "tit_s2", "fuel_g")


def means(run: Path) -> list[float]:
    with (run / "cv.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if r["finished"] == "1"]
    return [statistics.fmean(float(r[k]) for r in rows) for k in KEYS]


def red(base: float, value: float) -> float:
    return 100.0 * (base - value) / base


def main() -> None:
    dirs = [Path(d) for d in sys.argv[2:]] or [Path(d) for d in glob.glob("/tmp/cvadvisory-tune-*")]
    probe_all, cmd_all = [], []
    with open(sys.argv[1]) as fh:
        lines = fh.readlines()
    for line in lines:
        j = json.loads(line)
        name = f"{j['scenario']}_{j['group']}_{j['seed']}"
        runs = [d for d in dirs if (d / f"{name}_none" / "cv.csv").exists()]
        if not runs:
            continue
        n, c, m = means(runs[0] / f"{name}_none"), means(runs[0] / f"{name}_cloud"), j["means"]
        probe_all.append(red(n[1], m[1]))
        cmd_all.append(red(n[1], c[1]))
        print(
            f"{name:28s} travel probe {red(n[1], m[1]):+6.2f} command {red(n[1], c[1]):+6.2f}"
            f" | stopped {red(n[0], m[0]):+6.1f} / {red(n[0], c[0]):+6.1f}"
            f" | fuel {red(n[4], m[4]):+6.1f} / {red(n[4], c[4]):+6.1f}"
        )
    if probe_all:
        print(
            f"mean over {len(probe_all)} runs: probe {statistics.fmean(probe_all):+.2f}"
            f" (worst {min(probe_all):+.2f}), command {statistics.fmean(cmd_all):+.2f}"
            f" (worst {min(cmd_all):+.2f})"
        )


if __name__ == "__main__":
    main()

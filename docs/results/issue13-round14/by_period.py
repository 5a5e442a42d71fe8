"""Latency and complete signal ticks of one run directory, by 100 s of simulated time.

Usage: python by_period.py RUN_DIR END_S  (RUN_DIR holds ticks.csv and signals.csv)
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from cvadvisory.stats import percentile as pct


def read(path: Path, end: float) -> list[dict[str, str]]:
    with open(path) as fh:
        return [r for r in csv.DictReader(fh) if float(r["time_s"]) <= end]


def column(rows: list[dict[str, str]], name: str) -> list[float]:
    return [float(r[name]) for r in rows if r[name]]


def main(run: Path, end: float) -> None:
    ticks = read(run / "ticks.csv", end)
    sigs = read(run / "signals.csv", end)
    print("period (s) | CV rows | upload p50 | download p50 | e2e p50/p95 | ticks complete")
    for lo in range(0, int(end), 100):
        w = [r for r in ticks if lo < float(r["time_s"]) <= lo + 100]
        s = [r for r in sigs if lo < float(r["time_s"]) <= lo + 100]
        e2e = column(w, "e2e_ms")
        done = sum(r["complete"] == "1" for r in s)
        print(
            f"{lo:4d}-{lo + 100:<4d} | {len(w):6d} | {pct(column(w, 'upload_ms'), 0.5):7.0f} ms"
            f" | {pct(column(w, 'download_ms'), 0.5):7.0f} ms"
            f" | {pct(e2e, 0.5):5.0f} / {pct(e2e, 0.95):5.0f} ms"
            f" | {done}/{len(s)} ({100.0 * done / max(len(s), 1):.0f} %)"
        )
    done = sum(r["complete"] == "1" for r in sigs)
    print(
        f"all        | ticks complete {done}/{len(sigs)} ({100.0 * done / max(len(sigs), 1):.0f} %)"
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]))

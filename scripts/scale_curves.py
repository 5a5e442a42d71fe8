"""The scaling curves of docs/COST.md and the README: ``cvadvisory bench scale`` swept over
signals (at 50 CVs each), over CVs per signal (at a few signals) and over TrajectoryBucketS,
then a figure and a Markdown table.

    .venv/bin/python scripts/scale_curves.py --out out/scale --docs docs/results/scale

Each point is one bench run written to OUT/<sweep>-<value>.json (reused when present, so an
interrupted sweep resumes; --fresh reruns). The signals and CVs sweeps run on ``--transport``
(default local: the figures include moto's own CPU, on this machine's 2 cores); the bucket sweep
on inproc (the API calls and capacity units it compares do not depend on the transport).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "cvadvisory.cli", "bench", "scale"]


def point(
    out: Path,
    name: str,
    transport: str,
    signals: int,
    cvs: int,
    seconds: int,
    params: dict[str, str],
    fresh: bool,
) -> dict[str, Any]:
    path = out / f"{name}.json"
    if fresh or not path.is_file():
        cmd = [*CLI, "--transport", transport, "--signals", str(signals)]
        cmd += ["--cvs-per-signal", str(cvs), "--seconds", str(seconds), "--json", str(path)]
        for k, v in params.items():
            cmd += ["--parameter", f"{k}={v}"]
        print("#", " ".join(cmd[2:]), flush=True)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=ROOT)
    return dict(json.loads(path.read_text()))


def _per_tick(r: dict[str, Any], table: str, key: str, index: str | None = None) -> float:
    cap = r["usage"]["capacity"].get(f"cvadvisory-{table}", {})
    value = cap.get(key, {}).get(index, 0.0) if index else cap.get(key, 0.0)
    return float(value) / float(r["ticks"])


def row(label: str, r: dict[str, Any]) -> str:
    rss0, rss1 = r["local_cloud_rss_mb_start"], r["local_cloud_rss_mb_end"]
    mem = f"{rss0:.0f} -> {rss1:.0f} ({rss1 / rss0:.2f})" if rss0 else "-"
    idx = _per_tick(r, "TrajectoryTable", "index_write_units", "NearbyIndex")
    queries = r["api_calls_per_signal_tick_by_operation"].get("dynamodb:Query", 0.0)
    return (
        f"| {label} | {r['ticks_complete']}/{r['ticks']} | {r.get('ticks_late', 0)} | "
        f"{r['processing_ms_p50']:.0f} | "
        f"{r['processing_ms_p95']:.0f} | {r['api_calls_per_signal_tick']:.1f} | "
        f"{queries:.2f} | {idx:.1f} | {mem} |"
    )


HEADER = (
    "| run | ticks complete | seconds late | processing p50 (ms) | p95 (ms) | "
    "API calls / signal tick | Queries / signal tick | NearbyIndex WCU / signal tick | "
    "moto RSS MB start -> end |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def figure(
    path: Path, sig: list[tuple[int, dict[str, Any]]], cvs: list[tuple[int, dict[str, Any]]]
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for r, (data, xlabel) in enumerate(((sig, "signals (50 CVs each)"), (cvs, "CVs per signal"))):
        xs = [x for x, _ in data]
        ax = axes[r][0]
        ax.plot(xs, [d["processing_ms_p50"] for _, d in data], "o-", label="p50")
        ax.plot(xs, [d["processing_ms_p95"] for _, d in data], "s-", label="p95")
        ax.axhline(1000.0, color="grey", ls="--", lw=0.8, label="1 s budget")
        ax.set(xlabel=xlabel, ylabel="processing time (ms)")
        ax.legend()
        ax = axes[r][1]
        ax.plot(xs, [d["api_calls_per_signal_tick"] for _, d in data], "o-")
        ax.set(xlabel=xlabel, ylabel="AWS API calls per signal tick", ylim=(0, None))
        ax = axes[r][2]
        rss = [(x, d) for x, d in data if d["local_cloud_rss_mb_start"]]
        ax.plot(
            [x for x, _ in rss],
            [d["local_cloud_rss_mb_end"] / d["local_cloud_rss_mb_start"] for _, d in rss],
            "o-",
        )
        ax.axhline(1.5, color="grey", ls="--", lw=0.8)
        ax.set(xlabel=xlabel, ylabel="moto RSS end / start", ylim=(0.9, None))
    fig.suptitle("cvadvisory bench scale (this machine, 2 cores, shared): one second per tick")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=ROOT / "out" / "scale")
    p.add_argument("--docs", type=Path, default=None, help="also write scale.png/scale.md here")
    p.add_argument("--transport", default="local", choices=("local", "inproc"))
    p.add_argument("--seconds", type=int, default=60)
    p.add_argument("--signals", default="1,2,5,10,15,20")
    p.add_argument("--cvs", default="50,100,200,400")
    p.add_argument("--cvs-signals", type=int, default=3, help="signals of the CVs sweep")
    p.add_argument("--buckets", default="5,15,30,60", help="TrajectoryBucketS sweep (inproc)")
    p.add_argument("--fresh", action="store_true")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    sig = [
        (n, point(args.out, f"signals-{n}", args.transport, n, 50, args.seconds, {}, args.fresh))
        for n in map(int, args.signals.split(","))
    ]
    cvs = [
        (
            m,
            point(
                args.out,
                f"cvs-{m}",
                args.transport,
                args.cvs_signals,
                m,
                args.seconds,
                {},
                args.fresh,
            ),
        )
        for m in map(int, args.cvs.split(","))
    ]
    buckets = [
        (
            b,
            point(
                args.out,
                f"bucket-{b}",
                "inproc",
                3,
                50,
                min(args.seconds, 40),
                {"TrajectoryBucketS": str(b)},
                args.fresh,
            ),
        )
        for b in map(int, args.buckets.split(","))
        if args.buckets
    ]
    lines = [f"Signals at 50 CVs each ({args.transport}, {args.seconds} s):", "", HEADER]
    lines += [row(f"{n} signals", r) for n, r in sig]
    lines += ["", f"CVs per signal at {args.cvs_signals} signals ({args.transport}):", "", HEADER]
    lines += [row(f"{m} CVs", r) for m, r in cvs]
    if buckets:
        lines += ["", "TrajectoryBucketS at 3 signals x 50 CVs (inproc):", "", HEADER]
        lines += [row(f"{b} s buckets", r) for b, r in buckets]
    first, last = sig[0][1], [r for n, r in sig if n == 10] or [sig[-1][1]]
    growth = last[0]["api_calls_per_signal_tick"] / first["api_calls_per_signal_tick"]
    lines += ["", f"API calls per signal tick, 10 (or most) signals / 1 signal: {growth:.3f}"]
    text = "\n".join(lines) + "\n"
    print(text)
    (args.out / "scale.md").write_text(text)
    figure(args.out / "scale.png", sig, cvs)
    if args.docs is not None:
        args.docs.mkdir(parents=True, exist_ok=True)
        (args.docs / "scale.md").write_text(text)
        figure(args.docs / "scale.png", sig, cvs)
    return 0


if __name__ == "__main__":
    sys.exit(main())

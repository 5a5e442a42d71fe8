"""``cvadvisory bench cloud``: processing time of a signal tick on ``inproc`` and ``local``.

A synthetic corridor of N signals, each a cross intersection with two main-street lanes per
direction and CVs approaching in platoons. One tick = BSM upload, SPaT put on every signal,
wait for every history row to complete; the processing time (SPaT put -> last advisory write of
the tick, from the history row) is collected per signal tick, with the AWS API calls per tick.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, PlanPhase, SPaT

from ..stats import Target, percentile
from ..synthetic import SPACING_M, cross_map, platoon_bsms, red_main_spat, two_phase_plan
from .api import CloudSession
from .transports import Session, Transport, open_cloud


@dataclass(frozen=True)
class Scenario:
    maps: tuple[IntersectionMap, ...]
    plan: tuple[PlanPhase, ...]
    cvs_per_signal: int

    def signal_ids(self) -> list[str]:
        return [m.signal_id for m in self.maps]

    def spats(self, t: float, main_red_left_s: float = 12.0) -> list[SPaT]:
        """Main street red for ``main_red_left_s`` more seconds (case II: platoons form)."""
        return [red_main_spat(m.signal_id, t, main_red_left_s, self.plan) for m in self.maps]

    def bsms(self, t: float, advance_m: float = 0.0) -> list[BSM]:
        """CVs on the four main-street lanes of each signal (synthetic.platoon_bsms)."""
        return platoon_bsms(self.maps, t, self.cvs_per_signal, advance_m)


def scenario(signals: int = 3, cvs_per_signal: int = 50) -> Scenario:
    """A corridor of ``signals`` cross intersections ``SPACING_M`` apart."""
    main_len = SPACING_M / 2 - 20.0  # approaches end 10 m short of the midpoints
    maps = tuple(cross_map(f"J{k + 1}", SPACING_M * (k + 1), main_len) for k in range(signals))
    return Scenario(maps, two_phase_plan(), cvs_per_signal)


@dataclass
class TickResult:
    processing_ms: list[float]  # one per signal tick
    incomplete: int
    api_calls: Counter[str]
    moto_cpu_s: dict[str, float] | None = None  # local: CPU s spent in moto, by operation
    rss_mb: list[tuple[float, float]] | None = None  # local: (wall s, moto server RSS MB)
    ttl_expired: int = 0  # items the TTL sweeper deleted


def run_tick(
    cloud: CloudSession, sc: Scenario, t: float, advance_m: float = 0.0, timeout_s: float = 10.0
) -> dict[str, float | None]:
    """One 1 Hz tick: upload BSMs, put every SPaT, wait; processing ms per signal (None: none).
    ``t`` stamps the messages: the wall clock, as devices do (the assigner rejects a SPaT
    dated ahead of its Kinesis arrival). Vehicles are enrolled on their first tick."""
    bsms = sc.bsms(t, advance_m)
    cloud.enroll_vehicles([b.vehicle_id for b in bsms])
    cloud.put_bsms(bsms)
    ticks: dict[str, tuple[int, float]] = {}
    for spat in sc.spats(t):
        put = cloud.put_spat(spat)
        ticks[spat.signal_id] = (spat.tick, put.value)
    timings = cloud.wait_for_ticks(ticks, timeout_s)
    return {sid: (tt.processing_ms if tt.complete else None) for sid, tt in timings.items()}


def measure(
    transport: Transport,
    sc: Scenario,
    ticks: int,
    warmup: int,
    workdir: Path,
    pace_s: float = 0.0,
    rss_every_s: float = 60.0,
) -> TickResult:
    """``pace_s`` > 0 starts a tick every pace_s of wall time (a real-time run: TTL expiry
    keeps up with the writes), sampling the local moto server's RSS every ``rss_every_s``."""
    res = TickResult([], 0, Counter())
    with open_cloud(transport, workdir=workdir, signal_ids=sc.signal_ids()) as cloud:
        cloud.load_intersections(sc.maps, {m.signal_id: sc.plan for m in sc.maps})
        start = time.monotonic()
        local = cloud.local if isinstance(cloud, Session) else None
        if local is not None:
            res.rss_mb = [(0.0, local.moto_rss_mb())]
        for i in range(warmup + ticks):
            if i == warmup and isinstance(cloud, Session):
                cloud.reset_counts()
            if pace_s > 0:
                time.sleep(max(0.0, start + i * pace_s - time.monotonic()))
            now = time.monotonic() - start
            if local is not None and res.rss_mb and now - res.rss_mb[-1][0] >= rss_every_s:
                res.rss_mb.append((now, local.moto_rss_mb()))
            out = run_tick(cloud, sc, time.time(), advance_m=2.0 * i)
            if i < warmup:
                continue
            for v in out.values():
                if v is None:
                    res.incomplete += 1
                else:
                    res.processing_ms.append(v)
        if isinstance(cloud, Session):
            res.api_calls = cloud.api_counts()
            if cloud.local is not None:
                res.moto_cpu_s = cloud.local.moto_cpu()
                assert res.rss_mb is not None
                res.rss_mb.append((time.monotonic() - start, cloud.local.moto_rss_mb()))
                res.ttl_expired = cloud.local.sweep_ttl()["expired"]
            elif cloud.sweeper is not None:
                res.ttl_expired = cloud.sweeper.removed
    return res


# What one signal tick may take, SPaT put -> last advisory written (README, Benchmarks): the
# 1000 ms budget also holds the vehicles' upload and download.
PROCESSING_TARGET = Target("p95", 50.0)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="cvadvisory bench cloud", description=__doc__)
    p.add_argument("--transports", default="inproc,local")
    p.add_argument("--signals", type=int, default=3)
    p.add_argument("--cvs", type=int, default=50, help="CVs per signal")
    p.add_argument("--ticks", type=int, default=20)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--workdir", type=Path, default=None)
    p.add_argument(
        "--pace-s",
        type=float,
        default=0.0,
        help="start a tick every PACE s of wall time (1 = real time; 0 = back to back)",
    )
    args = p.parse_args(argv)
    sc = scenario(args.signals, args.cvs)
    print(
        "# bench cloud: time of one signal tick through the cloud (SPaT put -> last advisory "
        "of the tick written, from its history row), per transport, and the AWS API calls it "
        f"makes; {args.signals} signals x {args.cvs} CVs, {args.ticks} ticks "
        f"(+{args.warmup} warm-up); target {PROCESSING_TARGET} per signal tick"
    )
    with tempfile.TemporaryDirectory(prefix="cvadvisory-bench-") as tmp:
        for transport in args.transports.split(","):
            wd = (args.workdir or Path(tmp)) / transport
            r = measure(transport, sc, args.ticks, args.warmup, wd, pace_s=args.pace_s)  # type: ignore[arg-type]
            n = len(r.processing_ms)
            print(f"\n## {transport}: processing time per signal tick (SPaT put -> last write)")
            p95 = percentile(r.processing_ms, 0.95)
            if n:
                print(
                    f"  n={n} median={statistics.median(r.processing_ms):.1f} ms "
                    f"p95={p95:.1f} ms max={max(r.processing_ms):.1f} ms"
                    f" incomplete={r.incomplete}"
                )
            else:
                print(f"  no complete tick (incomplete={r.incomplete})")
            t = PROCESSING_TARGET
            print(f"  target: {t}  ->  {t.verdict(p95)} (p95 {p95:.1f} ms)")
            print("  API calls per tick (all signals), by operation:")
            for op, c in sorted(r.api_calls.items(), key=lambda kv: -kv[1]):
                print(f"    {op:42s} {c / args.ticks:8.1f}")
            print(f"    {'total':42s} {sum(r.api_calls.values()) / args.ticks:8.1f}")
            if r.rss_mb:
                samples = ", ".join(f"{t:.0f} s: {mb:.0f}" for t, mb in r.rss_mb)
                print(f"  moto server RSS (MB) by wall time: {samples}")
            print(f"  TTL sweeper: {r.ttl_expired} expired items deleted")
            if r.moto_cpu_s:
                print("  moto server CPU per tick (ms), by operation:")
                for op, cpu in sorted(r.moto_cpu_s.items(), key=lambda kv: -kv[1]):
                    print(f"    {op:42s} {cpu * 1000.0 / args.ticks:8.1f}")
                print(f"    {'total':42s} {sum(r.moto_cpu_s.values()) * 1000.0 / args.ticks:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

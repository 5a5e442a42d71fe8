"""``cvadvisory bench scale``: a corridor of N signals with M CVs each at 1 Hz, for S seconds.

The corridor is bench cloud's synthetic one (cvadvisory.cloud.bench.scenario: cross
intersections 600 m apart, CVs in platoons on the main street, main street red). Every second,
on the wall clock: every CV uploads its BSM, every signal puts its SPaT, the bench waits for each
signal's tick (processing = SPaT put -> last advisory of the tick written, from the history
rows), then every CV downloads its advisory (what the vehicles do; each signal's CVs upload
and download in a thread of their own). A tick still incomplete after ``--tick-timeout-s``
counts as incomplete; ``ticks_late`` counts the seconds that started more than half a second
late because the one before overran. After ``--warmup-s`` the counters are reset, so the JSON
describes the steady state: the fields the issue lists, the API calls per signal tick by
operation (the testbed's own calls apart, as ``harness_calls_per_signal_tick``: tick-timing
polls, and the reads standing in for an enhanced fan-out push), moto's CPU per operation, the
DynamoDB capacity units as AWS would bill them, the Lambda executions and durations, and the
usage ``cvadvisory cost --from-run`` prices.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from ..stats import percentile
from .bench import Scenario, scenario
from .localcloud import parse_parameters
from .transports import Session, Transport, open_cloud
from .usage import LogMark, collect


def _rss(session: Session) -> float | None:
    return session.local.moto_rss_mb() if session.local is not None else None


def run(
    transport: Transport,
    signals: int,
    cvs_per_signal: int,
    seconds: int,
    *,
    warmup_s: int = 5,
    parameters: dict[str, str] | None = None,
    signal_parameters: dict[str, str] | None = None,
    workdir: Path | None = None,
    tick_timeout_s: float = 5.0,
    pace_s: float = 1.0,
    download: bool = True,
) -> dict[str, Any]:
    sc: Scenario = scenario(signals, cvs_per_signal)
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="cvadvisory-scale-")
        workdir = Path(tmp.name)
    m = cvs_per_signal
    vehicles = [b.vehicle_id for b in sc.bsms(time.time())]
    by_signal = [vehicles[k * m : (k + 1) * m] for k in range(signals)]
    # The CVs of each signal upload and download concurrently, as real vehicles do (one
    # client thread per signal), so a tick's wall time does not add up every signal's calls.
    pool = ThreadPoolExecutor(max_workers=min(16, max(1, signals)))
    proc: list[float] = []
    down_ms: list[float] = []
    incomplete = late = 0
    load_start = os.getloadavg()
    try:
        with open_cloud(
            transport,
            workdir=workdir,
            signal_ids=sc.signal_ids(),
            parameters=parameters or {},
            signal_parameters=signal_parameters or {},
        ) as cloud:
            cloud.load_intersections(sc.maps, {m.signal_id: sc.plan for m in sc.maps})
            logs = (cloud.local.workdir if cloud.local is not None else workdir) / "logs"
            names = list(cloud.service.names()) if cloud.service is not None else []
            cloud.enroll_vehicles(vehicles)  # each CV signs in once, as at departure
            start = time.monotonic()
            rss_start: float | None = None
            mark = LogMark()
            spat_bytes0 = 0
            measured_from = 0.0
            for i in range(warmup_s + seconds):
                if i == warmup_s:
                    cloud.reset_counts()
                    mark = LogMark.take(logs, names)
                    spat_bytes0 = cloud.spat_bytes_put
                    rss_start = _rss(cloud)
                    measured_from = time.monotonic()
                slot = start + i * pace_s
                if pace_s > 0:
                    if time.monotonic() > slot + 0.5 * pace_s and i >= warmup_s:
                        late += 1  # the previous tick overran its second
                    time.sleep(max(0.0, slot - time.monotonic()))
                # The wall clock stamps the messages, as devices do: the assigner admits a SPaT
                # only near its Kinesis arrival (an unpaced run's ticks come faster than 1 Hz).
                t = time.time()
                bsms = sc.bsms(t, advance_m=2.0 * i)
                list(pool.map(cloud.put_bsms, [bsms[k * m : (k + 1) * m] for k in range(signals)]))
                ticks = {}
                for spat in sc.spats(t):
                    put = cloud.put_spat(spat)
                    ticks[spat.signal_id] = (spat.tick, put.value)
                timings = cloud.wait_for_ticks(ticks, tick_timeout_s)
                if download:
                    got = list(pool.map(cloud.get_advisories, by_signal))
                if i < warmup_s:
                    continue
                if download:
                    down_ms.append(max(g.elapsed_s for g in got) * 1000.0)
                for tt in timings.values():
                    if tt.complete and tt.processing_ms is not None:
                        proc.append(tt.processing_ms)
                    else:
                        incomplete += 1
            wall = time.monotonic() - measured_from
            if cloud.local is not None:
                cloud.local.sweep_ttl()  # what the sweeper would have freed by now
            rss_end = _rss(cloud)
            moto_cpu = cloud.local.moto_cpu() if cloud.local is not None else {}
            n_ticks = signals * seconds
            usage = collect(
                cloud,
                logs,
                mark,
                wall_s=wall,
                signal_ticks=n_ticks,
                signals=signals,
                kinesis_bytes=cloud.spat_bytes_put - spat_bytes0,
            )
    finally:
        pool.shutdown()
        if tmp is not None:
            tmp.cleanup()
    calls = usage["api_calls"]
    harness = usage["harness_calls"]
    return {
        "transport": transport,
        "signals": signals,
        "cvs_per_signal": cvs_per_signal,
        "seconds": seconds,
        "warmup_s": warmup_s,
        "parameters": dict(parameters or {}),
        "signal_parameters": dict(signal_parameters or {}),
        "ticks": n_ticks,
        "ticks_complete": len(proc),
        "ticks_late": late,
        "processing_ms_p50": percentile(proc, 0.5) if proc else None,
        "processing_ms_p95": percentile(proc, 0.95) if proc else None,
        "processing_ms_max": max(proc) if proc else None,
        "download_ms_p50": percentile(down_ms, 0.5) if down_ms else None,
        "download_ms_p95": percentile(down_ms, 0.95) if down_ms else None,
        "api_calls_per_signal_tick": sum(calls.values()) / n_ticks,
        "api_calls_per_signal_tick_by_operation": {k: v / n_ticks for k, v in calls.items()},
        "harness_calls_per_signal_tick": sum(harness.values()) / n_ticks,
        "local_cloud_rss_mb_start": rss_start,
        "local_cloud_rss_mb_end": rss_end,
        "moto_cpu_ms_per_tick": {
            k: v * 1000.0 / seconds for k, v in sorted(moto_cpu.items(), key=lambda kv: -kv[1])
        },
        "load_average_start": list(load_start),
        "load_average_end": list(os.getloadavg()),
        "usage": usage,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="cvadvisory bench scale", description=__doc__)
    p.add_argument("--signals", type=int, default=10)
    p.add_argument("--cvs-per-signal", type=int, default=50)
    p.add_argument("--seconds", type=int, default=60, help="measured seconds (after warm-up)")
    p.add_argument("--warmup-s", type=int, default=5)
    p.add_argument("--transport", choices=("local", "inproc"), default="local")
    p.add_argument("--json", type=Path, default=None, help="write the figures here")
    p.add_argument(
        "--parameter",
        "-p",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="core template parameter (e.g. TrajectoryBucketS=30)",
    )
    p.add_argument(
        "--signal-parameter",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="signal template parameter (e.g. EnhancedFanOut=true)",
    )
    p.add_argument("--tick-timeout-s", type=float, default=5.0)
    p.add_argument("--no-download", action="store_true", help="skip the CVs' advisory reads")
    p.add_argument("--workdir", type=Path, default=None, help="keep logs here")
    args = p.parse_args(argv)
    out = run(
        args.transport,
        args.signals,
        args.cvs_per_signal,
        args.seconds,
        warmup_s=args.warmup_s,
        parameters=parse_parameters(args.parameter),
        signal_parameters=parse_parameters(args.signal_parameter),
        workdir=args.workdir,
        tick_timeout_s=args.tick_timeout_s,
        download=not args.no_download,
    )
    brief = {k: v for k, v in out.items() if k != "usage"}
    print(json.dumps(brief, indent=1, default=float))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1, default=float))
        print(f"# written {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark of the pure advisory core (``cvadvisory bench core``).

Prints the compute time of one signal tick (map matching + platoons + leaders + every follower
QP) for 50, 200 and 500 CVs on one synthetic 4-approach intersection, and the follower solve
time per platoon size (random platoons, and "stress" ones from ``hard_platoon_task``: speeds to
20 m/s, gaps 2-80 m, arrival caps, mostly infeasible, as in the QP property test). Targets:
<= 5 ms for 50 CVs and <= 50 ms for 500 CVs on one core.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Sequence

import numpy as np

from advisory.follower import (
    build_follower_qp,
    gap_constraint_feasible_eq33,
    optimize_platoon,
    solve_hard_cvxopt,
    solve_soft_cvxopt,
)
from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.messages import BSM, AdvisoryParams, MovementState, PlanPhase, SignalState, SPaT
from advisory.planner import plan_intersection, prepare_map

from .stats import Target, percentile
from .synthetic import hard_platoon_task, random_task

S_MAX = 15.646  # 35 mph
LANE_LEN = 2000.0
_DIRS: tuple[tuple[str, str, tuple[float, float]], ...] = (
    ("W", "main", (1.0, 0.0)),
    ("E", "main", (-1.0, 0.0)),
    ("S", "side", (0.0, 1.0)),
    ("N", "side", (0.0, -1.0)),
)


def synthetic_map() -> IntersectionMap:
    """Four approaches, two lanes each, straight 1 km centre lines ending 10 m from the centre."""
    approaches = []
    for aid, group, (ux, uy) in _DIRS:
        lanes = []
        for k, off in enumerate((1.6, 4.8)):
            end = (-10.0 * ux + off * uy, -10.0 * uy - off * ux)
            start = (end[0] - LANE_LEN * ux, end[1] - LANE_LEN * uy)
            lanes.append(Lane(lane_id=f"{aid}_{k}", signal_group=group, polyline=(start, end)))
        approaches.append(Approach(approach_id=aid, speed_limit=S_MAX, lanes=tuple(lanes)))
    return IntersectionMap(signal_id="B1", approaches=tuple(approaches))


def synthetic_spat(now: float, rng: np.random.Generator) -> SPaT:
    plan = (
        PlanPhase(green_groups=("main",), green_s=50.0, yellow_s=4.0, all_red_s=2.0),
        PlanPhase(green_groups=("side",), green_s=28.0, yellow_s=4.0, all_red_s=2.0),
    )
    rem = float(rng.uniform(1.0, 50.0))

    def mv(state: SignalState, t: float) -> MovementState:
        return MovementState(state=state, min_end=now + t, max_end=now + t, likely_end=now + t)

    return SPaT(
        signal_id="B1",
        timestamp=now,
        movements={
            "main": mv(SignalState.GREEN, rem),
            "side": mv(SignalState.RED, rem + 6.0),
        },
        plan=plan,
    )


def synthetic_bsms(
    imap: IntersectionMap, n: int, now: float, rng: np.random.Generator
) -> list[BSM]:
    """n CVs spread over the 8 lanes; a slow queue near the line, free flow upstream."""
    lanes = [(a, ln) for a in imap.approaches for ln in a.lanes]
    out: list[BSM] = []
    per_lane = [n // len(lanes) + (1 if i < n % len(lanes) else 0) for i in range(len(lanes))]
    for (_, lane), count in zip(lanes, per_lane, strict=True):
        (x0, y0), (x1, y1) = lane.polyline
        ux, uy = (x1 - x0) / LANE_LEN, (y1 - y0) / LANE_LEN
        heading = math.degrees(math.atan2(ux, uy)) % 360.0
        d = float(rng.uniform(1.0, 5.0))
        for j in range(count):
            speed = float(np.clip(d / 15.0 + rng.normal(0.0, 1.0), 0.0, S_MAX))
            out.append(
                BSM(
                    vehicle_id=f"{lane.lane_id}.{j}",
                    timestamp=now - float(rng.uniform(0.0, 0.9)),
                    x=x1 - d * ux + float(rng.normal(0.0, 0.3)) * uy,
                    y=y1 - d * uy - float(rng.normal(0.0, 0.3)) * ux,
                    speed=speed,
                    heading_deg=(heading + float(rng.normal(0.0, 3.0))) % 360.0,
                    accel=0.0,
                    length=5.0,
                )
            )
            d += 5.0 + 2.0 + speed * float(rng.uniform(0.8, 2.5))
            if d >= LANE_LEN - 1.0:
                break
    return out


def one_tick(spat: SPaT, imap: IntersectionMap, bsms: Sequence[BSM], params: AdvisoryParams) -> int:
    plan = plan_intersection(spat, imap, bsms, params)
    n = len(plan.advisories)
    for task in plan.tasks:
        n += len(optimize_platoon(task))
    return n


# The core's budget per signal tick on one core (README, Benchmarks), by CVs at the signal.
TICK_TARGETS = {50: Target("median", 5.0), 500: Target("median", 50.0)}


def _stats(samples: list[float]) -> tuple[float, float]:
    return statistics.median(samples), percentile(samples, 0.95)


def bench_ticks(sizes: Sequence[int], repeats: int, seed: int) -> None:
    imap = synthetic_map()
    prepare_map(imap)  # the assigner caches the prepared MAP across ticks
    params = AdvisoryParams()
    print(
        "## one signal tick in the pure core (map matching + platoons + leaders + every "
        f"follower QP), one 4-approach intersection, {repeats} ticks per size"
    )
    c, a, p, m, q = ("CVs", "advised", "platoons", "median ms", "p95 ms")
    print(f"{c:>5} {a:>8} {p:>8} {m:>10} {q:>8}  {'target':<17} verdict")
    for n in sizes:
        rng = np.random.default_rng(seed + n)
        scenes = []
        for r in range(repeats):
            now = 1000.0 + r
            scenes.append((synthetic_spat(now, rng), synthetic_bsms(imap, n, now, rng)))
        one_tick(scenes[0][0], imap, scenes[0][1], params)  # warm-up
        times: list[float] = []
        advised = platoons = 0
        for spat, bsms in scenes:
            t0 = time.perf_counter()
            advised = one_tick(spat, imap, bsms, params)
            times.append((time.perf_counter() - t0) * 1e3)
            platoons = len(plan_intersection(spat, imap, bsms, params).platoons)
        med, p95 = _stats(times)
        t = TICK_TARGETS.get(n)
        target, verdict = (str(t), t.verdict(med)) if t else ("-", "")
        print(f"{n:>5} {advised:>8} {platoons:>8} {med:>10.2f} {p95:>8.2f}  {target:<17} {verdict}")


def bench_qp(max_followers: int, repeats: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    print(
        f"## follower MPC per platoon ({repeats} random platoons per size): optimize_platoon "
        "(build + solve + checks) and the solve alone, and optimize_platoon on stress platoons "
        "(hard_platoon_task); no target (it is part of the tick above)"
    )
    head = (
        "followers",
        "optimize median ms",
        "p95",
        "cvxopt median ms",
        "p95",
        "stress med",
        "p95",
    )
    print(f"{head[0]:>9} {head[1]:>19} {head[2]:>6} {head[3]:>17} {head[4]:>6} "
          f"{head[5]:>10} {head[6]:>6}")  # fmt: skip
    for n in range(1, max_followers + 1):
        tasks = [random_task(n, rng) for _ in range(repeats)]
        stress: list[float] = []
        for task in [hard_platoon_task(rng, n) for _ in range(repeats)]:
            t0 = time.perf_counter()
            optimize_platoon(task)
            stress.append((time.perf_counter() - t0) * 1e3)
        full: list[float] = []
        raw: list[float] = []
        for task in tasks:
            t0 = time.perf_counter()
            optimize_platoon(task)
            full.append((time.perf_counter() - t0) * 1e3)
            qp = build_follower_qp(task)
            hard = gap_constraint_feasible_eq33(qp)
            t0 = time.perf_counter()  # the solve as in optimize_platoon: cvxopt + polish
            if hard:
                solve_hard_cvxopt(qp)
            else:
                solve_soft_cvxopt(qp, task.params.soft_gap_penalty)
            raw.append((time.perf_counter() - t0) * 1e3)
        fm, fp = _stats(full)
        rm, rp = _stats(raw)
        sm, sp = _stats(stress)
        print(f"{n:>9} {fm:>19.3f} {fp:>6.3f} {rm:>17.3f} {rp:>6.3f} {sm:>10.3f} {sp:>6.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cvadvisory bench core", description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 200, 500], help="CVs per tick")
    ap.add_argument("--repeats", type=int, default=30, help="ticks per size")
    ap.add_argument("--qp-max", type=int, default=30, help="largest follower count to time")
    ap.add_argument("--qp-repeats", type=int, default=50, help="random platoons per size")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)
    print("# bench core: compute time of the pure advisory core on this machine (one process)")
    bench_ticks(args.sizes, args.repeats, args.seed)
    print()
    bench_qp(args.qp_max, args.qp_repeats, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Developer tool: sweep the advisory's tunables quickly, with the core called in-process.

Runs the real SUMO driver and measures, but replaces the cloud by a session that calls
``plan_intersection`` and ``optimize_platoon`` directly (same code the Lambdas run, no
DynamoDB/Kinesis/Lambda in between), so one run takes ~15 s instead of a minute. It is how the
defaults in ``AdvisoryParams`` were chosen (docs/TUNING.md). It is NOT a controller of the
study: every figure the study reports goes through a real transport.

    .venv/bin/python scripts/tune_direct.py --seeds 3 --scenarios corridor,/tmp/x/art.sumocfg \\
        --params '{"platoon_split_headway_s": 5.0}' --controllers none,none-obey,cloud \\
        [--jobs 2] [--cv-types cv] [--end 900] [--json out.json] [--label name]

A built-in scenario name (corridor, arterial, grid, actuated) = that scenario at low, medium and
high demand (CV type ``cv``); any other entry is a .sumocfg (group ``custom``; every vType is a
CV, bicycles, trams and other vehicles without an on-board unit excepted,
unless --cv-types says otherwise). Printed per scenario, group and controller: per-CV means of
stopped delay, travel time, time loss, TIT and fuel, and their reductions vs ``none`` on the
same seeds (positive = better); then the mean reduction over every scenario group.
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

import sumolib

from advisory.follower import optimize_platoon
from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, AdvisoryParams, PlanPhase, SolverStatus, SPaT
from advisory.planner import plan_intersection
from cvadvisory.cloud.api import ResourceNames, TickTiming, Timed
from cvadvisory.report import load_run
from cvadvisory.report_notes import rerouted
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import BUILTIN_SCENARIOS, Scenario, builtin_sumocfg

DENSITIES = ("low", "medium", "high")
KEYS = ("stopped_delay_s", "travel_time_s", "time_loss_s", "tit_s2", "fuel_g")
SHORT = ("stopped", "travel", "loss", "TIT", "fuel")


class DirectSession:
    """CloudSession stand-in that runs the core synchronously (tuning only)."""

    def __init__(
        self,
        params: AdvisoryParams,
        signals: Sequence[str],
        withhold: Sequence[str] = (),
        no_merge_nodes: bool = False,
    ) -> None:
        self.params = params
        self.no_merge_nodes = no_merge_nodes  # ablation: MAPs without their junction marks
        # diagnosis: no advice for vehicles on lanes whose id starts with one of these
        # (a signal id followed by "/" withholds a whole signal's advice)
        self.withhold = tuple(withhold)
        self.names = ResourceNames(
            "-", "-", "-", "-", "-", "-", "-", "-", 500.0, {s: "-" for s in signals}
        )
        self.bsms: dict[str, BSM] = {}
        self.adv: dict[str, Advisory] = {}
        self.maps: dict[str, IntersectionMap] = {}
        self.status: dict[str, int] = defaultdict(int)
        self.saturated_at: dict[str, float] = {}
        self.qp_s = 0.0
        self.tasks = 0

    def load_intersections(
        self, maps: Sequence[IntersectionMap], plans: Mapping[str, Sequence[PlanPhase]]
    ) -> None:
        self.maps = {m.signal_id: _without_merges(m) if self.no_merge_nodes else m for m in maps}

    def enroll_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, str]]:
        return Timed({v: v for v in vehicle_ids}, 0.0)  # no identities: the core only

    def put_bsms(self, bsms: Sequence[BSM]) -> Timed[int]:
        self.bsms = {b.vehicle_id: b for b in bsms}  # vehicles that left send no more
        return Timed(len(bsms), 0.0)

    def remove_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[int]:
        for v in vehicle_ids:
            self.bsms.pop(v, None)
        return Timed(len(vehicle_ids), 0.0)

    def put_spat(self, spat: SPaT) -> Timed[float]:
        sid = spat.signal_id
        plan = plan_intersection(
            spat, self.maps[sid], list(self.bsms.values()), self.params,
            saturated_at=self.saturated_at.get(sid),
        )  # fmt: skip
        if plan.saturated:  # what the assigner keeps in the signal's history state row
            self.saturated_at[sid] = spat.signal_clock
        if f"{spat.signal_id}/" in self.withhold:
            return Timed(time.time(), 0.0)
        held = {pl.lane_id for pl in plan.platoons if pl.lane_id.startswith(self.withhold)}
        skip = {v.vehicle_id for pl in plan.platoons if pl.lane_id in held for v in pl.vehicles}
        for a in plan.advisories:
            if a.vehicle_id in skip:
                continue
            self.adv[a.vehicle_id] = a
            self.status[a.status.value] += 1
        for task in plan.tasks:
            if task.lane_id in held:
                continue
            t = time.perf_counter()
            advs = optimize_platoon(task)
            self.qp_s += time.perf_counter() - t
            self.tasks += 1
            for a in advs:
                self.adv[a.vehicle_id] = a
                self.status[a.status.value] += 1
        return Timed(time.time(), 0.0)

    def get_advisories(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, Advisory]]:
        return Timed({v: self.adv[v] for v in vehicle_ids if v in self.adv}, 0.0)

    def wait_for_ticks(
        self, ticks: Mapping[str, tuple[int, float]], timeout_s: float
    ) -> dict[str, TickTiming]:
        return {s: TickTiming(s, t, p, True, p, 0, 0, 0, 0) for s, (t, p) in ticks.items()}

    def close(self) -> None:
        pass


def _without_merges(imap: IntersectionMap) -> IntersectionMap:
    approaches = tuple(
        a.model_copy(update={"lanes": tuple(ln.model_copy(update={"merge_nodes": ()})
                                            for ln in a.lanes)})
        for a in imap.approaches
    )  # fmt: skip
    return imap.model_copy(update={"approaches": approaches})


Job = tuple[Any, ...]  # scenario, group, sumocfg, seed, controller, out, params, cv types,
# begin, end, speed-up, depart-before, apply, merge-free, withheld lanes, vehroute output,
# no merge nodes, penetration, fcd output, sumo log


def one(job: Job) -> tuple[str, str, str, int, list[float], dict[str, Any]]:
    scenario, group, sumocfg, seed, controller, out, params_json, cv_types = job[:8]
    begin, end, up = job[8:11]
    depart_before = job[11] if len(job) > 11 else None
    apply: Literal["slowdown", "setspeed"] = job[12] if len(job) > 12 else "slowdown"
    merge_free = job[13] if len(job) > 13 else True
    withhold = job[14] if len(job) > 14 else ()
    vehroutes = job[15] if len(job) > 15 else False
    no_merge_nodes = job[16] if len(job) > 16 else False
    penetration = job[17] if len(job) > 17 else 1.0
    fcd = job[18] if len(job) > 18 else False
    sumo_log = job[19] if len(job) > 19 else False
    params = AdvisoryParams.model_validate_json(params_json)
    sc = Scenario.from_sumocfg(Path(sumocfg), name=scenario)
    signals = [t.getID() for t in sumolib.net.readNet(str(sc.net)).getTrafficLights()]
    session = DirectSession(params, signals, withhold, no_merge_nodes)

    @contextmanager
    def factory(signal_ids: Sequence[str]) -> Iterator[DirectSession]:
        yield session

    cfg = RunConfig(
        scenario=sc,
        controller=controller,  # type: ignore[arg-type]
        seed=seed,
        out=Path(out),
        group=group,
        cv_types=frozenset(cv_types.split(",")) if cv_types else None,
        progress=False,
        begin_s=begin,
        end_s=end,
        measure_until_s=depart_before,
        speed_up=up,
        apply=apply,
        merge_free=merge_free,
        penetration=penetration,
        sumo_args=(
            ("--vehroute-output", str(Path(out) / "vehroutes.xml"), "--vehroute-output.exit-times")
            if vehroutes
            else ()
        )
        + (
            ("--fcd-output", str(Path(out) / "fcd.xml"), "--fcd-output.attributes", "speed")
            if fcd
            else ()
        )
        + (("--log", str(Path(out) / "sumo.log")) if sumo_log else ()),
    )
    try:
        run(cfg, factory if controller == "cloud" else None)  # type: ignore[arg-type]
    except Exception as err:  # libsumo's TraCIException does not pickle back to the parent
        raise RuntimeError(f"{out}: {type(err).__name__}: {err}") from None
    with (Path(out) / "cv.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if r["finished"] == "1"]
    means = [statistics.fmean(float(r[k]) for r in rows) if rows else float("nan") for k in KEYS]
    meta = json.loads((Path(out) / "run.json").read_text())
    extra = {"cvs": len(rows), "status": dict(session.status), "tasks": session.tasks,
             "qp_ms": 1000.0 * session.qp_s / max(1, session.tasks),
             "teleports": meta["teleports"]}  # fmt: skip
    return scenario, group, controller, seed, means, extra


def scenario_groups(name: str) -> list[tuple[str, str, str]]:
    """(scenario, group, sumocfg) of one --scenarios entry."""
    if name in BUILTIN_SCENARIOS:
        return [(name, d, str(builtin_sumocfg(name, d))) for d in DENSITIES]
    path = Path(name)
    return [(path.stem, "custom", str(path))]


def red(base: float, value: float) -> float:
    return 100.0 * (base - value) / base if base else 0.0


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--scenarios", default="corridor")
    ap.add_argument("--params", default="{}", help="AdvisoryParams overrides (JSON)")
    ap.add_argument("--controllers", default="none,cloud")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cv-types", default=None, help="default: cv on the corridor, all elsewhere")
    ap.add_argument("--begin", type=float, default=None, help="begin of the simulation (s)")
    ap.add_argument("--end", type=float, default=None, help="end of the simulation (s)")
    ap.add_argument(
        "--depart-before", type=float, default=None, help="measure only CVs departing earlier (s)"
    )
    ap.add_argument("--apply", default="slowdown", choices=("slowdown", "setspeed"))
    ap.add_argument(
        "--apply-while-merging",
        action="store_true",
        help="apply advisories to CVs that must still change lanes (RunConfig.merge_free=False)",
    )
    ap.add_argument(
        "--withhold",
        default="",
        help="diagnosis: no advice on lanes whose id starts with one of these (comma-separated; "
        "SIGNAL/ for a whole signal)",
    )
    ap.add_argument(
        "--vehroutes",
        action="store_true",
        help="diagnosis: write each run's vehroutes.xml with edge exit times beside tripinfo.xml",
    )
    ap.add_argument(
        "--fcd",
        action="store_true",
        help="diagnosis: write each run's fcd.xml (speeds every step; scripts/slow_time.py)",
    )
    ap.add_argument(
        "--sumo-log",
        action="store_true",
        help="diagnosis: write each run's SUMO warnings (teleports and why) to sumo.log",
    )
    ap.add_argument(
        "--no-merge-nodes",
        action="store_true",
        help="ablation: drop the MAPs' merge nodes (only the lanes' upstream ends are entries)",
    )
    ap.add_argument(
        "--penetration", type=float, default=1.0,
        help="share of the CV types that is connected (the rest drive unadvised, unseen by the "
        "cloud, and are measured too); the none baseline does not depend on it",
    )  # fmt: skip
    ap.add_argument("--json", type=Path, default=None, help="append the results to this file")
    ap.add_argument("--label", default="")
    ap.add_argument(
        "--no-speed-up", action="store_true", help="CVs follow advisories only downwards"
    )
    ap.add_argument(
        "--cache", type=Path, default=None, help="JSON cache of the baseline runs (not cloud)"
    )
    args = ap.parse_args(argv)
    params = AdvisoryParams(**json.loads(args.params))
    controllers = args.controllers.split(",")
    if "none" not in controllers:
        controllers.insert(0, "none")
    tmp = Path(tempfile.mkdtemp(prefix="cvadvisory-tune-"))
    jobs: list[Job] = []
    groups: list[tuple[str, str]] = []
    for entry in args.scenarios.split(","):
        for scen, group, cfg in scenario_groups(entry):
            groups.append((scen, group))
            cvt = args.cv_types or ("cv" if entry in BUILTIN_SCENARIOS else None)
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                for c in controllers:
                    out = tmp / f"{scen}_{group}_{seed}_{c}"
                    jobs.append((scen, group, cfg, seed, c, str(out), params.model_dump_json(),
                                 cvt, args.begin, args.end, not args.no_speed_up,
                                 args.depart_before, args.apply,
                                 not args.apply_while_merging,
                                 tuple(w for w in args.withhold.split(",") if w),
                                 args.vehroutes, args.no_merge_nodes,
                                 args.penetration, args.fcd, args.sumo_log))  # fmt: skip
    t0 = time.perf_counter()
    cache: dict[str, Any] = {}
    if args.cache is not None and args.cache.exists():
        cache = json.loads(args.cache.read_text())

    def key(j: Job) -> str:
        extra = [j[11]] if j[11] is not None else []  # keys of older caches stay valid
        return json.dumps([j[0], j[1], j[3], j[4], j[7], j[8], j[9], *extra])

    todo = [j for j in jobs if j[4] == "cloud" or key(j) not in cache]
    # one process per run: libsumo keeps state across runs in one process (its results then
    # depend on which runs a worker did before, i.e. on the scheduling)
    with ProcessPoolExecutor(args.jobs, max_tasks_per_child=1) as ex:
        done = dict(zip(map(key, todo), ex.map(one, todo), strict=True))
    if args.cache is not None:
        cache.update({k: v for k, v in done.items() if json.loads(k)[3] != "cloud"})
        args.cache.write_text(json.dumps(cache))
    results = [done[key(j)] if key(j) in done else tuple(cache[key(j)]) for j in jobs]
    per: dict[tuple[str, str, str], dict[int, list[float]]] = defaultdict(dict)
    extras: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    jams: dict[tuple[str, str, str], dict[int, int]] = defaultdict(dict)
    for scen, group, c, seed, means, extra in results:
        per[(scen, group, c)][seed] = means
        extras[(scen, group, c)].append(extra)
        if extra.get("teleports"):
            jams[(scen, group, c)][seed] = extra["teleports"]
    # vehicles that drove another route than under `none` (SUMO routes trips at insertion on
    # the current travel times); a cached `none` run has no folder left to compare with
    outs = {(j[0], j[1], j[4], j[3]): Path(j[5]) for j in jobs}
    loaded = functools.cache(load_run)  # each `none` run is compared with every controller
    detours: dict[tuple[str, str, str], dict[int, int]] = defaultdict(dict)
    for (scen, group, c, seed), out in outs.items():
        ref = outs[(scen, group, "none", seed)] if c != "none" else None
        if ref is None or not (ref / "cv.csv").exists() or not (out / "cv.csv").exists():
            continue
        if n := rerouted(loaded(out), loaded(ref)):
            detours[(scen, group, c)][seed] = n
    overall: dict[str, list[list[float]]] = defaultdict(list)
    doc: dict[str, Any] = {"label": args.label, "params": json.loads(args.params), "rows": []}
    for scen, group in groups:
        base = per[(scen, group, "none")]
        for c in controllers:
            ours = per[(scen, group, c)]
            m = [statistics.fmean(v[i] for v in ours.values()) for i in range(len(KEYS))]
            b = [statistics.fmean(base[s][i] for s in ours) for i in range(len(KEYS))]
            r = [red(b[i], m[i]) for i in range(len(KEYS))]
            seed_tt = {s: round(red(base[s][1], ours[s][1]), 2) for s in sorted(ours)}
            seed_tl = {s: round(red(base[s][2], ours[s][2]), 2) for s in sorted(ours)}
            worst_tt = min(seed_tt.values())
            cells = "  ".join(f"{SHORT[i]} {m[i]:7.2f} ({r[i]:6.1f}%)" for i in range(len(KEYS)))
            note = ""
            if c == "cloud":
                rows = extras[(scen, group, c)]
                st: dict[str, int] = defaultdict(int)
                for e in rows:
                    for k, v in e["status"].items():
                        st[k] += v
                tot = max(1, sum(st.values()))
                free = 100 * st.get(SolverStatus.FREE.value, 0) / tot
                note = (f" | worst-seed travel {worst_tt:5.1f}% | free {free:4.1f}% "
                        f"soft {100 * st.get(SolverStatus.SOFTENED.value, 0) / tot:4.2f}% "
                        f"qp {statistics.fmean(e['qp_ms'] for e in rows):5.2f} ms")  # fmt: skip
            print(f"{scen:14s} {group:6s} {c:10s} {cells}{note}")
            if jams[(scen, group, c)]:
                print(f"{'':14s} {'':6s} {'':10s} teleports per seed {jams[(scen, group, c)]}")
            if detours[(scen, group, c)]:
                print(f"{'':14s} {'':6s} {'':10s} vehicles on other routes than none's, "
                      f"per seed {detours[(scen, group, c)]}")  # fmt: skip
            if c != "none" and len(ours) > 1:
                print(f"{'':14s} {'':6s} {'':10s} per seed travel {seed_tt} loss {seed_tl}")
            if c != "none":
                overall[c].append(r)
            doc["rows"].append({"scenario": scen, "group": group, "controller": c,
                                "means": dict(zip(KEYS, m, strict=True)),
                                "reductions_pct": dict(zip(KEYS, r, strict=True)),
                                "worst_seed_travel_pct": worst_tt, "seed_travel_pct": seed_tt,
                                "seed_time_loss_pct": seed_tl})  # fmt: skip
    for c, rs in overall.items():
        avg = [statistics.fmean(x[i] for x in rs) for i in range(len(KEYS))]
        print(
            f"{'ALL':14s} {'mean':6s} {c:10s} "
            + "  ".join(f"{SHORT[i]} ({avg[i]:6.1f}%)" for i in range(len(KEYS)))
        )
    print(f"{len(jobs)} runs in {time.perf_counter() - t0:.0f} s ({tmp})")
    if args.json is not None:
        with args.json.open("a") as fh:
            fh.write(json.dumps(doc) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

"""The cloud-in-the-loop driver: one SUMO run under one controller.

libsumo by default (traci + sumo-gui with ``gui=True``). Per simulation step it reads the
vehicles' subscriptions (speed, position, angle, acceleration, same-lane leader) and updates the
measures; every message period the `cloud` controller uploads BSMs, puts each signal's SPaT,
waits for the tick (lockstep) or not (realtime), downloads and applies the advisories.
Outputs in ``out``: cv.csv (per measured vehicle), ticks.csv (per CV per tick),
signals.csv (per signal per tick), tripinfo.xml, run.json; ``out/sumo`` holds the configuration
SUMO ran and everything the scenario itself writes (its log, detector outputs; runfiles.py).
"""

from __future__ import annotations

import contextlib
import csv
import json
import random
import sys
import time
from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import asdict
from functools import partial
from pathlib import Path
from typing import Any

import sumolib
import traci.constants as tc

from advisory.intersection_map import IntersectionMap

from ..cloud.api import CloudSession
from .controllers import SIGNAL_FIELDS, TICK_FIELDS, CloudAdvisor
from .demand import measured_per_lane, nominal_per_lane
from .maps import maps_for_programs, maps_from_net
from .measures import CV_FIELDS, MeasureCollector, cv_records, read_tripinfo, route_key
from .programs import read_program, read_signals
from .progress import RunHorizon, SimProgress
from .runconfig import (
    OBEY_SPEED_FACTOR,
    RunConfig,
    RunResult,
    SessionFactory,
    glosa_equipment,
    sumo_command,
)
from .runfiles import prepare_run_files
from .signal_ids import scenario_signal_ids
from .vehicles import CV_VARS, LEADER_RANGE_M, SpeedUp, needs_route_lane_change

# The measures (stops, leader gaps) and the advice (a speed per vehicle) are microscopic.
MESO_UNSUPPORTED = (
    "SUMO's mesoscopic model (--mesosim) moves vehicles queue by queue, without the speeds, "
    "stops and gaps of single vehicles that the advice sets and the measures count; run the "
    "scenario without mesosim"
)


def _unit(seed: int, vehicle_id: str, what: str) -> float:
    """A per-vehicle uniform draw independent of insertion order (same on every controller)."""
    return random.Random(f"{seed}:{vehicle_id}:{what}").random()


@contextlib.contextmanager
def _sumo(cmd: list[str], gui: bool) -> Iterator[Any]:
    if gui:
        import traci as ts
    else:
        import libsumo as ts
    ts.start(cmd)
    try:
        yield ts
    finally:
        with contextlib.suppress(Exception):
            ts.close()


def _write_csv(path: Path, fields: tuple[str, ...], rows: list[dict[str, object]]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields))
        w.writeheader()
        w.writerows(rows)


def run(config: RunConfig, session_factory: SessionFactory | None = None) -> RunResult:
    """Run one simulation; `session_factory` opens the cloud (controller `cloud` only)."""
    cfg = config
    if cfg.controller == "cloud" and session_factory is None:
        raise ValueError("controller 'cloud' needs a cloud session factory")
    out = cfg.out
    out.mkdir(parents=True, exist_ok=True)
    sc = cfg.scenario
    demand = sc.demand()
    # default: every vehicle with an on-board unit (no bicycles, trams, ...)
    cv_types = demand.expand(cfg.cv_types) if cfg.cv_types is not None else demand.bsm_types()
    net = sumolib.net.readNet(str(sc.net), withInternal=True)
    maps_all = maps_from_net(net, advisory_range_m=cfg.map_range_m)
    extra, vtype_params = glosa_equipment(cfg, cv_types, demand, maps_all)
    files = prepare_run_files(sc, out / "sumo", vtype_params)
    begin_s = cfg.begin_s if cfg.begin_s is not None else sc.begin_s
    end_s = cfg.end_s if cfg.end_s is not None else sc.end_s
    cmd = sumo_command(cfg, files.sumocfg, extra)
    window_end = min((t for t in (end_s, cfg.measure_until_s) if t is not None), default=None)
    expected = demand.expected_count(cv_types, begin_s, window_end)
    glosa_checked = 0
    steps_per_tick = max(1, round(cfg.period_s / cfg.step_length_s))

    collector = MeasureCollector(dt=cfg.step_length_s)
    lengths: dict[str, float] = {}
    connected: set[str] = set()
    compliant: set[str] = set()
    measured_arrived = 0
    tick_rows: list[dict[str, object]] = []
    signal_rows: list[dict[str, object]] = []
    ticks = 0
    wall0 = time.perf_counter()
    sim_t = 0.0
    advisor: CloudAdvisor | None = None
    speed_up: SpeedUp | None = None

    with ExitStack() as stack:
        session: CloudSession | None = None
        if cfg.controller == "cloud":
            assert session_factory is not None
            # Every signal of the scenario gets its stream before SUMO starts (on aws a
            # missing one is a one-line error here, signals.MissingSignalsError).
            session = stack.enter_context(session_factory(scenario_signal_ids(sc)))
        ts = stack.enter_context(_sumo(cmd, cfg.gui))
        if ts.simulation.getOption("mesosim") == "true":
            raise ValueError(MESO_UNSUPPORTED)
        programs, untimed = read_signals(ts)
        if untimed and cfg.controller == "cloud":
            print(
                f"cvadvisory: {len(untimed)} signals have no SPaT (not advised): {untimed}",
                file=sys.stderr,
            )
        maps: list[IntersectionMap] = maps_for_programs(net, programs, cfg.map_range_m)[0]
        if session is not None:
            served = set(session.names.signal_streams)
            maps = [m for m in maps if m.signal_id in served]
            if not maps:
                raise RuntimeError(
                    f"no traffic light of the net ({sorted(programs)}) has a stream in the "
                    f"stack ({sorted(served)})"
                    + (f"; untimed, so never advised: {untimed}" if untimed else "")
                )
            speed_up = SpeedUp(ts.vehicle, cfg.period_s) if cfg.speed_up else None
            advisor = CloudAdvisor(
                session=session,
                programs={m.signal_id: programs[m.signal_id] for m in maps},
                maps=maps,
                pacing=cfg.pacing,
                budget_s=cfg.budget_s,
                set_speed=ts.vehicle.setSpeed,
                slow_down=ts.vehicle.slowDown if cfg.apply == "slowdown" else None,
                period_s=cfg.period_s,
                allow_speed=speed_up.allow if speed_up is not None else None,
                desired_speed=speed_up.desired if speed_up is not None else None,
                merging=partial(needs_route_lane_change, ts.vehicle) if cfg.merge_free else None,
            )
            for sid in advisor.programs:
                ts.trafficlight.subscribe(
                    sid,
                    [tc.TL_CURRENT_PHASE, tc.TL_NEXT_SWITCH, tc.TL_SPENT_DURATION,
                     tc.TL_CURRENT_PROGRAM],
                )  # fmt: skip

        horizon = RunHorizon(ts.simulation.getTime(), end_s, expected)
        progress = stack.enter_context(
            SimProgress(horizon, f"{cfg.controller} {cfg.group} seed {cfg.seed}", cfg.progress)
        )
        veh = ts.vehicle
        step = 0
        teleports = 0  # of every vehicle, measured or not: a jammed run is not a clean comparison
        while True:
            ts.simulationStep()
            step += 1
            sim_t = ts.simulation.getTime()
            departed_cvs: list[str] = []
            for vid in ts.simulation.getDepartedIDList():
                vtype = veh.getTypeID(vid)
                if cv_types is None or vtype in cv_types:
                    if cfg.controller == "sumo-glosa":
                        # SUMO ignores a device parameter it cannot attach: check each CV.
                        if veh.getParameter(vid, "has.glosa.device") != "true":
                            raise RuntimeError(
                                f"sumo-glosa: CV {vid!r} (vType {vtype!r}) carries no glosa "
                                "device; its vType definition did not receive the parameter"
                            )
                        glosa_checked += 1
                    veh.subscribe(vid, CV_VARS, 0.0, 1e9, {tc.VAR_LEADER: LEADER_RANGE_M})
                    if cfg.measure_until_s is None or sim_t < cfg.measure_until_s:
                        horizon.depart(vid, sim_t)
                        collector.add(vid, vtype, veh.getMinGap(vid), route_key(veh.getRoute(vid)))
                    if cfg.controller == "none-obey":
                        veh.setSpeedFactor(vid, OBEY_SPEED_FACTOR)
                    lengths[vid] = veh.getLength(vid)
                    if _unit(cfg.seed, vid, "penetration") < cfg.penetration:
                        connected.add(vid)
                        departed_cvs.append(vid)
                        if _unit(cfg.seed, vid, "compliance") < cfg.compliance:
                            compliant.add(vid)
                else:
                    veh.subscribe(vid, (tc.VAR_SPEED,))
            if advisor is not None and departed_cvs:
                advisor.enroll(departed_cvs)  # each CV gets its cloud identity at departure
            for vid in ts.simulation.getArrivedIDList():
                if vid in collector.vehicles:
                    measured_arrived += 1
                    horizon.arrive(vid, sim_t)
                if advisor is not None:
                    advisor.forget(vid)
                if speed_up is not None:
                    speed_up.forget(vid)

            if jumps := ts.simulation.getStartingTeleportIDList():
                teleports += len(jumps)
                collector.teleported(jumps)
            res = veh.getAllSubscriptionResults()
            speeds = {v: r[tc.VAR_SPEED] for v, r in res.items()}
            leaders = {v: r[tc.VAR_LEADER] for v, r in res.items() if tc.VAR_LEADER in r}
            collector.step(sim_t, speeds, leaders)
            if speed_up is not None:  # before this tick's advisories change any speed factor
                collector.adjust_time_loss(speed_up.account(res, cfg.step_length_s))
            if advisor is not None:
                advisor.expire(sim_t)
                advisor.leave_junctions(res)
                if step % steps_per_tick == 0:
                    present = [v for v in leaders if v in connected]
                    if present:
                        tl = ts.trafficlight.getAllSubscriptionResults()
                        for sid, r in tl.items():
                            # a time-of-day plan (WAUT) or an operator switched the program:
                            # the SPaT describes the one that runs
                            if (pid := str(r[tc.TL_CURRENT_PROGRAM])) != advisor.running[sid]:
                                advisor.switch_program(sid, pid, read_program(ts, sid))
                        rows, sig = advisor.tick(
                            sim_t,
                            {v: res[v] for v in present},
                            lengths,
                            {v for v in present if v in compliant},
                            {
                                sid: (
                                    int(r[tc.TL_CURRENT_PHASE]),
                                    float(r[tc.TL_NEXT_SWITCH]),
                                    float(r[tc.TL_SPENT_DURATION]),
                                )
                                for sid, r in tl.items()
                            },
                        )
                        tick_rows.extend(rows)
                        signal_rows.extend(sig)
                        ticks += 1
                        for row in rows:
                            m = collector.vehicles.get(str(row["vehicle_id"]))
                            if row["applied"] and m is not None:
                                m.advised_ticks += 1
                    if cfg.pacing == "realtime":
                        lag = sim_t - (time.perf_counter() - wall0)
                        if lag > 0:
                            time.sleep(lag)
            if step % steps_per_tick == 0:
                progress.advance(sim_t)
            if expected is not None and measured_arrived >= expected:
                break
            if end_s is not None and sim_t >= end_s:
                break
            if (
                cfg.measure_until_s is not None
                and sim_t >= cfg.measure_until_s
                and not horizon.en_route
            ):
                break  # every measured CV has arrived
            if ts.simulation.getMinExpectedNumber() == 0:
                break
        if advisor is not None:
            signal_rows.extend(advisor.flush())
    wall = time.perf_counter() - wall0
    if cfg.controller == "sumo-glosa" and not glosa_checked:
        raise RuntimeError("sumo-glosa: no CV departed, so no vehicle carried the glosa device")

    trips = read_tripinfo(out / "tripinfo.xml")
    records = cv_records(collector, trips, connected)
    _write_csv(out / "cv.csv", CV_FIELDS, records)
    _write_csv(out / "ticks.csv", TICK_FIELDS, tick_rows)
    _write_csv(out / "signals.csv", SIGNAL_FIELDS, signal_rows)
    lanes_of = {e.getID(): e.getLaneNumber() for e in net.getEdges()}
    per_lane = nominal_per_lane(sc.routes, cv_types, lanes_of)
    if per_lane is None:
        per_lane = measured_per_lane(
            ((t.depart_edge, t.depart) for v, t in trips.items() if v in collector.vehicles),
            lanes_of,
        )
    finished = sum(int(bool(r["finished"])) for r in records)
    applied = sum(int(bool(r["applied"])) for r in tick_rows)
    meta: dict[str, Any] = {
        "scenario": sc.name,
        "group": cfg.group,
        "controller": cfg.controller,
        "seed": cfg.seed,
        "transport": cfg.transport if cfg.controller == "cloud" else "",
        "pacing": cfg.pacing,
        "penetration": cfg.penetration,
        "compliance": cfg.compliance,
        "cv_types": sorted(cv_types) if cv_types is not None else None,
        "untimed_signals": untimed,
        "demand_veh_h_lane": None if per_lane is None else round(per_lane, 1),
        "step_length_s": cfg.step_length_s,
        "period_s": cfg.period_s,
        "sim_s": sim_t,
        "wall_s": round(wall, 3),
        "cvs": len(records),
        "finished": finished,
        "ticks": ticks,
        "advisories_applied": applied,
        "teleports": teleports,
        "sumo_cmd": cmd[1:],
        "sumo_files": {
            "config": str(files.sumocfg),
            "copies": [str(p) for p in files.copies],
            "outputs": [str(p) for p in files.outputs],
        },
        "glosa_equipped": glosa_checked if cfg.controller == "sumo-glosa" else None,
        "config": {k: str(v) for k, v in asdict(cfg).items() if k != "scenario"},
    }
    (out / "run.json").write_text(json.dumps(meta, indent=2, default=str))
    return RunResult(out, wall, sim_t, len(records), finished, ticks, applied, meta)

"""The `cloud` controller (CloudAdvisor): the CVs and signals of a run as clients of our cloud.

`cloud`: per message period, BSMs up, SPaTs in, advisories down and applied with slowDown (or
setSpeed) or released (advisories.py: how an advisory acts on a vehicle). The other baseline,
`sumo-glosa`, is SUMO's own device (glosa.py).
A cloud call that fails after its client's retries (throttling, 5xx, a timeout) is counted in
``cloud_errors`` and the run goes on, as a vehicle or an RSU would: the per-signal rows show the
ticks it left incomplete (``complete`` 0, ``error`` naming the failed call).

Clocks: like real devices, CVs and signals stamp their messages with the wall clock when they
send them (the cloud checks SPaT times against Kinesis arrival, docs/SECURITY.md), while SUMO
runs on simulation time, faster than the wall clock in lockstep pacing. An advisory's validity
is therefore carried into simulation time through the tick it answers: the simulation time at
which that SPaT was put, plus the advisory's valid_until - issued_at. The signals' own clock
(``SPaT.signal_time_s``, what the cloud's saturation hold counts cycles in) is the simulation
time, as a controller's cycle runs on its own clock.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence, Set
from functools import partial
from typing import Any, TypeVar

import traci.constants as tc
from botocore.exceptions import BotoCoreError, ClientError

from advisory.intersection_map import IntersectionMap
from advisory.messages import Advisory

from ..cloud.api import CloudSession, TickTiming
from .advisories import AdvisoryApplier, in_junction
from .v2x import SignalProgram, build_bsm, on_road

TICK_FIELDS = (
    "time_s",
    "vehicle_id",
    "signal_id",
    "adv_tick",
    "new",
    "role",
    "status",
    "advised_speed",
    "speed",
    "applied",
    "upload_ms",
    "processing_ms",
    "download_ms",
    "e2e_ms",
)
SIGNAL_FIELDS = (
    "time_s",
    "signal_id",
    "tick",
    "complete",
    "processing_ms",
    "platoons",
    "optimizers_expected",
    "optimizers_done",
    "cvs",
    "error",
)

T = TypeVar("T")
# What a cloud call raises once its client's retries are spent (RuntimeError: the bounded
# UnprocessedItems/UnprocessedKeys retries of the batch calls).
CLOUD_ERRORS = (BotoCoreError, ClientError, RuntimeError)


class CloudAdvisor:
    """The `cloud` controller: one tick of BSM upload, SPaT put, advisory download and apply."""

    def __init__(
        self,
        session: CloudSession,
        programs: Mapping[str, SignalProgram],
        maps: Sequence[IntersectionMap],
        pacing: str,
        budget_s: float,
        set_speed: Callable[[str, float], None],
        slow_down: Callable[[str, float, float], None] | None = None,
        period_s: float = 1.0,
        allow_speed: Callable[[str, float, float], bool] | None = None,
        desired_speed: Callable[[str], float] | None = None,
        merging: Callable[[str], bool] | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.session = session
        self.programs = dict(programs)
        # the program each signal runs (a switched-to program may have no green: no SPaT)
        self.running = {sid: p.program_id for sid, p in programs.items()}
        self._clock = clock  # the devices' wall clock (epoch s)
        self.pacing = pacing
        self.budget_s = budget_s
        self.period_s = period_s
        # the speed commands (see AdvisoryApplier for what each callable does)
        self.applier = AdvisoryApplier(set_speed, slow_down, allow_speed, desired_speed, merging)
        # (signal, tick) -> simulation time its SPaT was put at: how advisories map to sim time
        self.sim_of_tick: dict[tuple[str, int], float] = {}
        self.seen: dict[str, tuple[str, int]] = {}  # vehicle -> (signal, tick) last seen
        self.processing: dict[tuple[str, int], float | None] = {}
        self.pending: dict[str, tuple[int, float]] = {}
        self.pending_time = 0.0
        # realtime: rows whose advisory's tick timing arrives later (signal, tick) -> rows
        self.awaiting: dict[tuple[str, int], list[dict[str, object]]] = {}
        # Trajectory items are the vehicles' own: a CV that left deletes its item (next tick).
        self.enrolled: set[str] = set()
        self.departed: list[str] = []
        self.cloud_errors: Counter[str] = Counter()  # failed cloud calls, by call
        session.load_intersections(maps, {sid: p.plan for sid, p in self.programs.items()})

    def switch_program(
        self, signal_id: str, program_id: str, program: SignalProgram | None
    ) -> None:
        """The signal now runs `program_id` (a time-of-day plan, an operator's switch); its
        SPaTs describe `program` from the next tick on, and a program without a green (off,
        all red, flashing) sends none, so its vehicles' advisories lapse."""
        self.running[signal_id] = program_id
        if program is None:
            self.programs.pop(signal_id, None)
        else:
            self.programs[signal_id] = program

    def _cloud(self, call: str, fn: Callable[[], T]) -> T | None:
        """``fn()``, or None (counted under ``call``) when the cloud failed it."""
        try:
            return fn()
        except CLOUD_ERRORS:
            self.cloud_errors[call] += 1
            return None

    def _timings(
        self, ticks: Mapping[str, tuple[int, float]], timeout_s: float
    ) -> tuple[dict[str, TickTiming], str | None]:
        got = self._cloud("wait_for_ticks", partial(self.session.wait_for_ticks, ticks, timeout_s))
        return (got, None) if got is not None else ({}, "wait_for_ticks")

    # -- advisory lifetime -------------------------------------------------------------
    def leave_junctions(self, values: Mapping[str, Mapping[int, Any]]) -> None:
        """Release the advisories of vehicles inside a junction (values: subscription
        results; AdvisoryApplier.leave_junctions)."""
        self.applier.leave_junctions(values)

    def expire(self, sim_t: float) -> None:
        """Release every applied advisory whose validity ended before ``sim_t``."""
        self.applier.expire(sim_t)

    def enroll(self, vids: Sequence[str]) -> None:
        """CVs that departed: each gets its cloud identity now, before its first BSM (one the
        cloud failed to enroll is tried again at its next tick)."""
        new = [v for v in vids if v not in self.enrolled]
        if not new:
            return
        if self._cloud("enroll_vehicles", partial(self.session.enroll_vehicles, new)) is not None:
            self.enrolled.update(new)

    def forget(self, vid: str) -> None:
        """The vehicle left the simulation."""
        self.applier.forget(vid)
        self.seen.pop(vid, None)
        if vid in self.enrolled:
            self.enrolled.discard(vid)
            self.departed.append(vid)

    def valid_until_sim(self, adv: Advisory) -> float | None:
        """The advisory's end of validity in simulation time (None: not an answer to a SPaT
        this run put)."""
        issued = self.sim_of_tick.get((adv.signal_id, adv.tick))
        return None if issued is None else issued + (adv.valid_until - adv.issued_at)

    def _remove_departed(self) -> None:
        """Delete the items of the CVs that left (kept for the next tick if the cloud failed)."""
        if not self.departed:
            return
        done = self._cloud("remove_vehicles", partial(self.session.remove_vehicles, self.departed))
        if done is not None:
            self.departed = []

    # -- timing ------------------------------------------------------------------------
    def _signal_rows(
        self,
        sim_t: float,
        ticks: Mapping[str, tuple[int, float]],
        got: Mapping[str, TickTiming],
        error: str | None = None,
    ) -> list[dict[str, object]]:
        rows: list[dict[str, object]] = []
        for sid, (tick, _put) in ticks.items():
            tm = got.get(sid)
            proc = tm.processing_ms if tm is not None and tm.tick == tick else None
            self.processing[(sid, tick)] = proc
            for late in self.awaiting.pop((sid, tick), []):
                if proc is not None:
                    up_ms, down_ms = late["upload_ms"], late["download_ms"]
                    assert isinstance(up_ms, float) and isinstance(down_ms, float)
                    late["processing_ms"] = round(proc, 3)
                    late["e2e_ms"] = round(up_ms + proc + down_ms, 3)
            rows.append(
                {
                    "time_s": sim_t,
                    "signal_id": sid,
                    "tick": tick,
                    "complete": int(bool(tm and tm.complete)),
                    "processing_ms": proc,
                    "platoons": tm.platoons if tm else None,
                    "optimizers_expected": tm.optimizers_expected if tm else None,
                    "optimizers_done": tm.optimizers_done if tm else None,
                    "cvs": tm.cvs if tm else None,
                    "error": error,
                }
            )
        if len(self.processing) > 64 * max(1, len(self.programs)):
            for key in list(self.processing)[: len(self.processing) // 2]:
                del self.processing[key]
        return rows

    def flush(self) -> list[dict[str, object]]:
        """Timing of the last realtime tick (lockstep has nothing pending)."""
        self._remove_departed()
        if not self.pending:
            return []
        got, err = self._timings(self.pending, self.budget_s)
        rows = self._signal_rows(self.pending_time, self.pending, got, err)
        self.pending = {}
        return rows

    # -- one tick ----------------------------------------------------------------------
    def tick(
        self,
        sim_t: float,
        cvs: Mapping[str, Mapping[int, Any]],
        lengths: Mapping[str, float],
        compliant: Set[str],
        tls: Mapping[str, tuple[int, float, float]],
    ) -> tuple[list[dict[str, object]], list[dict[str, object]]]:
        """BSMs of `cvs` (subscription results) up, SPaTs in, advisories down and applied.

        Returns the per-CV rows (vehicles holding a valid advisory) and the per-signal rows.
        """
        started = time.perf_counter()
        sig_rows: list[dict[str, object]] = []
        if self.pending:  # realtime: whatever the previous tick produced by now
            got, err = self._timings(self.pending, 0.0)
            sig_rows += self._signal_rows(self.pending_time, self.pending, got, err)
            self.pending = {}
        self.enroll(list(cvs))  # no-op for CVs enrolled at departure
        bsms = [
            build_bsm(
                vid,
                self._clock(),
                r[tc.VAR_POSITION],
                r[tc.VAR_SPEED],
                r[tc.VAR_ANGLE],
                r[tc.VAR_ACCELERATION],
                lengths.get(vid, 5.0),
            )
            for vid, r in cvs.items()
            if vid in self.enrolled and on_road(r[tc.VAR_POSITION], r[tc.VAR_ACCELERATION])
        ]
        self._remove_departed()
        t_up = time.perf_counter()
        up = self._cloud("put_bsms", partial(self.session.put_bsms, bsms))
        up_err = None if up is not None else "put_bsms"
        up_s = up.elapsed_s if up is not None else time.perf_counter() - t_up
        ticks: dict[str, tuple[int, float]] = {}
        unsent: dict[str, tuple[int, float]] = {}
        for sid, prog in self.programs.items():
            phase, next_switch, spent = tls[sid]
            # stamped when sent; the signal's own clock is the simulation's
            spat = prog.spat(self._clock(), phase, next_switch - sim_t, float(sim_t), spent)
            self.sim_of_tick[(sid, spat.tick)] = sim_t
            put = self._cloud("put_spat", partial(self.session.put_spat, spat))
            if put is None:
                unsent[sid] = (spat.tick, time.time())
            else:
                ticks[sid] = (spat.tick, put.value)
        if len(self.sim_of_tick) > 64 * max(1, len(self.programs)):
            for key in list(self.sim_of_tick)[: len(self.sim_of_tick) // 2]:
                del self.sim_of_tick[key]
        if unsent:  # the gap, reported at once: these ticks never reached the cloud
            sig_rows += self._signal_rows(sim_t, unsent, {}, "put_spat")
        if self.pacing == "lockstep":
            remaining = max(0.0, self.budget_s - (time.perf_counter() - started))
            got, err = self._timings(ticks, remaining)
            sig_rows += self._signal_rows(sim_t, ticks, got, err or up_err)
        else:
            self.pending, self.pending_time = ticks, sim_t
        mine = [v for v in cvs if v in self.enrolled]
        down = self._cloud("get_advisories", partial(self.session.get_advisories, mine))
        if down is None:  # no advisories this tick: applied ones expire on their own
            return [], sig_rows
        up_ms, down_ms = up_s * 1000.0, down.elapsed_s * 1000.0
        rows: list[dict[str, object]] = []
        for vid in cvs:
            adv = down.value.get(vid)
            until = self.valid_until_sim(adv) if adv is not None else None
            if adv is None or until is None or until < sim_t or in_junction(cvs[vid]):
                if vid in self.applier.active:
                    self.applier.release(vid)
                continue
            key = (adv.signal_id, adv.tick)
            new = self.seen.get(vid) != key
            self.seen[vid] = key
            proc = self.processing.get(key)
            e2e = up_ms + proc + down_ms if new and proc is not None else None
            applied = self.applier.apply(vid, adv, until, vid in compliant)
            row: dict[str, object] = {
                "time_s": sim_t,
                "vehicle_id": vid,
                "signal_id": adv.signal_id,
                "adv_tick": adv.tick,
                "new": int(new),
                "role": adv.role.value,
                "status": adv.status.value,
                "advised_speed": round(adv.speed, 4),
                "speed": round(float(cvs[vid][tc.VAR_SPEED]), 4),
                "applied": int(applied),
                "upload_ms": round(up_ms, 3),
                "processing_ms": None if proc is None else round(proc, 3),
                "download_ms": round(down_ms, 3),
                "e2e_ms": None if e2e is None else round(e2e, 3),
            }
            rows.append(row)
            if new and key not in self.processing:
                self.awaiting.setdefault(key, []).append(row)
        if len(self.awaiting) > 64 * max(1, len(self.programs)):
            for k in list(self.awaiting)[: len(self.awaiting) // 2]:
                del self.awaiting[k]
        return rows, sig_rows

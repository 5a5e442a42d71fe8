"""The assigner fuzz's world: the signals, their MAPs and CVs, the batches it draws, and the
oracle each batch is checked against (the pure core on what the assigner reads; see
test_fuzz_assigner.py)."""

from __future__ import annotations

import base64
import json
import os
import random
from collections.abc import Hashable
from dataclasses import dataclass, field
from typing import Any

from assigner_inputs import corrupt_item, odd_bsm, random_spat
from conftest import Cloud, fx
from harness import (
    Tally,
    assigner_reads,
    batch_get,
    put_bsms,
    read_key,
    trajectory_item,
)
from payloads import broken_data, dumps, mutate
from pydantic import ValidationError

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, SPaT
from advisory.planner import FUTURE_TOLERANCE_S, IntersectionPlan, LateTickError, plan_intersection
from advisory_cloud.admission import SUPERSEDE_WINDOW_S
from advisory_cloud.models import item_to_advisory
from advisory_cloud.naming import signal_of_stream, stream_of_arn
from advisory_cloud.spat_records import SpatRecord
from cvadvisory.synthetic import platoon_bsms, red_main_spat

SEED = int(os.environ.get("FUZZ_SEED", "20260101"))

# Valid signals far apart (no tile shared); F3's clock runs near the end of the epoch range.
SIGNALS = {"F1": (21_000.0, fx.T0), "F2": (41_000.0, fx.T0 + 0.25), "F3": (61_000.0, 4.1e9)}


@dataclass
class Case:
    kind: str
    record: dict[str, Any]
    spat: SPaT | None  # None: the record does not validate as a SPaT
    expect: str = ""  # processed | rejected | late | duplicate
    plan: IntersectionPlan | None = None
    replaces: Case | None = None  # an earlier record of the same tick processed in this batch


@dataclass
class World:
    cloud: Cloud
    rng: random.Random
    deps: Any
    tally: Tally
    clock: dict[str, float] = field(default_factory=dict)
    done: set[tuple[str, int]] = field(default_factory=set)
    done_records: set[str] = field(default_factory=set)  # event ids of processed records
    processed_records: list[dict[str, Any]] = field(default_factory=list)
    seq: int = 0
    bad_items: int = 0
    limit_of: dict[str, float] = field(default_factory=dict)  # platoon id -> lane limit
    # signal -> signal clock of its newest saturated tick processed (the state row's saturated_at)
    saturated_at: dict[str, float] = field(default_factory=dict)
    maps: dict[str, IntersectionMap] = field(default_factory=dict)
    foreign: list[str] = field(default_factory=list)  # signals without a sound MAP

    def next_seq(self) -> int:
        self.seq += 1
        return self.seq

    # Inputs ---------------------------------------------------------------------------------
    def valid_case(self, sid: str, t: float, kind: str) -> Case:
        spat = random_spat(self.rng, sid, t)
        return Case(kind, fx.spat_record(spat, self.next_seq()), spat)

    def poison_case(self) -> Case:
        rng = self.rng
        sid = rng.choice(list(SIGNALS))
        base = random_spat(rng, sid, self.clock[sid] + rng.uniform(0.0, 0.9))
        text = base.model_dump_json()
        roll = rng.random()
        if roll < 0.3:
            kind, data, is_raw = broken_data(rng, text)
            record = fx.kinesis_record(data, self.next_seq(), raw_data=is_raw)
        else:
            kind, doc = mutate(rng, json.loads(text))
            record = fx.kinesis_record(
                dumps(doc), self.next_seq(), partition_key=sid, stream_arn=fx.stream_arn(sid)
            )
        return Case(kind, record, _parse(record))

    def foreign_case(self) -> Case:
        """A valid SPaT of a signal without a (sound) MAP."""
        sid = self.rng.choice(self.foreign)
        spat = red_main_spat(sid, fx.T0 + self.rng.uniform(0.0, 500.0))
        return Case(f"map:{sid}", fx.spat_record(spat, self.next_seq()), spat)

    def batch(self) -> list[Case]:
        rng = self.rng
        cases: list[Case] = []
        for _ in range(rng.randint(1, 10)):
            roll = rng.random()
            if roll < 0.40:
                sid = rng.choice(list(SIGNALS))
                step = rng.choice([0.25, 0.5, 1.0, 1.0, 1.0, 2.5])
                self.clock[sid] += step
                cases.append(self.valid_case(sid, self.clock[sid], f"valid_step_{step}"))
            elif roll < 0.47:
                sid = rng.choice(list(SIGNALS))
                back = rng.choice([1.5, 5.0, 60.0, 3600.0])
                old = max(0.0, self.clock[sid] - back)
                cases.append(self.valid_case(sid, old, f"out_of_order_{back}"))
            elif roll < 0.52 and self.processed_records:
                rec = dict(rng.choice(self.processed_records))
                rec = fx.kinesis_record(
                    _data(rec),
                    self.next_seq(),
                    partition_key=rec["kinesis"]["partitionKey"],
                    stream_arn=rec["eventSourceARN"],
                )
                cases.append(Case("replay", rec, _parse(rec)))
            elif roll < 0.56 and cases:
                twin = rng.choice(cases)
                cases.append(Case("duplicate_in_batch", twin.record, twin.spat))
            elif roll < 0.64:
                cases.append(self.foreign_case())
            else:
                cases.append(self.poison_case())
        return cases

    def upload(self, cases: list[Case]) -> None:
        """The CVs of every signal with a valid tick in the batch, at its newest tick."""
        newest: dict[str, float] = {}
        for c in cases:
            if c.spat is not None and c.spat.signal_id in SIGNALS:
                sid = c.spat.signal_id
                newest[sid] = max(newest.get(sid, 0.0), self.clock[sid], c.spat.timestamp)
        names = self.cloud.stack.names
        for sid, t in newest.items():
            cx, t0 = SIGNALS[sid]
            imap = self.maps[sid]
            advance = (t - t0) % 400.0
            bsms = platoon_bsms([imap], t, 24, advance, centres=[cx])
            bsms += [odd_bsm(self.rng, f"{sid}_odd{k}", cx, t) for k in range(4)]
            put_bsms(self.cloud.ddb, names.trajectory_table, bsms)
            for k in range(self.rng.randint(0, 3)):
                good = bsms[self.rng.randrange(len(bsms))]
                planted = good.model_copy(update={"vehicle_id": f"{sid}_bad{k}"})
                kind, item = corrupt_item(self.rng, trajectory_item(planted))
                self.cloud.ddb.put_item(TableName=names.trajectory_table, Item=item)
                self.bad_items += 1
                self.tally.kinds[f"item:{kind}"] += 1

    # Oracle ---------------------------------------------------------------------------------
    def expect(self, cases: list[Case]) -> None:
        """Fill in what the handler must do with each record (mirrors its documented order)."""
        params = self.deps.settings.advisory_params()
        seen: set[str] = set()  # event ids processed in this batch
        reads: dict[Hashable, tuple[BSM, ...]] = {}  # the trajectory table holds still in a batch
        processed: dict[tuple[str, int], Case] = {}
        for c in cases:
            spat = c.spat
            if spat is None:
                c.expect = "rejected"
                continue
            if not _admitted(self.deps, c):
                c.expect = "rejected"  # signal_mismatch, or dated outside its arrival window
                continue
            key = (spat.signal_id, spat.tick)
            event_id = c.record["eventID"]
            if event_id in seen:
                c.expect = "duplicate"  # the same record again
                continue
            try:
                imap = self.deps.intersections.get(spat.signal_id)
                if imap is not None:
                    self.deps.tiles(spat.signal_id, imap)
            except ValueError:
                imap = None
            if imap is None:
                c.expect = "rejected"
                continue
            if _superseded(spat, imap, cases, self.deps):
                c.expect = "late"
                continue
            if event_id in self.done_records:
                c.expect = "duplicate"  # redelivered after it was processed
                seen.add(event_id)
                continue
            rk = read_key(self.deps, spat, imap)
            if rk not in reads:
                reads[rk] = assigner_reads(self.deps, spat, imap)
            try:
                held = self.saturated_at.get(spat.signal_id)
                c.plan = plan_intersection(spat, imap, reads[rk], params, saturated_at=held)
            except LateTickError:
                c.expect = "late"
                continue
            except ValueError:
                c.expect = "rejected"
                continue
            c.expect = "processed"
            seen.add(event_id)
            if c.plan.saturated and (held is None or spat.signal_clock > held):
                self.saturated_at[spat.signal_id] = spat.signal_clock  # never moves back
            if key in processed:  # a second record of the tick: its writes replace the first's
                c.replaces = processed[key]
            processed[key] = c

    # Checks ---------------------------------------------------------------------------------
    def check(
        self,
        cases: list[Case],
        response: Any,
        logs: list[Any],
        invokes_before: int,
    ) -> None:
        tally = self.tally
        failed = {f["itemIdentifier"] for f in (response or {}).get("batchItemFailures", [])}
        reasons: dict[str, list[str]] = {}
        for r in logs:
            seq = getattr(r, "sequence_number", None)
            if seq is not None and getattr(r, "reason", None):
                reasons.setdefault(seq, []).append(r.reason)
            if r.levelname == "ERROR" or r.exc_info:
                tally.bad("crashes", f"{r.getMessage()} {getattr(r, 'reason', '')}")
        new_tasks = [call.task for call in self.cloud.invokes.calls[invokes_before:]]
        by_tick: dict[tuple[str, int], list[Any]] = {}
        for task in new_tasks:
            by_tick.setdefault((task.signal_id, task.tick), []).append(task)
        for c in cases:
            tally.inputs += 1
            tally.kinds[c.kind.split(":")[0]] += 1
            seq = c.record["kinesis"]["sequenceNumber"]
            label = f"{c.kind} expect={c.expect} seq={seq}"
            if seq in failed:
                counter = "valid_lost" if c.expect == "processed" else "poison_as_failure"
                tally.bad(counter, f"batch item failure: {label}")
                continue
            if c.expect == "processed":
                tally.valid += 1
                replaced = any(d.replaces is c for d in cases)
                if not replaced:  # the last record of its tick decides what the tick holds
                    self._check_processed(c, by_tick, label)
            elif c.expect in ("rejected", "late"):
                if not reasons.get(seq):
                    tally.bad("poison_as_failure", f"no logged rejection reason: {label}")
                if c.spat is not None and (c.spat.signal_id, c.spat.tick) not in self.done:
                    key = (c.spat.signal_id, c.spat.tick)
                    if self.cloud.history(*key) is not None or key in by_tick:
                        tally.bad("poison_as_failure", f"rejected record was planned: {label}")
        for c in cases:
            if c.expect == "processed" and c.spat is not None:
                self.done.add((c.spat.signal_id, c.spat.tick))
                self.done_records.add(c.record["eventID"])
                self.processed_records.append(c.record)
                for pl in c.plan.platoons if c.plan else ():
                    imap = self.maps[c.spat.signal_id]
                    lane_limit = {
                        lane.lane_id: a.speed_limit for a in imap.approaches for lane in a.lanes
                    }
                    self.limit_of[pl.platoon_id] = lane_limit[pl.lane_id]

    def _check_processed(
        self, c: Case, by_tick: dict[tuple[str, int], list[Any]], label: str
    ) -> None:
        assert c.spat is not None and c.plan is not None
        key = (c.spat.signal_id, c.spat.tick)
        row = self.cloud.history(*key)
        if row is None or "assigner_done_at" not in row:
            self.tally.bad("valid_lost", f"no history row: {label}")
            return
        leaders = c.plan.leader_advisories
        keys = [{"vehicle_id": {"S": a.vehicle_id}, "tick": {"N": str(a.tick)}} for a in leaders]
        stored = batch_get(self.cloud.ddb, self.cloud.stack.names.advisory_table, keys)
        got_leaders = sorted((item_to_advisory(i) for i in stored), key=lambda a: a.vehicle_id)
        if got_leaders != sorted(leaders, key=lambda a: a.vehicle_id):
            self.tally.bad(
                "valid_lost", f"{len(stored)}/{len(leaders)} leaders as planned: {label}"
            )
        plans = [c.plan]
        earlier = c.replaces
        while earlier is not None and earlier.plan is not None:
            plans.append(earlier.plan)  # their invokes went out too
            earlier = earlier.replaces
        expected = sorted((t for p in plans for t in p.tasks), key=lambda t: t.platoon_id)
        got = sorted(by_tick.get(key, []), key=lambda t: t.platoon_id)
        if got != expected:
            self.tally.bad("valid_lost", f"{len(got)} invokes != {len(expected)} tasks: {label}")


def _data(record: dict[str, Any]) -> bytes:
    return base64.b64decode(record["kinesis"]["data"])


def _parse(record: dict[str, Any]) -> SPaT | None:
    try:
        spat: SPaT = SpatRecord.model_validate(record).kinesis.data
    except ValidationError:
        return None
    return spat


def _stream_signal(record: dict[str, Any]) -> str | None:
    """The signal whose stream delivered the record (None: not a signal stream)."""
    try:
        return signal_of_stream(fx.SPAT_STREAM_PREFIX, stream_of_arn(record["eventSourceARN"]))
    except ValueError:
        return None


def _admitted(deps: Any, c: Case) -> bool:
    """On its signal's stream, and dated within the window around its Kinesis arrival."""
    assert c.spat is not None
    if c.spat.signal_id != _stream_signal(c.record):
        return False
    offset = c.spat.timestamp - float(c.record["kinesis"]["approximateArrivalTimestamp"])
    s = deps.settings
    return -s.spat_max_lag_s <= offset <= s.spat_max_lead_s


def _superseded(spat: SPaT, imap: IntersectionMap, cases: list[Case], deps: Any) -> bool:
    for other in cases:
        o = other.spat
        if o is None or o.signal_id != spat.signal_id or not _admitted(deps, other):
            continue
        if not FUTURE_TOLERANCE_S < o.timestamp - spat.timestamp <= SUPERSEDE_WINDOW_S:
            continue
        try:
            imap.check_spat(o)
        except ValueError:
            continue
        return True
    return False

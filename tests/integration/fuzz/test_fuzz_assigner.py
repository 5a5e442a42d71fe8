"""Fuzzing the PlatoonAssigner through ``lambda_handler`` against moto (issue 9).

Batches of 1-10 Kinesis records mix valid SPaTs of three signals (odd but valid timing, ticks in
and out of order, replays, duplicates, a signal whose clock is near the end of the epoch range)
with poison: bad base64 / UTF-8 / JSON, documents that are not SPaTs (every field mutated to a
wrong type, NaN, inf, huge, negative, huge strings, deep nesting, missing and extra fields),
unknown signals and signals whose stored MAP is corrupt. Before each batch the trajectory table
gets the signals' CVs, odd-but-valid BSMs and corrupt items (nested or oversized payloads,
missing or mistyped attributes). The captured optimizer invokes then run through the optimizer.

The oracle is the pure core on what the assigner reads: a record whose SPaT validates, came on
its signal's stream dated within the window around its Kinesis arrival, whose MAP is sound and
which is neither a redelivery of a record nor superseded must come out exactly as
``plan_intersection`` says (history row, leader advisories, one invoke per task); anything
else must be rejected with a logged reason and write nothing. No record may be a batch item
failure (moto has no transient errors), no exception may escape, and every stored advisory
must be finite and within [0, its lane's limit].
"""

from __future__ import annotations

import json
import os
import random
import time
from collections.abc import Iterator

import pytest
from assigner_inputs import corrupt_map_items
from assigner_world import SEED, SIGNALS, World
from conftest import ASSIGNER, OPTIMIZER, Cloud, fx
from harness import (
    HANDLER_ENV,
    Tally,
    call,
    captured_logs,
    check_advisories,
    fast_moto,
    scan,
)

from advisory.intersection_map import IntersectionMap
from advisory_cloud.repositories import IntersectionRepository
from cvadvisory.synthetic import cross_map, two_phase_plan


@pytest.fixture
def world(cloud: Cloud) -> Iterator[World]:
    names = cloud.stack.names
    repo = IntersectionRepository(cloud.ddb, names.intersection_table)
    maps: dict[str, IntersectionMap] = {}
    for sid, (cx, _) in SIGNALS.items():
        maps[sid] = cross_map(sid, cx, 590.0)
        repo.put(maps[sid], two_phase_plan(), updated_at=fx.T0)
    corrupt = corrupt_map_items()
    for item in corrupt.values():
        cloud.ddb.put_item(TableName=names.intersection_table, Item=item)
    w = World(
        cloud=cloud,
        rng=random.Random(SEED),
        deps=cloud.assigner_deps(**HANDLER_ENV),
        tally=Tally("assigner"),
        clock={sid: t0 for sid, (_, t0) in SIGNALS.items()},
        maps=maps,
        foreign=[*corrupt, "U_unknown"],
    )
    with fast_moto():
        yield w


def run_assigner_fuzz(world: World, n_inputs: int) -> Tally:
    tally = world.tally
    with captured_logs() as logs:
        while tally.inputs < n_inputs:
            cases = world.batch()
            world.upload(cases)
            world.expect(cases)
            before = len(world.cloud.invokes.calls)
            logs.take()
            event = fx.kinesis_event([c.record for c in cases])
            try:
                response = call(ASSIGNER, world.deps, event, "PlatoonAssigner")
            except Exception as exc:  # an exception escaping the handler
                tally.bad("crashes", f"{type(exc).__name__}: {exc} on {[c.kind for c in cases]}")
                response = None
            world.check(cases, response, logs.take(), before)
    return tally


def run_pipeline_optimizer(world: World) -> Tally:
    """Every task the assigner invoked, as Lambda would deliver it, through the optimizer."""
    tally = Tally("optimizer (pipeline)")
    deps = world.cloud.optimizer_deps()
    with captured_logs() as logs:
        for inv in world.cloud.invokes.calls:
            tally.inputs += 1
            tally.valid += 1
            try:
                result = call(OPTIMIZER, deps, json.loads(inv.payload), "PlatoonOptimizer")
            except Exception as exc:
                tally.bad("crashes", f"{type(exc).__name__}: {exc}")
                continue
            if not result.get("ok"):
                tally.bad("valid_lost", f"task rejected: {result}")
            for r in logs.take():
                if r.levelname == "ERROR" or r.exc_info:
                    tally.bad("crashes", r.getMessage())
    return tally


@pytest.mark.parametrize(
    "n_inputs",
    [
        int(os.environ.get("FUZZ_N", "1000")),
        pytest.param(10_000, marks=pytest.mark.slow, id="10000"),
    ],
)
def test_fuzz_assigner(world: World, n_inputs: int, capsys: pytest.CaptureFixture[str]) -> None:
    t0 = time.perf_counter()
    tally = run_assigner_fuzz(world, n_inputs)
    t1 = time.perf_counter()
    pipeline = run_pipeline_optimizer(world)
    t2 = time.perf_counter()
    names = world.cloud.stack.names
    check_advisories(scan(world.cloud.ddb, names.advisory_table), world.limit_of, tally)
    with capsys.disabled():
        print(f"\n{tally.line()} corrupt_items_planted={world.bad_items} seed={SEED}")
        print(f"  input kinds: {dict(sorted(tally.kinds.items()))}")
        print(f"{pipeline.line()}")
        print(f"  wall: assigner {t1 - t0:.1f} s, optimizer {t2 - t1:.1f} s")
    assert tally.valid > n_inputs // 5  # the run exercised the valid path, not only rejections
    assert len(world.cloud.invokes.calls) > 0
    tally.assert_clean()
    pipeline.assert_clean()

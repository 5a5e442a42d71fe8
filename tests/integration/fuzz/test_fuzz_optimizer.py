"""Fuzzing the PlatoonOptimizer through ``lambda_handler`` against moto (issue 9).

Payloads as Lambda delivers an async invoke (the JSON document, parsed): valid platoon tasks
with odd but valid platoons and parameters (up to 255 followers, vehicles at the same spot,
speeds far above the limit, every tunable at its bounds), and invalid ones: every field
mutated (wrong types, NaN, inf, huge, negative, huge strings, nesting, missing and extra
fields), tasks that validate field by field but are inconsistent (the leader listed again as a
follower, a follower twice, followers out of order, a validity window the advisories cannot
have, dt beyond an advisory's horizon, more vehicles than the platoon size, a window past
max_green_windows, a leader advisory above the limit), and events that are not objects.

A valid task must come out exactly as ``optimize_platoon`` says (every follower's advisory and
the completion row written); an invalid one is rejected with its reason, writing nothing. No
exception may escape, and every advisory must be finite and within [0, the task's limit].
"""

from __future__ import annotations

import json
import os
import random
import time
from collections.abc import Iterator
from typing import Any

import pytest
from conftest import OPTIMIZER, Cloud
from harness import Tally, batch_get, call, captured_logs, check_advisories, fast_moto, scan
from payloads import dumps, hostile_value, mutate
from pydantic import ValidationError

from advisory.follower import optimize_platoon
from advisory.leader import leader_speed
from advisory.limits import MAX_EPOCH_S, MAX_PLATOON_SIZE, tick_of
from advisory.messages import AdvisoryParams, PlatoonTask, VehicleState
from advisory_cloud.models import completion_sort_key, item_to_advisory

SEED = int(os.environ.get("FUZZ_SEED", "20260101"))
N_INPUTS = int(os.environ.get("FUZZ_N", "1000"))


def random_params(rng: random.Random) -> AdvisoryParams:
    if rng.random() < 0.6:
        return AdvisoryParams()
    return AdvisoryParams(
        a_acc=rng.choice([0.1, 2.6, 20.0]),
        a_brk=rng.choice([-20.0, -4.5, -0.1]),
        time_gap_s=rng.choice([0.1, 2.0, 10.0]),
        standstill_gap_m=rng.choice([0.0, 2.0, 20.0]),
        dt_s=rng.choice([0.1, 1.0, 3.0, 60.0]),
        max_platoon_size=MAX_PLATOON_SIZE,
        soft_gap_penalty=rng.choice([1e-3, 1e4, 1e12]),
        max_green_windows=16,
        follower_arrival_caps=rng.random() < 0.5,
    )


def random_task(rng: random.Random, case: int) -> PlatoonTask:
    """A valid task with an odd but valid platoon."""
    params = random_params(rng)
    limit = rng.choice([2.0, 11.176, 15.6464, 30.0, 70.0])
    n = rng.choice([1, 1, 2, 3, 5, 12, 40]) if rng.random() > 0.02 else MAX_PLATOON_SIZE - 1
    n = min(n, params.max_platoon_size - 1)
    d = rng.choice([0.0, 0.5, 30.0, 400.0, 2500.0])
    vehicles = []
    for j in range(n + 1):
        vehicles.append(
            VehicleState(
                vehicle_id=f"o{case}_{j}",
                distance=min(d, 10_000.0),
                speed=rng.choice([0.0, limit, rng.uniform(0.0, 60.0), 163.8]),
                length=rng.choice([0.1, 5.0, 30.0]),
                max_speed=rng.choice([None, None, rng.uniform(0.0, limit)]),
            )
        )
        d += rng.choice([0.0, 0.1, 7.0, 25.0, rng.uniform(0.0, 300.0)])
    window = rng.randint(0, params.max_green_windows)
    lead = vehicles[0]
    if rng.random() < 0.7:
        adv, _ = leader_speed(
            lead.distance, lead.speed, limit, window, rng.uniform(-5.0, 300.0), params
        )
    else:
        adv = rng.uniform(0.0, limit)
    issued = rng.choice([0.0, 1_767_225_600.0 + case, MAX_EPOCH_S - 700.0])
    return PlatoonTask(
        signal_id=rng.choice(["J1", "S" * 128, "é/ü:#"]),
        tick=tick_of(issued) + case,
        platoon_id=f"P{case}",
        lane_id="L0",
        window=window,
        issued_at=issued,
        valid_until=issued + rng.choice([0.0, 3.0, 600.0]),
        speed_limit=limit,
        leader=lead,
        leader_advisory=adv,
        followers=tuple(vehicles[1:]),
        params=params,
    )


def inconsistent(rng: random.Random, doc: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """A task whose every field validates but which is not one platoon's task."""
    out = json.loads(json.dumps(doc))
    kind = rng.choice(
        [
            "leader_again_as_follower",
            "follower_twice",
            "followers_out_of_order",
            "valid_until_before_issued_at",
            "validity_too_long",
            "dt_beyond_horizon",
            "more_vehicles_than_platoon_size",
            "window_past_max_green_windows",
            "leader_advisory_above_limit",
            "no_followers",
            "too_many_followers",
            "params_out_of_bounds",
        ]
    )
    if kind == "leader_again_as_follower":
        out["followers"].append({**out["leader"], "distance": out["followers"][-1]["distance"]})
    elif kind == "follower_twice":
        out["followers"].append(dict(out["followers"][-1]))
    elif kind == "followers_out_of_order":
        out["followers"].append({**out["followers"][-1], "vehicle_id": "late", "distance": 0.0})
        out["leader"]["distance"] = max(out["leader"]["distance"], 1.0)
    elif kind == "valid_until_before_issued_at":
        out["valid_until"] = out["issued_at"] - 1.0
        if out["valid_until"] < 0:
            out["issued_at"], out["valid_until"] = 10.0, 9.0
    elif kind == "validity_too_long":
        out["valid_until"] = out["issued_at"] + 601.0
    elif kind == "dt_beyond_horizon":
        out["params"]["dt_s"] = rng.choice([60.5, 61.0, 1e6])
    elif kind == "more_vehicles_than_platoon_size":
        out["params"]["max_platoon_size"] = len(out["followers"])
    elif kind == "window_past_max_green_windows":
        out["params"]["max_green_windows"] = 1
        out["window"] = 2
    elif kind == "leader_advisory_above_limit":
        out["leader_advisory"] = out["speed_limit"] + rng.choice([0.01, 10.0])
    elif kind == "no_followers":
        out["followers"] = []
    elif kind == "too_many_followers":
        f = out["followers"][-1]
        out["followers"] = [
            {**f, "vehicle_id": f"x{i}", "distance": f["distance"]} for i in range(MAX_PLATOON_SIZE)
        ]
    else:
        key = rng.choice(["a_acc", "a_brk", "soft_gap_penalty", "max_platoon_size", "time_gap_s"])
        out["params"][key] = {"a_acc": 25.0, "a_brk": -30.0, "soft_gap_penalty": 1e13}.get(key, 0)
    return kind, out


INCONSISTENT = "inconsistent:"


def payload(rng: random.Random, case: int) -> tuple[str, Any]:
    """(kind, the event Lambda hands the handler); None when Lambda could not parse it."""
    task = random_task(rng, case)
    doc = json.loads(task.model_dump_json())
    roll = rng.random()
    if roll < 0.45:
        return "valid", doc
    if roll < 0.70:
        kind, bad = inconsistent(rng, doc)
        return INCONSISTENT + kind, bad
    if roll < 0.95:
        kind, bad = mutate(rng, doc)
        try:  # what Lambda's runtime does with the invoke's JSON document
            return kind, json.loads(dumps(bad))
        except (ValueError, RecursionError):
            return kind, None  # refused by the Invoke API; never reaches the handler
    name, value = hostile_value(rng)
    event = rng.choice([[doc], "task", 7, None, True, {"task": doc}, value])
    kind = f"event_{name}" if event is value else f"event_{type(event).__name__}"
    try:
        return kind, json.loads(dumps(event))
    except (ValueError, RecursionError):
        return kind, None


@pytest.fixture
def optimizer_world(cloud: Cloud) -> Iterator[Cloud]:
    with fast_moto():
        yield cloud


def run_optimizer_fuzz(cloud: Cloud, n_inputs: int, rng: random.Random) -> Tally:
    tally = Tally("optimizer")
    deps = cloud.optimizer_deps()
    names = cloud.stack.names
    limit_of: dict[str, float] = {}
    case = 0
    with captured_logs() as logs:
        while tally.inputs < n_inputs:
            case += 1
            kind, event = payload(rng, case)
            if event is None:
                continue
            tally.inputs += 1
            tally.kinds[kind.removeprefix(INCONSISTENT).split(":")[0]] += 1
            try:
                task: PlatoonTask | None = PlatoonTask.model_validate(event)
            except (ValidationError, TypeError):
                task = None
            logs.take()
            label = f"case {case} {kind}"
            try:
                result = call(OPTIMIZER, deps, event, "PlatoonOptimizer")
            except Exception as exc:
                tally.bad("crashes", f"{type(exc).__name__}: {exc} ({label})")
                continue
            for r in logs.take():
                if r.levelname == "ERROR" or r.exc_info:
                    tally.bad("crashes", f"{r.getMessage()} ({label})")
            if task is None:
                if result.get("ok") is not False or not result.get("error"):
                    tally.bad("poison_as_failure", f"not rejected: {result} ({label})")
                continue
            if kind.startswith(INCONSISTENT):
                tally.bad("poison_accepted", f"validated: {label}")
                continue
            tally.valid += 1
            limit_of[task.platoon_id] = task.speed_limit
            expected = optimize_platoon(task)
            keys = [
                {"vehicle_id": {"S": f.vehicle_id}, "tick": {"N": str(task.tick)}}
                for f in task.followers
            ]
            stored = batch_get(cloud.ddb, names.advisory_table, keys)
            got = sorted((item_to_advisory(i) for i in stored), key=lambda a: a.vehicle_id)
            mark = cloud.ddb.get_item(
                TableName=names.history_table,
                Key={
                    "signal_id": {"S": task.signal_id},
                    "sk": {"S": completion_sort_key(task.tick, task.platoon_id)},
                },
            ).get("Item")
            if result.get("ok") is not True or mark is None:
                tally.bad("valid_lost", f"{result} mark={mark is not None} ({label})")
            elif got != sorted(expected, key=lambda a: a.vehicle_id):
                tally.bad("valid_lost", f"{len(got)}/{len(expected)} as optimized ({label})")
    check_advisories(scan(cloud.ddb, names.advisory_table), limit_of, tally)
    return tally


@pytest.mark.parametrize(
    "n_inputs", [N_INPUTS, pytest.param(10_000, marks=pytest.mark.slow, id="10000")]
)
def test_fuzz_optimizer(
    optimizer_world: Cloud, n_inputs: int, capsys: pytest.CaptureFixture[str]
) -> None:
    t0 = time.perf_counter()
    tally = run_optimizer_fuzz(optimizer_world, n_inputs, random.Random(SEED))
    with capsys.disabled():
        print(f"\n{tally.line()} seed={SEED} wall={time.perf_counter() - t0:.1f} s")
        print(f"  input kinds: {dict(sorted(tally.kinds.items()))}")
    assert tally.valid > n_inputs // 4
    tally.assert_clean()

"""Adapters of advisory_cloud on moto and botocore Stubber: item mappings, retries, caching
(the trajectory table's in test_trajectories.py)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import boto3
import pytest
from botocore.stub import ANY, Stubber
from conftest import REGION, Cloud, fx
from pydantic import ValidationError

from advisory.messages import Advisory, Role, SolverStatus
from advisory_cloud.batch import UnprocessedItemsError, batch_put, batch_write_items
from advisory_cloud.invoker import InvokeRejected, OptimizerInvoker
from advisory_cloud.models import (
    advisory_to_item,
    advisory_written_at,
    cap_speed_limits,
    item_to_advisory,
    num,
    tick_sort_key,
)
from advisory_cloud.repositories import (
    STATE_SORT_KEY,
    AdvisoryRepository,
    AdvisoryWrite,
    HistoryRepository,
    IntersectionRepository,
)

POOL = ThreadPoolExecutor(max_workers=4)


def advisory(vid: str, tick: int, speed: float = 12.0) -> Advisory:
    return Advisory(
        vehicle_id=vid,
        speed=speed,
        role=Role.FOLLOWER,
        platoon_id="p",
        signal_id="J1",
        tick=tick,
        issued_at=tick / 1000.0,
        valid_until=tick / 1000.0 + 3.0,
        status=SolverStatus.OPTIMAL,
    )


def offline_client(service: str) -> Any:
    session = boto3.Session(region_name=REGION, aws_access_key_id="x", aws_secret_access_key="y")
    return session.client(service)  # type: ignore[call-overload]


# --- pure mappings -------------------------------------------------------------------------


def test_advisory_item_round_trip() -> None:
    adv = advisory("v", 1767225600123, speed=15.646262788165103)
    item = advisory_to_item(adv, written_at=1767225600.987654321, ttl=99)
    assert set(item) == {"vehicle_id", "tick", "ttl", "adv"}
    assert item["tick"] == {"N": "1767225600123"} and item["ttl"] == {"N": "99"}
    assert item_to_advisory(item) == adv
    assert advisory_written_at(item) == 1767225600.987654321
    item["adv"] = {"S": item["adv"]["S"].replace('"follower"', '"boss"')}
    with pytest.raises(ValidationError):
        item_to_advisory(item)


def test_num_rejects_non_finite_and_bool() -> None:
    with pytest.raises(ValueError):
        num(float("nan"))
    with pytest.raises(TypeError):
        num(True)
    assert num(1e-7) == {"N": "0.0000001"}


def test_cap_speed_limits_only_lowers() -> None:
    imap = fx.j1_map()
    capped = cap_speed_limits(imap, 12.0)
    assert [a.speed_limit for a in capped.approaches] == [12.0, 12.0, 11.176, 11.176]
    assert cap_speed_limits(imap, 20.0) is imap and cap_speed_limits(imap, None) is imap
    # a lane's own limit (MAP paths whose limit differs from the approach's) is capped too
    first = imap.approaches[0]
    lane = first.lanes[0].model_copy(update={"speed_limit": 14.0})
    with_lane = imap.model_copy(
        update={"approaches": (first.model_copy(update={"lanes": (lane,)}),)}
    )
    assert cap_speed_limits(with_lane, 12.0).approaches[0].lanes[0].speed_limit == 12.0
    assert cap_speed_limits(with_lane, 15.0).approaches[0].lanes[0].speed_limit == 14.0


# --- batch writes ------------------------------------------------------------------------------


def test_batch_write_retries_unprocessed_items_with_backoff() -> None:
    client = offline_client("dynamodb")
    items = [{"k": {"S": str(i)}} for i in range(3)] + [{"k": {"S": "0"}, "v": {"N": "1"}}]
    put = [
        {"PutRequest": {"Item": it}}
        for it in ({"k": {"S": "0"}, "v": {"N": "1"}}, items[1], items[2])
    ]
    sleeps: list[float] = []
    with Stubber(client) as stub:
        stub.add_response(
            "batch_write_item", {"UnprocessedItems": {"t": put[1:]}}, {"RequestItems": {"t": put}}
        )
        stub.add_response(
            "batch_write_item",
            {"UnprocessedItems": {"t": put[2:]}},
            {"RequestItems": {"t": put[1:]}},
        )
        stub.add_response(
            "batch_write_item", {"UnprocessedItems": {}}, {"RequestItems": {"t": put[2:]}}
        )
        written = batch_write_items(client, "t", items, key_names=("k",), sleep=sleeps.append)
        stub.assert_no_pending_responses()
    assert written == 3  # the duplicate key collapsed to the last item
    assert len(sleeps) == 2 and all(0.0 <= s <= 1.0 for s in sleeps)


def test_batch_write_gives_up_after_bounded_attempts() -> None:
    client = offline_client("dynamodb")
    put = [{"PutRequest": {"Item": {"k": {"S": "a"}}}}]
    with Stubber(client) as stub:
        for _ in range(3):
            stub.add_response(
                "batch_write_item", {"UnprocessedItems": {"t": put}}, {"RequestItems": ANY}
            )
        with pytest.raises(UnprocessedItemsError):
            batch_write_items(
                client,
                "t",
                [{"k": {"S": "a"}}],
                key_names=("k",),
                max_attempts=3,
                sleep=lambda _: None,
            )


# --- append-only advisory writes ------------------------------------------------------------------


def test_advisories_append_per_tick_and_readers_get_the_newest(cloud: Cloud) -> None:
    repo = AdvisoryRepository(cloud.ddb, cloud.stack.names.advisory_table)
    assert repo.write([advisory("a", 2000)], written_at=1.0, ttl=10) == AdvisoryWrite(1, 1)
    result = repo.write([advisory("a", 1000), advisory("b", 1000), advisory("c", 1000)], 2.0, 10)
    assert (result.written, result.calls) == (3, 1)  # no condition: the older tick is appended
    same_tick = repo.write([advisory("a", 2000, speed=9.0)], 3.0, 10)  # a retry rewrites its own
    assert same_tick.written == 1
    assert len(cloud.advisory_items()) == 4
    assert repo.latest("a") == advisory("a", 2000, speed=9.0)
    assert repo.latest("b") == advisory("b", 1000)
    assert repo.latest("zz") is None


def test_more_than_25_advisories_go_in_several_batch_writes(cloud: Cloud) -> None:
    repo = AdvisoryRepository(cloud.ddb, cloud.stack.names.advisory_table)
    advs = [advisory(f"v{i}", 1000) for i in range(60)] + [advisory("v0", 900)]
    advs += [advisory("v1", 1000, speed=3.0)]  # same key as an earlier one: the last wins
    result = repo.write(advs, written_at=1.0, ttl=10)
    assert (result.written, result.calls) == (61, 3)
    assert repo.latest("v0") == advisory("v0", 1000)
    assert repo.latest("v1") == advisory("v1", 1000, speed=3.0)


def test_batch_put_retries_unprocessed_and_sends_last_items_after_the_rest() -> None:
    client = offline_client("dynamodb")
    sleeps: list[float] = []
    adv = [("A", {"k": {"S": str(i)}}) for i in range(26)]
    mark = ("H", {"k": {"S": "done"}})
    req = [{"PutRequest": {"Item": it}} for _, it in adv]
    with Stubber(client) as stub:
        stub.add_response("batch_write_item", {}, {"RequestItems": {"A": req[:25]}})
        stub.add_response(  # the final call: last advisory + the mark; the mark is unprocessed
            "batch_write_item",
            {"UnprocessedItems": {"H": [{"PutRequest": {"Item": mark[1]}}]}},
            {"RequestItems": {"A": req[25:], "H": [{"PutRequest": {"Item": mark[1]}}]}},
        )
        stub.add_response(
            "batch_write_item", {}, {"RequestItems": {"H": [{"PutRequest": {"Item": mark[1]}}]}}
        )
        calls = batch_put(client, adv, last=lambda: [mark], sleep=sleeps.append)
    assert calls == 3 and len(sleeps) == 1


def test_batch_write_latency_on_moto(cloud: Cloud, benchmark: Any) -> None:
    """Benchmark (prints figures): one tick's worth of leader advisories, 10 vehicles."""
    repo = AdvisoryRepository(cloud.ddb, cloud.stack.names.advisory_table)
    tick = iter(range(1000, 10**6, 1000))
    result = benchmark.pedantic(
        lambda: repo.write([advisory(f"v{i}", next(tick)) for i in range(10)], 1.0, 10),
        rounds=20,
        iterations=1,
    )
    assert result.written == 10


# --- intersections and invokes -------------------------------------------------------------------


def test_intersection_cache_hits_misses_and_expiry(cloud: Cloud) -> None:
    calls: list[str] = []
    cloud.ddb.meta.events.register("before-call.dynamodb.GetItem", lambda **kw: calls.append("get"))
    clock = [0.0]
    repo = IntersectionRepository(
        cloud.ddb,
        cloud.stack.names.intersection_table,
        12.0,
        cache_ttl_s=60.0,
        monotonic=lambda: clock[0],
    )
    first = repo.get("J1")
    assert first is not None and repo.get("J1") is first and len(calls) == 1
    assert max(a.speed_limit for a in first.approaches) == 12.0
    assert repo.get("J9") is None and repo.get("J9") is None and len(calls) == 3  # misses uncached
    clock[0] = 61.0
    assert repo.get("J1") == first and len(calls) == 4


def test_invoker_raises_on_non_202() -> None:
    client = offline_client("lambda")
    task = fx.optimizer_task_event()
    from advisory.messages import PlatoonTask

    tasks = [PlatoonTask.model_validate(task | {"platoon_id": p}) for p in ("p1", "p2")]
    with Stubber(client) as stub:
        stub.add_response("invoke", {"StatusCode": 202})
        stub.add_response("invoke", {"StatusCode": 200})
        with pytest.raises(InvokeRejected):
            OptimizerInvoker(client, "opt", POOL).invoke_all(tasks)


def test_tick_state_reads_both_rows_in_one_batch_get_and_retries_unprocessed_keys() -> None:
    session = boto3.Session(region_name=REGION, aws_access_key_id="x", aws_secret_access_key="y")
    client = session.client("dynamodb")
    row = {"signal_id": {"S": "J1"}, "sk": {"S": tick_sort_key(7)}, "source_seq": {"S": "42"},
           "assigner_done_at": {"N": "1.0"}}  # fmt: skip
    state = {"signal_id": {"S": "J1"}, "sk": {"S": STATE_SORT_KEY}, "saturated_at": {"N": "5.5"}}
    keys = [{"signal_id": {"S": "J1"}, "sk": {"S": k}} for k in (tick_sort_key(7), STATE_SORT_KEY)]
    request = {"Keys": keys, "ConsistentRead": True, "ProjectionExpression": ANY}
    slept: list[float] = []
    with Stubber(client) as stub:
        stub.add_response(
            "batch_get_item",
            {"Responses": {"h": [row]}, "UnprocessedKeys": {"h": {"Keys": keys[1:]}}},
            {"RequestItems": {"h": request}},
        )
        stub.add_response(
            "batch_get_item",
            {"Responses": {"h": [state]}},
            {"RequestItems": {"h": {"Keys": keys[1:]}}},  # as DynamoDB hands them back
        )
        stub.add_response(
            "batch_get_item", {"Responses": {"h": []}}, {"RequestItems": {"h": request}}
        )
        history = HistoryRepository(client, "h", sleep=slept.append)
        got = history.tick_state("J1", 7)
        assert (got.assigned_from, got.saturated_at) == ("42", 5.5)
        nothing = history.tick_state("J1", 7)  # neither row: unassigned, never saturated
        assert (nothing.assigned_from, nothing.saturated_at) == (None, None)
    assert len(slept) == 1

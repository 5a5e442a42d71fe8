"""Issue 9's failures, one test each: what used to fail, and what it does now (moto)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from conftest import ASSIGNER, OPTIMIZER, Cloud, fx, metric_total, read_event

from advisory.limits import MAX_EPOCH_S
from advisory.messages import PlatoonTask
from advisory.tiles import tiles_for_map
from advisory_cloud.models import bsm_to_item, intersection_to_item
from cvadvisory.cloud.client import CloudClient


def run(cloud: Cloud, records: list[dict[str, Any]]) -> list[str]:
    result = ASSIGNER.handle(fx.kinesis_event(records), None, cloud.assigner_deps())
    return [f["itemIdentifier"] for f in result["batchItemFailures"]]


def test_nested_json_trajectory_item_is_skipped_not_a_batch_failure(cloud: Cloud) -> None:
    """1: a RecursionError from one planted item used to fail every SPaT of its tiles."""
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    names = cloud.stack.names
    for depth, vid in ((3000, "deep"), (1500, "deep2")):
        item = bsm_to_item(fx.j1_bsms(fx.T0)[0], names.tile_size_m, names.trajectory_bucket_s)
        item |= {"vehicle_id": {"S": vid}, "bsm": {"S": "[" * depth + "]" * depth}}
        cloud.ddb.put_item(TableName=names.trajectory_table, Item=item)
    assert run(cloud, [fx.spat_record(fx.j1_spat(fx.T0), 0)]) == []
    assert cloud.history("J1", fx.j1_spat(fx.T0).tick) is not None
    # past the stop line + both items (the stale BSM lies in an older bucket: never read)
    assert metric_total("RejectedBSMs") == 1 + 2


def _map_item(sid: str, text: str | None = None, **attrs: Any) -> dict[str, Any]:
    item = intersection_to_item(fx.j1_map().model_copy(update={"signal_id": sid}), fx.j1_plan(), 0)
    if text is not None:
        item["map"] = {"S": text}
    item.update(attrs)
    return item


def _lane_doc(polyline: list[list[float]]) -> str:
    doc = json.loads(fx.j1_map().model_dump_json())
    doc["signal_id"] = "BAD"
    doc["approaches"][0]["lanes"][0]["polyline"] = polyline
    return json.dumps(doc)


@pytest.mark.parametrize(
    "item",
    [
        _map_item("BAD", map={"N": "1"}),  # mistyped attribute
        {"signal_id": {"S": "BAD"}},  # missing attribute
        _map_item("BAD", _lane_doc([[-1e308, -1.6], [1e308, -1.6]])),  # infinite length
        _map_item("BAD", _lane_doc([[0.0, -1.6], [1e300, -1.6]])),  # loops forever in tiles
        _map_item("BAD", _lane_doc([[-1e6, -1.6], [1e6, -1.6]])),  # 2,000 km: 4,003 Queries
        _map_item("BAD", '{"signal_id": "BAD", "approaches": ' + "[" * 5000),
    ],
    ids=["mistyped", "missing", "infinite", "1e300", "2000km", "deep"],
)
def test_corrupt_map_item_is_rejected_with_a_reason(cloud: Cloud, item: dict[str, Any]) -> None:
    """2: corrupt MAP items failed as transient (KeyError, OverflowError, a 13.8 s tick)."""
    cloud.ddb.put_item(TableName=cloud.stack.names.intersection_table, Item=item)
    spat = fx.j1_spat(fx.T0, signal_id="BAD")
    assert run(cloud, [fx.spat_record(spat, 0)]) == []
    assert metric_total("RejectedRecords") == 1
    assert cloud.history("BAD", spat.tick) is None


def test_a_map_covering_too_many_tiles_is_rejected(cloud: Cloud) -> None:
    deps = cloud.assigner_deps(TILE_SIZE_M="10")
    doc = json.loads(fx.j1_map().model_dump_json())
    doc["signal_id"] = "WIDE"
    doc["approaches"][0]["lanes"][0]["polyline"] = [[-9000.0, -1.6], [590.0, -1.6]]
    item = _map_item("WIDE", json.dumps(doc))
    cloud.ddb.put_item(TableName=cloud.stack.names.intersection_table, Item=item)
    spat = fx.j1_spat(fx.T0, signal_id="WIDE")
    result = ASSIGNER.handle(fx.kinesis_event([fx.spat_record(spat, 0)]), None, deps)
    assert result["batchItemFailures"] == [] and metric_total("RejectedRecords") == 1
    with pytest.raises(ValueError, match="tiles"):
        tiles_for_map(deps.intersections.get("WIDE"), 10.0)


@pytest.mark.parametrize("timestamp", [1e35, 1e300, MAX_EPOCH_S + 1.0, -1.0])
def test_spat_time_out_of_range_is_an_invalid_record(cloud: Cloud, timestamp: float) -> None:
    """3: schema-valid huge times overflowed later and were retried as transient."""
    doc = json.loads(fx.j1_spat(fx.T0).model_dump_json())
    doc["timestamp"] = timestamp
    for mv in doc["movements"].values():
        mv.update(min_end=timestamp + 1, max_end=timestamp + 1, likely_end=timestamp + 1)
    assert run(cloud, [fx.kinesis_record(json.dumps(doc), 0)]) == []
    assert metric_total("RejectedRecords") == 1


def _task(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = read_event("optimizer_task.json")
    for key, value in changes.items():
        doc[key] = value(doc) if callable(value) else value
    return doc


@pytest.mark.parametrize(
    "event",
    [
        _task(valid_until=lambda d: d["issued_at"] - 1.0),
        _task(params=lambda d: {**d["params"], "dt_s": 61.0}),
        _task(followers=lambda d: [*d["followers"], {**d["leader"], "distance": 999.0}]),
        _task(followers=lambda d: [*d["followers"], d["followers"][-1]]),
    ],
    ids=["valid_until<issued_at", "dt_s>60", "leader_as_follower", "follower_twice"],
)
def test_optimizer_rejects_tasks_advisories_could_not_have(
    cloud: Cloud, event: dict[str, Any]
) -> None:
    """4: the optimizer crashed on tasks its parser accepted, or overwrote the leader."""
    result = OPTIMIZER.handle(event, None, cloud.optimizer_deps())
    assert result == {"ok": False, "error": "invalid_task", "detail": result["detail"]}
    assert cloud.advisories() == {}


def test_late_tick_is_rejected_as_late_not_completed_empty(cloud: Cloud) -> None:
    """5: a tick processed late filtered the newer BSMs as future and 'completed' with 0 CVs."""
    late = fx.j1_spat(fx.T0)
    cloud.put_bsms([b.model_copy(update={"timestamp": fx.T0 + 8.0}) for b in fx.j1_bsms(fx.T0)])
    assert run(cloud, [fx.spat_record(late, 0)]) == []
    assert cloud.history("J1", late.tick) is None  # the driver sees it incomplete
    assert metric_total("LateTicks") == 1 and cloud.advisories() == {}


def test_backlogged_ticks_are_superseded_by_the_newest_of_the_batch(cloud: Cloud) -> None:
    """5: after throttling a retry batch holds seconds of one signal's ticks: only the newest is
    planned (the others would see the vehicles' newer BSMs), and the shard catches up."""
    spats = [fx.j1_spat(fx.T0 + i, 10.0 - i) for i in range(4)]
    cloud.put_bsms(fx.j1_bsms(fx.T0 + 3.0))
    assert run(cloud, [fx.spat_record(s, i) for i, s in enumerate(spats)]) == []
    done = [s.tick for s in spats if cloud.history("J1", s.tick) is not None]
    assert done == [spats[2].tick, spats[3].tick]  # within 1 s of the newest: still planned
    assert metric_total("LateTicks") == 2
    # A newer SPaT that does not fit the MAP supersedes nothing.
    odd = fx.j1_spat(fx.T0 + 20.0).model_copy(update={"movements": {}})
    ok = fx.j1_spat(fx.T0 + 18.0, 12.0)
    cloud.put_bsms(fx.j1_bsms(fx.T0 + 18.0))
    bad = fx.kinesis_record(odd.model_dump_json(), 9)
    assert run(cloud, [fx.spat_record(ok, 8), bad]) == []
    assert cloud.history("J1", ok.tick) is not None


def test_reader_takes_the_newest_tick_not_the_last_written(cloud: Cloud) -> None:
    """6: three replayed older SPaTs hid every vehicle's newest advisory. Each vehicle now reads
    its own partition, newest tick first (docs/SECURITY.md): an older tick written after the
    newest cannot hide it."""
    client = CloudClient(cloud.session, cloud.stack.names)
    local = [b.vehicle_id for b in fx.j1_bsms(fx.T0)]
    ids = client.enroll_vehicles(local).value
    client.put_bsms(fx.j1_bsms(fx.T0 + 10.0))
    newest, older = fx.j1_spat(fx.T0 + 10.0), fx.j1_spat(fx.T0 + 9.6)
    assert run(cloud, [fx.spat_record(newest, 0)]) == []
    assert run(cloud, [fx.spat_record(older, 1)]) == []  # its advisories written last
    advised = client.get_advisories(local).value
    assert advised and {a.tick for a in advised.values()} == {newest.tick}
    assert all(a.vehicle_id == ids[v] for v, a in advised.items())
    client.close()


def test_optimizer_task_payload_round_trips_the_bounds() -> None:
    task = PlatoonTask.model_validate(read_event("optimizer_task.json"))
    assert PlatoonTask.model_validate_json(task.model_dump_json()) == task

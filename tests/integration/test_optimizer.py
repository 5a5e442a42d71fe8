"""PlatoonOptimizer handler on moto, fed with the exact events/ file and the assigner's invokes."""

from __future__ import annotations

import json
from typing import Any

from advisory.follower import optimize_platoon
from advisory.messages import Advisory, PlatoonTask, Role, SolverStatus
from advisory_cloud.models import done_attribute, get_float, get_int
from advisory_cloud.repositories import HistoryRepository, TickRecord
from conftest import ASSIGNER, OPTIMIZER, ROOT, Cloud, fx, metric_total, read_event


def optimize(cloud: Cloud, event: Any) -> dict[str, Any]:
    result: dict[str, Any] = OPTIMIZER.handle(event, None, cloud.optimizer_deps())
    return result


def test_events_file_task_writes_followers_and_marks_done(cloud: Cloud) -> None:
    event = read_event("optimizer_task.json")
    task = PlatoonTask.model_validate(event)
    result = optimize(cloud, event)

    assert result["ok"] is True and result["written"] == len(task.followers)
    stored = cloud.advisories()
    for adv in optimize_platoon(task):
        assert stored[adv.vehicle_id]["advisory"] == adv
        assert stored[adv.vehicle_id]["advisory"].role is Role.FOLLOWER
    row = cloud.history(task.signal_id, task.tick)
    assert row is not None and done_attribute(task.platoon_id) in row
    assert "assigner_done_at" not in row  # the optimizer only adds its mark
    assert get_int(row, "ttl") > get_float(row, done_attribute(task.platoon_id))


def test_both_handlers_on_the_exact_events_files_complete_every_tick(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    result = ASSIGNER.handle(read_event("assigner_kinesis.json"), None, cloud.assigner_deps())
    assert result["batchItemFailures"] == []
    calls = list(cloud.invokes.calls)
    assert calls
    for call in calls:  # what Lambda would deliver: the captured wire payload, parsed as JSON
        assert optimize(cloud, json.loads(call.payload))["ok"] is True

    ticks = {c.task.tick for c in calls}
    for tick in ticks:
        row = cloud.history("J1", tick)
        assert row is not None and "assigner_done_at" in row
        done = [k for k in row if k.startswith("done_")]
        assert len(done) == get_int(row, "optimizers_expected")  # the tick is complete
    # Every matched CV of the newest tick holds an advisory of that tick.
    newest = max(ticks)
    stored = cloud.advisories()
    latest = [c.task for c in calls if c.task.tick == newest]
    followers = {f.vehicle_id for t in latest for f in t.followers}
    assert followers and all(stored[v]["advisory"].tick == newest for v in followers)
    assert metric_total("SolverOptimal") + metric_total("SolverSoftened") + metric_total(
        "SolverFallback"
    ) == len(calls)


def test_invalid_task_is_rejected_with_an_error_payload(cloud: Cloud) -> None:
    bad = read_event("optimizer_task.json") | {"followers": []}
    result = optimize(cloud, bad)
    assert result["ok"] is False and result["error"] == "invalid_task"
    assert optimize(cloud, ["not", "a", "task"])["ok"] is False
    assert cloud.advisories() == {}
    assert metric_total("RejectedRecords") == 2


def test_follower_write_respects_never_older_rule(cloud: Cloud) -> None:
    task = PlatoonTask.model_validate(read_event("optimizer_task.json"))
    first = task.followers[0].vehicle_id
    newer = Advisory(
        vehicle_id=first,
        speed=10.0,
        role=Role.LEADER,
        platoon_id="newer",
        signal_id=task.signal_id,
        tick=task.tick + 1000,
        issued_at=task.issued_at + 1.0,
        valid_until=task.valid_until + 1.0,
        status=SolverStatus.OPTIMAL,
    )
    deps = cloud.optimizer_deps()
    deps.advisories.write([newer], written_at=fx.T0, ttl=int(fx.T0) + 60)
    result = optimize(cloud, task.model_dump(mode="json"))
    assert result["stale_dropped"] == 1 and result["written"] == len(task.followers) - 1
    assert cloud.advisories()[first]["advisory"] == newer
    assert metric_total("StaleAdvisoriesDropped") == 1


def test_optimizer_mark_before_assigner_row_is_not_clobbered(cloud: Cloud) -> None:
    history = HistoryRepository(cloud.ddb, cloud.stack.names.history_table)
    history.mark_done("J1", 5, "p1", done_at=100.0, ttl=1000)
    history.record_tick(
        TickRecord(
            signal_id="J1",
            tick=5,
            spat_timestamp=0.005,
            distances={"a": 12.5},
            platoons=2,
            optimizers_expected=2,
            leaders_written_at=99.0,
            assigner_done_at=99.5,
            ttl=2000,
        )
    )
    history.mark_done("J1", 5, "p2", done_at=101.0, ttl=3000)
    row = cloud.history("J1", 5)
    assert row is not None
    assert get_float(row, "done_p1") == 100.0 and get_float(row, "done_p2") == 101.0
    assert get_int(row, "ttl") == 2000  # the optimizer's mark never resets the assigner's ttl
    assert history.assigner_done("J1", 5) and not history.assigner_done("J1", 6)


def test_event_files_match_their_generator() -> None:
    for path, doc in fx.generated_files().items():
        assert path.read_text() == fx.render(doc), (
            f"{path.relative_to(ROOT)} is out of date: run python tests/fixtures/cv_fixtures.py"
        )

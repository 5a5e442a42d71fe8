"""PlatoonAssigner handler on moto: events/ files, generated batches, partial batch failures."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import ASSIGNER, Cloud, fx, metric_total, read_event

from advisory.messages import BSM, AdvisoryParams, Role, SolverStatus, SPaT
from advisory.planner import IntersectionPlan, plan_intersection
from advisory.tiles import tiles_for_map
from advisory_cloud.models import (
    get_float,
    get_int,
    item_distances,
    location_key,
    trajectory_bucket,
)
from advisory_cloud.repositories import AdvisoryRepository, HistoryRepository
from cvadvisory.synthetic import MAIN_MPS


def expected_plan(spat: SPaT, params: AdvisoryParams | None = None) -> IntersectionPlan:
    return plan_intersection(spat, fx.j1_map(), fx.j1_bsms(fx.T0), params or AdvisoryParams())


def run(cloud: Cloud, event: dict[str, Any], deps: Any | None = None) -> dict[str, Any]:
    result: dict[str, Any] = ASSIGNER.handle(event, None, deps or cloud.assigner_deps())
    return result


def failures(result: dict[str, Any]) -> list[str]:
    return [f["itemIdentifier"] for f in result["batchItemFailures"]]


def assert_tick_recorded(cloud: Cloud, plan: IntersectionPlan) -> dict[str, Any]:
    row = cloud.history(plan.signal_id, plan.tick)
    assert row is not None
    assert get_int(row, "platoons") == len(plan.platoons)
    assert get_int(row, "optimizers_expected") == len(plan.tasks)
    assert [v["S"] for v in row["optimizer_platoons"]["L"]] == [t.platoon_id for t in plan.tasks]
    assert item_distances(row) == plan.distances()  # exact: JSON floats round-trip
    assert get_float(row, "spat_timestamp") == plan.tick / 1000.0
    assert get_float(row, "assigner_done_at") >= get_float(row, "leaders_written_at")
    assert get_int(row, "ttl") > get_float(row, "assigner_done_at")
    return row


def test_events_file_writes_leaders_invokes_optimizers_and_history(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    event = read_event("assigner_kinesis.json")
    result = run(cloud, event)
    assert failures(result) == []

    first, second = expected_plan(fx.j1_spat(fx.T0)), expected_plan(fx.j1_spat(fx.T0 + 1.0, 29.0))
    assert len(first.tasks) == 3 and len(second.tasks) == 3  # the fixture's platoons
    # The later tick's leader advisories are the stored ones.
    stored = cloud.advisories()
    assert {vid for vid, a in stored.items() if a["advisory"].role is Role.LEADER} == {
        a.vehicle_id for a in second.leader_advisories
    }
    for adv in second.leader_advisories:
        assert stored[adv.vehicle_id]["advisory"] == adv
        assert get_int(stored[adv.vehicle_id]["item"], "ttl") > fx.T0
    # One Event invoke per platoon with followers and tick, payload = the core's task.
    assert all(c.invocation_type == "Event" for c in cloud.invokes.calls)
    assert {c.function_name for c in cloud.invokes.calls} == {cloud.stack.names.optimizer_function}
    assert sorted(cloud.invokes.tasks(), key=lambda t: (t.tick, t.platoon_id)) == sorted(
        first.tasks + second.tasks, key=lambda t: (t.tick, t.platoon_id)
    )
    assert_tick_recorded(cloud, first)
    assert_tick_recorded(cloud, second)
    assert metric_total("Platoons") == len(first.platoons) + len(second.platoons)
    # past the stop line, twice; the stale CV's item sits in an older time bucket: never read
    assert metric_total("RejectedBSMs") == 2


def test_malformed_event_file_rejects_poison_records_without_batch_failures(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    event = read_event("assigner_kinesis_malformed.json")
    assert len(event["Records"]) == len(fx.MALFORMED_CASES)
    result = run(cloud, event)

    assert failures(result) == []  # a poison record must not block the shard
    outcomes = [case for _, case in fx.MALFORMED_CASES]
    assert metric_total("RejectedRecords") == outcomes.count("rejected")
    assert metric_total("DuplicateRecords") == outcomes.count("duplicate")
    ticks = {t.tick for t in cloud.invokes.tasks()}
    assert ticks == {fx.j1_spat(fx.T0).tick, fx.j1_spat(fx.T0 + 1.0, 29.0).tick}
    assert len(cloud.invokes.calls) == 6  # the redelivered record was not re-planned
    assert cloud.history("J9", fx.j1_spat(fx.T0).tick) is None
    # the J1 SPaTs that came on J2's stream and on a foreign stream, the one dated ahead of
    # its arrival and the replay were not planned
    for t in (fx.T0 + 2.0, fx.T0 + 3.0, fx.T0 + 2.4, fx.T0 - 59.0):
        assert cloud.history("J1", fx.j1_spat(t).tick) is None


def test_signal_comes_from_the_stream_not_the_record(
    cloud: Cloud, caplog: pytest.LogCaptureFixture
) -> None:
    """A SPaT is processed only on its own signal's stream: a J1 SPaT put on J2's stream (or a
    J2 SPaT on J1's) is a logged ``signal_mismatch`` rejection, not a batch failure."""
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    forged = fx.j1_spat(fx.T0, signal_id="J2")
    event = fx.kinesis_event(
        [
            fx.spat_record(fx.j1_spat(fx.T0), 0, on_stream_of="J2"),
            fx.spat_record(forged, 1, on_stream_of="J1"),
            fx.spat_record(fx.j1_spat(fx.T0 + 1.0, 29.0), 2),
        ]
    )
    assert failures(run(cloud, event)) == []
    assert metric_total("RejectedRecords") == 2
    assert cloud.history("J1", fx.j1_spat(fx.T0).tick) is None
    assert cloud.history("J1", fx.j1_spat(fx.T0 + 1.0).tick) is not None
    assert {t.tick for t in cloud.invokes.tasks()} == {fx.j1_spat(fx.T0 + 1.0).tick}
    reasons = [getattr(r, "reason", None) for r in caplog.records]
    assert reasons.count("signal_mismatch") == 2


def test_stale_and_departed_trajectories_never_reach_the_planner(
    cloud: Cloud, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Vehicles that passed a minute ago (old buckets) and vehicles that deleted their item at
    trip end are never handed to the planner, however many there are."""
    from advisory_cloud.trajectories import delete_trajectories

    present = fx.j1_bsms(fx.T0)
    passed = [
        b.model_copy(update={"vehicle_id": f"passed{i}", "timestamp": fx.T0 - 60.0 - i})
        for i in range(200)
        for b in present[:1]
    ]
    left = [b.model_copy(update={"vehicle_id": f"left{i}"}) for i, b in enumerate(present)]
    cloud.put_bsms(passed + left)
    delete_trajectories(cloud.ddb, cloud.stack.names.trajectory_table, [b.vehicle_id for b in left])
    cloud.put_bsms(present)
    seen: list[set[str]] = []
    real = ASSIGNER.plan_intersection

    def spy(spat: SPaT, imap: Any, bsms: Any, params: AdvisoryParams, **kw: Any) -> Any:
        seen.append({b.vehicle_id for b in bsms})
        return real(spat, imap, bsms, params, **kw)

    monkeypatch.setattr(ASSIGNER, "plan_intersection", spy)
    assert failures(run(cloud, read_event("assigner_kinesis.json"))) == []
    fresh = {b.vehicle_id for b in present if b.timestamp > fx.T0 - 3.0}
    assert seen == [fresh, fresh]  # the 10 s stale fixture CV is in an older bucket too


def test_throttled_record_is_the_only_failure_and_is_recovered_on_retry(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    # 0.5 s apart: within 1 s of each other no tick of the batch supersedes another
    spats = [fx.j1_spat(fx.T0 + 0.5 * i, 30.0 - 0.5 * i) for i in range(3)]
    bad = fx.j1_spat(fx.T0).model_copy(update={"signal_id": "J1"})
    event = fx.kinesis_event(
        [
            fx.spat_record(spats[0], 0),
            fx.kinesis_record("{]", 1),  # malformed: success, not a failure
            fx.spat_record(spats[1], 2),  # its optimizer invoke is throttled
            fx.spat_record(bad, 3),  # duplicate of record 0
            fx.spat_record(spats[2], 4),
        ]
    )
    throttled = spats[1].tick
    cloud.invokes.fail = lambda task: "TooManyRequestsException" if task.tick == throttled else None
    result = run(cloud, event)

    assert failures(result) == [fx.sequence_number(2)]
    assert cloud.history("J1", spats[0].tick) is not None
    assert cloud.history("J1", spats[2].tick) is not None
    row = cloud.history("J1", throttled)
    assert row is None or "assigner_done_at" not in row

    # The mapping retries from the failed record: done ticks are skipped, the failed one lands.
    cloud.invokes.fail = None
    before = len(cloud.invokes.calls)
    retry = run(cloud, fx.kinesis_event(event["Records"][2:]))
    assert failures(retry) == []
    assert_tick_recorded(cloud, expected_plan(spats[1]))
    assert {t.tick for t in cloud.invokes.tasks()[before:]} == {throttled}


def test_older_tick_never_overwrites_newer_advisory(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    newer, older = fx.j1_spat(fx.T0 + 1.0, 29.0), fx.j1_spat(fx.T0)
    assert failures(run(cloud, fx.kinesis_event([fx.spat_record(newer, 1)]))) == []
    assert failures(run(cloud, fx.kinesis_event([fx.spat_record(older, 0)]))) == []

    # The older tick's write landed (append-only) but readers still get the newer advisory.
    leaders = expected_plan(newer).leader_advisories
    old_leaders = {a.vehicle_id: a for a in expected_plan(older).leader_advisories}
    assert leaders and set(old_leaders) & {a.vehicle_id for a in leaders}
    ticks = {(i["vehicle_id"]["S"], get_int(i, "tick")) for i in cloud.advisory_items()}
    assert {(v, a.tick) for v, a in old_leaders.items()} <= ticks
    repo = AdvisoryRepository(cloud.ddb, cloud.stack.names.advisory_table)
    for adv in leaders:
        assert repo.latest(adv.vehicle_id) == adv
    assert repo.latest("nobody") is None


def test_spat_not_fitting_map_and_corrupt_items_are_rejected_not_failed(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    # Invalid stored trajectory items in one of J1's tiles (no payload, a corrupt payload) are
    # skipped and counted.
    names = cloud.stack.names
    tile = tiles_for_map(fx.j1_map(), names.tile_size_m)[0]
    tb = location_key(tile, trajectory_bucket(fx.T0, names.trajectory_bucket_s))
    for vid, extra in (("broken", {}), ("corrupt", {"bsm": {"S": "[1.0,2.0"}})):
        cloud.ddb.put_item(
            TableName=names.trajectory_table,
            Item={"vehicle_id": {"S": vid}, "tb": {"S": tb}, "ts": {"N": str(fx.T0)}, **extra},
        )
    main_only = SPaT.model_validate(
        {
            "signal_id": "J1",
            "timestamp": fx.T0 + 2.0,
            "movements": {"main": fx.j1_spat(fx.T0).movements["main"].model_dump()},
            "plan": [
                {"green_groups": ["main"], "green_s": 50.0, "yellow_s": 4.0, "all_red_s": 2.0}
            ],
        }
    )
    event = fx.kinesis_event([fx.spat_record(main_only, 0), fx.spat_record(fx.j1_spat(fx.T0), 1)])
    result = run(cloud, event)
    assert failures(result) == []
    assert metric_total("RejectedRecords") == 1  # the SPaT lacks the MAP's "side" group
    assert cloud.history("J1", main_only.tick) is None
    assert metric_total("RejectedBSMs") == 1 + 2  # past the stop line + the two broken items


def test_map_speed_limits_hold_unless_the_optional_cap_is_set(cloud: Cloud) -> None:
    cloud.put_bsms(fx.j1_bsms(fx.T0))
    assert cloud.assigner_env["SPEED_LIMIT_CAP_MPS"] == "0"  # off by default
    assert failures(run(cloud, fx.kinesis_event([fx.spat_record(fx.j1_spat(fx.T0), 0)]))) == []
    assert {t.speed_limit for t in cloud.invokes.tasks()} == {MAIN_MPS}  # the MAP's own
    cloud.invokes.calls.clear()
    deps = cloud.assigner_deps(SPEED_LIMIT_CAP_MPS="12.0")
    event = fx.kinesis_event([fx.spat_record(fx.j1_spat(fx.T0 + 1.0, 29.0), 1)])
    assert failures(run(cloud, event, deps)) == []
    stored = cloud.advisories()
    assert stored and all(a["advisory"].speed <= 12.0 + 1e-9 for a in stored.values())
    assert all(t.speed_limit == 12.0 for t in cloud.invokes.tasks())


def test_bad_environment_fails_the_cold_start(cloud: Cloud) -> None:
    env = cloud.assigner_env
    del env["OPTIMIZER_FUNCTION"]
    with pytest.raises(ValueError, match="OPTIMIZER_FUNCTION"):
        ASSIGNER.Deps.from_env(env, dynamodb=cloud.ddb, lambda_=cloud.lam)
    with pytest.raises(ValueError, match="A_BRK"):
        ASSIGNER.Deps.from_env(
            cloud.assigner_env | {"A_BRK": "4.5"}, dynamodb=cloud.ddb, lambda_=cloud.lam
        )


def test_a_saturated_tick_leaves_the_signal_free_for_a_cycle(cloud: Cloud) -> None:
    # 30 CVs queued on EB_0: the next main green (50 s at 2 s headways) cannot clear them
    queue = [
        BSM(vehicle_id=f"q{i}", timestamp=fx.T0 - 0.5, x=585.0 - 7.5 * i, y=-1.6, speed=0.0,
            heading_deg=90.0, accel=0.0)
        for i in range(30)
    ]  # fmt: skip
    first = fx.j1_spat(fx.T0)
    assert plan_intersection(first, fx.j1_map(), queue, AdvisoryParams()).saturated
    cloud.put_bsms(queue)
    assert failures(run(cloud, fx.kinesis_event([fx.spat_record(first, 0)]))) == []
    history = HistoryRepository(cloud.ddb, cloud.stack.names.history_table)
    assert history.tick_state("J1", first.tick).saturated_at == first.timestamp
    assert history.assigned_from("J1", first.tick) is not None

    def tick(t: float, seq: int) -> IntersectionPlan:
        """Fresh fixture CVs at t (the queue's BSMs are stale by then): what the assigner
        stored for them, and the plan the core makes of them with no saturation known."""
        cloud.invokes.calls.clear()
        cloud.put_bsms(fx.j1_bsms(t))
        spat = fx.j1_spat(t)
        assert failures(run(cloud, fx.kinesis_event([fx.spat_record(spat, seq)]))) == []
        return plan_intersection(spat, fx.j1_map(), fx.j1_bsms(t), AdvisoryParams())

    later = fx.j1_spat(fx.T0 + 30.0)
    plan = tick(later.timestamp, 1)
    assert plan.tasks and not plan.saturated  # unsaturated on its own: it would be advised
    assert cloud.invokes.calls == []  # but within a cycle of the saturated tick: all free
    stored = cloud.advisories()
    assert {stored[a.vehicle_id]["advisory"].status for a in plan.advisories} == {SolverStatus.FREE}
    old = fx.j1_spat(fx.T0 - 50.0)  # an older tick, marked late
    history.mark_saturated("J1", old.tick, old.signal_clock, ttl=int(fx.T0) + 3600)
    assert history.tick_state("J1", later.tick).saturated_at == first.timestamp
    plan = tick(fx.T0 + 30.0 + later.cycle_s, 2)  # more than a cycle after: advised again
    assert sorted(cloud.invokes.tasks(), key=lambda t: t.platoon_id) == sorted(
        plan.tasks, key=lambda t: t.platoon_id
    )

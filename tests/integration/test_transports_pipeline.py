"""The whole pipeline through the local cloud (real HTTP on loopback: moto server child, our
Lambda endpoint, worker processes) and parity of one scenario tick between inproc and local."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from advisory.messages import Advisory, Role
from cvadvisory.cloud.bench import Scenario, scenario
from cvadvisory.cloud.transports import Session, open_cloud

# One epoch for both transports, so they see the same messages: a minute before the module was
# loaded. Messages older than their arrival by more than SpatMaxLagS are rejected, so the lag is
# widened for both runs.
T0 = float(int(time.time())) - 60.0
PARAMS = {"SpatMaxLagS": "3600"}


@pytest.fixture(scope="module")
def sc() -> Scenario:
    return scenario(signals=2, cvs_per_signal=12)


def run_ticks(cloud: Session, sc: Scenario, n: int) -> list[dict[str, Advisory]]:
    cloud.load_intersections(sc.maps, {m.signal_id: sc.plan for m in sc.maps})
    out = []
    for i in range(n):
        t = T0 + i
        cloud.enroll_vehicles([b.vehicle_id for b in sc.bsms(t)])
        cloud.put_bsms(sc.bsms(t, advance_m=3.0 * i))
        ticks = {}
        for spat in sc.spats(t):
            ticks[spat.signal_id] = (spat.tick, cloud.put_spat(spat).value)
        timings = cloud.wait_for_ticks(ticks, timeout_s=30.0)
        assert all(tt.complete for tt in timings.values()), timings
        ids = [b.vehicle_id for b in sc.bsms(t)]
        got = cloud.get_advisories(ids).value
        # The cloud knows each CV by its identity id (random per enrollment), the driver by
        # its own id: compare runs on the driver's ids.
        assert all(a.vehicle_id == cloud.fleet.identity(v) for v, a in got.items())
        out.append({v: a.model_copy(update={"vehicle_id": v}) for v, a in got.items()})
    return out


@pytest.fixture(scope="module")
def local_run(
    sc: Scenario, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[Session, list[dict[str, Advisory]]]]:
    with open_cloud(
        "local",
        workdir=tmp_path_factory.mktemp("local"),
        signal_ids=sc.signal_ids(),
        parameters=PARAMS,
    ) as cloud:
        yield cloud, run_ticks(cloud, sc, 2)


def test_spat_put_runs_assigner_and_optimizers_and_advisories_are_readable(
    local_run: tuple[Session, list[dict[str, Advisory]]], sc: Scenario
) -> None:
    cloud, results = local_run
    last = results[-1]
    spat_tick = sc.spats(T0 + 1)[0].tick
    vehicles = {b.vehicle_id for b in sc.bsms(T0)}
    assert set(last) == vehicles  # every approaching CV is advised
    assert {a.tick for a in last.values()} == {spat_tick}
    assert {a.role for a in last.values()} == {Role.LEADER, Role.FOLLOWER}
    assert all(0.0 <= a.speed <= 15.6464 + 1e-6 for a in last.values())
    # the optimizers ran, invoked asynchronously through our Lambda endpoint over HTTP
    assert cloud.service is not None
    assert cloud.service.counts["lambda:Invoke:Event"] > 0
    # a tick is complete once its last advisory is written, which can be a moment before the
    # runtime has counted that execution
    assert cloud.service.wait_idle(30.0)
    assert (
        cloud.service.executions[cloud.names.optimizer_function]
        == cloud.service.counts["lambda:Invoke:Event"]
    )
    calls = cloud.api_counts()
    # the mapping reads an enhanced fan-out consumer: its reads stand in for the push and are
    # the testbed's (harness) calls, not the system's
    assert calls["harness:kinesis:GetRecords"] > 0 and calls["dynamodb:BatchWriteItem"] > 0
    assert "kinesis:GetRecords" not in calls
    assert "dynamodb:TransactWriteItems" not in calls and "dynamodb:UpdateItem" not in calls


def test_history_rows_give_processing_time(
    local_run: tuple[Session, list[dict[str, Advisory]]], sc: Scenario
) -> None:
    cloud, _ = local_run
    t = T0 + 5
    cloud.put_bsms(sc.bsms(t))
    spat = sc.spats(t)[0]
    put = cloud.put_spat(spat)
    assert put.elapsed_s > 0 and abs(put.value - time.time()) < 30
    tt = cloud.wait_for_ticks({spat.signal_id: (spat.tick, put.value)}, 30.0)[spat.signal_id]
    assert tt.complete and tt.optimizers_done == tt.optimizers_expected > 0
    assert tt.cvs == sc.cvs_per_signal and tt.processing_ms is not None and tt.processing_ms > 0


def test_inproc_and_local_yield_identical_advisories(
    local_run: tuple[Session, list[dict[str, Advisory]]], sc: Scenario, tmp_path: Path
) -> None:
    _, local_results = local_run
    with open_cloud(
        "inproc", workdir=tmp_path, signal_ids=sc.signal_ids(), parameters=PARAMS
    ) as cloud:
        inproc_results = run_ticks(cloud, sc, 2)
        assert cloud.service is not None and cloud.service.counts["lambda:Invoke:Event"] > 0
    # The same advisories, every field but the speed exactly. The speed to 1e-6 m/s: a QP
    # solved in a worker process can differ from one solved here in the last bits (seen: a
    # softened follower at 2.4999999999954525 against 2.5 m/s, at some times of day only, as
    # T0 sets the signals' phase).
    assert [sorted(r) for r in inproc_results] == [sorted(r) for r in local_results]
    for got, want in zip(inproc_results, local_results, strict=True):
        for vid, adv in got.items():
            assert adv.speed == pytest.approx(want[vid].speed, abs=1e-6), vid
            assert adv.model_copy(update={"speed": want[vid].speed}) == want[vid], vid

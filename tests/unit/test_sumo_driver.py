"""The driver applies advisories faithfully and releases them (fake cloud session)."""

from __future__ import annotations

import csv
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import pytest

from advisory.messages import SolverStatus
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario, ensure_corridor_net

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

from fake_session import ADVISED, ROUTES, SILENT_AFTER, FakeSession, factory_of, silent_session


@pytest.fixture
def scenario(tmp_path: Path) -> Scenario:
    routes = tmp_path / "few.rou.xml"
    routes.write_text(ROUTES)
    return Scenario(name="few", net=ensure_corridor_net(), routes=(routes,), end_s=200.0)


def test_advisories_applied_then_released(tmp_path: Path, scenario: Scenario) -> None:
    fake = FakeSession()

    @contextmanager
    def factory(signal_ids: Sequence[str]) -> Iterator[FakeSession]:
        fake.opened_for = list(signal_ids)
        yield fake

    res = run(
        RunConfig(scenario=scenario, controller="cloud", seed=1, out=tmp_path / "out",
                  cv_types=frozenset({"cv"}), progress=False),
        factory,  # type: ignore[arg-type]
    )  # fmt: skip
    assert fake.opened_for == ["J1", "J2", "J3"]  # the net's signals, before SUMO started
    assert fake.loaded is not None
    maps, plans = fake.loaded
    assert sorted(m.signal_id for m in maps) == ["J1", "J2", "J3"] == sorted(plans)
    assert res.cvs == 3 and res.advisories_applied > 0
    assert set(fake.speeds) == {"cv_eb.0", "cv_eb.1", "cv_eb.2"}  # bg sends no BSMs
    assert sorted(fake.enrolled) == sorted(fake.speeds)  # each once, at departure
    # SPaTs carry the wall clock at sending, which lockstep runs far behind simulated time
    stamps = [s.timestamp for s in fake.spats if s.signal_id == "J1"]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] < 0.5 * len(stamps)
    # ... while the signals' own clock is the simulation's: one SPaT per simulated second
    clocks = [s.signal_clock for s in fake.spats if s.signal_id == "J1"]
    assert clocks == [float(k) for k in range(int(clocks[0]), int(clocks[0]) + len(clocks))]
    for vid, series in fake.speeds.items():
        held = [s for k, s in series if 15 < k <= SILENT_AFTER + 1]
        assert held and max(held) == pytest.approx(ADVISED, abs=0.05), vid
        after = [s for k, s in series if k > SILENT_AFTER + 8]
        assert after and max(after) > 12.0, vid  # released: back to normal driving
    with (tmp_path / "out" / "ticks.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all(r["applied"] == "1" for r in rows)
    new = [r for r in rows if r["new"] == "1"]
    assert new and float(new[0]["e2e_ms"]) == pytest.approx(2.0 + 50.0 + 3.0, abs=0.01)


def test_no_compliance_means_no_change(tmp_path: Path, scenario: Scenario) -> None:
    fake = FakeSession()
    factory = factory_of(fake)

    run(
        RunConfig(scenario=scenario, controller="cloud", seed=1, out=tmp_path / "c0",
                  cv_types=frozenset({"cv"}), compliance=0.0, progress=False),
        factory,  # type: ignore[arg-type]
    )  # fmt: skip
    base = run(
        RunConfig(scenario=scenario, controller="none", seed=1, out=tmp_path / "none",
                  cv_types=frozenset({"cv"}), progress=False)
    )  # fmt: skip
    with (tmp_path / "c0" / "cv.csv").open() as a, (base.out / "cv.csv").open() as b:
        ours = {r["vehicle_id"]: r["travel_time_s"] for r in csv.DictReader(a)}
        ref = {r["vehicle_id"]: r["travel_time_s"] for r in csv.DictReader(b)}
    assert ours == ref


# One slow and one fast driver (speed factors 0.8 and 1.2 of the 15.646 m/s limit), no dawdling.
SF_ROUTES = """<routes>
  <vType id="cv" sigma="0" accel="2.6" decel="4.5" length="5" minGap="2" speedDev="0"/>
  <vehicle id="slow" type="cv" depart="0" departSpeed="max" departLane="0" speedFactor="0.8">
    <route edges="W_J1 J1_J2"/></vehicle>
  <vehicle id="fast" type="cv" depart="0" departSpeed="max" departLane="1" speedFactor="1.2">
    <route edges="W_J1 J1_J2"/></vehicle>
</routes>
"""
LIMIT = 15.646


def top_speeds(tmp_path: Path, controller: str, fake: FakeSession | None) -> dict[str, float]:
    tmp_path.mkdir(parents=True, exist_ok=True)
    routes = tmp_path / "sf.rou.xml"
    routes.write_text(SF_ROUTES)
    sc = Scenario(name="sf", net=ensure_corridor_net(), routes=(routes,), end_s=30.0)

    @contextmanager
    def factory(signal_ids: Sequence[str]) -> Iterator[FakeSession]:
        assert fake is not None
        yield fake

    run(
        RunConfig(scenario=sc, controller=controller, seed=1, out=tmp_path / controller,  # type: ignore[arg-type]
                  cv_types=frozenset({"cv"}), progress=False),
        factory if controller == "cloud" else None,  # type: ignore[arg-type]
    )  # fmt: skip
    assert fake is not None  # the fake observes the speeds in the BSMs it receives
    return {v: max(sp for tick, sp in series if tick > 15)
            for v, series in fake.speeds.items()}  # fmt: skip


def test_free_advisory_never_caps_and_case_i_never_slows_a_faster_driver(tmp_path: Path) -> None:
    # FREE: both drive their own speeds
    free = top_speeds(tmp_path, "cloud", FakeSession(LIMIT, SolverStatus.FREE))
    assert free["fast"] == pytest.approx(1.2 * LIMIT, abs=0.05)
    assert free["slow"] == pytest.approx(0.8 * LIMIT, abs=0.05)
    # the limit (case I): the slow driver speeds up to it, the fast one is not slowed
    lim = top_speeds(tmp_path / "l", "cloud", FakeSession(LIMIT, SolverStatus.CASE_I))
    assert lim["slow"] == pytest.approx(LIMIT, abs=0.05)
    assert lim["fast"] == pytest.approx(1.2 * LIMIT, abs=0.05)
    # case I below the slow driver's own desired speed (0.8 x limit = 12.5 m/s) leaves it free
    mid = top_speeds(tmp_path / "m", "cloud", FakeSession(11.0, SolverStatus.CASE_I))
    assert mid["slow"] == pytest.approx(0.8 * LIMIT, abs=0.05)
    # a case II speed below both is followed by both
    low = top_speeds(tmp_path / "o", "cloud", FakeSession(10.0, SolverStatus.OPTIMAL))
    assert low == pytest.approx({"slow": 10.0, "fast": 10.0}, abs=0.05)


def trips(tmp_path: Path, fake: FakeSession) -> dict[str, dict[str, str]]:
    """cv.csv rows of the SF_ROUTES drivers under the fake cloud, driven to their arrival."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    routes = tmp_path / "sf.rou.xml"
    routes.write_text(SF_ROUTES)
    sc = Scenario(name="sf", net=ensure_corridor_net(), routes=(routes,), end_s=400.0)
    run(
        RunConfig(scenario=sc, controller="cloud", seed=1, out=tmp_path / "out",
                  cv_types=frozenset({"cv"}), progress=False),
        factory_of(fake),  # type: ignore[arg-type]
    )  # fmt: skip
    with (tmp_path / "out" / "cv.csv").open() as fh:
        return {r["vehicle_id"]: r for r in csv.DictReader(fh)}


def test_a_speed_up_counts_time_loss_against_the_drivers_own_ideal_speed(tmp_path: Path) -> None:
    # The slow driver follows "the limit" by raising its desired speed (its speed factor) for
    # SILENT_AFTER ticks. Time loss = duration - the integral of dx / (own ideal speed) over the
    # same lanes, so against the driver's own ideal it moves with the duration, one for one;
    # tripinfo alone (against the raised factor) would miss that by about 10 s here.
    free = trips(tmp_path / "free", FakeSession(LIMIT, SolverStatus.FREE))["slow"]
    fake = FakeSession(LIMIT, SolverStatus.CASE_I)
    up = trips(tmp_path / "up", fake)["slow"]
    assert free["finished"] == up["finished"] == "1"
    gained = float(free["travel_time_s"]) - float(up["travel_time_s"])
    assert gained > 5.0  # it did speed up
    loss_gained = float(free["time_loss_s"]) - float(up["time_loss_s"])
    assert loss_gained == pytest.approx(gained, abs=0.3)
    # at the limit while advised, and its own speed factor back once the cloud falls silent
    speeds = fake.speeds["slow"]
    assert max(s for k, s in speeds if 15 < k <= SILENT_AFTER) == pytest.approx(LIMIT, abs=0.05)
    after = [s for k, s in speeds if k > SILENT_AFTER + 10]
    assert after and max(after) == pytest.approx(0.8 * LIMIT, abs=0.05)


def test_none_obey_drivers_keep_the_limit(tmp_path: Path) -> None:
    routes = tmp_path / "sf.rou.xml"
    routes.write_text(SF_ROUTES)
    sc = Scenario(name="sf", net=ensure_corridor_net(), routes=(routes,), end_s=200.0)
    times = {}
    for c in ("none", "none-obey"):
        run(RunConfig(scenario=sc, controller=c, seed=1, out=tmp_path / c,  # type: ignore[arg-type]
                      cv_types=frozenset({"cv"}), progress=False))  # fmt: skip
        with (tmp_path / c / "cv.csv").open() as fh:
            times[c] = {r["vehicle_id"]: float(r["travel_time_s"]) for r in csv.DictReader(fh)}
    assert times["none"]["fast"] < times["none"]["slow"] - 10.0
    assert times["none-obey"]["fast"] == pytest.approx(times["none-obey"]["slow"], abs=1.0)


def test_cvs_delete_their_trajectory_item_at_trip_end(tmp_path: Path) -> None:
    routes = tmp_path / "short.rou.xml"
    routes.write_text(
        """<routes>
  <vType id="cv" accel="2.6" decel="4.5" sigma="0.5" length="5" minGap="2"/>
  <flow id="cv_eb" type="cv" begin="0" number="3" period="4" departLane="best" departSpeed="max">
    <route edges="W_J1 J1_J2"/></flow>
</routes>
"""
    )
    sc = Scenario(name="short", net=ensure_corridor_net(), routes=(routes,), end_s=150.0)
    fake = FakeSession()
    factory = factory_of(fake)

    res = run(
        RunConfig(scenario=sc, controller="cloud", seed=1, out=tmp_path / "out",
                  cv_types=frozenset({"cv"}), progress=False),
        factory,  # type: ignore[arg-type]
    )  # fmt: skip
    assert res.finished == 3
    assert sorted(fake.removed) == sorted(fake.speeds) == ["cv_eb.0", "cv_eb.1", "cv_eb.2"]


def test_measure_until_measures_early_departures_until_they_arrive(
    tmp_path: Path, scenario: Scenario
) -> None:
    # the flow departs at 0, 4 and 8 s: only the first two are measured, and the run goes on
    # until both have arrived (not until the scenario's end)
    res = run(
        RunConfig(scenario=scenario, controller="none", seed=1, out=tmp_path / "m",
                  cv_types=frozenset({"cv"}), progress=False, measure_until_s=6.0,
                  end_s=900.0),
    )  # fmt: skip
    with (tmp_path / "m" / "cv.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(r["vehicle_id"] for r in rows) == ["cv_eb.0", "cv_eb.1"]
    assert all(r["finished"] == "1" and float(r["depart_s"]) < 6.0 for r in rows)
    assert res.sim_s == pytest.approx(max(float(r["arrival_s"]) for r in rows), abs=0.5)


def test_an_advisory_is_released_inside_a_junction(tmp_path: Path, scenario: Scenario) -> None:
    # every CV is held at 6 m/s on its approaches; inside a junction it drives on its own
    fake = silent_session()
    factory = factory_of(fake)

    fcd = tmp_path / "fcd.xml"
    run(
        RunConfig(scenario=scenario, controller="cloud", seed=1, out=tmp_path / "j",
                  cv_types=frozenset({"cv"}), progress=False, end_s=200.0,
                  sumo_args=("--fcd-output", str(fcd))),
        factory,  # type: ignore[arg-type]
    )  # fmt: skip
    import xml.etree.ElementTree as ET

    inside: list[float] = []
    outside: list[float] = []
    for step in ET.parse(fcd).getroot().iter("timestep"):
        t = float(step.get("time", "0"))
        for v in step.iter("vehicle"):
            if not str(v.get("id")).startswith("cv_eb") or t < 15.0:
                continue
            speed = float(v.get("speed", "0"))
            (inside if str(v.get("lane")).startswith(":") else outside).append(speed)
    held = [v for v in outside if abs(v - ADVISED) < 0.1]
    assert outside and len(held) > 0.8 * len(outside)  # held on the approach lanes
    assert inside and max(inside) > ADVISED + 0.3  # released in the junction


MERGE_ROUTES = """<routes>
  <vType id="cv" accel="2.6" decel="4.5" sigma="0" length="5" minGap="2" speedFactor="1"/>
  <vType id="bg" accel="2.6" decel="4.5" sigma="0" length="5" minGap="2" speedFactor="1"
         maxSpeed="6"/>
  <flow id="blockers" type="bg" begin="0" number="100" period="1" departLane="1"
        departSpeed="max"><route edges="W_J1 J1_J2"/></flow>
  <vehicle id="merger" type="cv" depart="20" departLane="0" departSpeed="max">
    <route edges="W_J1 J1_N1"/></vehicle>
  <vehicle id="straight" type="cv" depart="30" departLane="best" departSpeed="max">
    <route edges="W_J1 J1_J2"/></vehicle>
</routes>
"""


@pytest.mark.parametrize("merge_free", [True, False])
def test_a_cv_merging_for_its_route_drives_by_itself(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, merge_free: bool
) -> None:
    # "merger" departs in the right lane but turns left at J1: it must change lanes, and a
    # dense stream beside it at its advised 6 m/s keeps it from doing so; "straight" never
    # has to change
    import cvadvisory.sumo.driver as driver

    wants: dict[str, list[tuple[float, bool]]] = {}
    real = driver.needs_route_lane_change

    def spy(vehicle: object, vid: str) -> bool:
        got = real(vehicle, vid)
        wants.setdefault(vid, []).append((vehicle.getLanePosition(vid), got))  # type: ignore[attr-defined]
        return got

    monkeypatch.setattr(driver, "needs_route_lane_change", spy)
    routes = tmp_path / "merge.rou.xml"
    routes.write_text(MERGE_ROUTES)
    sc = Scenario(name="merge", net=ensure_corridor_net(), routes=(routes,), end_s=200.0)
    fake = silent_session()
    factory = factory_of(fake)

    out = tmp_path / "m"
    run(
        RunConfig(scenario=sc, controller="cloud", seed=1, out=out, cv_types=frozenset({"cv"}),
                  progress=False, merge_free=merge_free),
        factory,  # type: ignore[arg-type]
    )  # fmt: skip
    with (out / "ticks.csv").open() as fh:
        applied = [(r["vehicle_id"], r["applied"] == "1") for r in csv.DictReader(fh)]
    if not merge_free:
        assert not wants  # the rule is off: SUMO is never asked
        assert all(a for _, a in applied)
        return
    assert any(w for _, w in wants["merger"])  # it had to change lanes
    assert not any(w for _, w in wants["straight"])
    # every tick it wanted to merge it was left alone; once in its lane it followed again
    merging = [w for _, w in wants["merger"]]
    merger_applied = [a for v, a in applied if v == "merger"]
    assert merger_applied == [not w for w in merging]
    assert any(merger_applied) and not all(merger_applied)
    assert all(a for v, a in applied if v == "straight")


def test_teleports_are_counted_per_vehicle_and_run(tmp_path: Path, scenario: Scenario) -> None:
    # the side-street vehicle waits at J1's red longer than SUMO lets it: it teleports
    res = run(
        RunConfig(scenario=scenario, controller="none", seed=1, out=tmp_path / "t",
                  cv_types=None, progress=False, sumo_args=("--time-to-teleport", "2")),
    )  # fmt: skip
    with (tmp_path / "t" / "cv.csv").open() as fh:
        rows = {r["vehicle_id"]: int(r["teleports"]) for r in csv.DictReader(fh)}
    assert rows["bg0"] >= 1
    assert res.meta["teleports"] == sum(rows.values()) >= 1
    clean = run(
        RunConfig(scenario=scenario, controller="none", seed=1, out=tmp_path / "c",
                  cv_types=None, progress=False),
    )  # fmt: skip
    assert clean.meta["teleports"] == 0


def test_a_mesoscopic_run_is_refused_with_the_reason(tmp_path: Path, scenario: Scenario) -> None:
    # queue-based meso gives every controller the same figures: a comparison that means nothing
    with pytest.raises(ValueError, match="mesoscopic model"):
        run(
            RunConfig(scenario=scenario, controller="none", seed=1, out=tmp_path / "m",
                      cv_types=None, progress=False, sumo_args=("--mesosim", "true")),
        )  # fmt: skip

"""Any scenario layout: vTypes and distributions in additional files, outputs under --out."""

from __future__ import annotations

import csv
import json
import os
import stat
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import libsumo
import pytest
import sumolib

from cvadvisory.cli import main
from cvadvisory.sumo import driver
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.runfiles import prepare_run_files
from cvadvisory.sumo.scenario import (
    SCENARIOS_DIR,
    Scenario,
    builtin_sumocfg,
    ensure_corridor_net,
    netccfg_files,
    scan_demand,
)

PASUBIO = Path(__file__).resolve().parents[2] / ".." / "shared" / "scenarios" / "bologna-pasubio"

VTYPES = """<additional>
  <vTypeDistribution id="cvd">
    <vType id="car" accel="2.6" decel="4.5" sigma="0.5" length="5" minGap="2" probability="0.7"/>
    <vType id="van" accel="2.0" decel="4.5" sigma="0.5" length="6.5" minGap="2" probability="0.3"/>
  </vTypeDistribution>
  <vType id="bg" accel="2.6" decel="4.5" sigma="0.5" length="5" minGap="2"/>
  <inductionLoop id="d0" lane="W_J1_0" pos="300" period="60" file="out/e1.xml"/>
</additional>
"""
ROUTES = """<routes>
  <flow id="cv" type="cvd" begin="0" number="6" period="3" departLane="best" departSpeed="max">
    <route edges="W_J1 J1_J2"/></flow>
  <vehicle id="bg0" type="bg" depart="0" departSpeed="max"><route edges="N1_J1 J1_S1"/></vehicle>
  <vehicle id="bg1" type="bg" depart="20" departSpeed="max"><route edges="S1_J1 J1_N1"/></vehicle>
</routes>
"""


@pytest.fixture
def readonly_scenario(tmp_path: Path) -> Iterator[Path]:
    """A scenario whose folder must stay untouched (tests compare its files before and after):
    vTypes (a distribution) and a detector in an additional file, a relative log and tripinfo
    output in the configuration. The folder is made read-only too (root ignores that)."""
    d = tmp_path / "scenario"
    (d / "out").mkdir(parents=True)
    (d / "types.add.xml").write_text(VTYPES)
    (d / "demand.rou.xml").write_text(ROUTES)
    (d / "run.sumocfg").write_text(
        f"""<configuration>
  <input>
    <net value="{ensure_corridor_net()}"/>
    <route-files value="demand.rou.xml"/>
    <additional-files value="types.add.xml"/>
  </input>
  <output><tripinfo-output value="trips.xml"/></output>
  <time><end value="400"/></time>
  <report><log value="sumo_log.txt"/></report>
</configuration>
"""
    )
    for p in (d, d / "out"):
        p.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        yield d / "run.sumocfg"
    finally:
        for p in (d, d / "out"):
            p.chmod(stat.S_IRWXU)


def test_demand_of_additional_files(readonly_scenario: Path) -> None:
    sc = Scenario.from_sumocfg(readonly_scenario)
    assert sc.end_s == 400.0 and sc.net == ensure_corridor_net()  # 'net' is a synonym
    demand = sc.demand()
    assert set(demand.vtypes) == {"car", "van", "bg"}
    assert demand.distributions == {"cvd": ("car", "van")}
    assert demand.expand(["cvd"]) == {"car", "van"}
    assert demand.expand(["cvd", "bg"]) == {"car", "van", "bg"}
    with pytest.raises(ValueError, match="neither a vType nor a vTypeDistribution"):
        demand.expand(["passenger1"])
    assert demand.expected_count(frozenset({"car", "van"})) == 6
    assert demand.expected_count(frozenset({"car"})) is None  # the draw decides
    assert demand.expected_count(None) == 8
    assert demand.expected_count(frozenset({"bg"}), begin=10.0) == 1
    assert demand.expected_count(frozenset({"bg"}), end=10.0) == 1


def test_grid_scenario_keeps_vtypes_in_an_additional_file() -> None:
    sc = Scenario.from_sumocfg(builtin_sumocfg("grid", "low"))
    demand = sc.demand()
    assert demand.distributions["cv"] == ("cv_car", "cv_van")
    assert demand.vtypes["cv_car"].name == "grid.vtypes.add.xml"
    assert demand.expected_count(demand.expand(["cv"])) == 208


def _programs(net: Path) -> dict[str, sumolib.net.TLSProgram]:
    return {
        t.getID(): t.getPrograms()["0"]
        for t in sumolib.net.readNet(net, withPrograms=True).getTrafficLights()
    }


def test_actuated_scenario_is_the_arterial_with_actuated_signals() -> None:
    """The arterial's net and demand (its files, not copies), its phases as actuated programs."""
    _, inputs = netccfg_files(SCENARIOS_DIR / "actuated" / "actuated.netccfg")
    arterial = SCENARIOS_DIR / "arterial"
    assert {arterial / f"arterial.{k}.xml" for k in ("nod", "edg", "con")} <= set(inputs)
    for density in ("low", "medium", "high"):
        act = Scenario.from_sumocfg(builtin_sumocfg("actuated", density))
        assert act.routes == (arterial / f"arterial_{density}.rou.xml",)
    art = Scenario.from_sumocfg(builtin_sumocfg("arterial", "low"))
    fixed, actuated = _programs(art.net), _programs(act.net)
    assert sorted(actuated) == ["K1", "K2", "K3", "K4", "K5"]
    for tl, prog in actuated.items():
        assert prog.getType() == "actuated" and prog.getOffset() == fixed[tl].getOffset()
        pairs = list(zip(fixed[tl].getPhases(), prog.getPhases(), strict=True))
        for old, ph in pairs:
            assert ph.state == old.state and ph.duration == old.duration
            if "G" in ph.state:  # a green ends between minDur and maxDur
                assert 0 < ph.minDur < ph.duration < ph.maxDur <= 1.5 * ph.duration
            else:  # yellow and all-red fixed
                assert ph.minDur == ph.maxDur == -1


def test_actuated_greens_end_on_gaps() -> None:
    """SUMO runs the programs as actuated ones: greens end before or after the fixed plan's."""
    libsumo.start(["sumo", "-c", str(builtin_sumocfg("actuated", "high")), "--no-step-log"])
    try:
        ids = libsumo.trafficlight.getIDList()
        assert {libsumo.trafficlight.getAllProgramLogics(t)[0].type for t in ids} == {3}
        phase = {t: libsumo.trafficlight.getPhase(t) for t in ids}
        since = dict.fromkeys(ids, 0.0)
        greens: list[tuple[float, float]] = []  # (realised, fixed) green durations
        while libsumo.simulation.getTime() < 300.0:
            libsumo.simulationStep()
            now = libsumo.simulation.getTime()
            for t in ids:
                if (p := libsumo.trafficlight.getPhase(t)) != phase[t]:
                    ph = libsumo.trafficlight.getAllProgramLogics(t)[0].phases[phase[t]]
                    if "G" in ph.state:
                        greens.append((now - since[t], ph.duration))
                    phase[t], since[t] = p, now
    finally:
        libsumo.close()
    assert any(abs(real - fixed) > 1.0 for real, fixed in greens)
    assert len({round(real) for real, _ in greens}) > 3  # not one fixed value per phase


def test_pasubio_distributions() -> None:
    if not (PASUBIO / "run.sumocfg").exists():
        pytest.skip("../shared/scenarios/bologna-pasubio is absent")
    demand = scan_demand(Scenario.from_sumocfg(PASUBIO / "run.sumocfg").data_files)
    assert len(demand.expand(["private"])) == 6 and "passenger1" in demand.expand(["private"])
    assert demand.vtypes["bus"].name == "pasubio_vtypes.add.xml"


def _written_under(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def test_outputs_go_under_out(readonly_scenario: Path, tmp_path: Path) -> None:
    before = _written_under(readonly_scenario.parent)
    sc = Scenario.from_sumocfg(readonly_scenario)
    out = tmp_path / "run"
    res = run(
        RunConfig(scenario=sc, controller="none", seed=1, out=out,
                  cv_types=frozenset({"cvd"}), progress=False)
    )  # fmt: skip
    assert _written_under(readonly_scenario.parent) == before
    assert res.cvs == 6 and res.finished == 6
    assert (out / "sumo" / "sumo_log.txt").exists() and (out / "sumo" / "e1.xml").exists()
    assert (out / "tripinfo.xml").exists()
    with (out / "cv.csv").open() as fh:
        vtypes = {line.split(",")[1] for line in fh.readlines()[1:]}
    assert vtypes <= {"car", "van"} and vtypes
    cfg = ET.parse(out / "sumo" / "run.sumocfg").getroot()
    values = {el.tag: el.get("value", "") for el in cfg.iter() if "value" in el.attrib}
    assert values["tripinfo-output"] == str(out / "sumo" / "trips.xml")
    assert values["route-files"] == str(readonly_scenario.parent / "demand.rou.xml")
    assert values["additional-files"] == str(out / "sumo" / "types.add.xml")  # has an output
    meta = json.loads((out / "run.json").read_text())
    assert meta["cv_types"] == ["car", "van"]
    assert str(out / "sumo" / "e1.xml") in meta["sumo_files"]["outputs"]


def test_sumo_glosa_equips_types_defined_in_additional_files(
    readonly_scenario: Path, tmp_path: Path
) -> None:
    sc = Scenario.from_sumocfg(readonly_scenario)
    out = tmp_path / "glosa"
    res = run(
        RunConfig(scenario=sc, controller="sumo-glosa", seed=1, out=out,
                  cv_types=frozenset({"cvd"}), progress=False)
    )  # fmt: skip
    assert res.meta["glosa_equipped"] == 6
    copy = ET.parse(out / "sumo" / "types.add.xml").getroot()
    params = {
        vt.get("id"): {p.get("key"): p.get("value") for p in vt.iter("param")}
        for vt in copy.iter("vType")
    }
    assert params["car"] == params["van"] == {"has.glosa.device": "true"}
    assert params["bg"] == {}
    # every vehicle a CV: SUMO's own option equips them all
    every = run(
        RunConfig(scenario=sc, controller="sumo-glosa", seed=1, out=tmp_path / "all",
                  progress=False)
    )  # fmt: skip
    assert every.meta["glosa_equipped"] == every.cvs == 8


def test_sumo_glosa_run_without_devices_is_an_error(
    readonly_scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """If the vType parameters did not reach SUMO, the run stops instead of equalling `none`."""
    sc = Scenario.from_sumocfg(readonly_scenario)

    def unequipped(scenario: Scenario, workdir: Path, vtype_params: object = None) -> object:
        return prepare_run_files(scenario, workdir, None)

    monkeypatch.setattr(driver, "prepare_run_files", unequipped)
    with pytest.raises(RuntimeError, match="carries no glosa device"):
        run(
            RunConfig(scenario=sc, controller="sumo-glosa", seed=1, out=tmp_path / "g",
                      cv_types=frozenset({"cvd"}), progress=False)
        )  # fmt: skip
    with pytest.raises(ValueError, match="built-in types"):
        run(
            RunConfig(scenario=sc, controller="sumo-glosa", seed=1, out=tmp_path / "d",
                      cv_types=frozenset({"DEFAULT_VEHTYPE"}), progress=False)
        )  # fmt: skip


def test_begin_end_window(readonly_scenario: Path, tmp_path: Path) -> None:
    sc = Scenario.from_sumocfg(readonly_scenario)
    res = run(
        RunConfig(scenario=sc, controller="none", seed=1, out=tmp_path / "w",
                  cv_types=frozenset({"bg"}), begin_s=10.0, end_s=120.0, progress=False)
    )  # fmt: skip
    assert res.sim_s <= 120.0 and res.cvs == 1  # bg0 departs before the window
    assert res.meta["sumo_cmd"][res.meta["sumo_cmd"].index("--begin") + 1] == "10.0"


MIXED = """<routes>
  <vType id="car" length="5"/>
  <vType id="bike" vClass="bicycle" length="1.6" maxSpeed="5.5"/>
  <flow id="c" type="car" begin="0" number="4" period="3" departSpeed="max">
    <route edges="W_J1 J1_J2"/></flow>
  <flow id="b" type="bike" begin="1" number="3" period="3"><route edges="W_J1 J1_J2"/></flow>
  <vehicle id="d" depart="5"><route edges="N1_J1 J1_S1"/></vehicle>
  <vehicle id="db" type="DEFAULT_BIKETYPE" depart="6"><route edges="S1_J1 J1_N1"/></vehicle>
</routes>
"""


@pytest.mark.parametrize("controller", ["none", "sumo-glosa"])
def test_without_cv_types_every_motor_vehicle_is_a_cv(tmp_path: Path, controller: str) -> None:
    """Bicycles send no BSM (J2735 gives cyclists the PSM): by default they are background
    traffic, neither advised nor measured; cars of any type, SUMO's default one too, are CVs."""
    routes = tmp_path / "mixed.rou.xml"
    routes.write_text(MIXED)
    sc = Scenario(name="mixed", net=ensure_corridor_net(), routes=(routes,), end_s=300.0)
    assert sc.demand().bsm_types() == {"car", "DEFAULT_VEHTYPE"}
    assert sc.demand().vclass("DEFAULT_BIKETYPE") == "bicycle"
    res = run(RunConfig(scenario=sc, controller=controller, seed=1, out=tmp_path / "o",
                        progress=False))  # fmt: skip
    with (tmp_path / "o" / "cv.csv").open() as fh:
        measured = {row["vehicle_id"] for row in csv.DictReader(fh)}
    assert measured == {"c.0", "c.1", "c.2", "c.3", "d"} and res.cvs == 5
    cars = Scenario(name="cars", net=sc.net, routes=(routes,), additionals=())
    only_cars = cars.demand()
    assert replace(only_cars, departures=only_cars.departures[:1]).bsm_types() is None


def test_cli_cv_types_accepts_distributions(readonly_scenario: Path, tmp_path: Path) -> None:
    out = tmp_path / "cli"
    code = main(
        ["simulate", "--sumocfg", str(readonly_scenario), "--controller", "sumo-glosa",
         "--cv-types", "cvd", "--end", "300", "--quiet", "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["cv_types"] == ["car", "van"] and meta["glosa_equipped"] == 6
    assert os.path.exists(out / "sumo" / "sumo_log.txt")


def test_sumo_glosa_runs_with_a_relative_out(
    readonly_scenario: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the copied type file lives under a relative out; SUMO must still find it
    monkeypatch.chdir(tmp_path)
    sc = Scenario.from_sumocfg(readonly_scenario)
    res = run(
        RunConfig(scenario=sc, controller="sumo-glosa", seed=1, out=Path("rel") / "glosa",
                  cv_types=frozenset({"cvd"}), progress=False)
    )  # fmt: skip
    assert res.meta["glosa_equipped"] == 6


def test_gzipped_inputs_run_like_plain_ones(tmp_path: Path) -> None:
    """SUMO reads gzipped nets, routes and additionals (OSM imports and calibrated scenarios
    ship so, e.g. SUMO's own fokr_bs_demo); the testbed scans and rewrites them too (before:
    a ParseError on the first gzipped route file)."""
    import gzip

    d = tmp_path / "gz"
    d.mkdir()
    for name, text in (
        ("net.net.xml.gz", ensure_corridor_net().read_bytes()),
        ("demand.rou.xml.gz", ROUTES.encode()),
        ("types.add.xml.gz", VTYPES.replace("out/e1.xml", "e1.xml").encode()),
    ):
        (d / name).write_bytes(gzip.compress(text))
    cfg = d / "run.sumocfg"
    cfg.write_text(
        """<configuration><input><net-file value="net.net.xml.gz"/>
  <route-files value="demand.rou.xml.gz"/><additional-files value="types.add.xml.gz"/>
  </input><time><end value="400"/></time></configuration>"""
    )
    sc = Scenario.from_sumocfg(cfg)
    assert sc.demand().expand({"cvd"}) == {"car", "van"}
    out = tmp_path / "run"
    res = run(
        RunConfig(scenario=sc, controller="none", seed=1, out=out,
                  cv_types=frozenset({"cvd"}), progress=False)
    )  # fmt: skip
    assert res.cvs == 6 and res.finished == 6
    # the additional with an output is rewritten, as plain XML under a plain name
    assert (out / "sumo" / "types.add.xml").is_file() and (out / "sumo" / "e1.xml").is_file()

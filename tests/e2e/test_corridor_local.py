"""A short corridor run (a few CVs, 120 s) through the `local` cloud: advisories arrive, are
applied, and the run is measured."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from cvadvisory.experiment import CloudOptions, session_factory
from cvadvisory.report import load_run, summarize
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario, ensure_corridor_net

pytestmark = pytest.mark.e2e

ROUTES = """<routes>
  <vType id="cv" vClass="passenger" sigma="0.5" accel="2.6" decel="4.5" length="5" minGap="2"/>
  <vType id="bg" vClass="passenger" sigma="0.5" accel="2.6" decel="4.5" length="5" minGap="2"/>
  <flow id="cv_eb" type="cv" begin="0" number="4" period="3" departLane="best" departSpeed="max">
    <route edges="W_J1 J1_J2"/></flow>
  <flow id="cv_wb" type="cv" begin="0" number="2" period="3" departLane="best" departSpeed="max">
    <route edges="E_J3 J3_J2"/></flow>
  <vehicle id="bg0" type="bg" depart="5" departSpeed="max"><route edges="N1_J1 J1_S1"/></vehicle>
</routes>
"""


def test_short_corridor_through_local_cloud(tmp_path: Path) -> None:
    routes = tmp_path / "short.rou.xml"
    routes.write_text(ROUTES)
    sc = Scenario(name="short", net=ensure_corridor_net(), routes=(routes,), end_s=120.0)
    out = tmp_path / "run"
    res = run(
        RunConfig(
            scenario=sc,
            controller="cloud",
            seed=1,
            out=out,
            cv_types=frozenset({"cv"}),
            progress=False,
            end_s=120.0,
            transport="local",
        ),
        session_factory(CloudOptions(transport="local"), tmp_path / "cloud"),
    )
    assert res.cvs == 6
    assert res.ticks > 30
    assert res.advisories_applied > 0
    with (out / "ticks.csv").open() as fh:
        ticks = list(csv.DictReader(fh))
    assert {r["vehicle_id"] for r in ticks if r["applied"] == "1"} <= {
        f"cv_eb.{i}" for i in range(4)
    } | {"cv_wb.0", "cv_wb.1"}
    assert all(0.0 <= float(r["advised_speed"]) <= 15.646 + 1e-6 for r in ticks)
    e2e = [float(r["e2e_ms"]) for r in ticks if r["e2e_ms"]]
    assert e2e and all(x > 0.0 for x in e2e)
    with (out / "signals.csv").open() as fh:
        assert any(r["complete"] == "1" and r["processing_ms"] for r in csv.DictReader(fh))
    with (out / "cv.csv").open() as fh:
        cvs = list(csv.DictReader(fh))
    assert sum(int(r["advised_ticks"]) for r in cvs) == res.advisories_applied
    assert all(r["finished"] == "1" for r in cvs)
    summary = summarize([load_run(out)])
    entry = summary["controllers"]["cloud"]["custom"]
    assert entry["cvs"] == 6 and entry["e2e_ms_p95"] is not None
    json.dumps(summary)

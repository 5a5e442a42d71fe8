"""Measures against SUMO's own: stopped delay vs tripinfo waitingTime, TTC vs the SSM device."""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import libsumo
import pytest
import traci.constants as tc

from cvadvisory.sumo.driver import run
from cvadvisory.sumo.measures import MeasureCollector, route_key, tit_term_eq35, ttc_eq36
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario, corridor_sumocfg, ensure_corridor_net
from cvadvisory.sumo.vehicles import LEADER_RANGE_M

STEP = 0.2


def test_ttc_and_tit_terms() -> None:
    assert ttc_eq36(10.0, 15.0, 10.0) == pytest.approx(2.0)
    assert ttc_eq36(10.0, 10.0, 15.0) == math.inf
    assert ttc_eq36(10.0, 10.0, 10.0) == math.inf
    assert tit_term_eq35(0.5) == pytest.approx(1.5)
    assert tit_term_eq35(2.5) == 0.0
    assert tit_term_eq35(math.inf) == 0.0


def test_collector_integrates_tit_and_stops_over_time() -> None:
    m = MeasureCollector(dt=0.5)
    m.add("f", "cv", 2.0)
    # gap 3 m (1 m + minGap 2 m), closing 3 m/s -> TTC 1 s -> TIT term 1 s, times dt 0.5 s
    m.step(0.5, {"f": 5.0, "l": 2.0}, {"f": ("l", 1.0)})
    m.step(1.0, {"f": 0.05, "l": 0.0}, {"f": ("l", 1.0)})  # stopped; TTC 60 s
    m.step(1.5, {"f": 0.0}, {"f": ("", -1.0)})  # stopped, no leader
    v = m.vehicles["f"]
    assert v.tit_s2 == pytest.approx(0.5)
    assert v.stopped_s == pytest.approx(1.0)
    assert v.min_ttc_s == pytest.approx(1.0)


def test_stopped_delay_matches_tripinfo_waiting_time(tmp_path: Path) -> None:
    sc = Scenario.from_sumocfg(corridor_sumocfg("high"), name="corridor")
    res = run(
        RunConfig(
            scenario=sc,
            controller="none",
            seed=7,
            out=tmp_path,
            group="high",
            cv_types=frozenset({"cv"}),
            progress=False,
        )
    )
    assert res.finished == res.cvs == 50
    assert res.meta["demand_veh_h_lane"] == pytest.approx(1900.0, abs=1.0)
    with (tmp_path / "cv.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sum(float(r["stopped_delay_s"]) for r in rows) > 100.0  # the corridor does stop CVs
    for r in rows:
        assert float(r["stopped_delay_s"]) == pytest.approx(float(r["waiting_time_s"]), abs=STEP)
        assert float(r["fuel_g"]) > 0.0
        # time loss (tripinfo timeLoss) counts every stop and every slow stretch
        assert float(r["time_loss_s"]) >= float(r["stopped_delay_s"]) - STEP
        assert float(r["travel_time_s"]) > 2414.0 / 15.646 * 0.9
        # tripinfo routeLength: the length driven, from the departure to the arrival position
        assert float(r["route_length_m"]) == pytest.approx(2414.0, abs=50.0)
    # one key per route: the corridor's two directions
    east, west = ["W_J1", "J1_J2", "J2_J3", "J3_E"], ["E_J3", "J3_J2", "J2_J1", "J1_W"]
    assert {r["route"] for r in rows} == {route_key(east), route_key(west)}


ROUTES = """<routes>
  <vType id="cv" sigma="0" accel="2.6" decel="4.5" length="5" minGap="2" speedFactor="1"
         speedDev="0" lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0"/>
  <vType id="brk" sigma="0" accel="2.6" decel="9" length="5" minGap="2" speedFactor="1"
         speedDev="0" lcStrategic="-1" lcSpeedGain="0" lcKeepRight="0"/>
  <vehicle id="lead" type="brk" depart="0" departSpeed="15" departLane="0">
    <route edges="W_J1 J1_J2"/></vehicle>
  <vehicle id="fol" type="cv" depart="1.6" departSpeed="15" departLane="0">
    <route edges="W_J1 J1_J2"/></vehicle>
</routes>
"""


def test_ttc_matches_ssm_device_on_car_following(tmp_path: Path) -> None:
    """Two cars at 15 m/s, the leader brakes to 3 m/s at t = 20 s; our TTC vs SSM's TTCSpan."""
    routes = tmp_path / "cf.rou.xml"
    routes.write_text(ROUTES)
    ssm = tmp_path / "ssm.xml"
    libsumo.start(
        ["sumo", "-n", str(ensure_corridor_net()), "-r", str(routes), "--step-length", str(STEP),
         "--device.ssm.explicit", "fol", "--device.ssm.measures", "TTC",
         "--device.ssm.trajectories", "true", "--device.ssm.range", "100",
         "--device.ssm.thresholds", "1000", "--device.ssm.file", str(ssm), "--no-step-log"]
    )  # fmt: skip
    collector = MeasureCollector(dt=STEP, trace=[])
    collector.add("fol", "cv", 2.0)
    try:
        for _ in range(200):
            libsumo.simulationStep()
            for vid in libsumo.simulation.getDepartedIDList():
                libsumo.vehicle.subscribe(
                    vid, (tc.VAR_SPEED, tc.VAR_LEADER), 0.0, 1e9, {tc.VAR_LEADER: LEADER_RANGE_M}
                )
            if libsumo.simulation.getTime() >= 20.0 and "lead" in libsumo.vehicle.getIDList():
                libsumo.vehicle.setSpeed("lead", 3.0)
            res = libsumo.vehicle.getAllSubscriptionResults()
            collector.step(
                libsumo.simulation.getTime(),
                {v: r[tc.VAR_SPEED] for v, r in res.items()},
                {v: r[tc.VAR_LEADER] for v, r in res.items() if v == "fol"},
            )
    finally:
        libsumo.close()
    conflict = ET.parse(ssm).getroot().find("conflict")
    assert conflict is not None

    def attr(tag: str, key: str) -> str:
        el = conflict.find(tag)
        assert el is not None, tag
        return el.get(key, "")

    times = [float(x) for x in attr("timeSpan", "values").split()]
    ttcs = attr("TTCSpan", "values").split()
    # SSM labels a step's values with the step's begin time; we read them after the step.
    ssm_ttc = {round(t + STEP, 1): float(v) for t, v in zip(times, ttcs, strict=True) if v != "NA"}
    ours = {round(t, 1): ttc for t, _vid, ttc in collector.trace or []}
    common = [t for t in ours if t in ssm_ttc and ssm_ttc[t] < 20.0]
    assert len(common) > 20
    for t in common:
        assert ours[t] == pytest.approx(ssm_ttc[t], abs=0.006, rel=1e-3), t
    m = collector.vehicles["fol"]
    assert m.min_ttc_s == pytest.approx(float(attr("minTTC", "value")), abs=0.01)


def test_nominal_and_measured_demand_per_lane(tmp_path: Path) -> None:
    from cvadvisory.sumo.demand import flow_rate_veh_h, measured_per_lane, nominal_per_lane

    lanes = {"W_J1": 2, "E_J3": 2, "N1_J1": 1}
    for density, rate in (("low", 633.0), ("medium", 1267.0), ("high", 1900.0)):
        sc = Scenario.from_sumocfg(corridor_sumocfg(density))
        assert nominal_per_lane(sc.routes, {"cv"}, lanes) == pytest.approx(rate, abs=1.0)
    assert flow_rate_veh_h(ET.fromstring('<flow vehsPerHour="300"/>')) == 300.0
    assert flow_rate_veh_h(ET.fromstring('<flow period="4"/>')) == 900.0
    assert flow_rate_veh_h(ET.fromstring('<flow number="10" begin="0" end="60"/>')) == 600.0
    # trips: no stated rate; measured: 11 departures 6 s apart (10 headways in 60 s) on one
    # 2-lane edge = 300/h/lane
    trips = tmp_path / "t.rou.xml"
    trips.write_text('<routes><trip id="a" type="cv" depart="0" from="W_J1" to="J1_J2"/></routes>')
    assert nominal_per_lane((trips,), {"cv"}, lanes) is None
    deps = [("W_J1", 6.0 * i) for i in range(11)]
    assert measured_per_lane(deps, lanes) == pytest.approx(300.0)

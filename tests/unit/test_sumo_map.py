"""MAP derivation (lane paths upstream) from SUMO nets, and timing plans from programs."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
import sumolib

from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.mapmatch import PreparedMap, match_vehicles
from advisory.messages import BSM, AdvisoryParams
from advisory_cloud.models import intersection_to_item, item_to_intersection
from cvadvisory.sumo.intersections import ProgramPhase, plan_from_phases
from cvadvisory.sumo.maps import (
    DEFAULT_RANGE_M,
    approach_length,
    derive_maps,
    lane_length,
)
from cvadvisory.sumo.mapview import running_programs, scenario_maps, summary
from cvadvisory.sumo.scenario import (
    Scenario,
    builtin_sumocfg,
    ensure_corridor_net,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

from sumo_nets import assert_no_shared_lanes, read_net

PASUBIO = Path(__file__).resolve().parents[2] / ".." / "shared" / "scenarios" / "bologna-pasubio"


def test_corridor_maps() -> None:
    """The reference corridor's MAPs: same approaches, lanes and groups; ~593 m approaches."""
    maps, infos = derive_maps(ensure_corridor_net())
    maps_by = {m.signal_id: m for m in maps}
    assert sorted(maps_by) == ["J1", "J2", "J3"]
    j1 = maps_by["J1"]
    approaches = {a.approach_id: a for a in j1.approaches}
    assert sorted(approaches) == ["J2_J1", "N1_J1", "S1_J1", "W_J1"]
    west = approaches["W_J1"]
    assert west.speed_limit == pytest.approx(15.646)
    assert approaches["N1_J1"].speed_limit == pytest.approx(11.176)
    lanes = {ln.lane_id: ln for ln in west.lanes}
    # right lane: right turn (link 10) + straight (11) -> straight; left lane: 12 (s), 13 (l)
    assert lanes["W_J1_0"].signal_group == "11"
    assert lanes["W_J1_1"].signal_group == "12"
    for ln in west.lanes:
        (x0, _), (x1, _) = ln.polyline[0], ln.polyline[-1]
        assert x0 == pytest.approx(0.0)
        assert 585.0 < x1 < 600.0  # ends at the stop line, before the junction centre at x = 600
        assert ln.speed_limit is None  # the approach's limit
    east = {ln.lane_id: ln for ln in approaches["J2_J1"].lanes}
    assert east["J2_J1_0"].polyline[-1][0] > 600.0  # westbound stop line lies east of J1
    # main-street approaches: the whole block (~593 m), into the previous signal's junction
    for p in infos:
        if p.approach_id.startswith(("N", "S")):
            assert p.length_m == pytest.approx(289.6, abs=0.5) and p.start == "boundary"
        else:
            assert 585.0 <= p.length_m <= DEFAULT_RANGE_M + 1e-6, p
            assert p.lanes == (p.lane_id,)
    assert 585.0 < approach_length(j1) <= 600.0
    assert_no_shared_lanes(infos)


def test_paths_run_upstream_through_unsignalised_junctions(tmp_path: Path) -> None:
    """Arterial K2: the 2 -> 3 lane bay node is crossed; the bay lane's path starts at the split,
    and the lane that also feeds the bay (a lead left phase: another signal) carries the bay's
    movement upstream of the split."""
    net, maps, infos = scenario_maps(
        Scenario.from_sumocfg(builtin_sumocfg("arterial", "low")), tmp_path
    )
    assert sorted(m.signal_id for m in maps) == ["K1", "K2", "K3", "K4", "K5"]
    paths = {p.lane_id: p for p in infos}
    through = paths["B2e_K2_1"]  # fed by K1_B2e_1, which also feeds the left bay B2e_K2_2
    assert through.lanes == ("K1_B2e_1", "B2e_K2_1")
    assert through.start == "signal" and through.length_m > 530.0
    bay = paths["B2e_K2_2"]
    assert bay.lanes == ("B2e_K2_2",) and bay.start == "shared" and bay.signal_group == "13"
    assert paths["B2e_K2_0"].lanes == ("K1_B2e_0", "B2e_K2_0")
    lanes = {ln.lane_id: ln for m in maps for ap in m.approaches for ln in ap.lanes}
    # upstream of the split (B2e_K2's start) the through lane's vehicles may be bound for the bay
    branches = lanes["B2e_K2_1"].branches
    assert [b.groups for b in branches] == [("13",)]
    split = lanes["B2e_K2_1"].polyline[branches[0].node]
    assert math.dist(split, net.getLane("B2e_K2_1").getShape()[0]) < 0.01
    assert "13" not in lanes["B2e_K2_1"].movement_groups and not lanes["B2e_K2_0"].branches
    text = summary(maps, infos, DEFAULT_RANGE_M)
    assert "B2e_K2_1: also groups 13 upstream of 79 m" in text
    k2 = next(m for m in maps if m.signal_id == "K2")  # the cloud reads the branches back
    assert item_to_intersection(intersection_to_item(k2, (), updated_at=0.0))[0] == k2
    assert_no_shared_lanes(infos)
    # polylines are stitched in travel order through every lane of the path and end on the
    # stop line; nothing of the bay node's internal lanes is missing (length adds up)
    k2 = next(m for m in maps if m.signal_id == "K2")
    for ap in k2.approaches:
        for ln in ap.lanes:
            path = paths[ln.lane_id]
            assert lane_length(ln) == pytest.approx(path.length_m)
            points = list(ln.polyline)
            idx = [
                min(range(len(points)), key=lambda i, q=q: math.dist(points[i], q))
                for name in path.lanes
                for q in (net.getLane(name).getShape()[0], net.getLane(name).getShape()[-1])
            ]
            assert idx == sorted(idx) and idx[-1] == len(points) - 1
            assert ln.polyline[-1] == pytest.approx(net.getLane(ln.lane_id).getShape()[-1])
    # Map matching on the derived MAP: a vehicle 300 m along the lane before the bay node (the lane
    # feeding both the through and the bay lane) matches the through path at its path distance.
    k1_b2e_1 = net.getLane("K1_B2e_1")
    x, y = sumolib.geomhelper.positionAtShapeOffset(k1_b2e_1.getShape(), 300.0)
    bsm = BSM(vehicle_id="v", timestamp=1.0, x=x, y=y, speed=15.0, heading_deg=90.0, accel=0.0)
    matched, rejected = match_vehicles(k2, [bsm], AdvisoryParams())
    assert not rejected and matched[0].lane_id == "B2e_K2_1" and matched[0].signal_group == "12"
    expected = sum(net.getLane(x).getLength() for x in (":B2e_0_1", "B2e_K2_1"))
    expected += k1_b2e_1.getLength() - 300.0
    assert matched[0].distance == pytest.approx(expected, abs=2.0)
    # ... and inside the bay it matches the bay lane (left turn group).
    bx, by = sumolib.geomhelper.positionAtShapeOffset(net.getLane("B2e_K2_2").getShape(), 40.0)
    bay_bsm = bsm.model_copy(update={"x": bx, "y": by})
    matched, _ = match_vehicles(k2, [bay_bsm], AdvisoryParams())
    assert matched[0].lane_id == "B2e_K2_2" and matched[0].signal_group == "13"


def test_range_cuts_paths() -> None:
    maps, infos = derive_maps(ensure_corridor_net(), advisory_range_m=250.0)
    assert all(p.length_m <= 250.0 + 1e-6 for p in infos)
    main = [p for p in infos if not p.approach_id.startswith(("N", "S"))]
    assert main and all(p.start == "range" and p.length_m == pytest.approx(250.0) for p in main)
    assert max(approach_length(m) for m in maps) == pytest.approx(250.0)
    with pytest.raises(ValueError):
        derive_maps(ensure_corridor_net(), advisory_range_m=0.0)


def test_lane_speed_limit_is_optional_and_validated() -> None:
    lane = Lane(lane_id="l", signal_group="1", polyline=((0.0, 0.0), (10.0, 0.0)))
    assert lane.speed_limit is None and lane.merge_nodes == ()
    three = ((0.0, 0.0), (4.0, 0.0), (10.0, 0.0))
    assert Lane(lane_id="l", signal_group="1", polyline=three, merge_nodes=(1,)).merge_nodes == (1,)
    for bad in [(0,), (2,), (1, 1)]:  # the first node, the stop line, not increasing
        with pytest.raises(ValueError):
            Lane(lane_id="l", signal_group="1", polyline=three, merge_nodes=bad)
    with pytest.raises(ValueError):
        Lane(lane_id="l", signal_group="1", polyline=((0.0, 0.0), (1.0, 0.0)), speed_limit=0.0)
    imap = IntersectionMap(
        signal_id="s",
        approaches=(Approach(approach_id="a", speed_limit=20.0, lanes=(lane,)),),
    )
    assert PreparedMap(imap).lanes[0].speed_limit == 20.0


@pytest.fixture(scope="module")
def pasubio(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[sumolib.net.Net, dict[str, set[str]]]:
    if not (PASUBIO / "run.sumocfg").exists():
        pytest.skip("../shared/scenarios/bologna-pasubio is absent")
    sc = Scenario.from_sumocfg(PASUBIO / "run.sumocfg")
    programs = running_programs(sc, tmp_path_factory.mktemp("pasubio"))
    return read_net(sc.net), {sid: set(p.groups) for sid, p in programs.items()}


def test_pasubio_maps(pasubio: tuple[sumolib.net.Net, dict[str, set[str]]]) -> None:
    """Bologna: every signal mapped, paths reach the range or the previous signal."""
    net, usable = pasubio
    maps, infos = derive_maps(net, usable)
    assert sorted(m.signal_id for m in maps) == sorted(usable) and len(maps) == 8
    assert_no_shared_lanes(infos)
    on_path = {lane for p in infos for lane in p.lanes}
    for p in infos:
        assert p.signal_group in usable[p.signal_id]  # a group the running program shows green
        assert p.length_m >= 30.0, p  # no 0.2 m approaches
        first = net.getLane(p.lanes[0])
        incoming = [
            c
            for conns in first.getEdge().getIncoming().values()
            for c in conns
            if c.getToLane() == first
            and not c.getFromLane().getID().startswith(":")
            and c.getDirection() != "t"
        ]
        if p.start == "range":
            assert p.length_m == pytest.approx(DEFAULT_RANGE_M)
        elif p.start == "signal":  # the previous signal's junction
            assert any(c.getTLSID() for c in incoming)
        elif p.start == "boundary":
            assert not incoming
        else:  # shared: every unsignalised predecessor lies on another path
            assert p.start == "shared" and incoming
            assert all(c.getFromLane().getID() in on_path for c in incoming if not c.getTLSID())
    # the 0.2 m stub before signal 218 gets the approach behind it
    stub = [p for p in infos if p.approach_id == "2[1][1][0]"]
    assert stub and all(p.length_m > 400.0 and len(p.lanes) >= 3 for p in stub)
    # per signal, the longest approach path is hundreds of metres where the net has them
    longest = {m.signal_id: approach_length(m) for m in maps}
    assert min(longest.values()) > 200.0
    text = summary(maps, infos, DEFAULT_RANGE_M)
    assert text.startswith("8 signals") and "signal 218:" in text


def test_corridor_plan() -> None:
    main, side = "rrrGGGgrrrGGGg", "GGgrrrrGGgrrrr"
    phases = [
        ProgramPhase(main, 50, 50, 50),
        ProgramPhase("rrryyyyrrryyyy", 4, 4, 4),
        ProgramPhase("r" * 14, 2, 2, 2),
        ProgramPhase(side, 28, 28, 28),
        ProgramPhase("yyyrrrryyyrrrr", 4, 4, 4),
        ProgramPhase("r" * 14, 2, 2, 2),
    ]
    plan = plan_from_phases(phases)
    assert len(plan) == 2
    assert (plan[0].green_s, plan[0].yellow_s, plan[0].all_red_s) == (50, 4, 2)
    assert (plan[1].green_s, plan[1].yellow_s, plan[1].all_red_s) == (28, 4, 2)
    assert set(plan[0].green_groups) == {"3", "4", "5", "6", "10", "11", "12", "13"}
    assert set(plan[1].green_groups) == {"0", "1", "2", "7", "8", "9"}
    # a program that starts in yellow is rotated to start at its first green
    rotated = plan_from_phases(phases[1:] + phases[:1])
    assert [p.green_s for p in rotated] == [28, 50]
    assert [p.yellow_s + p.all_red_s for p in rotated] == [6, 6]


def test_plan_needs_a_green() -> None:
    with pytest.raises(ValueError):
        plan_from_phases([ProgramPhase("rr", 10, 10, 10)])


def test_map_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cvadvisory.cli import main

    assert main(["map", "--scenario", "grid", "--density", "low", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("12 signals, advisory range 600 m") and "signal G11:" in text
    assert "11.2 m/s (25 mph)" in text
    assert (tmp_path / "map.png").stat().st_size > 10_000
    raw = json.loads((tmp_path / "maps.json").read_text())
    maps = [IntersectionMap.model_validate(m) for m in raw]
    assert len(maps) == 12
    with (tmp_path / "paths.csv").open() as fh:
        assert len(fh.readlines()) == 1 + sum(len(a.lanes) for m in maps for a in m.approaches)

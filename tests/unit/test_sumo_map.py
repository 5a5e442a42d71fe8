"""MAP derivation (lane paths upstream) from SUMO nets, and timing plans from programs."""

from __future__ import annotations

import json
import math
import subprocess
import xml.etree.ElementTree as ET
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
    PathInfo,
    approach_length,
    derive_maps,
    lane_length,
    maps_from_net,
)
from cvadvisory.sumo.mapview import running_programs, scenario_maps, summary
from cvadvisory.sumo.scenario import (
    SCENARIOS_DIR,
    Scenario,
    builtin_sumocfg,
    ensure_corridor_net,
)

PASUBIO = Path(__file__).resolve().parents[2] / ".." / "shared" / "scenarios" / "bologna-pasubio"


def _net(path: Path) -> sumolib.net.Net:
    return sumolib.net.readNet(str(path), withInternal=True)


def _no_shared_lanes(infos: list[PathInfo]) -> None:
    owner: dict[str, str] = {}
    for p in infos:
        for lane in p.lanes:
            assert lane not in owner, f"{lane} on the paths of {owner[lane]} and {p.lane_id}"
            owner[lane] = p.lane_id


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
    _no_shared_lanes(infos)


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
    _no_shared_lanes(infos)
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


def _two_speed_net(tmp_path: Path, side_road: bool = False) -> Path:
    """Stop-line edge A_J (2 lanes, 13.9 m/s) behind U_A whose left lane is signed 8 m/s;
    with `side_road`, S_A joins at A (an unsignalised junction inside the MAP lanes)."""
    side_node = '<node id="S" x="300" y="-200"/>' if side_road else ""
    side_edge = '<edge id="S_A" from="S" to="A" numLanes="1" speed="8.0"/>' if side_road else ""
    (tmp_path / "n.nod.xml").write_text(
        '<nodes><node id="U" x="0" y="0"/><node id="A" x="300" y="0" type="priority"/>'
        f'<node id="J" x="500" y="0" type="traffic_light"/><node id="E" x="700" y="0"/>{side_node}'
        "</nodes>"
    )
    (tmp_path / "n.edg.xml").write_text(
        '<edges><edge id="U_A" from="U" to="A" numLanes="2" speed="13.9">'
        '<lane index="1" speed="8.0"/></edge>'
        '<edge id="A_J" from="A" to="J" numLanes="2" speed="13.9"/>'
        f'<edge id="J_E" from="J" to="E" numLanes="2" speed="13.9"/>{side_edge}</edges>'
    )
    net = tmp_path / "n.net.xml"
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", "n.nod.xml", "-e", "n.edg.xml", "-o", net.name,
         "--no-turnarounds", "true"],
        cwd=tmp_path, check=True, capture_output=True,
    )  # fmt: skip
    return net


def test_per_lane_speed_limits(tmp_path: Path) -> None:
    """A path's limit is its slowest lane; lanes below the approach's limit carry their own."""
    (imap,) = maps_from_net(_two_speed_net(tmp_path))
    (approach,) = imap.approaches
    assert approach.approach_id == "A_J" and approach.speed_limit == pytest.approx(13.9)
    lanes = {ln.lane_id: ln for ln in approach.lanes}
    assert lanes["A_J_0"].speed_limit is None
    assert lanes["A_J_1"].speed_limit == pytest.approx(8.0)
    infos = PreparedMap(imap).lanes
    assert {li.lane_id: li.speed_limit for li in infos} == {"A_J_0": 13.9, "A_J_1": 8.0}
    # A joins two edges of one road: no junction inside the lanes, the upstream end is the
    # only entry
    assert all(ln.merge_nodes == () for ln in approach.lanes)
    assert all(li.entries == (pytest.approx(li.length),) for li in infos)


def test_junctions_inside_a_map_lane_are_merge_nodes(tmp_path: Path) -> None:
    """Where a side road joins the path (node A), the MAP marks A's downstream end."""
    net_path = _two_speed_net(tmp_path, side_road=True)
    net = _net(net_path)
    (imap,) = maps_from_net(net)
    (approach,) = imap.approaches
    for ln, li in zip(approach.lanes, PreparedMap(imap).lanes, strict=True):
        (node,) = ln.merge_nodes
        assert ln.polyline[node] == pytest.approx(net.getLane(ln.lane_id).getShape()[0])
        assert li.entries == (
            pytest.approx(li.length),
            pytest.approx(net.getLane(ln.lane_id).getLength(), abs=0.5),
        )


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
    return _net(sc.net), {sid: set(p.groups) for sid, p in programs.items()}


def test_pasubio_maps(pasubio: tuple[sumolib.net.Net, dict[str, set[str]]]) -> None:
    """Bologna: every signal mapped, paths reach the range or the previous signal."""
    net, usable = pasubio
    maps, infos = derive_maps(net, usable)
    assert sorted(m.signal_id for m in maps) == sorted(usable) and len(maps) == 8
    _no_shared_lanes(infos)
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


def test_a_lanes_other_connections_are_its_movement_groups(tmp_path: Path) -> None:
    """One lane turning right, going through and turning left at a signal: its group is the
    through link's, the turns' links are its movement groups (J2735 connectsTo)."""
    (tmp_path / "t.nod.xml").write_text(
        '<nodes><node id="W" x="0" y="0"/><node id="J" x="300" y="0" type="traffic_light"/>'
        '<node id="E" x="600" y="0"/><node id="N" x="300" y="300"/>'
        '<node id="S" x="300" y="-300"/></nodes>'
    )
    (tmp_path / "t.edg.xml").write_text(
        "<edges>"
        + "".join(f'<edge id="{a}_{b}" from="{a}" to="{b}" numLanes="1" speed="13.9"/>'
                  for a, b in [("W", "J"), ("J", "E"), ("J", "N"), ("J", "S")])
        + "</edges>"
    )  # fmt: skip
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", "t.nod.xml", "-e", "t.edg.xml", "-o",
         "t.net.xml", "--no-turnarounds", "true"],
        cwd=tmp_path, check=True, capture_output=True,
    )  # fmt: skip
    net = _net(tmp_path / "t.net.xml")
    (imap,) = maps_from_net(net)
    (lane,) = imap.approaches[0].lanes
    links = {c.getDirection(): str(c.getTLLinkIndex()) for c in net.getLane("W_J_0").getOutgoing()}
    assert set(links) == {"r", "s", "l"}
    assert lane.signal_group == links["s"]
    assert set(lane.movement_groups) == {links["r"], links["l"]}
    assert imap.signal_groups == set(links.values())


def _bay_net(tmp_path: Path, side_road: bool = False) -> sumolib.net.Net:
    """W_B (1 lane) widens at B into B_J: lane 0 turns right (link 0) and goes through (link
    1) at signal J, lane 1 is a left-turn bay (link 2). With `side_road`, Q_B joins at B, so B
    is a junction rather than a node of one road."""
    side = [("Q_B", "B_J", 0, 0)] if side_road else []
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "b.nod.xml").write_text(
        '<nodes><node id="W" x="0" y="0"/><node id="B" x="300" y="0" type="priority"/>'
        '<node id="J" x="400" y="0" type="traffic_light"/><node id="E" x="700" y="0"/>'
        '<node id="N" x="400" y="300"/><node id="S" x="400" y="-300"/>'
        + ('<node id="Q" x="300" y="-300"/>' if side_road else "")
        + "</nodes>"
    )
    (tmp_path / "b.edg.xml").write_text(
        '<edges><edge id="W_B" from="W" to="B" numLanes="1" speed="13.9"/>'
        '<edge id="B_J" from="B" to="J" numLanes="2" speed="13.9"/>'
        + "".join(f'<edge id="J_{b}" from="J" to="{b}" numLanes="1" speed="13.9"/>' for b in "ENS")
        + ('<edge id="Q_B" from="Q" to="B" numLanes="1" speed="13.9"/>' if side_road else "")
        + "</edges>"
    )
    (tmp_path / "b.con.xml").write_text(
        "<connections>"
        + "".join(f'<connection from="{a}" to="{b}" fromLane="{i}" toLane="{j}"/>'
                  for a, b, i, j in [("W_B", "B_J", 0, 0), ("W_B", "B_J", 0, 1),
                                     ("B_J", "J_S", 0, 0), ("B_J", "J_E", 0, 0),
                                     ("B_J", "J_N", 1, 0), *side])
        + "</connections>"
    )  # fmt: skip
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", "b.nod.xml", "-e", "b.edg.xml", "-x",
         "b.con.xml", "-o", "b.net.xml", "--no-turnarounds", "true"],
        cwd=tmp_path, check=True, capture_output=True,
    )  # fmt: skip
    return _net(tmp_path / "b.net.xml")


def test_a_lane_feeding_a_bay_carries_the_bays_movements_upstream(tmp_path: Path) -> None:
    """A lane feeding lanes with different signals (a bay with its own phase) branches: before
    the split its vehicles may head for either (unknown until they pick a lane), past it they
    have chosen. Where the signals agree in every phase it is an ordinary widening."""
    net = _bay_net(tmp_path)
    split = net.getLane("B_J_0").getShape()[0]
    protected_left = ["GGr", "yyr", "rrG", "rry", "rrr"]  # the bay has its own phase
    permitted_left = ["GGG", "yyy", "rrr"]  # one signal for every movement
    for states, bay in [
        (None, [("2",)]),  # no program: different links, different signals
        (protected_left, [("2",)]),
        (permitted_left, []),
    ]:
        maps, infos = derive_maps(net, None, DEFAULT_RANGE_M,
                                  None if states is None else {"J": states})  # fmt: skip
        paths = {p.lane_id: p for p in infos}
        assert paths["B_J_0"].lanes == ("W_B_0", "B_J_0") and paths["B_J_0"].start == "boundary"
        assert paths["B_J_1"].lanes == ("B_J_1",) and paths["B_J_1"].start == "shared"
        _no_shared_lanes(infos)
        lanes = {ln.lane_id: ln for ap in maps[0].approaches for ln in ap.lanes}
        through = lanes["B_J_0"]
        assert through.signal_group == "1" and through.movement_groups == ("0",)  # right turn
        assert [b.groups for b in through.branches] == bay
        assert all(math.dist(through.polyline[b.node], split) < 0.01 for b in through.branches)
        assert maps[0].signal_groups == {"0", "1", "2"}
        assert lanes["B_J_1"].movement_groups == () and lanes["B_J_1"].branches == ()
    # a lane forking at a junction is not a bay: its vehicles may leave on the side road's
    # approach; the path keeps the through lane's groups (the preferred-successor rule)
    maps, _ = derive_maps(_bay_net(tmp_path / "side", side_road=True), None, DEFAULT_RANGE_M,
                          {"J": protected_left})  # fmt: skip
    lanes = {ln.lane_id: ln for ap in maps[0].approaches for ln in ap.lanes}
    assert lanes["B_J_0"].movement_groups == ("0",) and lanes["B_J_0"].branches == ()


def test_nema_signals_are_not_advised(tmp_path: Path) -> None:
    """SUMO's NEMA controller runs ring-and-barrier phases that TraCI's program shows only one by
    one, with no next switch: such a signal gets no SPaT (wrong timing would be wrong advice),
    and the map summary says so; the others are advised as before."""
    from cvadvisory.sumo.mapview import write_map_outputs

    d = SCENARIOS_DIR / "corridor"
    net = tmp_path / "nema.net.xml"
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", str(d / "corridor.nod.xml"), "-e",
         str(d / "corridor.edg.xml"), "--tls.default-type", "NEMA", "--no-turnarounds", "true",
         "--no-warnings", "true", "-o", str(net)],
        check=True,
    )  # fmt: skip
    tll = tmp_path / "j1.add.xml"  # J1 back on the corridor's fixed-time program
    root = ET.parse(d / "corridor.tll.xml").getroot()
    for logic in [e for e in root if e.get("id") != "J1"]:
        root.remove(logic)
    for logic in root:
        logic.set("programID", "fixed")  # loaded last, so the one J1 runs
    tll.write_text(ET.tostring(root, encoding="unicode"))
    sc = Scenario(name="nema", net=net, routes=(), additionals=(tll,))
    text, _ = write_map_outputs(sc, tmp_path / "map")
    assert text.startswith("1 signals")
    assert "signal J2: NEMA controller" in text and "signal J3: NEMA controller" in text
    assert sorted(running_programs(sc, tmp_path / "run")) == ["J1"]


def test_a_loop_of_unsignalised_links_upstream_ends_the_path(tmp_path: Path) -> None:
    """A one-way block upstream of the stop line (A→B→C→D→A, all priority junctions) is a
    loop of unsignalised links: the MAP follows it once and stops (SUMO's game net bs3d
    recursed without end here)."""
    (tmp_path / "r.nod.xml").write_text(
        '<nodes><node id="A" x="0" y="0" type="priority"/><node id="B" x="0" y="100"'
        ' type="priority"/><node id="C" x="-100" y="100" type="priority"/><node id="D"'
        ' x="-100" y="0" type="priority"/><node id="J" x="100" y="0" type="traffic_light"/>'
        '<node id="E" x="300" y="0"/><node id="N" x="100" y="200"/><node id="S" x="100"'
        ' y="-200"/></nodes>'
    )
    ring = ("A_B", "A", "B"), ("B_C", "B", "C"), ("C_D", "C", "D"), ("D_A", "D", "A")
    roads = ("A_J", "A", "J"), ("J_E", "J", "E"), ("N_J", "N", "J"), ("J_S", "J", "S")
    (tmp_path / "r.edg.xml").write_text(
        "<edges>"
        + "".join(
            f'<edge id="{e}" from="{f}" to="{t}" numLanes="1" speed="13.9"/>'
            for e, f, t in ring + roads
        )
        + "</edges>"
    )
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", "r.nod.xml", "-e", "r.edg.xml", "-o",
         "r.net.xml"],
        cwd=tmp_path, check=True, capture_output=True,
    )  # fmt: skip
    net = _net(tmp_path / "r.net.xml")
    maps, infos = derive_maps(net, None, advisory_range_m=1000.0)
    (imap,) = maps
    assert {a.approach_id for a in imap.approaches} == {"A_J", "N_J"}
    (path,) = [p for p in infos if p.lane_id == "A_J_0"]
    assert path.lanes[-1] == "A_J_0" and len(path.lanes) == len(set(path.lanes))
    assert set(path.lanes) <= {"A_J_0", "D_A_0", "C_D_0", "B_C_0", "A_B_0"}
    _no_shared_lanes(infos)


def test_a_signal_whose_id_no_spat_can_carry_is_not_advised(tmp_path: Path) -> None:
    """An old OSM import names a joined junction by all its nodes (here 200 characters; SPaT
    and MAP ids hold at most 128): that signal gets no stream, no MAP and no SPaT, and the map
    summary says why; the others are advised (before: a validation traceback)."""
    from cvadvisory.sumo.mapview import write_map_outputs
    from cvadvisory.sumo.signal_ids import signal_ids

    d = SCENARIOS_DIR / "corridor"
    long_id = "cluster_" + "_".join(f"{n:09d}" for n in range(20))[:192]
    (tmp_path / "c.tll.xml").write_text(
        (d / "corridor.tll.xml").read_text().replace('id="J2"', f'id="{long_id}"')
    )
    (tmp_path / "c.nod.xml").write_text(
        (d / "corridor.nod.xml").read_text().replace('tl="J2"', f'tl="{long_id}"')
    )
    net = tmp_path / "c.net.xml"
    subprocess.run(
        [sumolib.checkBinary("netconvert"), "-n", "c.nod.xml", "-e",
         str(d / "corridor.edg.xml"), "-i", "c.tll.xml", "--no-turnarounds", "true",
         "--no-warnings", "true", "-o", net.name],
        cwd=tmp_path, check=True,
    )  # fmt: skip
    assert len(long_id) == 200 and long_id in {t.getID() for t in _net(net).getTrafficLights()}
    assert signal_ids([net]) == ["J1", "J3"]
    assert [m.signal_id for m in maps_from_net(_net(net))] == ["J1", "J3"]
    sc = Scenario(name="long-id", net=net, routes=(), additionals=())
    text, _ = write_map_outputs(sc, tmp_path / "map")
    assert text.startswith("2 signals")
    assert f"signal {long_id}: its id has 200 characters, a SPaT's at most 128" in text
    assert sorted(running_programs(sc, tmp_path / "run")) == ["J1", "J3"]

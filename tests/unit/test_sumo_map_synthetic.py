"""MAP derivation on small nets built for one case each: per-lane limits, junctions inside
a lane, movement groups, turn bays, and the signals that get no MAP."""

from __future__ import annotations

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import sumolib

from advisory.mapmatch import PreparedMap
from cvadvisory.sumo.maps import (
    DEFAULT_RANGE_M,
    derive_maps,
    maps_from_net,
)
from cvadvisory.sumo.mapview import running_programs
from cvadvisory.sumo.scenario import (
    SCENARIOS_DIR,
    Scenario,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

from sumo_nets import assert_no_shared_lanes, read_net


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
    net = read_net(net_path)
    (imap,) = maps_from_net(net)
    (approach,) = imap.approaches
    for ln, li in zip(approach.lanes, PreparedMap(imap).lanes, strict=True):
        (node,) = ln.merge_nodes
        assert ln.polyline[node] == pytest.approx(net.getLane(ln.lane_id).getShape()[0])
        assert li.entries == (
            pytest.approx(li.length),
            pytest.approx(net.getLane(ln.lane_id).getLength(), abs=0.5),
        )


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
    net = read_net(tmp_path / "t.net.xml")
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
    return read_net(tmp_path / "b.net.xml")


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
        assert_no_shared_lanes(infos)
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
    net = read_net(tmp_path / "r.net.xml")
    maps, infos = derive_maps(net, None, advisory_range_m=1000.0)
    (imap,) = maps
    assert {a.approach_id for a in imap.approaches} == {"A_J", "N_J"}
    (path,) = [p for p in infos if p.lane_id == "A_J_0"]
    assert path.lanes[-1] == "A_J_0" and len(path.lanes) == len(set(path.lanes))
    assert set(path.lanes) <= {"A_J_0", "D_A_0", "C_D_0", "B_C_0", "A_B_0"}
    assert_no_shared_lanes(infos)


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
    assert len(long_id) == 200 and long_id in {t.getID() for t in read_net(net).getTrafficLights()}
    assert signal_ids([net]) == ["J1", "J3"]
    assert [m.signal_id for m in maps_from_net(read_net(net))] == ["J1", "J3"]
    sc = Scenario(name="long-id", net=net, routes=(), additionals=())
    text, _ = write_map_outputs(sc, tmp_path / "map")
    assert text.startswith("2 signals")
    assert f"signal {long_id}: its id has 200 characters, a SPaT's at most 128" in text
    assert sorted(running_programs(sc, tmp_path / "run")) == ["J1", "J3"]

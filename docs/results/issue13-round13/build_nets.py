"""Two corridors nobody tuned on: a 55 mph rural highway with isolated signals, and a 30 mph
downtown main street with short blocks, 60 s cycles and permissive lefts from shared lanes.

Run in an empty folder (it writes rural/ and downtown/, each with its .sumocfg):
    BIN=$(.venv/bin/python -c 'import sumo, os; print(os.path.dirname(sumo.__file__))')/bin
    python build_nets.py "$BIN/netconvert"
Programs are netconvert's own (static, offset 0, greens split evenly); demand is random
(flow probabilities), 0-900 s, every vehicle a CV.
"""

import itertools
import subprocess
import sys
from pathlib import Path

NETCONVERT = sys.argv[1]


def write(p, s):
    Path(p).write_text(s)


def corridor(name, xs, end, side, speed, lanes, cycle, yellow, flows_main, flows_side, left_share):
    d = Path(name)
    d.mkdir(exist_ok=True)
    nodes = [
        '<node id="W" x="0" y="0" type="priority"/>',
        f'<node id="E" x="{end}" y="0" type="priority"/>',
    ]
    for i, x in enumerate(xs, 1):
        nodes += [
            f'<node id="T{i}" x="{x}" y="0" type="traffic_light"/>',
            f'<node id="N{i}" x="{x}" y="{side}" type="priority"/>',
            f'<node id="S{i}" x="{x}" y="{-side}" type="priority"/>',
        ]
    write(d / "net.nod.xml", "<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
    chain = ["W"] + [f"T{i}" for i in range(1, len(xs) + 1)] + ["E"]
    edges = []
    for a, b in itertools.pairwise(chain):
        edges.append(f'<edge id="{a}_{b}" from="{a}" to="{b}" numLanes="{lanes}" speed="{speed}"/>')
        edges.append(f'<edge id="{b}_{a}" from="{b}" to="{a}" numLanes="{lanes}" speed="{speed}"/>')
    for i in range(1, len(xs) + 1):
        for s in ("N", "S"):
            side_speed = f'numLanes="1" speed="{speed * 0.7:.2f}"'
            edges.append(f'<edge id="{s}{i}_T{i}" from="{s}{i}" to="T{i}" {side_speed}/>')
            edges.append(f'<edge id="T{i}_{s}{i}" from="T{i}" to="{s}{i}" {side_speed}/>')
    write(d / "net.edg.xml", "<edges>\n" + "\n".join(edges) + "\n</edges>\n")
    subprocess.run(
        [
            NETCONVERT,
            "-n",
            str(d / "net.nod.xml"),
            "-e",
            str(d / "net.edg.xml"),
            "-o",
            str(d / "net.net.xml"),
            "--no-turnarounds",
            "--tls.cycle.time",
            str(cycle),
            "--tls.yellow.time",
            str(yellow),
            "--tls.left-green.time",
            "0",
            "--no-warnings",
        ],
        check=True,
    )
    n = len(xs)
    eb = " ".join(f"{a}_{b}" for a, b in itertools.pairwise(chain))
    wb = " ".join(f"{b}_{a}" for a, b in reversed(list(itertools.pairwise(chain))))
    vtype = (
        '<vType id="car" vClass="passenger" sigma="0.5" accel="2.6" decel="4.5" length="5"'
        ' minGap="2.5"/>'
    )

    # main: through + a left at every signal; side streets: through
    def flow(fid, vph):
        return (
            f'<flow id="{fid}" type="car" begin="0" end="900" probability="{vph / 3600.0:.5f}"'
            f' route="{fid}" departLane="best" departSpeed="max"/>'
        )

    rs, fs = [], []
    for dirn, chain_e, to_side in (("eb", eb.split(), "N"), ("wb", wb.split(), "S")):
        rs.append(f'<route id="{dirn}" edges="{" ".join(chain_e)}"/>')
        fs.append(("", dirn, flows_main * (1 - left_share * n)))
        for i in range(1, n + 1):
            k = i if dirn == "eb" else n + 1 - i
            node = f"T{k}"
            upto = [
                e
                for e in chain_e[
                    : chain_e.index(next(e for e in chain_e if e.endswith("_" + node))) + 1
                ]
            ]
            rid = f"{dirn}_l{k}"
            rs.append(f'<route id="{rid}" edges="{" ".join(upto)} {node}_{to_side}{k}"/>')
            fs.append(("", rid, flows_main * left_share))
    for i in range(1, n + 1):
        for s, o in (("N", "S"), ("S", "N")):
            rid = f"{s}{i}_thru"
            rs.append(f'<route id="{rid}" edges="{s}{i}_T{i} T{i}_{o}{i}"/>')
            fs.append(("", rid, flows_side))
    xml = (
        "<routes>\n"
        + vtype
        + "\n"
        + "\n".join(rs)
        + "\n"
        + "\n".join(flow(r, v) for _, r, v in fs)
        + "\n</routes>\n"
    )
    write(d / "demand.rou.xml", xml)
    write(
        d / f"{name}.sumocfg",
        """<configuration>
    <input><net-file value="net.net.xml"/><route-files value="demand.rou.xml"/></input>
    <time><begin value="0"/><end value="2400"/><step-length value="0.2"/></time>
    <processing><time-to-teleport value="-1"/></processing>
    <report><no-step-log value="true"/><no-warnings value="true"/></report>
</configuration>
""",
    )


# 55 mph, 2 lanes, isolated signals 1.3-1.7 km apart, 120 s cycles, 5 s yellow; 500 veh/h/lane
corridor("rural", [1000, 2700, 4000], 5000, 500, 24.59, 2, 120, 5, 1000.0, 150.0, 0.04)
# 30 mph main street, 1 lane, 6 signals 180-260 m apart, 60 s cycles, lefts from the shared lane
corridor(
    "downtown", [200, 420, 600, 860, 1060, 1300], 1500, 150, 13.41, 1, 60, 3, 450.0, 120.0, 0.02
)

#!/usr/bin/env bash
# Builds the generated test nets of issue 13's sixth round into DIR (default: .):
# lgrid (grid, left-turn bays with protected left phases), lgrida (the same, actuated),
# lgridi (the same, one phase per approach: saturated), pgrid (the same grid without bays),
# spider (radial city, actuated) and pike (a 50 mph arterial, delay-based signals).
# Run from the repo root with the project's venv: bash docs/results/issue13-round6/build_nets.sh DIR
source "$(dirname "$0")/../net-tools.sh" "${1:-.}"
GRID=(--grid --grid.x-number 5 --grid.y-number 3 --grid.x-length 260 --grid.y-length 200
      --grid.attach-length 250 -L 2 --default.speed 13.89 --tls.guess true --no-turnarounds true)

netgenerate "${GRID[@]}" --turn-lanes 1 --turn-lanes.length 70 -o lgrid.net.xml
netgenerate "${GRID[@]}" --turn-lanes 1 --turn-lanes.length 70 --tls.default-type actuated -o lgrida.net.xml
netgenerate "${GRID[@]}" --turn-lanes 1 --turn-lanes.length 70 --tls.layout incoming -o lgridi.net.xml
netgenerate "${GRID[@]}" -o pgrid.net.xml
netgenerate --spider --spider.arm-number 6 --spider.circle-number 4 --spider.space-radius 180 \
    -L 1 --default.speed 13.89 --default-junction-type traffic_light --tls.default-type actuated \
    --no-turnarounds true -o spider.net.xml
"$ROOT/.venv/bin/python" - <<'PY'
# pike: 7 junctions 450-850 m apart on a 2-lane 50 mph road (J3 unsignalised), 1-lane side streets
xs = [0, 500, 1150, 1600, 2450, 3000, 3700]
nodes = ['<node id="W" x="-600" y="0"/>', f'<node id="E" x="{xs[-1] + 600}" y="0"/>']
edges = []
def road(a, b, lanes, speed, prio):
    for u, v in ((a, b), (b, a)):
        edges.append(f'<edge id="{u}{v}" from="{u}" to="{v}" numLanes="{lanes}" '
                     f'speed="{speed}" priority="{prio}"/>')
for i, x in enumerate(xs):
    kind = "priority" if i == 3 else "traffic_light"
    nodes += [f'<node id="J{i}" x="{x}" y="0" type="{kind}"/>',
              f'<node id="N{i}" x="{x}" y="350"/>', f'<node id="S{i}" x="{x}" y="-350"/>']
    road(f"N{i}", f"J{i}", 1, 13.89, 1)
    road(f"S{i}", f"J{i}", 1, 13.89, 1)
chain = ["W", *[f"J{i}" for i in range(len(xs))], "E"]
for a, b in zip(chain, chain[1:]):
    road(a, b, 2, 22.35, 3)
open("pike.nod.xml", "w").write("<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
open("pike.edg.xml", "w").write("<edges>\n" + "\n".join(edges) + "\n</edges>\n")
PY
netconvert -n pike.nod.xml -e pike.edg.xml --tls.default-type delay_based --no-turnarounds true \
    -o pike.net.xml

$RT -n lgrid.net.xml -r lgrid.rou.xml -o lgrid.trips.xml -e 900 -p 1.3 --seed 4 --fringe-factor 10 --min-distance 700 "${TRIPS[@]}"
$RT -n pgrid.net.xml -r pgrid.rou.xml -o pgrid.trips.xml -e 900 -p 1.3 --seed 4 --fringe-factor 10 --min-distance 700 "${TRIPS[@]}"
$RT -n spider.net.xml -r spider.rou.xml -o spider.trips.xml -e 900 -p 0.9 --seed 3 --fringe-factor 5 --min-distance 700 "${TRIPS[@]}"
$RT -n pike.net.xml -r pike.rou.xml -o pike.trips.xml -e 900 -p 1.2 --seed 5 --fringe-factor 100 --min-distance 2500 "${TRIPS[@]}"
for n in lgrid lgrida lgridi pgrid spider pike; do
r=$n; case $n in lgrid?) r=lgrid;; esac  # the bay grids share lgrid's demand
cat > $n.sumocfg <<CFG
<configuration>
  <input><net-file value="$n.net.xml"/><route-files value="$r.rou.xml"/></input>
  <time><begin value="0"/><end value="1800"/><step-length value="0.2"/></time>
  <processing><time-to-teleport value="300"/></processing>
  <report><no-step-log value="true"/><no-warnings value="true"/></report>
</configuration>
CFG
done

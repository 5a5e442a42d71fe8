#!/usr/bin/env bash
# Builds round 8's unseen-feature test nets into DIR (default: .), features no earlier net had:
# pedgrid  (grid with sidewalks, signalised pedestrian crossings, pedestrians and 10 % bicycles),
# lhgrid   (left-hand traffic, turn bays with protected right-turn phases, 15 % trucks and buses),
# boulevard (a divided 45 mph road whose twin junctions are joined into one signal each, as
#            OSM imports build them, 100 s cycles; its queues spill over the 24 m median links),
# boulevardlo (the same road at about half the demand).
# Run from the repo root with the project's venv: bash docs/results/issue13-round8/build_nets.sh DIR
source "$(dirname "$0")/../net-tools.sh" "${1:-.}"
GRID=(--grid --grid.x-number 5 --grid.y-number 3 --grid.x-length 240 --grid.y-length 200
      --grid.attach-length 250 -L 2 --default.speed 13.89 --tls.guess true --no-turnarounds true)

netgenerate "${GRID[@]}" --sidewalks.guess true --crossings.guess true -o pedgrid.net.xml
netgenerate "${GRID[@]}" --lefthand true --turn-lanes 1 --turn-lanes.length 70 -o lhgrid.net.xml

"$ROOT/.venv/bin/python" - <<'PY'
# boulevard: a 2+2-lane divided road (carriageways 24 m apart, 20.1 m/s) crossed by 1-lane side
# streets at 5 places 350-700 m apart; each crossing is two junctions (one per carriageway)
xs = [0, 450, 800, 1500, 2050]
nodes = ['<node id="Wn" x="-600" y="12"/>', '<node id="Ws" x="-600" y="-12"/>',
         f'<node id="En" x="{xs[-1] + 600}" y="12"/>', f'<node id="Es" x="{xs[-1] + 600}" y="-12"/>']
edges = []
def edge(u, v, lanes, speed, prio):
    edges.append(f'<edge id="{u}_{v}" from="{u}" to="{v}" numLanes="{lanes}" speed="{speed}" '
                 f'priority="{prio}"/>')
for i, x in enumerate(xs):
    nodes += [f'<node id="A{i}" x="{x}" y="12" type="traffic_light"/>',
              f'<node id="B{i}" x="{x}" y="-12" type="traffic_light"/>',
              f'<node id="N{i}" x="{x}" y="330"/>', f'<node id="S{i}" x="{x}" y="-330"/>']
    for u, v in ((f"N{i}", f"A{i}"), (f"A{i}", f"N{i}"), (f"S{i}", f"B{i}"), (f"B{i}", f"S{i}"),
                 (f"A{i}", f"B{i}"), (f"B{i}", f"A{i}")):
        edge(u, v, 1, 13.89, 1)
north = ["En", *[f"A{i}" for i in reversed(range(len(xs)))], "Wn"]  # westbound carriageway
south = ["Ws", *[f"B{i}" for i in range(len(xs))], "Es"]  # eastbound carriageway
for chain in (north, south):
    for u, v in zip(chain, chain[1:]):
        edge(u, v, 2, 20.12, 3)
open("boulevard.nod.xml", "w").write("<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
open("boulevard.edg.xml", "w").write("<edges>\n" + "\n".join(edges) + "\n</edges>\n")
PY
netconvert -n boulevard.nod.xml -e boulevard.edg.xml --tls.join true --tls.join-dist 30 \
    --tls.cycle.time 100 --no-turnarounds true -o boulevard.net.xml

$RT -n pedgrid.net.xml -r pedgrid.rou.xml -o pedgrid.trips.xml -e 900 -p 1.3 --seed 6 --fringe-factor 10 --min-distance 700 "${TRIPS[@]}" \
    --vehicle-class passenger
$RT -n pedgrid.net.xml -r pedgrid.bike.rou.xml -o pedgrid.btrips.xml -e 900 -p 12 --seed 7 --fringe-factor 10 --min-distance 500 \
    --vehicle-class bicycle --prefix bike --validate
$RT -n pedgrid.net.xml -r pedgrid.ped.rou.xml -o pedgrid.ptrips.xml -e 900 -p 3 --seed 8 --pedestrians --max-distance 800 \
    --prefix ped
# left-hand grid: 85 % cars, 10 % trucks, 5 % buses
cat > lhgrid.vtypes.xml <<'XML'
<additional>
  <vTypeDistribution id="mix">
    <vType id="car" vClass="passenger" probability="0.85"/>
    <vType id="truck" vClass="truck" length="12" maxSpeed="25" accel="1.0" decel="3.5" probability="0.10"/>
    <vType id="bus" vClass="bus" length="12" accel="1.2" decel="4" probability="0.05"/>
  </vTypeDistribution>
</additional>
XML
$RT -n lhgrid.net.xml -r lhgrid.rou.xml -o lhgrid.trips.xml -e 900 -p 1.3 --seed 9 --fringe-factor 10 --min-distance 700 \
    --validate --trip-attributes 'type="mix" departLane="best" departSpeed="max"' --additional-file lhgrid.vtypes.xml
$RT -n boulevard.net.xml -r boulevard.rou.xml -o boulevard.trips.xml -e 900 -p 1.1 --seed 10 --fringe-factor 60 --min-distance 1500 "${TRIPS[@]}"
# the same road at about half the demand: boulevard's queues spill over the 24 m median links
$RT -n boulevard.net.xml -r boulevardlo.rou.xml -o boulevardlo.trips.xml -e 900 -p 2.0 --seed 10 --fringe-factor 60 --min-distance 1500 "${TRIPS[@]}"
cfg() {  # name net routes [additional]
local add=""
[ -n "${4:-}" ] && add="<additional-files value=\"$4\"/>"
cat > $1.sumocfg <<CFG
<configuration>
  <input><net-file value="$2"/><route-files value="$3"/>$add</input>
  <time><begin value="0"/><end value="1800"/><step-length value="0.2"/></time>
  <processing><time-to-teleport value="300"/></processing>
  <report><no-step-log value="true"/><no-warnings value="true"/></report>
</configuration>
CFG
}
cfg pedgrid pedgrid.net.xml pedgrid.rou.xml,pedgrid.bike.rou.xml,pedgrid.ped.rou.xml
cfg lhgrid lhgrid.net.xml lhgrid.rou.xml  # the routes carry the vTypes
cfg boulevard boulevard.net.xml boulevard.rou.xml
cfg boulevardlo boulevard.net.xml boulevardlo.rou.xml

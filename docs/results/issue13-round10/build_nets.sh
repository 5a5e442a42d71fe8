#!/usr/bin/env bash
# Copies round 10's scenarios from SUMO's own tools (the eclipse-sumo wheel) into DIR (default .):
# nets and demand nobody here built or tuned on.
# - fokr_bs_demo: DLR's research intersection in Braunschweig (Forschungskreuzung), its real
#   signal plan, one hour of counted demand (15:00-16:00), pedestrians and bicycles.
# - fkk_real: Ingolstadt (game scenario fkk_in) with the net's real programs, not the game's
#   hand-switched one; grid6: the game's 6-signal grid with its own programs.
# - gamecorridor, bs3d_tls, cross_net: the game's corridor, Braunschweig and crossing, whose
#   programs are placeholders switched by the player (10000 s phases): rebuilt by netconvert
#   --tls.rebuild (90 s, offsets 0), or (cross_net) the net's own 90 s program.
# - drtcity: the OSM city of the DRT game scenario (21 signals, actuated), with 1200 random car
#   trips in 1800 s instead of its taxi rides.
# Run from the repo root with the project's venv: bash docs/results/issue13-round10/build_nets.sh DIR
source "$(dirname "$0")/../net-tools.sh" "${1:-.}"
G=$SUMO_HOME/tools/game
for d in corridor bs3d grid6 fokr_bs_demo cross fkk_in DRT; do rm -rf "$d"; cp -r "$G/$d" .; done
netconvert -s corridor/corridor.net.xml --tls.rebuild -o corridor/corridor_tls.net.xml
netconvert -s bs3d/bs.net.xml --tls.rebuild -o bs3d/bs_tls.net.xml
$RT -n DRT/osm.net.xml -o DRT/cars.trips.xml -r DRT/cars.rou.xml -b 0 -e 1800 -p 1.5 \
    --fringe-factor 10 --min-distance 500 --seed 7 --validate --vehicle-class passenger
# The game's configurations without its outputs (input_additional.add.xml) and GUI settings.
cfg() {  # cfg NAME SOURCE_CFG SED_SCRIPT
    sed -e 's/input_additional.add.xml,\?//; s/,"/"/' -e '/gui_only/,/\/gui_only/d' -e "$3" \
        "$G/$2.sumocfg" > "$1.sumocfg"
}
cfg gamecorridor corridor 's#corridor/corridor.net.xml#corridor/corridor_tls.net.xml#'
cfg bs3d_tls bs3d 's#bs3d/bs.net.xml#bs3d/bs_tls.net.xml#'
cfg cross_net cross 's#cross/cross.tls.add.xml##'
cfg fkk_real fkk_in 's#fkk_in/fkk_in.tls.add.xml##'
cfg grid6 grid6 ''
cfg fokr_bs_demo fokr_bs_demo ''
cat > drtcity.sumocfg <<CFG
<configuration>
  <input><net-file value="DRT/osm.net.xml"/><route-files value="DRT/cars.rou.xml"/></input>
  <time><begin value="0"/><end value="2400"/></time>
</configuration>
CFG

#!/usr/bin/env bash
# Builds round 9's random city into DIR (default: .): randnet (netgenerate --rand: 120 nodes, 85
# signals, 1-2 lanes per edge at random, random priorities, irregular angles and lengths 180-450 m;
# 750 random trips in 900 s) and randnet7 (the same trips shifted to 7:00, begin 25200 s).
# Run from the repo root with the project's venv: bash docs/results/issue13-round9/build_nets.sh DIR
source "$(dirname "$0")/../net-tools.sh" "${1:-.}"
netgenerate --rand --rand.iterations 120 --rand.min-distance 180 --rand.max-distance 450 \
    --rand.min-angle 40 --rand.connectivity 0.9 --rand.neighbor-dist5 3 --rand.neighbor-dist6 0.5 \
    -L 2 --random-lanenumber --random-priority --default.speed 13.89 --tls.guess true \
    --tls.guess.threshold 40 --no-turnarounds true --seed 11 -o randnet.net.xml
$RT -n randnet.net.xml -r randnet.rou.xml -o randnet.trips.xml -e 900 -p 1.2 --seed 12 --fringe-factor 5 --min-distance 900 "${TRIPS[@]}"
$RT -n randnet.net.xml -r randnet7.rou.xml -o randnet7.trips.xml -b 25200 -e 26100 -p 1.2 --seed 12 --fringe-factor 5 --min-distance 900 "${TRIPS[@]}"
for n in randnet randnet7; do
b=0; e=1800; [ $n = randnet7 ] && b=25200 && e=27000
cat > $n.sumocfg <<CFG
<configuration>
  <input><net-file value="randnet.net.xml"/><route-files value="$n.rou.xml"/></input>
  <time><begin value="$b"/><end value="$e"/><step-length value="0.2"/></time>
  <processing><time-to-teleport value="300"/></processing>
  <report><no-step-log value="true"/><no-warnings value="true"/></report>
</configuration>
CFG
done

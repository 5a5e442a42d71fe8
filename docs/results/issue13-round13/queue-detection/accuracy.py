"""Accuracy of hidden_queue against the truth, no advice, 50 % connected."""

import collections
import random
import sys

import libsumo
import sumolib

from advisory.mapmatch import PreparedMap
from advisory.messages import AdvisoryParams
from advisory.platoons import hidden_queue
from cvadvisory.sumo.maps import maps_for_programs
from cvadvisory.sumo.programs import read_programs
from cvadvisory.sumo.queues import QueueDetection
from cvadvisory.sumo.scenario import builtin_sumocfg
from cvadvisory.sumo.v2x import build_bsm

scen, dens, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
cfg = builtin_sumocfg(scen, dens)
libsumo.start(
    ["sumo", "-c", str(cfg), "--seed", str(seed), "--step-length", "0.2", "--no-step-log", "true"]
)
net_file = next(w for w in cfg.read_text().split('"') if w.endswith(".net.xml"))
net = sumolib.net.readNet(str(cfg.parent / net_file), withInternal=True)
programs = read_programs(libsumo)
maps, paths = maps_for_programs(net, programs)
det = QueueDetection(libsumo.lane, libsumo.vehicle, maps, paths, 200.0)
pms = {m.signal_id: PreparedMap(m) for m in maps}
P = AdvisoryParams()


def conn(v):
    return random.Random(f"{seed}:{v}:penetration").random() < 0.5


err = collections.Counter()
n = 0
tot_true = tot_est = 0
for step in range(int(900 / 0.2)):
    libsumo.simulationStep()
    if step % 5:
        continue
    ids = libsumo.vehicle.getIDList()
    meas = det.measure(0.0)
    for sid, pm in pms.items():
        bsms = [
            build_bsm(
                v,
                0.0,
                libsumo.vehicle.getPosition(v),
                libsumo.vehicle.getSpeed(v),
                libsumo.vehicle.getAngle(v),
                libsumo.vehicle.getAcceleration(v),
                libsumo.vehicle.getLength(v),
            )
            for v in ids
        ]
        matched, _ = pm.match(bsms, P)
        by = collections.defaultdict(list)
        for m in matched:
            by[m.lane_id].append(m)
        for lane, q in meas[sid].items():
            vs = by[lane]
            cvs = [m for m in vs if m.vehicle_id.startswith("cv") and conn(m.vehicle_id)]
            est = len(hidden_queue(q, cvs, P))
            true = sum(
                1
                for m in vs
                if m.distance < q and not (m.vehicle_id.startswith("cv") and conn(m.vehicle_id))
            )
            err[est - true] += 1
            n += 1
            tot_true += true
            tot_est += est
print(scen, dens, seed, "lane-ticks", n, "true", tot_true, "est", tot_est)
print(sorted(err.items()))

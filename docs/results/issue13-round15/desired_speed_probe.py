"""Diagnosis, not the testbed: one tune_direct run whose CVs take an advisory as their desired
speed instead of following a TraCI speed command.

The driver applies an advisory with slowDown (speed mode bit 6 set while it exceeds the
driver's own desired speed), so SUMO's car following stays in force but its lane-change model's
speed adjustments (making room for a merging vehicle) do not. Here the same calls are patched:
a restriction becomes the vehicle's maxSpeed and a speed-up above the driver's own desired
speed its speed factor, so every other part of SUMO's driver model stays in force. tripinfo's
timeLoss then measures against the raised speed factor, so only stopped delay and travel time
compare. Each invocation runs one controller in a fresh process (libsumo keeps state between
runs in one process):

    .venv/bin/python docs/results/issue13-round15/desired_speed_probe.py \
        SCENARIO SEED GROUP CONTROLLER

SCENARIO is a built-in (corridor, arterial, grid, actuated; GROUP its density, CV type `cv`)
or a .sumocfg (GROUP `custom`, every vType a CV; END=900 in the environment ends it at 900 s).
Prints one JSON line: the run's per-CV means (stopped delay, travel time, time loss, TIT, fuel).
"""

import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "scripts"))
import libsumo as ls
import tune_direct as td

import cvadvisory.sumo.vehicles as vehicles
from advisory.messages import AdvisoryParams
from cvadvisory.sumo.scenario import BUILTIN_SCENARIOS, builtin_sumocfg

veh = ls.vehicle
own_max: dict[str, float] = {}
own_factor: dict[str, float] = {}


def as_max_speed(vid: str, speed: float, *_: float) -> None:
    """slowDown / setSpeed: the advisory caps the desired speed; -1 restores the driver's."""
    if speed < 0:
        if vid in own_max:
            veh.setMaxSpeed(vid, own_max.pop(vid))
        return
    own_max.setdefault(vid, veh.getMaxSpeed(vid))
    veh.setMaxSpeed(vid, max(0.1, speed))


def lane_limit(vid: str) -> float:
    lane = veh.getLaneID(vid)
    if lane and not lane.startswith(":"):
        return float(ls.lane.getMaxSpeed(lane))
    return float(veh.getAllowedSpeed(vid))


def allow(self: vehicles.SpeedUp, vid: str, speed: float) -> None:
    """A speed-up above the driver's own desired speed raises its speed factor instead."""
    factor = own_factor.get(vid, veh.getSpeedFactor(vid))
    if speed >= 0 and speed > lane_limit(vid) * factor + 1e-6:
        own_factor.setdefault(vid, factor)
        veh.setSpeedFactor(vid, speed / lane_limit(vid))
    elif vid in own_factor:
        veh.setSpeedFactor(vid, own_factor.pop(vid))


def desired(self: vehicles.SpeedUp, vid: str) -> float:
    return lane_limit(vid) * own_factor.get(vid, veh.getSpeedFactor(vid))


def main() -> None:
    scenario, seed, group, controller = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    veh.slowDown = as_max_speed
    veh.setSpeed = as_max_speed
    vehicles.SpeedUp.allow = allow  # type: ignore[method-assign]
    vehicles.SpeedUp.desired = desired  # type: ignore[method-assign]
    if scenario in BUILTIN_SCENARIOS:
        name, cfg, cv_types = scenario, str(builtin_sumocfg(scenario, group)), "cv"
    else:
        name, cfg, cv_types = Path(scenario).stem, scenario, None
    end = float(os.environ["END"]) if os.environ.get("END") else None
    out = tempfile.mkdtemp(prefix="desired-speed-")
    job = (name, group, cfg, seed, controller, out, AdvisoryParams().model_dump_json(), cv_types,
           None, end, True, None, "slowdown", True, (), False, False, 1.0, False)  # fmt: skip
    means = td.one(job)[4]
    print(json.dumps({"scenario": name, "group": group, "seed": seed,
                      "controller": controller, "means": means}))  # fmt: skip


if __name__ == "__main__":
    main()

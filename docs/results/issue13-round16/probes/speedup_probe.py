"""Diagnosis on main 106f3d3 (round 15's driver), not the testbed: one tune_direct run of the
`cloud` controller with the way a CV follows a speed-up patched, in one fresh process:

    .venv/bin/python speedup_probe.py VARIANT SCENARIO SEED GROUP cloud   (from the repo root)

VARIANT:
- `fixdesired`: round 15's driver with only SpeedUp.desired fixed (getAllowedSpeed, which
  already includes the speed factor, instead of getAllowedSpeed x the factor);
- `hybrid`: a speed-up above the driver's own desired speed raises its speed factor to the
  advised speed, with no TraCI command; restrictions stay slowDown commands; the driver keeps
  dawdling;
- `hybrid0`: the same, with the driver's imperfection (sigma) 0 while its factor is raised;
- `hybrid0r`: the same, the desired speed raised towards the advised one by a third of the
  remaining gap per tick (the 3 s horizon of slowDown's ramp), from the larger of its speed and
  its own desired speed (what round 16 ships).

In the hybrids SpeedUp.desired is the driver's own desired speed (lane limit x own factor), and
tripinfo's timeLoss counts against the raised factor (round 16's driver corrects it), so compare
stopped delay, travel time and fuel. SCENARIO is a built-in (corridor, arterial, grid,
actuated; GROUP its density) or a .sumocfg (GROUP `custom`; END=900 in the environment ends it
at 900 s). Prints one JSON line: the run's per-CV means (stopped delay, travel time, time
loss, TIT, fuel).
"""

import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path.cwd() / "scripts"))
import libsumo as ls
import tune_direct as td

import cvadvisory.sumo.vehicles as vehicles
from advisory.messages import AdvisoryParams
from cvadvisory.sumo.scenario import BUILTIN_SCENARIOS, builtin_sumocfg

VARIANTS = ("fixdesired", "hybrid", "hybrid0", "hybrid0r")
veh = ls.vehicle
own_factor: dict[str, float] = {}
own_sigma: dict[str, float] = {}
no_dawdle = ramped = False


def lane_limit(vid: str) -> float:
    lane = veh.getLaneID(vid)
    if lane and not lane.startswith(":"):
        return float(ls.lane.getMaxSpeed(lane))
    return float(veh.getAllowedSpeed(vid))


def allow(self: vehicles.SpeedUp, vid: str, speed: float) -> None:
    """A speed-up above the driver's own desired speed raises its speed factor instead."""
    factor = own_factor.get(vid, veh.getSpeedFactor(vid))
    if speed >= 0 and speed > lane_limit(vid) * factor + 1e-6:
        if no_dawdle and vid not in own_factor:
            own_sigma[vid] = veh.getImperfection(vid)
            veh.setImperfection(vid, 0.0)
        own_factor.setdefault(vid, factor)
        target = speed
        if ramped:
            v = veh.getSpeed(vid)
            target = min(speed, max(v, lane_limit(vid) * own_factor[vid]) + (speed - v) / 3.0)
        veh.setSpeedFactor(vid, target / lane_limit(vid))
    elif vid in own_factor:
        veh.setSpeedFactor(vid, own_factor.pop(vid))
        if no_dawdle:
            veh.setImperfection(vid, own_sigma.pop(vid))


def desired(self: vehicles.SpeedUp, vid: str) -> float:
    return lane_limit(vid) * own_factor.get(vid, veh.getSpeedFactor(vid))


def fixed_desired(self: vehicles.SpeedUp, vid: str) -> float:
    return float(veh.getAllowedSpeed(vid))


def patch_hybrid() -> None:
    orig_slow, orig_set = veh.slowDown, veh.setSpeed

    def slow(vid: str, speed: float, dur: float) -> None:
        # a speed-up (the factor raised by allow) is left to the driver: no command
        if vid in own_factor:
            orig_set(vid, -1.0)
        else:
            orig_slow(vid, speed, dur)

    def setspeed(vid: str, speed: float) -> None:
        if speed >= 0 and vid in own_factor:
            orig_set(vid, -1.0)
        else:
            orig_set(vid, speed)

    veh.slowDown = slow
    veh.setSpeed = setspeed
    vehicles.SpeedUp.allow = allow  # type: ignore[method-assign]
    vehicles.SpeedUp.desired = desired  # type: ignore[method-assign]


def main() -> None:
    global no_dawdle, ramped
    variant, scenario, seed, group = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    controller = sys.argv[5]
    assert variant in VARIANTS, f"VARIANT is one of {VARIANTS}"
    if variant == "fixdesired":
        vehicles.SpeedUp.desired = fixed_desired  # type: ignore[method-assign]
    else:
        no_dawdle, ramped = variant in ("hybrid0", "hybrid0r"), variant == "hybrid0r"
        patch_hybrid()
    if scenario in BUILTIN_SCENARIOS:
        name, cfg, cv_types = scenario, str(builtin_sumocfg(scenario, group)), "cv"
    else:
        name, cfg, cv_types = Path(scenario).stem, scenario, None
    end = float(os.environ["END"]) if os.environ.get("END") else None
    out = tempfile.mkdtemp(prefix=f"{variant}-")
    job = (name, group, cfg, seed, controller, out, AdvisoryParams().model_dump_json(), cv_types,
           None, end, True, None, "slowdown", True, (), False, False, 1.0, False)  # fmt: skip
    means = td.one(job)[4]
    print(json.dumps({"scenario": name, "group": group, "seed": seed,
                      "controller": controller, "means": means}))  # fmt: skip


if __name__ == "__main__":
    main()

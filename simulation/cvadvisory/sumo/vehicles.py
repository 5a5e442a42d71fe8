"""What the driver does to a CV in SUMO: what it subscribes to, whether its lane leads along its
route, and letting a compliant driver follow an advisory above its own desired speed."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import traci.constants as tc

LEADER_RANGE_M = 50.0  # TTC <= 2 s needs gap <= 2 * closing speed (< 2 * 15.6 m/s)
CV_VARS = (
    tc.VAR_SPEED,
    tc.VAR_POSITION,
    tc.VAR_ANGLE,
    tc.VAR_ACCELERATION,
    tc.VAR_LEADER,
    tc.VAR_LANE_ID,
    tc.VAR_ALLOWED_SPEED,
)


def needs_route_lane_change(vehicle: Any, vid: str) -> bool:
    """Whether the vehicle's lane does not lead on along its route (SUMO's best-lanes offset of
    its current lane is not 0): it has to change lanes, blocked or not yet begun."""
    lane = vehicle.getLaneID(vid)
    for best in vehicle.getBestLanes(vid):
        if best[0] == lane:
            return int(best[3]) != 0
    return False


class SpeedUp:
    """Lets a compliant CV follow an advisory above its own desired speed the way a driver
    does: it raises its desired speed (SUMO's speed factor, as SUMO's GLOSA device does) and
    keeps driving by itself, so SUMO's lane-change cooperation (slowing to let a merging
    vehicle in) stays in force, which a TraCI speed command would override. Like a driver
    under a speed command it reaches the advised speed over the advisory's horizon (the
    desired speed rises by one tick's share of the way, as slowDown's ramp does) and holds it
    without dawdling (imperfection 0) while the advisory applies (docs/STUDY.md,
    "Speed-ups"). The driver's own factor and imperfection are restored on release. While the
    factor is raised, tripinfo's timeLoss counts against the raised desired speed, so
    ``account`` measures what the driver's own ideal speed would have counted instead."""

    def __init__(self, vehicle: Any, period_s: float = 1.0) -> None:
        self._veh = vehicle
        self._period = period_s  # between two advisories of a vehicle (the message period)
        self._own: dict[str, float] = {}  # vehicle -> its own speed factor, while raised
        self._raised: dict[str, float] = {}  # vehicle -> the factor it is raised to
        self._sigma: dict[str, float] = {}  # vehicle -> its own imperfection, while raised

    def allow(self, vid: str, speed: float, horizon_s: float = 0.0) -> bool:
        """Raise the driver's desired speed towards ``speed`` where that exceeds its own,
        reaching it over ``horizon_s`` (s < 0, or not above: its own again). Returns whether it
        is raised: the driver then follows the advisory by itself, with no speed command."""
        factor = float(self._veh.getSpeedFactor(vid))
        own = self._own.get(vid, factor)
        limit = float(self._veh.getAllowedSpeed(vid)) / factor if factor > 0.0 else 0.0
        if speed >= 0.0 and limit > 0.0 and speed > limit * own + 1e-6:
            if vid not in self._own:
                self._own[vid] = own
                self._sigma[vid] = float(self._veh.getImperfection(vid))
                self._veh.setImperfection(vid, 0.0)
            v = float(self._veh.getSpeed(vid))
            share = min(1.0, self._period / horizon_s) if horizon_s > 0.0 else 1.0
            target = min(speed, max(v, limit * own) + share * (speed - v))
            self._raised[vid] = target / limit
            self._veh.setSpeedFactor(vid, self._raised[vid])
            return True
        if vid in self._own:
            del self._raised[vid]
            self._veh.setSpeedFactor(vid, self._own.pop(vid))
            self._veh.setImperfection(vid, self._sigma.pop(vid))
        return False

    def forget(self, vid: str) -> None:
        self._own.pop(vid, None)
        self._raised.pop(vid, None)
        self._sigma.pop(vid, None)

    def desired(self, vid: str) -> float:
        """The driver's own desired speed here (getAllowedSpeed is the lane limit times the
        speed factor in force, capped by the vehicle's maximum speed)."""
        allowed = float(self._veh.getAllowedSpeed(vid))
        if vid in self._own:
            return allowed * self._own[vid] / self._raised[vid]
        return allowed

    def account(self, results: Mapping[str, Mapping[int, Any]], dt: float) -> dict[str, float]:
        """Per raised vehicle, the time loss of the step just made against its own ideal speed
        minus what tripinfo counted against the raised one (s; tripinfo adds
        dt (1 - v / v_max) with v_max the allowed speed, CV_VARS' VAR_ALLOWED_SPEED)."""
        out: dict[str, float] = {}
        for vid, own in self._own.items():
            r = results.get(vid)
            if r is None or tc.VAR_ALLOWED_SPEED not in r:
                continue
            vmax = float(r[tc.VAR_ALLOWED_SPEED])
            raised = self._raised[vid]  # kept, not read back: this runs every step
            if vmax > 0.0 and raised > 0.0:
                out[vid] = dt * float(r[tc.VAR_SPEED]) * (1.0 / vmax - raised / (own * vmax))
        return out

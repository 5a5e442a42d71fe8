"""What the driver does to a CV in SUMO: what it subscribes to, whether its lane leads along its
route, and letting a compliant driver follow an advisory above its own desired speed."""

from __future__ import annotations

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
    """Lets a compliant CV follow an advisory above its own desired speed (speed factor x lane
    limit): SUMO's setSpeed and slowDown never exceed that unless speed mode bit 6 ("disregard
    speed limit") is set, so the bit is set while such an advisory is applied and the driver's
    own mode restored on release. The speed factor stays the driver's own, so tripinfo's
    timeLoss keeps measuring against the driver's own ideal speed (docs/STUDY.md)."""

    DISREGARD_LIMIT = 1 << 6

    def __init__(self, vehicle: Any) -> None:
        self._veh = vehicle
        self._mode: dict[str, int] = {}  # vehicle -> its own speed mode, while bit 6 is set

    def allow(self, vid: str, speed: float) -> None:
        if speed >= 0.0 and speed > self.desired(vid) + 1e-6:
            if vid not in self._mode:
                mode = int(self._veh.getSpeedMode(vid))
                self._veh.setSpeedMode(vid, mode | self.DISREGARD_LIMIT)
                self._mode[vid] = mode
        elif vid in self._mode:
            self._veh.setSpeedMode(vid, self._mode.pop(vid))

    def forget(self, vid: str) -> None:
        self._mode.pop(vid, None)

    def desired(self, vid: str) -> float:
        """The driver's own desired speed here: speed factor x lane limit."""
        return float(self._veh.getAllowedSpeed(vid)) * float(self._veh.getSpeedFactor(vid))

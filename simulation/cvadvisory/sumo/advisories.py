"""How the `cloud` controller's advisories act on the CVs in SUMO: applied and released.

A restriction is applied with slowDown (or setSpeed); a speed-up above the driver's own desired
speed raises that desired speed instead (vehicles.SpeedUp), so the driver follows it by itself.
Either is released (setSpeed -1, the own speed factor) once it expires or disappears, so a
silent cloud degrades to normal driving, and a ``free`` advisory (no restriction) releases the
vehicle too: SUMO's setSpeed/slowDown cap a faster driver, so applying the limit as a speed
would slow the upper half of SUMO's default drivers. A vehicle inside a junction is released
as well. Kept apart from the cloud exchange (controllers.CloudAdvisor),
which decides what each CV was advised.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import traci.constants as tc

from advisory.messages import Advisory, SolverStatus


def in_junction(values: Mapping[int, Any]) -> bool:
    """Whether a CV's subscription values put it on a junction's internal lane."""
    return str(values.get(tc.VAR_LANE_ID, "")).startswith(":")


class AdvisoryApplier:
    """The advisories applied to the CVs: each one's speed command and validity (sim s)."""

    def __init__(
        self,
        set_speed: Callable[[str, float], None],
        slow_down: Callable[[str, float, float], None] | None = None,
        allow_speed: Callable[[str, float, float], bool] | None = None,
        desired_speed: Callable[[str], float] | None = None,
        merging: Callable[[str], bool] | None = None,
    ) -> None:
        self._set_speed = set_speed
        # slowDown reaches the advised speed linearly over the advisory's horizon, the motion
        # eqs 15-16 assume; SUMO hands control back when the ramp ends, so it is re-issued
        # every tick (receding horizon) while the advisory is valid.
        self._slow_down = slow_down
        # allow_speed(v, s, horizon): where s exceeds v's own desired speed, raise that towards
        # s (reached over the horizon) and return True (a compliant driver follows "speed up to
        # s" by itself, like SUMO's GLOSA device, via the speed factor); s < 0 restores the
        # driver's own. None: advisories only ever slow vehicles down.
        self._allow_speed = allow_speed
        # desired_speed(v): the driver's own desired speed now; a case I advisory (the limit)
        # does not slow a driver who is faster anyway (None: it does, as the paper applies it).
        self._desired_speed = desired_speed
        # merging(v): v's lane does not lead along its route, it has to change lanes. Until it
        # has, it drives by itself, as a driver does: a TraCI speed command would replace the
        # speed SUMO's lane-change model picks to reach a gap (docs/STUDY.md, "Merging CVs").
        self._merging = merging
        self.active: dict[str, float] = {}  # vehicle -> valid_until (sim s) of its advisory
        self.applied_speed: dict[str, float] = {}

    def release(self, vid: str) -> None:
        """Hand the vehicle back to its driver (its own speed and speed mode)."""
        self.active.pop(vid, None)
        self.applied_speed.pop(vid, None)
        self._set_speed(vid, -1.0)
        if self._allow_speed is not None:
            self._allow_speed(vid, -1.0, 0.0)

    def leave_junctions(self, values: Mapping[str, Mapping[int, Any]]) -> None:
        """Release every applied advisory of a vehicle inside a junction: an advisory is for
        the approach up to the stop line, and a held speed (above all a speed-up past the
        limit) must not carry a vehicle through a turn (values: subscription results)."""
        for vid in [v for v in self.active if in_junction(values.get(v, {}))]:
            self.release(vid)

    def expire(self, sim_t: float) -> None:
        """Release every applied advisory whose validity ended before ``sim_t``."""
        if not self.active:
            return
        for vid in [v for v, until in self.active.items() if until < sim_t]:
            self.release(vid)

    def forget(self, vid: str) -> None:
        """The vehicle left the simulation."""
        self.active.pop(vid, None)
        self.applied_speed.pop(vid, None)

    def apply(self, vid: str, adv: Advisory, until: float, compliant: bool) -> bool:
        """Apply the vehicle's valid advisory (valid until ``until``, sim s) if its driver
        complies, the advisory restricts it and it is not merging; release it otherwise.
        Returns whether it was applied."""
        free = adv.status is SolverStatus.FREE or (
            adv.status is SolverStatus.CASE_I
            and self._desired_speed is not None
            and self._desired_speed(vid) >= adv.speed - 1e-6
        )
        applied = compliant and not free and not (self._merging is not None and self._merging(vid))
        if not applied:
            if vid in self.active:
                self.release(vid)
            return False
        raised = (
            self._allow_speed(vid, adv.speed, adv.horizon_s)
            if self._allow_speed is not None
            else False
        )
        if raised:
            if vid in self.applied_speed:  # from a restriction: the driver drives by itself now
                del self.applied_speed[vid]
                self._set_speed(vid, -1.0)
        elif self._slow_down is not None:
            self._slow_down(vid, adv.speed, adv.horizon_s)
            self.applied_speed[vid] = adv.speed
        elif self.applied_speed.get(vid) != adv.speed:
            self._set_speed(vid, adv.speed)
            self.applied_speed[vid] = adv.speed
        self.active[vid] = until
        return True

"""BSM and SPaT messages built from the running simulation (pure functions of SUMO's values).

Times are epoch seconds of the wall clock when the message is sent, as a real device stamps
them (controllers.CloudAdvisor: the cloud checks SPaT times against Kinesis arrival); the
SPaT's signal timing is laid out from that stamp with the simulation's offsets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from advisory.messages import (
    BSM,
    MAX_MOVEMENT_EVENTS,
    MovementEvent,
    MovementState,
    PlanPhase,
    SignalState,
    SPaT,
)

from .intersections import ProgramPhase, green_links, link_class, plan_from_phases

# What TraCI reports for a vehicle that is not on the road (teleporting across a jam)
INVALID_DOUBLE = -1073741824.0


def on_road(position: tuple[float, float], accel: float) -> bool:
    """False for a vehicle SUMO is teleporting: it has no position to report, so no BSM."""
    return min(position[0], position[1], accel) > INVALID_DOUBLE / 2.0


def build_bsm(
    vehicle_id: str,
    timestamp: float,
    position: tuple[float, float],
    speed: float,
    angle_deg: float,
    accel: float,
    length: float,
) -> BSM:
    """A BSM from SUMO's vehicle values (position = front bumper, angle clockwise from north)."""
    return BSM(
        vehicle_id=vehicle_id,
        timestamp=timestamp,
        x=float(position[0]),
        y=float(position[1]),
        speed=max(0.0, float(speed)),
        heading_deg=float(angle_deg) % 360.0,
        accel=float(accel),
        length=float(min(max(length, 0.1), 30.0)),
    )


@dataclass(frozen=True)
class SignalProgram:
    """The running program of one traffic light and the signal groups its SPaT reports."""

    signal_id: str
    phases: tuple[ProgramPhase, ...]
    plan: tuple[PlanPhase, ...]
    groups: Mapping[str, int]  # signal group -> link index

    @property
    def cycle_s(self) -> float:
        return sum(p.duration for p in self.phases)

    def spat(
        self,
        timestamp: float,
        phase_index: int,
        next_switch_offset: float,
        signal_time: float | None = None,
    ) -> SPaT:
        """SPaT at `timestamp`; the current phase ends `next_switch_offset` s after it;
        `signal_time`: the controller's clock (the simulation time), ``SPaT.signal_time_s``.

        Each group's state and its upcoming events come from walking the program cyclically
        from the next switch with the phases' durations (likely times), consecutive phases of
        one state class (G/Y/R) merged; the current state's min/max ends add minDur/maxDur.
        """
        first_end = timestamp + max(0.0, next_switch_offset)
        movements = {
            group: self._movement(link, timestamp, phase_index, first_end)
            for group, link in self.groups.items()
        }
        return SPaT(
            signal_id=self.signal_id,
            timestamp=timestamp,
            movements=movements,
            plan=self.plan,
            signal_time_s=signal_time,
        )

    def _movement(
        self, link: int, timestamp: float, phase_index: int, first_end: float
    ) -> MovementState:
        """The group's current state and its upcoming events.

        The walk stops once the events hold a green that ends a cycle or more after
        `timestamp` (one full cycle plus the green after it), or at MAX_MOVEMENT_EVENTS
        events; an interval the walk's three-cycle horizon cuts is dropped, its end being no
        state change (so a group that never changes has no upcoming events).
        """
        n = len(self.phases)
        cycle = self.cycle_s
        ivs = [_Interval(link_class(self.phases[phase_index].state[link]), timestamp, first_end)]
        lo = hi = first_end
        k, cut = phase_index, True
        while ivs[-1].end < first_end + 3.0 * cycle:
            k = (k + 1) % n
            p = self.phases[k]
            if p.duration <= 0.0:
                continue
            state, last = link_class(p.state[link]), ivs[-1]
            if state is last.state:
                last.end += p.duration
                if len(ivs) == 1:
                    lo += min(p.min_dur, p.duration)
                    hi += max(p.max_dur, p.duration)
                continue
            enough = (
                len(ivs) > 1 and last.state is SignalState.GREEN and last.end >= timestamp + cycle
            )
            if enough or len(ivs) > MAX_MOVEMENT_EVENTS:
                cut = False
                break
            ivs.append(_Interval(state, last.end, last.end + p.duration))
        if cut and len(ivs) > 1:
            ivs.pop()
        now = ivs[0]
        return MovementState(
            state=now.state,
            min_end=min(lo, now.end),
            max_end=max(hi, now.end),
            likely_end=now.end,
            upcoming=tuple(MovementEvent(state=i.state, start=i.start, end=i.end) for i in ivs[1:]),
        )


@dataclass
class _Interval:
    state: SignalState
    start: float
    end: float


def program_from_logic(signal_id: str, phases: Sequence[ProgramPhase]) -> SignalProgram:
    """SignalProgram reporting every link index that is green in some phase.

    The SPaT must name every group of its plan and every group must be served by the plan,
    so the groups are exactly the links ever shown green.
    """
    return SignalProgram(
        signal_id=signal_id,
        phases=tuple(phases),
        plan=plan_from_phases(phases),
        groups={str(i): i for i in sorted(green_links([p for p in phases if p.duration > 0]))},
    )

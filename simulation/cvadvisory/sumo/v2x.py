"""BSM and SPaT messages built from the running simulation (pure functions of SUMO's values).

Times are epoch seconds of the wall clock when the message is sent, as a real device stamps
them (controllers.CloudAdvisor: the cloud checks SPaT times against Kinesis arrival); the
SPaT's signal timing is laid out from that stamp with the simulation's offsets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from advisory.limits import MAX_MOVEMENT_EVENTS
from advisory.messages import BSM, MovementEvent, MovementState, PlanPhase, SignalState, SPaT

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
    program_id: str = ""  # SUMO's programID: a time-of-day plan switch changes it

    @property
    def cycle_s(self) -> float:
        return sum(p.duration for p in self.phases)

    def spat(
        self,
        timestamp: float,
        phase_index: int,
        next_switch_offset: float,
        signal_time: float | None = None,
        spent_s: float | None = None,
    ) -> SPaT:
        """SPaT at `timestamp`; the current phase ends `next_switch_offset` s after it at the
        earliest (SUMO's next switch; an actuated phase may extend it), after `spent_s` s in
        it (None, or a phase of fixed length: its end is the next switch); `signal_time`:
        the controller's clock (the simulation time), ``SPaT.signal_time_s``.

        Each group's state and its upcoming events come from walking the program cyclically
        from the next switch with the phases' durations (likely times), consecutive phases of
        one state class (G/Y/R) merged. Each state's earliest and latest end add the phases'
        minDur / maxDur (equal to the duration on a fixed-time program); the current phase's
        latest end is its start plus its maxDur.
        """
        first_lo = timestamp + max(0.0, next_switch_offset)
        first_hi = first_end = first_lo
        p = self.phases[phase_index]
        # a fixed phase ends at the next switch: its time spent can be shorter than its
        # duration says (a program started mid-phase by its offset)
        if spent_s is not None and p.max_dur > p.min_dur:
            begun = timestamp - max(0.0, spent_s)
            first_hi = max(first_lo, begun + max(p.max_dur, p.duration))
            first_end = min(max(first_lo, begun + p.duration), first_hi)
        movements = {
            group: self._movement(link, timestamp, phase_index, (first_lo, first_end, first_hi))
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
        self, link: int, timestamp: float, phase_index: int, first: tuple[float, float, float]
    ) -> MovementState:
        """The group's current state and its upcoming events; `first`: the current phase's
        earliest, likely and latest end.

        The walk stops once the events hold a green that ends a cycle or more after
        `timestamp` (one full cycle plus the green after it), or at MAX_MOVEMENT_EVENTS
        events; an interval the walk's three-cycle horizon cuts is dropped, its end being no
        state change (so a group that never changes has no upcoming events).
        """
        n = len(self.phases)
        cycle = self.cycle_s
        lo, first_end, hi = first
        ivs = [_Interval(link_class(self.phases[phase_index].state[link]), timestamp, first_end,
                         lo, hi)]  # fmt: skip
        k, cut = phase_index, True
        while ivs[-1].end < first_end + 3.0 * cycle:
            k = (k + 1) % n
            p = self.phases[k]
            if p.duration <= 0.0:
                continue
            state, last = link_class(p.state[link]), ivs[-1]
            p_lo, p_hi = min(p.min_dur, p.duration), max(p.max_dur, p.duration)
            if state is last.state:
                last.end += p.duration
                last.lo += p_lo
                last.hi += p_hi
                continue
            enough = (
                len(ivs) > 1 and last.state is SignalState.GREEN and last.end >= timestamp + cycle
            )
            if enough or len(ivs) > MAX_MOVEMENT_EVENTS:
                cut = False
                break
            ivs.append(_Interval(state, last.end, last.end + p.duration, last.lo + p_lo,
                                 last.hi + p_hi))  # fmt: skip
        if cut and len(ivs) > 1:
            ivs.pop()
        now = ivs[0]
        return MovementState(
            state=now.state,
            min_end=now.lo,
            max_end=now.hi,
            likely_end=now.end,
            upcoming=tuple(
                MovementEvent(
                    state=i.state,
                    start=i.start,
                    end=i.end,
                    min_end=i.lo if i.lo < i.end else None,
                    max_end=i.hi if i.hi > i.end else None,
                )
                for i in ivs[1:]
            ),
        )


@dataclass
class _Interval:
    state: SignalState
    start: float
    end: float  # likely
    lo: float  # earliest end
    hi: float  # latest end


def program_from_logic(
    signal_id: str, phases: Sequence[ProgramPhase], actuated: bool = False, program_id: str = ""
) -> SignalProgram:
    """SignalProgram reporting every link index that is green in some phase.

    The SPaT must name every group of its plan and every group must be served by the plan,
    so the groups are exactly the links ever shown green. `actuated`: the controller decides
    phase ends within minDur..maxDur (any SUMO type but static); a fixed-time program's
    phases last their duration whatever minDur / maxDur they carry.
    """
    if not actuated:
        phases = [replace(p, min_dur=p.duration, max_dur=p.duration) for p in phases]
    return SignalProgram(
        signal_id=signal_id,
        phases=tuple(phases),
        plan=plan_from_phases(phases),
        groups={str(i): i for i in sorted(green_links([p for p in phases if p.duration > 0]))},
        program_id=program_id,
    )

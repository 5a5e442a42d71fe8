"""BSM and SPaT messages built from the running simulation (pure functions of SUMO's values).

Times are epoch seconds: ``t0 + simulation time``, t0 being the wall clock at the start of the
run, so that the cloud's TTLs and age checks work against real clocks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from advisory.messages import BSM, MovementState, PlanPhase, SPaT

from .intersections import ProgramPhase, green_links, link_class, plan_from_phases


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

    def spat(self, timestamp: float, phase_index: int, next_switch_offset: float) -> SPaT:
        """SPaT at `timestamp`; the current phase ends `next_switch_offset` s after it.

        Each group's end times walk the program from the next switch until the group's state
        class (G/Y/R) changes: likely with the phase durations, min/max with minDur/maxDur.
        """
        n = len(self.phases)
        first_end = timestamp + max(0.0, next_switch_offset)
        movements: dict[str, MovementState] = {}
        for group, link in self.groups.items():
            cls = link_class(self.phases[phase_index].state[link])
            likely = lo = hi = first_end
            for k in range(1, n):
                p = self.phases[(phase_index + k) % n]
                if link_class(p.state[link]) != cls:
                    break
                likely += p.duration
                lo += min(p.min_dur, p.duration)
                hi += max(p.max_dur, p.duration)
            movements[group] = MovementState(
                state=cls, min_end=min(lo, likely), max_end=max(hi, likely), likely_end=likely
            )
        return SPaT(
            signal_id=self.signal_id, timestamp=timestamp, movements=movements, plan=self.plan
        )


def program_from_logic(signal_id: str, phases: Sequence[ProgramPhase]) -> SignalProgram:
    """SignalProgram reporting every link index that is green in some phase.

    The SPaT must name every group of its plan and every group must be served by the plan,
    so the groups are exactly the links ever shown green.
    """
    return SignalProgram(
        signal_id=signal_id,
        phases=tuple(phases),
        plan=plan_from_phases(phases),
        groups={str(i): i for i in sorted(green_links(phases))},
    )

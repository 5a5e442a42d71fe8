"""The signal programs SUMO runs, read through TraCI: what each signal's SPaT describes."""

from __future__ import annotations

from typing import Any

import traci.constants as tc

from .intersections import ProgramPhase, green_links
from .v2x import SignalProgram, program_from_logic

# Controllers whose next switches TraCI reports as the program's phases run: a SPaT can be built
# from them. SUMO's NEMA controller runs ring-and-barrier phases its program lists only one by
# one (getNextSwitch is the current step), a rail crossing switches when a train comes: their
# signals send no SPaT and are not advised (`untimed_signals`), rather than wrongly advised.
_TIMED_TYPES = frozenset(
    {tc.TRAFFICLIGHT_TYPE_STATIC, tc.TRAFFICLIGHT_TYPE_ACTUATED, tc.TRAFFICLIGHT_TYPE_DELAYBASED}
)
_TYPE_NAMES = {0: "static", 1: "rail_signal", 2: "rail_crossing", 3: "actuated", 4: "NEMA",
               5: "delay_based", 6: "off"}  # fmt: skip


def _running_logic(ts: Any, tls: str) -> tuple[Any, list[ProgramPhase]] | None:
    """The logic `tls` runs now and its phases (None: no phase shows a green)."""
    current = ts.trafficlight.getProgram(tls)
    for logic in ts.trafficlight.getAllProgramLogics(tls):
        if logic.programID == current:
            phases = [
                ProgramPhase(p.state, float(p.duration), float(p.minDur), float(p.maxDur))
                for p in logic.phases
            ]
            return (logic, phases) if green_links(phases) else None
    return None


def read_program(ts: Any, tls: str) -> SignalProgram | None:
    """The program `tls` runs now (None: it never shows a green, or its controller type gives
    no timing, so it has no SPaT)."""
    running = _running_logic(ts, tls)
    if running is None or running[0].type not in _TIMED_TYPES:
        return None
    logic, phases = running
    actuated = logic.type != tc.TRAFFICLIGHT_TYPE_STATIC
    return program_from_logic(tls, phases, actuated, logic.programID)


def read_programs(ts: Any) -> dict[str, SignalProgram]:
    out = {tls: read_program(ts, tls) for tls in ts.trafficlight.getIDList()}
    return {tls: p for tls, p in out.items() if p is not None}


def untimed_signals(ts: Any) -> dict[str, str]:
    """Signals with greens whose controller type gives no SPaT timing -> that type's name."""
    out: dict[str, str] = {}
    for tls in ts.trafficlight.getIDList():
        running = _running_logic(ts, tls)
        if running is not None and running[0].type not in _TIMED_TYPES:
            out[tls] = _TYPE_NAMES.get(int(running[0].type), str(running[0].type))
    return out

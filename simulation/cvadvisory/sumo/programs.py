"""The signal programs SUMO runs, read through TraCI: what each signal's SPaT describes."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import traci.constants as tc

from .intersections import ProgramPhase, green_links
from .signal_ids import wire_id_problem
from .v2x import SignalProgram, program_from_logic

# Controllers whose next switches TraCI reports as the program's phases run: a SPaT can be built
# from them. SUMO's NEMA controller runs ring-and-barrier phases its program lists only one by
# one (getNextSwitch is the current step), a rail crossing switches when a train comes: their
# signals send no SPaT and are not advised (`read_signals`), rather than wrongly advised.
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


def read_signals(
    ts: Any, ids: Iterable[str] | None = None
) -> tuple[dict[str, SignalProgram], dict[str, str]]:
    """The programs of the signals (`ids`; None: all) that have a SPaT, and the signals with
    greens that have none -> why (a controller type that gives no SPaT timing, an id no SPaT
    can carry)."""
    programs: dict[str, SignalProgram] = {}
    untimed: dict[str, str] = {}
    for tls in ts.trafficlight.getIDList() if ids is None else ids:
        running = _running_logic(ts, tls)
        if running is None:
            continue
        logic, phases = running
        if (problem := wire_id_problem(tls)) is not None:
            untimed[tls] = problem
        elif logic.type in _TIMED_TYPES:
            actuated = logic.type != tc.TRAFFICLIGHT_TYPE_STATIC
            programs[tls] = program_from_logic(tls, phases, actuated, logic.programID)
        else:
            kind = _TYPE_NAMES.get(int(logic.type), str(logic.type))
            untimed[tls] = f"{kind} controller, whose timing SUMO does not give"
    return programs, untimed


def read_program(ts: Any, tls: str) -> SignalProgram | None:
    """The program `tls` runs now (None: it never shows a green, or its controller type gives
    no timing, so it has no SPaT): after a program switch."""
    return read_signals(ts, [tls])[0].get(tls)


def read_programs(ts: Any) -> dict[str, SignalProgram]:
    return read_signals(ts)[0]

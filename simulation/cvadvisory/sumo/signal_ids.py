"""The traffic signals a scenario needs served, read from its files before SUMO starts.

A signal is a ``tlLogic`` (in the net or an additional file) with at least one green link:
only those have movements a SPaT can describe. The cloud provisions (or, on ``aws``, checks)
one stream per id before the simulation begins.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import sumolib
from pydantic import TypeAdapter, ValidationError

from advisory.limits import MAX_ID_CHARS
from advisory.messages import Id

from .intersections import ProgramPhase, green_links
from .scenario import Scenario

_WIRE_ID: TypeAdapter[str] = TypeAdapter(Id)  # the SPaT's and MAP's own id rule


def wire_id_problem(tls_id: str) -> str | None:
    """Why a SUMO traffic light's id cannot name its signal in a SPaT or MAP (None: it can).

    The testbed's roadside units send SUMO's ids as they are; such a signal is not advised.
    """
    if len(tls_id) > MAX_ID_CHARS:
        return (
            f"its id has {len(tls_id)} characters, a SPaT's at most {MAX_ID_CHARS} (netconvert "
            "--max-join-ids abbreviates the ids of joined junctions)"
        )
    try:
        _WIRE_ID.validate_python(tls_id)
    except ValidationError:
        return "its id is not one a SPaT can carry (control characters)"
    return None


def signal_ids(files: Iterable[Path]) -> list[str]:
    """Ids of the tlLogics with a green link in ``files`` (net and additionals) that can name a
    signal on the wire, sorted."""
    ids: set[str] = set()
    for path in files:
        if not Path(path).is_file():
            continue
        for logic in sumolib.xml.parse(str(path), "tlLogic"):
            phases = [
                ProgramPhase(str(p.state), 0.0, 0.0, 0.0) for p in (logic.getChild("phase") or [])
            ]
            if green_links(phases) and wire_id_problem(str(logic.id)) is None:
                ids.add(str(logic.id))
    return sorted(ids)


def scenario_signal_ids(scenario: Scenario) -> list[str]:
    return signal_ids([scenario.net, *scenario.additionals])


def sumocfg_signal_ids(sumocfg: Path) -> list[str]:
    return scenario_signal_ids(Scenario.from_sumocfg(sumocfg))

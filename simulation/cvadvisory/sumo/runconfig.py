"""A run's configuration, and the SUMO command line it becomes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import sumolib

from advisory.intersection_map import IntersectionMap

from ..cloud.api import CloudSession
from .glosa import glosa_options
from .maps import DEFAULT_RANGE_M
from .scenario import SUMO_DEFAULT_TYPES, Demand, Scenario

Controller = Literal["none", "none-obey", "sumo-glosa", "cloud"]
CONTROLLERS: tuple[Controller, ...] = ("none", "none-obey", "sumo-glosa", "cloud")
# `none-obey`: no advice, but the CVs' drivers keep the limit (speed factor 1 instead of SUMO's
# default distribution, whose upper half drives above it): what capping at the limit costs.
OBEY_SPEED_FACTOR = 1.0
Pacing = Literal["lockstep", "realtime"]
# Opens the cloud serving the given signal ids (the scenario's, before SUMO starts).
SessionFactory = Callable[[Sequence[str]], AbstractContextManager[CloudSession]]


@dataclass(frozen=True)
class RunConfig:
    scenario: Scenario
    controller: Controller
    seed: int
    out: Path
    group: str = "custom"
    # vType or vTypeDistribution ids of the measured CVs; None: every vehicle
    cv_types: frozenset[str] | None = None
    step_length_s: float = 0.2
    period_s: float = 1.0
    pacing: Pacing = "lockstep"
    budget_s: float = 1.0
    penetration: float = 1.0
    compliance: float = 1.0
    gui: bool = False
    progress: bool = True
    begin_s: float | None = None  # None: the scenario's
    end_s: float | None = None  # None: the scenario's (none there: until the network is empty)
    # measure only the CVs that depart before this time; the run goes on (demand and advice
    # included) until they have all arrived, so a slower controller is not measured on its
    # survivors. None: every CV that departs before the end
    measure_until_s: float | None = None
    transport: str = ""
    apply: Literal["setspeed", "slowdown"] = "slowdown"
    map_range_m: float = DEFAULT_RANGE_M  # advisory range: how far upstream MAP lanes reach
    # a compliant CV follows an advisory above its own desired speed too (up to the advised
    # speed, which never exceeds the limit); False: advisories only slow vehicles down
    speed_up: bool = True
    # a CV whose lane does not lead along its route drives by itself until it has changed
    # lanes (False: the advisory is applied throughout, overriding SUMO's merging speed)
    merge_free: bool = True
    sumo_args: tuple[str, ...] = ()  # extra SUMO options (e.g. an --fcd-output for a trace)


@dataclass
class RunResult:
    out: Path
    wall_s: float
    sim_s: float
    cvs: int
    finished: int
    ticks: int
    advisories_applied: int
    meta: dict[str, Any] = field(default_factory=dict)


def glosa_equipment(
    cfg: RunConfig, cv_types: frozenset[str] | None, demand: Demand, maps: list[IntersectionMap]
) -> tuple[list[str], dict[str, dict[str, str]]]:
    """SUMO options and vType parameters that give `sumo-glosa`'s CVs their device."""
    if cfg.controller != "sumo-glosa":
        return [], {}
    extra: list[str] = []
    vtype_params: dict[str, dict[str, str]] = {}
    builtin = sorted((cv_types & SUMO_DEFAULT_TYPES) - set(demand.vtypes)) if cv_types else []
    if cv_types is None or (builtin and cfg.cv_types is None):
        # every vehicle gets a device (the CVs are among them); only the CVs are measured
        extra += ["--device.glosa.probability", "1"]
    else:
        if builtin:
            raise ValueError(
                f"sumo-glosa equips CV types through their definitions; {builtin} are SUMO's "
                "built-in types: define them in a route or additional file"
            )
        vtype_params = {t: {"has.glosa.device": "true"} for t in cv_types}
    return extra + glosa_options(maps), vtype_params


def sumo_command(cfg: RunConfig, sumocfg: Path, extra: Sequence[str]) -> list[str]:
    """The SUMO command line of a run: its configuration, seed, step and outputs."""
    out = cfg.out
    binary = sumolib.checkBinary("sumo-gui" if cfg.gui else "sumo")
    cmd = [binary, "-c", str(sumocfg)]
    if cfg.begin_s is not None:
        cmd += ["--begin", str(cfg.begin_s)]
    if cfg.end_s is not None:
        cmd += ["--end", str(cfg.end_s)]
    cmd += ["--seed", str(cfg.seed), "--step-length", str(cfg.step_length_s)]
    cmd += ["--tripinfo-output", str(out / "tripinfo.xml"), "--device.emissions.probability", "1"]
    cmd += ["--no-step-log", "true", "--duration-log.disable", "true"]
    if "--log" not in cfg.sumo_args:  # SUMO takes an option once: a log keeps the warnings
        cmd += ["--no-warnings", "true"]
    if cfg.gui:
        cmd += ["--start", "true", "--quit-on-end", "true"]
    return cmd + list(extra) + list(cfg.sumo_args)

"""SUMO scenarios: the built-in ones (nets built with netconvert on first use) and any .sumocfg.

Built-in scenarios live in simulation/scenarios/<name>/ as plain inputs (.nod/.edg[/.con]/.tll.xml,
<name>.netccfg, one .rou.xml and .sumocfg per density; docs/STUDY.md describes them). Their
.net.xml is generated beside the inputs (git-ignored) whenever it is missing or older than an
input the .netccfg names; any scenario whose net has a .netccfg producing it is built the same way.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import sumolib

from .xmlfiles import parse_xml

SCENARIOS_DIR = Path(__file__).resolve().parents[2] / "scenarios"
CORRIDOR_DIR = SCENARIOS_DIR / "corridor"
BUILTIN_SCENARIOS = ("corridor", "arterial", "grid", "actuated")
DENSITIES = ("low", "medium", "high")


def _paths(value: str, base: Path) -> list[Path]:
    return [(base / v.strip()).resolve() for v in value.split(",") if v.strip()]


def netccfg_files(netccfg: Path) -> tuple[Path, list[Path]]:
    """(output net, input files) of a netconvert configuration (paths relative to it resolved)."""
    root = parse_xml(netccfg).getroot()
    base = netccfg.resolve().parent
    inputs = [netccfg.resolve()]
    for section in root.iter("input"):
        for el in section:
            inputs += _paths(el.get("value", ""), base)
    outs = [p for el in root.iter("output-file") for p in _paths(el.get("value", ""), base)]
    if not outs:
        raise ValueError(f"{netccfg} names no output-file")
    return outs[0], inputs


def ensure_net(netccfg: Path) -> Path:
    """Build the net of `netccfg` with netconvert unless an up-to-date one exists (atomic)."""
    net, inputs = netccfg_files(netccfg)
    newest = max(p.stat().st_mtime for p in inputs)
    if net.exists() and net.stat().st_mtime >= newest:
        return net
    tmp = net.with_name(f".{net.stem}.{os.getpid()}.net.xml")
    cmd = [sumolib.checkBinary("netconvert"), "-c", netccfg.name, "-o", str(tmp)]
    subprocess.run(cmd, cwd=netccfg.resolve().parent, check=True, capture_output=True, text=True)
    tmp.replace(net)
    return net


def ensure_net_for(net: Path) -> Path:
    """Build `net` when a .netccfg beside it produces it; any other net is used as it is."""
    for cfg in sorted(net.parent.glob("*.netccfg")):
        try:
            out, _ = netccfg_files(cfg)
        except (ET.ParseError, ValueError):
            continue
        if out == net.resolve():
            return ensure_net(cfg)
    return net


def ensure_corridor_net(directory: Path = CORRIDOR_DIR) -> Path:
    return ensure_net(directory / "corridor.netccfg")


def builtin_sumocfg(scenario: str, density: str) -> Path:
    """The .sumocfg of a built-in scenario at one density (its net built if needed)."""
    if scenario not in BUILTIN_SCENARIOS:
        raise ValueError(f"scenario must be one of {BUILTIN_SCENARIOS}, not {scenario!r}")
    if density not in DENSITIES:
        raise ValueError(f"density must be one of {DENSITIES}, not {density!r}")
    directory = SCENARIOS_DIR / scenario
    ensure_net(directory / f"{scenario}.netccfg")
    return directory / f"{scenario}_{density}.sumocfg"


def corridor_sumocfg(density: str) -> Path:
    return builtin_sumocfg("corridor", density)


@dataclass(frozen=True)
class OptionKinds:
    """SUMO's options: canonical names (synonyms resolved), the files it reads and writes."""

    canonical: Mapping[str, str]
    inputs: frozenset[str]
    outputs: frozenset[str]


@functools.cache
def option_kinds() -> OptionKinds:
    """From SUMO itself (`sumo --save-template`), not from a list kept here."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "template.xml"
        subprocess.run(
            [sumolib.checkBinary("sumo"), "--save-template", str(path)],
            check=True,
            capture_output=True,
        )
        root = ET.parse(path).getroot()
    canonical: dict[str, str] = {}
    inputs: set[str] = set()
    outputs: set[str] = set()
    for section in root:
        for opt in section:
            name = opt.tag
            canonical[name] = name
            for syn in opt.get("synonymes", "").split():
                canonical.setdefault(syn, name)
            if opt.get("type") != "FILE":
                continue
            written = (
                (section.tag in ("output", "report") and not name.endswith("input-file"))
                or name.startswith("save-")
                or name.endswith((".output", "-output"))
            )
            (outputs if written else inputs).add(name)
    return OptionKinds(canonical, frozenset(inputs), frozenset(outputs))


def config_options(sumocfg: Path) -> dict[str, str]:
    """Option values of a SUMO configuration, by canonical name."""
    canonical = option_kinds().canonical
    return {
        canonical.get(el.tag, el.tag): el.get("value", "")
        for el in ET.parse(sumocfg).getroot().iter()
        if "value" in el.attrib
    }


def _time(value: str | None) -> float | None:
    """A SUMO time value (s, or [[d:]h:]m:s); None when unset or negative (SUMO: no limit)."""
    if value is None or not value.strip():
        return None
    parts = [float(x) for x in value.strip().split(":")]
    if len(parts) > 4:
        raise ValueError(f"not a time: {value!r}")
    units = (86400.0, 3600.0, 60.0, 1.0)[-len(parts) :]
    secs = sum(u * x for u, x in zip(units, parts, strict=True))
    return secs if secs >= 0.0 else None


@dataclass(frozen=True)
class Scenario:
    """Resolved input files of a SUMO run (from a .sumocfg or given directly)."""

    name: str
    net: Path
    routes: tuple[Path, ...]
    additionals: tuple[Path, ...] = ()
    sumocfg: Path | None = None
    end_s: float | None = None
    begin_s: float | None = None

    @classmethod
    def from_sumocfg(cls, path: Path, name: str | None = None) -> Scenario:
        opts = config_options(path)
        base = path.resolve().parent
        nets = _paths(opts.get("net-file", ""), base)
        if not nets:
            raise ValueError(f"{path} names no net-file")
        ensure_net_for(nets[0])
        return cls(
            name=name or path.stem,
            net=nets[0],
            routes=tuple(_paths(opts.get("route-files", ""), base)),
            additionals=tuple(_paths(opts.get("additional-files", ""), base)),
            sumocfg=path.resolve(),
            end_s=_time(opts.get("end")),
            begin_s=_time(opts.get("begin")),
        )

    @property
    def data_files(self) -> tuple[Path, ...]:
        """Route and additional files: where vTypes, distributions and vehicles may be defined."""
        return self.additionals + self.routes

    def demand(self) -> Demand:
        return scan_demand(self.data_files)


# Types SUMO defines itself (vehicles without a type attribute are DEFAULT_VEHTYPE).
SUMO_DEFAULT_TYPES = frozenset(
    {
        "DEFAULT_VEHTYPE",
        "DEFAULT_PEDTYPE",
        "DEFAULT_BIKETYPE",
        "DEFAULT_TAXITYPE",
        "DEFAULT_RAILTYPE",
        "DEFAULT_CONTAINERTYPE",
    }
)
_VEHICLE_TAGS = ("vehicle", "trip", "flow")
# vClasses that carry no on-board unit sending BSMs (SAE J2735 has the PSM for pedestrians and
# cyclists; rail and water traffic are not road vehicles): never CVs unless --cv-types says so.
NO_BSM_CLASSES = frozenset(
    {"pedestrian", "bicycle", "scooter", "wheelchair", "tram", "rail_urban", "rail",
     "rail_electric", "rail_fast", "subway", "cable_car", "ship", "container", "aircraft", "drone"}
)  # fmt: skip
_DEFAULT_CLASSES = {"DEFAULT_PEDTYPE": "pedestrian", "DEFAULT_BIKETYPE": "bicycle",
                    "DEFAULT_TAXITYPE": "taxi", "DEFAULT_RAILTYPE": "rail",
                    "DEFAULT_CONTAINERTYPE": "container"}  # fmt: skip


@dataclass(frozen=True)
class Departure:
    """A vehicle, trip or flow of the demand: its type, depart (or flow begin) and count."""

    vtype: str
    depart: float | None  # None: not a number (triggered, split, ...)
    count: int | None  # None: an open-ended flow


@dataclass(frozen=True)
class Demand:
    """What the route and additional files define."""

    vtypes: Mapping[str, Path]  # vType id -> file defining it
    distributions: Mapping[str, tuple[str, ...]]  # vTypeDistribution id -> member vType ids
    departures: tuple[Departure, ...]
    vclasses: Mapping[str, str] = field(default_factory=dict)  # vType id -> its vClass

    def vclass(self, vtype: str) -> str:
        return self.vclasses.get(vtype) or _DEFAULT_CLASSES.get(vtype, "passenger")

    def bsm_types(self) -> frozenset[str] | None:
        """The vTypes whose vehicles send BSMs (CVs by default: every motor vehicle); None
        when that is every type of the demand."""
        used = {m for d in self.departures for m in self.distributions.get(d.vtype, (d.vtype,))}
        motor = {t for t in {*self.vtypes, *used} if self.vclass(t) not in NO_BSM_CLASSES}
        return None if used <= motor else frozenset(motor)

    def expand(self, names: Iterable[str]) -> frozenset[str]:
        """vType ids meant by vType and vTypeDistribution ids (a distribution = its members)."""
        out: set[str] = set()
        unknown: list[str] = []
        for n in names:
            if n in self.distributions:
                out.update(self.distributions[n])
            elif n in self.vtypes or n in SUMO_DEFAULT_TYPES:
                out.add(n)
            else:
                unknown.append(n)
        if unknown:
            known = sorted({*self.vtypes, *self.distributions})
            raise ValueError(
                f"--cv-types names neither a vType nor a vTypeDistribution of the scenario: "
                f"{sorted(unknown)} (defined: {known})"
            )
        return frozenset(out)

    def expected_count(
        self, cv_types: frozenset[str] | None, begin: float | None = None, end: float | None = None
    ) -> int | None:
        """How many vehicles of `cv_types` (None: all) SUMO will insert in [begin, end).

        None when unknown: an open-ended or cut flow, a non-numeric depart, or a distribution
        whose members are only partly CV types (the draw decides).
        """
        lo = begin if begin is not None else -math.inf
        hi = end if end is not None else math.inf
        total = 0
        for d in self.departures:
            members = self.distributions.get(d.vtype, (d.vtype,))
            hits = len(members) if cv_types is None else sum(m in cv_types for m in members)
            if hits == 0:
                continue
            if hits < len(members) or d.depart is None or d.count is None:
                return None
            if d.count > 1 and d.depart < lo:  # a flow that begins before the window
                return None
            if lo <= d.depart < hi:
                total += d.count
        return total


_DEMAND_CACHE: dict[tuple[tuple[str, float], ...], Demand] = {}


def scan_demand(files: Iterable[Path]) -> Demand:
    """vTypes, distributions and departures of route/additional files (cached by mtime)."""
    paths = tuple(files)
    key = tuple((str(p), p.stat().st_mtime) for p in paths)
    if key in _DEMAND_CACHE:
        return _DEMAND_CACHE[key]
    vtypes: dict[str, Path] = {}
    vclasses: dict[str, str] = {}
    dists: dict[str, tuple[str, ...]] = {}
    deps: list[Departure] = []
    for path in paths:
        root = parse_xml(path).getroot()
        for el in root.iter("vType"):
            vtypes[el.get("id", "")] = path
            vclasses[el.get("id", "")] = el.get("vClass", "passenger")
        for el in root.iter("vTypeDistribution"):
            members = [v.get("id", "") for v in el.iter("vType")]
            members += el.get("vTypes", "").split()
            dists[el.get("id", "")] = tuple(members)
        for el in root:
            if el.tag not in _VEHICLE_TAGS:
                continue
            vtype = el.get("type", "DEFAULT_VEHTYPE")
            if el.tag == "flow":
                number = el.get("number")
                count = int(number) if number is not None else None
                depart = _number(el.get("begin", "0"))
            else:
                count, depart = 1, _number(el.get("depart"))
            deps.append(Departure(vtype, depart, count))
    demand = Demand(vtypes, dists, tuple(deps), vclasses)
    _DEMAND_CACHE[key] = demand
    return demand


def _number(value: str | None) -> float | None:
    try:
        return _time(value)
    except ValueError:
        return None

"""SUMO scenarios: the reference corridor (built with netconvert on first use) and any .sumocfg.

The corridor's plain inputs (.nod/.edg/.tll.xml, corridor.netccfg, one .rou.xml and .sumocfg per
density) live in simulation/scenarios/corridor; corridor.net.xml is generated beside them (it is
git-ignored) whenever it is missing or older than its inputs.
"""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import sumolib

CORRIDOR_DIR = Path(__file__).resolve().parents[2] / "scenarios" / "corridor"
DENSITIES = ("low", "medium", "high")
_NET_INPUTS = ("corridor.nod.xml", "corridor.edg.xml", "corridor.tll.xml", "corridor.netccfg")


def ensure_corridor_net(directory: Path = CORRIDOR_DIR) -> Path:
    """Build corridor.net.xml with netconvert unless an up-to-date one exists (atomic rename)."""
    net = directory / "corridor.net.xml"
    newest = max((directory / f).stat().st_mtime for f in _NET_INPUTS)
    if net.exists() and net.stat().st_mtime >= newest:
        return net
    tmp = directory / f".corridor.{os.getpid()}.net.xml"
    cmd = [sumolib.checkBinary("netconvert"), "-c", "corridor.netccfg", "-o", tmp.name]
    subprocess.run(cmd, cwd=directory, check=True, capture_output=True, text=True)
    tmp.replace(net)
    return net


def corridor_sumocfg(density: str) -> Path:
    if density not in DENSITIES:
        raise ValueError(f"density must be one of {DENSITIES}, not {density!r}")
    ensure_corridor_net()
    return CORRIDOR_DIR / f"corridor_{density}.sumocfg"


@dataclass(frozen=True)
class Scenario:
    """Resolved input files of a SUMO run (from a .sumocfg or given directly)."""

    name: str
    net: Path
    routes: tuple[Path, ...]
    additionals: tuple[Path, ...] = ()
    sumocfg: Path | None = None
    end_s: float | None = None

    @classmethod
    def from_sumocfg(cls, path: Path, name: str | None = None) -> Scenario:
        root = ET.parse(path).getroot()
        base = path.resolve().parent

        def files(key: str) -> tuple[Path, ...]:
            for el in root.iter(key):
                value = el.get("value", "")
                return tuple((base / v.strip()).resolve() for v in value.split(",") if v.strip())
            return ()

        nets = files("net-file")
        if not nets:
            raise ValueError(f"{path} names no net-file")
        end = None
        for el in root.iter("end"):
            end = float(el.get("value", "nan"))
        return cls(
            name=name or path.stem,
            net=nets[0],
            routes=files("route-files"),
            additionals=files("additional-files"),
            sumocfg=path.resolve(),
            end_s=end,
        )

    def sumo_args(self, routes: tuple[Path, ...] | None = None) -> list[str]:
        """Input options; with a .sumocfg, command-line files override the configuration's."""
        args = ["-c", str(self.sumocfg)] if self.sumocfg else ["-n", str(self.net)]
        rts = self.routes if routes is None else routes
        if rts and (routes is not None or self.sumocfg is None):
            args += ["-r", ",".join(str(p) for p in rts)]
        if self.additionals and self.sumocfg is None:
            args += ["-a", ",".join(str(p) for p in self.additionals)]
        return args


def _route_elements(routes: tuple[Path, ...]) -> list[ET.Element]:
    out: list[ET.Element] = []
    for path in routes:
        out.extend(ET.parse(path).getroot())
    return out


def vtypes_of(routes: tuple[Path, ...]) -> set[str]:
    return {el.get("id", "") for el in _route_elements(routes) if el.tag == "vType"}


def expected_count(routes: tuple[Path, ...], vtypes: set[str] | None) -> int | None:
    """How many vehicles of the given types the routes will insert; None when open-ended."""
    total = 0
    for el in _route_elements(routes):
        vtype = el.get("type", "DEFAULT_VEHTYPE")
        if vtypes is not None and vtype not in vtypes:
            continue
        if el.tag in ("vehicle", "trip"):
            total += 1
        elif el.tag == "flow":
            number = el.get("number")
            if number is None:
                return None
            total += int(number)
    return total


def with_vtype_params(
    routes: tuple[Path, ...], vtypes: set[str] | None, params: dict[str, str], outdir: Path
) -> tuple[Path, ...]:
    """Copies of the route files whose vTypes (all, or the named ones) carry extra <param>s.

    Used to equip only the CV types with a SUMO device (has.<device>.device).
    """
    outdir.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    for i, path in enumerate(routes):
        tree = ET.parse(path)
        for el in tree.getroot().iter("vType"):
            if vtypes is None or el.get("id") in vtypes:
                for key, value in params.items():
                    ET.SubElement(el, "param", {"key": key, "value": value})
        target = outdir / f"{i}_{path.name}"
        tree.write(target, encoding="unicode", xml_declaration=True)
        out.append(target)
    return tuple(out)

"""The files one SUMO run reads and writes: every output under the run's own directory.

SUMO resolves a relative path against the file that names it, so a scenario's outputs (the
configuration's <output>/<report> files, the detector and meandata files of its additional
files) land beside the scenario: often a read-only folder, and one that parallel runs share.
``--output-prefix`` does not help: SUMO prepends it to the file name after resolving the folder
(an absolute prefix gives ``<scenario dir>//abs/...``). So each run writes into ``workdir`` a copy
of the configuration whose input paths are absolute and whose output paths lie in ``workdir``;
additional and route files are copied there, with the same rewriting, only when they hold outputs
or vTypes that receive parameters (sumo-glosa equips the CV types wherever they are defined).
Which configuration options are files, and which of those SUMO writes, comes from SUMO itself
(``sumo --save-template``), not from a list kept here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .scenario import Scenario, option_kinds
from .xmlfiles import parse_xml, plain_name

# Elements of additional files and the attribute naming the file SUMO writes.
OUTPUT_ATTRS: Mapping[str, str] = {
    **dict.fromkeys(
        (
            "e1Detector",
            "inductionLoop",
            "instantInductionLoop",
            "e2Detector",
            "laneAreaDetector",
            "e3Detector",
            "entryExitDetector",
            "edgeData",
            "laneData",
            "routeProbe",
            "vTypeProbe",
        ),
        "file",
    ),
    "calibrator": "output",
    "timedEvent": "dest",
}
# ... and the attributes naming files SUMO reads (made absolute in a copy).
INPUT_ATTRS: Mapping[str, str] = {
    "include": "href",
    "rerouter": "file",
    "variableSpeedSign": "file",
    "poi": "imgFile",
    "poly": "imgFile",
}


@dataclass(frozen=True)
class RunFiles:
    sumocfg: Path  # the configuration to run (in workdir)
    copies: tuple[Path, ...]  # rewritten route/additional files
    outputs: tuple[Path, ...]  # where the scenario's own outputs go


class _Writer:
    def __init__(self, workdir: Path) -> None:
        self.workdir = workdir
        self.outputs: list[Path] = []
        self.copies: list[Path] = []
        self._names: set[str] = set()

    def output(self, value: str) -> str:
        """Output path(s) `value` (comma-separated) moved into workdir, keeping the file names."""
        parts = []
        for v in value.split(","):
            if v.strip():
                target = self.workdir / Path(v.strip()).name
                self.outputs.append(target)
                parts.append(str(target))
        return ",".join(parts)

    def copy_name(self, src: Path) -> Path:
        plain = plain_name(src.name)  # the copy is written as plain XML
        name, i = plain, 1
        while name in self._names:
            name, i = f"{i}_{plain}", i + 1
        self._names.add(name)
        return self.workdir / name


def _absolute(value: str, base: Path) -> str:
    return ",".join(str((base / v.strip()).resolve()) for v in value.split(",") if v.strip())


def _rewrite_data_file(
    src: Path, writer: _Writer, vtype_params: Mapping[str, Mapping[str, str]]
) -> Path:
    """`src` itself, or a copy in workdir with outputs moved there and vType params set."""
    tree = parse_xml(src)
    base = src.resolve().parent
    changed = False
    for el in tree.getroot().iter():
        out_attr = OUTPUT_ATTRS.get(el.tag)
        if out_attr and el.get(out_attr):
            el.set(out_attr, writer.output(str(el.get(out_attr))))
            changed = True
        in_attr = INPUT_ATTRS.get(el.tag)
        if in_attr and el.get(in_attr):
            el.set(in_attr, _absolute(str(el.get(in_attr)), base))
        if el.tag == "vType" and el.get("id") in vtype_params:
            for key, value in vtype_params[str(el.get("id"))].items():
                for old in [p for p in el.findall("param") if p.get("key") == key]:
                    el.remove(old)
                ET.SubElement(el, "param", {"key": key, "value": value})
            changed = True
    if not changed:
        return src
    target = writer.copy_name(src)
    tree.write(target, encoding="unicode", xml_declaration=True)
    writer.copies.append(target)
    return target


def prepare_run_files(
    scenario: Scenario,
    workdir: Path,
    vtype_params: Mapping[str, Mapping[str, str]] | None = None,
) -> RunFiles:
    """Write the run's configuration (and the copies it needs) into `workdir`.

    vtype_params: vType id -> <param>s to set on it, in whichever file defines it.
    """
    # Absolute: SUMO resolves the copies' paths against the written config's own folder, so a
    # relative --out would be applied twice (out/x/sumo/out/x/sumo/a.rou.xml).
    workdir = workdir.resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    kinds = option_kinds()
    params = dict(vtype_params or {})
    writer = _Writer(workdir)
    if scenario.sumocfg is not None:
        root = ET.parse(scenario.sumocfg).getroot()
        base = scenario.sumocfg.parent
    else:
        root = ET.Element("configuration")
        ET.SubElement(ET.SubElement(root, "input"), "net-file", value=str(scenario.net))
        base = scenario.net.parent
    data_files = {"route-files": scenario.routes, "additional-files": scenario.additionals}
    seen: set[str] = set()
    for opt in root.iter():
        if "value" not in opt.attrib:
            continue
        name = kinds.canonical.get(opt.tag, opt.tag)
        value = opt.get("value", "")
        if name in data_files:
            seen.add(name)
            files = [_rewrite_data_file(p, writer, params) for p in data_files[name]]
            opt.set("value", ",".join(str(p) for p in files))
        elif name in kinds.outputs and value:
            opt.set("value", writer.output(value))
        elif name in kinds.inputs and value:
            opt.set("value", _absolute(value, base))
    inputs = root.find("input")
    if inputs is None:
        inputs = ET.SubElement(root, "input")
    for name, paths in data_files.items():
        if name not in seen and paths:
            files = [_rewrite_data_file(p, writer, params) for p in paths]
            ET.SubElement(inputs, name, value=",".join(str(p) for p in files))
    cfg = workdir / f"{scenario.name}.sumocfg"
    ET.ElementTree(root).write(cfg, encoding="unicode", xml_declaration=True)
    return RunFiles(cfg, tuple(writer.copies), tuple(dict.fromkeys(writer.outputs)))

"""constraints.txt pins every dependency the project names, inside the ranges it names."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
LAYER = (ROOT / "layers" / "advisory" / "requirements.txt").read_text().splitlines()
NAMED = [
    Requirement(r)
    for r in [*PROJECT["dependencies"], *PROJECT["optional-dependencies"]["dev"], *LAYER]
    if r.strip() and not r.startswith("#")
]


def pins(python: str) -> dict[str, str]:
    """name -> pinned version for one Python version (markers evaluated)."""
    env = {**default_environment(), "python_version": python}
    out: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        req = Requirement(line)
        (spec,) = req.specifier
        assert spec.operator == "==", line
        if req.marker is None or req.marker.evaluate(env):
            name = canonicalize_name(req.name)
            assert name not in out, f"{req.name} pinned twice for Python {python}"
            out[name] = spec.version
    return out


@pytest.mark.parametrize("python", ["3.11", "3.12", "3.13"])
def test_every_named_dependency_is_pinned_inside_its_range(python: str) -> None:
    pinned = pins(python)
    for req in NAMED:
        name = canonicalize_name(req.name)
        assert name in pinned, f"{req.name} has no pin in constraints.txt"
        assert req.specifier.contains(pinned[name]), f"{req.name}=={pinned[name]} not in {req}"


def test_the_layer_and_the_project_name_the_same_ranges() -> None:
    # the layer is what Lambda runs; the project installs the same core dependencies
    project = {
        canonicalize_name(Requirement(r).name): Requirement(r) for r in PROJECT["dependencies"]
    }
    for line in LAYER:
        if line.strip() and not line.startswith("#"):
            req = Requirement(line)
            assert str(project[canonicalize_name(req.name)].specifier) == str(req.specifier)


BUILT_LAYER = ROOT / ".aws-sam" / "build" / "AdvisoryLayer" / "python"


@pytest.mark.skipif(not BUILT_LAYER.is_dir(), reason="no sam build output (make sam-build)")
def test_the_built_layer_holds_the_pinned_versions() -> None:
    # make test builds first; what Lambda runs is what the figures were measured with
    built = {}
    for info in BUILT_LAYER.glob("*.dist-info"):
        name, version = info.name.removesuffix(".dist-info").rsplit("-", 1)
        built[canonicalize_name(name)] = version
    pinned = pins("3.12")  # the Lambda runtime
    assert built, "the layer holds no packages"
    for name, version in built.items():
        assert name in pinned, f"the layer holds {name}, which constraints.txt does not pin"
        assert version == pinned[name], f"layer {name}=={version}, constraints {pinned[name]}"

"""The core stack plus one signal stack per traffic signal, materialized in one session.

What ``cvadvisory signals deploy`` does on AWS with CloudFormation (docs/SAM.md, "One stack per
signal"), done here by ``template.materialize`` for the local and in-process clouds: the core
(template.yaml) once, then signal.yaml once per signal id with ``CoreStackName`` and the encoded
``SignalId``, each importing the core's exports. The event source mappings of the signal stacks
become the kinesis sources of the core's functions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import boto3

from advisory_cloud.naming import encode_signal_id, signal_stack_name, stream_name

from .api import ResourceNames
from .cfn import TemplateError, load_template
from .specs import FunctionSpec
from .template import DeployedStack, materialize
from .template_specs import resource_names

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_TEMPLATE = REPO_ROOT / "template.yaml"
DEFAULT_SIGNAL_TEMPLATE = REPO_ROOT / "signal.yaml"


@dataclass(frozen=True)
class Deployment:
    """A core stack and its signal stacks (signal id -> stack)."""

    core: DeployedStack
    signals: Mapping[str, DeployedStack]

    @property
    def stacks(self) -> tuple[DeployedStack, ...]:
        return (self.core, *self.signals.values())

    @property
    def names(self) -> ResourceNames:
        roles = {sid: s.outputs["ControllerRoleArn"] for sid, s in self.signals.items()}
        return resource_names(self.core.outputs, tuple(self.signals), roles)

    @property
    def functions(self) -> dict[str, FunctionSpec]:
        """The functions of every stack, each with the event source mappings that feed it."""
        out: dict[str, FunctionSpec] = {}
        by_name: dict[str, str] = {}
        for stack in self.stacks:
            for lid, spec in stack.functions.items():
                out[lid] = spec
                by_name[spec.name] = lid
        for stack in self.stacks:
            for m in stack.mappings:
                found = by_name.get(m.function_name)
                if found is None:
                    raise TemplateError(
                        f"{stack.stack_name}.{m.logical_id}: no function {m.function!r} in "
                        "this session"
                    )
                spec = out[found]
                out[found] = dataclasses.replace(
                    spec, kinesis_sources=(*spec.kinesis_sources, m.source)
                )
        return out


def deploy_stacks(
    session: boto3.Session,
    *,
    stack_name: str,
    region: str,
    signal_ids: Iterable[str] = (),
    parameters: Mapping[str, str] | None = None,
    template: Path = DEFAULT_TEMPLATE,
    signal_template: Path = DEFAULT_SIGNAL_TEMPLATE,
    signal_parameters: Mapping[str, str] | None = None,
) -> Deployment:
    """Materialize the core and one signal stack per id (duplicates collapsed, order kept);
    ``signal_parameters`` are given to every signal stack (e.g. ``EnhancedFanOut``)."""
    exports: dict[str, str] = {}
    core = materialize(
        load_template(template), dict(parameters or {}), stack_name, region, session,
        exports=exports,
    )  # fmt: skip
    prefix = core.outputs.get("SpatStreamPrefix")
    if prefix is None:
        raise TemplateError(f"{template} has no SpatStreamPrefix output")
    ids = list(dict.fromkeys(signal_ids))
    for sid in ids:
        stream_name(prefix, sid)  # ValueError naming the id before anything is created
    tpl = load_template(signal_template) if ids else {}
    signals: dict[str, DeployedStack] = {}
    for sid in ids:
        stack = materialize(
            tpl,
            {
                **dict(signal_parameters or {}),
                "CoreStackName": stack_name,
                "SignalId": encode_signal_id(sid),
            },
            signal_stack_name(stack_name, sid),
            region,
            session,
            exports=exports,
        )
        streams = {m.source.stream_name for m in stack.mappings}
        if streams != {stream_name(prefix, sid)}:
            raise TemplateError(
                f"{signal_template}: signal {sid!r} maps {sorted(streams)}, "
                f"expected {stream_name(prefix, sid)!r}"
            )
        signals[sid] = stack
    return Deployment(core, signals)

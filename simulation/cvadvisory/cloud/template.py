"""A template -> real resources on moto (or any boto3 endpoint), described as a DeployedStack.

The templates are the single source of truth: the local and in-process clouds create their
tables, streams and queues from template.yaml and signal.yaml and build their Lambda runtime and
Kinesis mapping emulator from :class:`FunctionSpec` / :class:`MappingSpec`, so nothing restates
a schema by hand. Parsing and intrinsics live in ``cfn.py``, resource creation in ``creator.py``,
the reading of specs and stack outputs in ``template_specs.py``; several stacks of one session
are combined by ``stacks.py``.

Resource types: AWS::DynamoDB::Table, AWS::Kinesis::Stream, AWS::Kinesis::StreamConsumer,
AWS::SQS::Queue, AWS::IAM::Role, AWS::IAM::ManagedPolicy, AWS::IAM::Policy, AWS::Logs::LogGroup,
AWS::Cognito::IdentityPool (created); AWS::Serverless::Function and
AWS::Lambda::EventSourceMapping (described: the local runtime and esm.py play them). The IAM
resources are also described (``DeployedStack.described``) and so is
AWS::Cognito::IdentityPoolRoleAttachment, which moto cannot store. The local clouds do not
enforce IAM; tests that do (moto's IAM enforcement) find the roles created. Other types are
resolved by name only (e.g. the layer). Outputs with ``Export`` are published to the
session's exports, which later stacks read with ``Fn::ImportValue``.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import boto3

from .api import ResourceNames
from .cfn import Resolver, TemplateError, Unresolved, deep_merge, scalar_str
from .creator import Creator, iam_name
from .specs import DescribedResource, FunctionSpec, MappingSpec
from .template_specs import esm_spec, function_spec, resource_names


@dataclass(frozen=True)
class DeployedStack:
    stack_name: str
    region: str
    account_id: str
    parameters: Mapping[str, str]
    outputs: Mapping[str, str]
    functions: Mapping[str, FunctionSpec]
    physical_ids: Mapping[str, str] = field(default_factory=dict)  # logical id -> Ref value
    exports: Mapping[str, str] = field(default_factory=dict)  # export name -> value
    mappings: tuple[MappingSpec, ...] = ()
    described: Mapping[str, DescribedResource] = field(default_factory=dict)
    output_exports: Mapping[str, str] = field(default_factory=dict)  # output -> export name

    @property
    def names(self) -> ResourceNames:
        """A core stack's contract outputs (no signals: see stacks.Deployment)."""
        return resource_names(self.outputs)


# --- materialization ------------------------------------------------------------------------------

_CREATED = {
    "AWS::DynamoDB::Table": "TableName",
    "AWS::Kinesis::Stream": "Name",
    "AWS::SQS::Queue": "QueueName",
    "AWS::Logs::LogGroup": "LogGroupName",
    "AWS::Cognito::IdentityPool": "IdentityPoolName",
}
_POOL_ROLES = "AWS::Cognito::IdentityPoolRoleAttachment"
# Ref is known only once created: a queue's is its URL, an ESM's its UUID, a pool's its id.
_REF_AFTER_CREATE = ("AWS::SQS::Queue", "AWS::Cognito::IdentityPool", _POOL_ROLES)
_FUNCTIONS = ("AWS::Serverless::Function", "AWS::Lambda::Function")
_LAYERS = ("AWS::Serverless::LayerVersion", "AWS::Lambda::LayerVersion")
_ESM = "AWS::Lambda::EventSourceMapping"
_CONSUMER = "AWS::Kinesis::StreamConsumer"  # enhanced fan-out (signal.yaml EnhancedFanOut)
# Ref property and ARN resource kind of the IAM types (arn:aws:iam::<account>:<kind>/<name>)
_IAM = {
    "AWS::IAM::Role": ("RoleName", "role"),
    "AWS::IAM::ManagedPolicy": ("ManagedPolicyName", "policy"),
    "AWS::IAM::Policy": ("PolicyName", None),
    "AWS::IAM::User": ("UserName", "user"),
    "AWS::IAM::Group": ("GroupName", "group"),
    "AWS::IAM::InstanceProfile": ("InstanceProfileName", "instance-profile"),
}


def _physical_name(logical: str, rtype: str, props: Mapping[str, Any], stack: str) -> str | None:
    """The name CloudFormation would generate, or None when a property names the resource."""
    explicit = _CREATED.get(rtype) or (
        "FunctionName" if rtype in _FUNCTIONS else (_IAM[rtype][0] if rtype in _IAM else None)
    )
    if explicit is not None and explicit in props:
        return None  # resolved from the property
    name = f"{stack}-{logical}"
    return iam_name(name) if rtype in _IAM else name


def materialize(
    template: Mapping[str, Any],
    parameters: Mapping[str, str],
    stack_name: str,
    region: str,
    session: boto3.Session,
    *,
    exports: dict[str, str] | None = None,
) -> DeployedStack:
    """Create the template's tables, streams and queues through ``session`` and describe its
    functions, event source mappings and IAM resources. Physical names are
    ``{stack_name}-{LogicalId}`` unless the template names them. ``exports`` is the session's
    export table: ``Fn::ImportValue`` reads it and this stack's exports are added to it."""
    session_exports = exports if exports is not None else {}
    resources: dict[str, Any] = dict(template.get("Resources") or {})
    creator = Creator(session, region)

    def account() -> str:
        if creator.account is None:
            creator.account = session.client("sts", region_name=region).get_caller_identity()[
                "Account"
            ]
        return creator.account

    r = Resolver(template, parameters, stack_name, region, account, imports=session_exports)
    active = {
        lid: res
        for lid, res in resources.items()
        if "Condition" not in res or r.condition(res["Condition"])
    }
    template_dir = Path(str(template.get("__path__", "template.yaml"))).resolve().parent

    # Names first (Ref of a table/stream/function is its name), then creation in dependency
    # order: a resource whose properties need an attribute not yet known is retried later.
    for lid, res in active.items():
        rtype = res["Type"]
        fixed = _physical_name(lid, rtype, res.get("Properties") or {}, stack_name)
        if rtype in _LAYERS:
            r.refs[lid] = f"arn:aws:lambda:{region}:{{account}}:layer:{stack_name}-{lid}:1"
        elif fixed is not None and rtype not in (*_REF_AFTER_CREATE, _ESM, _CONSUMER):
            r.refs[lid] = fixed  # a queue's Ref is its URL, an ESM's its UUID: known later
    pending = dict(active)
    mappings: list[tuple[str, dict[str, Any]]] = []
    described: dict[str, DescribedResource] = {}
    while pending:
        progress = False
        for lid in list(pending):
            res = pending.pop(lid)
            try:
                props = r.resolve(res.get("Properties") or {})
            except Unresolved:
                pending[lid] = res
                continue
            _create(lid, res["Type"], props, r, creator, account, stack_name, region)
            if res["Type"] == _ESM:
                mappings.append((lid, props))
            elif res["Type"] in _IAM or res["Type"] == _POOL_ROLES:
                described[lid] = DescribedResource(lid, res["Type"], r.refs[lid], props)
            progress = True
        if pending and not progress:
            raise TemplateError(f"cannot resolve resources {sorted(pending)} (cycle or unknown)")

    # Layer refs were placeholders until the account was known.
    for lid, value in list(r.refs.items()):
        if "{account}" in value:
            r.refs[lid] = value.replace("{account}", account())

    globals_fn = (template.get("Globals") or {}).get("Function") or {}
    functions: dict[str, FunctionSpec] = {}
    for lid, res in active.items():
        if res["Type"] != "AWS::Serverless::Function":
            continue
        props = r.resolve(deep_merge(globals_fn, res.get("Properties") or {}))
        functions[lid] = function_spec(lid, r.refs[lid], props, template_dir, creator.queue_url)

    outputs: dict[str, str] = {}
    own_exports: dict[str, str] = {}
    output_exports: dict[str, str] = {}
    for name, out in (template.get("Outputs") or {}).items():
        if "Condition" in out and not r.condition(out["Condition"]):
            continue
        outputs[name] = scalar_str(r.resolve(out["Value"]))
        if "Export" in out:
            export = scalar_str(r.resolve(out["Export"]["Name"]))
            if export in session_exports or export in own_exports:
                raise TemplateError(f"export {export!r} already exists in this session")
            own_exports[export] = outputs[name]
            output_exports[name] = export
    session_exports.update(own_exports)

    return DeployedStack(
        stack_name=stack_name,
        region=region,
        account_id=account(),
        parameters=dict(r.params),
        outputs=outputs,
        functions=functions,
        physical_ids=dict(r.refs),
        exports=own_exports,
        mappings=tuple(
            MappingSpec(
                lid, str(p["FunctionName"]), esm_spec(lid, p, creator.queue_url, r.refs[lid])
            )
            for lid, p in mappings
        ),
        described=described,
        output_exports=output_exports,
    )


def _create(
    lid: str,
    rtype: str,
    props: Mapping[str, Any],
    r: Resolver,
    creator: Creator,
    account: Any,
    stack_name: str,
    region: str,
) -> None:
    """Create (or name) one resource and record its Ref and attributes in the resolver."""
    if rtype in _CREATED:
        name = props.get(_CREATED[rtype]) or f"{stack_name}-{lid}"
        if rtype == "AWS::DynamoDB::Table":
            attrs = creator.table(name, props)
            r.refs[lid] = name
        elif rtype == "AWS::Kinesis::Stream":
            attrs = creator.stream(name, props)
            r.refs[lid] = name
        elif rtype == "AWS::Logs::LogGroup":
            attrs = creator.log_group(name, props, account())
            r.refs[lid] = name
        elif rtype == "AWS::Cognito::IdentityPool":
            attrs = creator.identity_pool(name, props)
            r.refs[lid] = attrs.pop("Ref")
        else:
            attrs = creator.queue(name, props)
            r.refs[lid] = attrs.pop("Ref")
        for attr, value in attrs.items():
            r.attrs[(lid, attr)] = value
    elif rtype in _FUNCTIONS:
        name = str(props.get("FunctionName") or r.refs[lid])
        r.refs[lid] = name
        r.attrs[(lid, "Arn")] = f"arn:aws:lambda:{region}:{account()}:function:{name}"
    elif rtype == _CONSUMER:
        attrs = creator.stream_consumer(str(props["ConsumerName"]), str(props["StreamARN"]))
        r.refs[lid] = attrs["ConsumerARN"]  # Ref of a stream consumer is its ARN
        for attr, value in attrs.items():
            r.attrs[(lid, attr)] = value
    elif rtype == _ESM:
        r.refs[lid] = str(uuid.uuid5(uuid.NAMESPACE_URL, f"{stack_name}/{lid}"))
    elif rtype == "AWS::IAM::Role":
        name = str(props.get("RoleName") or r.refs[lid])
        r.refs[lid] = name
        for attr, value in creator.role(name, props).items():
            r.attrs[(lid, attr)] = value
    elif rtype == "AWS::IAM::ManagedPolicy":
        name = str(props.get("ManagedPolicyName") or r.refs[lid])
        attrs = creator.managed_policy(name, props)
        r.refs[lid] = attrs["Ref"]  # a managed policy's Ref is its ARN
        r.attrs[(lid, "PolicyArn")] = attrs["PolicyArn"]
    elif rtype == "AWS::IAM::Policy":
        name = str(props.get("PolicyName") or r.refs[lid])
        r.refs[lid] = name
        for role in props.get("Roles") or []:
            creator.iam.put_role_policy(
                RoleName=str(role),
                PolicyName=name,
                PolicyDocument=json.dumps(props["PolicyDocument"]),
            )
    elif rtype in _IAM:  # users, groups, instance profiles: named and described, not created
        prop, kind = _IAM[rtype]
        name = str(props.get(prop) or r.refs[lid])
        r.refs[lid] = name
        if kind is not None:
            r.attrs[(lid, "Arn")] = f"arn:aws:iam::{account()}:{kind}/{name}"
    elif rtype == _POOL_ROLES:  # moto has no SetIdentityPoolRoles; the Ref is the pool's id
        r.refs[lid] = str(props["IdentityPoolId"])

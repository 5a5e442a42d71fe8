"""template.yaml -> real resources on moto (or any boto3 endpoint), and the functions' specs.

The SAM template is the single source of truth: the local and in-process clouds create their
tables, streams and queues from its resource definitions and build their Lambda runtime and
Kinesis mapping emulator from :class:`FunctionSpec`, so nothing restates a schema by hand.

Supported: every CloudFormation short-form tag; Parameters (defaults + overrides), Conditions,
``Ref``, ``Fn::GetAtt``, ``Fn::Sub``, ``Fn::If``, ``Fn::Equals``, ``Fn::Not``, ``Fn::And``,
``Fn::Or``, ``Fn::Select``, ``Fn::Join``, ``Fn::Split``, ``AWS::NoValue`` and the pseudo
parameters; SAM ``Globals.Function`` merging; resource types AWS::DynamoDB::Table,
AWS::Kinesis::Stream, AWS::SQS::Queue (created) and AWS::Serverless::Function (described).
Other resource types are resolved by name only (e.g. the layer).
"""

from __future__ import annotations

import copy
import json
import re
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import boto3
import yaml
from botocore.exceptions import ClientError

from .api import ResourceNames

# --- YAML with CloudFormation tags --------------------------------------------------------------

_TAGS = (
    "And", "Base64", "Cidr", "Equals", "FindInMap", "GetAZs", "If", "ImportValue", "Join",
    "Length", "Not", "Or", "Select", "Split", "Sub", "ToJsonString", "Transform",
)  # fmt: skip


class _CfnLoader(yaml.SafeLoader):
    """SafeLoader without the timestamp resolver ("2010-09-09" stays a string) + CFN tags."""


_CfnLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:timestamp"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def _node_value(loader: yaml.SafeLoader, node: yaml.Node) -> Any:
    if isinstance(node, yaml.ScalarNode):
        return loader.construct_scalar(node)
    if isinstance(node, yaml.SequenceNode):
        return loader.construct_sequence(node, deep=True)
    assert isinstance(node, yaml.MappingNode)
    return loader.construct_mapping(node, deep=True)


def _make_constructor(name: str) -> Callable[[yaml.SafeLoader, yaml.Node], Any]:
    def construct(loader: yaml.SafeLoader, node: yaml.Node) -> Any:
        value = _node_value(loader, node)
        if name == "Ref":
            return {"Ref": value}
        if name == "Condition":
            return {"Condition": value}
        if name == "GetAtt" and isinstance(value, str):
            logical, _, attr = value.partition(".")
            return {"Fn::GetAtt": [logical, attr]}
        return {f"Fn::{name}": value}

    return construct


for _tag in (*_TAGS, "Ref", "Condition", "GetAtt"):
    _CfnLoader.add_constructor(f"!{_tag}", _make_constructor(_tag))


def load_template(path: str | Path) -> dict[str, Any]:
    """Parse a CloudFormation/SAM YAML template, short-form tags turned into long form."""
    with open(path, encoding="utf-8") as fh:
        doc = yaml.load(fh, Loader=_CfnLoader)
    if not isinstance(doc, dict) or "Resources" not in doc:
        raise ValueError(f"{path} is not a CloudFormation template")
    doc["__path__"] = str(Path(path).resolve())
    return doc


# --- specs handed to the local cloud ------------------------------------------------------------


@dataclass(frozen=True)
class EventInvokeSpec:
    max_retry_attempts: int
    max_event_age_s: int
    on_failure_queue_url: str | None


@dataclass(frozen=True)
class EsmSpec:
    """A Kinesis event source mapping of a function (SAM ``Events`` of Type Kinesis)."""

    stream_name: str
    stream_arn: str
    batch_size: int
    max_batching_window_s: int
    starting_position: str
    report_batch_item_failures: bool
    bisect_on_error: bool
    max_retry_attempts: int  # -1 = infinite (the AWS default)
    max_record_age_s: int  # -1 = infinite (the AWS default)
    on_failure_queue_url: str | None
    enabled: bool = True


@dataclass(frozen=True)
class FunctionSpec:
    logical_id: str
    name: str
    handler: str
    code_dir: Path
    runtime: str
    timeout_s: int
    memory_mb: int
    reserved_concurrency: int | None
    environment: Mapping[str, str]
    event_invoke_config: EventInvokeSpec | None
    kinesis_sources: tuple[EsmSpec, ...]
    layers: tuple[str, ...] = ()

    @property
    def module_path(self) -> Path:
        """File of the handler module (``app.lambda_handler`` -> code_dir/app.py)."""
        module, _, _ = self.handler.rpartition(".")
        return self.code_dir / (module.replace(".", "/") + ".py")

    @property
    def function_name(self) -> str:
        return self.handler.rpartition(".")[2]


@dataclass(frozen=True)
class DeployedStack:
    stack_name: str
    region: str
    account_id: str
    parameters: Mapping[str, str]
    outputs: Mapping[str, str]
    functions: Mapping[str, FunctionSpec]
    physical_ids: Mapping[str, str] = field(default_factory=dict)  # logical id -> Ref value

    @property
    def names(self) -> ResourceNames:
        """The contract outputs as ResourceNames (TemplateError if the template lacks them)."""
        return resource_names(self.outputs)


# --- intrinsic resolution -------------------------------------------------------------------------

# Stack outputs the driver reads (docs/ARCHITECTURE.md): their names are a contract.
CONTRACT_OUTPUTS = (
    "TrajectoryTableName", "AdvisoryTableName", "SignalHistoryTableName", "IntersectionTableName",
    "PlatoonAssignerName", "PlatoonOptimizerName", "SpatFailureQueueUrl",
    "OptimizerFailureQueueUrl", "TileSizeM", "SignalStreams",
)  # fmt: skip

_NO_VALUE = object()
_SUB_VAR = re.compile(r"\$\{([^}]+)\}")
_SUPPORTED = ("AWS::DynamoDB::Table", "AWS::Kinesis::Stream", "AWS::SQS::Queue")


class TemplateError(ValueError):
    """The template uses something this resolver does not support, or is inconsistent."""


class _Unresolved(Exception):
    """An attribute of a resource that has not been created yet (resolution is retried)."""


class _Resolver:
    def __init__(
        self,
        template: Mapping[str, Any],
        parameters: Mapping[str, str],
        stack_name: str,
        region: str,
        account: Callable[[], str],
    ) -> None:
        self.template = template
        self.stack_name = stack_name
        self.region = region
        self._account = account
        self.params = self._parameters(parameters)
        self.refs: dict[str, str] = {}  # logical id -> Ref value
        self.attrs: dict[tuple[str, str], str] = {}
        self._conditions: dict[str, bool] = {}

    def _parameters(self, overrides: Mapping[str, str]) -> dict[str, str]:
        decl = self.template.get("Parameters", {}) or {}
        unknown = set(overrides) - set(decl)
        if unknown:
            raise TemplateError(f"unknown parameters {sorted(unknown)}")
        out: dict[str, str] = {}
        for name, spec in decl.items():
            if name in overrides:
                value = str(overrides[name])
            elif "Default" in spec:
                value = _scalar_str(spec["Default"])
            else:
                raise TemplateError(f"parameter {name} has no default and no value")
            allowed = spec.get("AllowedValues")
            if allowed is not None and value not in [_scalar_str(a) for a in allowed]:
                raise TemplateError(f"parameter {name}={value!r} not in {allowed}")
            pattern = spec.get("AllowedPattern")
            if pattern is not None and not re.fullmatch(pattern, value):
                raise TemplateError(f"parameter {name}={value!r} does not match {pattern}")
            if spec.get("Type") == "Number":
                number = float(value)
                if "MinValue" in spec and number < float(spec["MinValue"]):
                    raise TemplateError(f"parameter {name}={value} < MinValue")
                if "MaxValue" in spec and number > float(spec["MaxValue"]):
                    raise TemplateError(f"parameter {name}={value} > MaxValue")
            out[name] = value
        return out

    def pseudo(self, name: str) -> str:
        if name == "AWS::Region":
            return self.region
        if name == "AWS::StackName":
            return self.stack_name
        if name == "AWS::AccountId":
            return self._account()
        if name == "AWS::Partition":
            return "aws"
        if name == "AWS::URLSuffix":
            return "amazonaws.com"
        if name == "AWS::StackId":
            return (
                f"arn:aws:cloudformation:{self.region}:{self._account()}:stack/"
                f"{self.stack_name}/00000000-0000-0000-0000-000000000000"
            )
        raise TemplateError(f"unsupported pseudo parameter {name}")

    def condition(self, name: str) -> bool:
        if name not in self._conditions:
            decl = (self.template.get("Conditions") or {}).get(name)
            if decl is None:
                raise TemplateError(f"unknown condition {name}")
            value = self.resolve(decl)
            if not isinstance(value, bool):
                raise TemplateError(f"condition {name} is not boolean")
            self._conditions[name] = value
        return self._conditions[name]

    def ref(self, name: str) -> str:
        if name in self.params:
            return self.params[name]
        if name.startswith("AWS::"):
            return self.pseudo(name)
        if name in self.refs:
            return self.refs[name]
        if name in (self.template.get("Resources") or {}):
            raise _Unresolved(name)
        raise TemplateError(f"Ref to unknown {name}")

    def get_att(self, logical: str, attr: str) -> str:
        key = (logical, attr)
        if key in self.attrs:
            return self.attrs[key]
        if logical in (self.template.get("Resources") or {}):
            raise _Unresolved(f"{logical}.{attr}")
        raise TemplateError(f"GetAtt of unknown resource {logical}")

    def _sub(self, text: str, variables: Mapping[str, Any]) -> str:
        def repl(m: re.Match[str]) -> str:
            name = m.group(1)
            if name.startswith("!"):
                return "${" + name[1:] + "}"
            if name in variables:
                return _scalar_str(self.resolve(variables[name]))
            if "." in name and not name.startswith("AWS::"):
                logical, _, attr = name.partition(".")
                return self.get_att(logical, attr)
            return self.ref(name)

        return _SUB_VAR.sub(repl, text)

    def resolve(self, value: Any) -> Any:
        """Resolve intrinsics in ``value``; ``AWS::NoValue`` removes the key/element."""
        if isinstance(value, list):
            items = [self.resolve(v) for v in value]
            return [v for v in items if v is not _NO_VALUE]
        if not isinstance(value, dict):
            return value
        if len(value) == 1:
            ((key, arg),) = value.items()
            if key == "Ref":
                return _NO_VALUE if arg == "AWS::NoValue" else self.ref(arg)
            if key == "Condition" and isinstance(arg, str):
                return self.condition(arg)
            if key.startswith("Fn::"):
                return self._fn(key[4:], arg)
        out: dict[str, Any] = {}
        for k, v in value.items():
            r = self.resolve(v)
            if r is not _NO_VALUE:
                out[k] = r
        return out

    def _fn(self, fn: str, arg: Any) -> Any:
        if fn == "GetAtt":
            logical, attr = arg.split(".", 1) if isinstance(arg, str) else arg
            return self.get_att(logical, self.resolve(attr))
        if fn == "Sub":
            if isinstance(arg, str):
                return self._sub(arg, {})
            text, variables = arg
            return self._sub(text, variables)
        if fn == "If":
            cond, yes, no = arg
            return self.resolve(yes if self.condition(cond) else no)
        if fn == "Equals":
            a, b = (self.resolve(x) for x in arg)
            return _scalar_str(a) == _scalar_str(b)
        if fn == "Not":
            (inner,) = arg
            return not self._bool(inner)
        if fn == "And":
            return all(self._bool(x) for x in arg)
        if fn == "Or":
            return any(self._bool(x) for x in arg)
        if fn == "Select":
            index, items = arg
            items = self.resolve(items)
            return items[int(self.resolve(index))]
        if fn == "Join":
            sep, items = arg
            return sep.join(_scalar_str(x) for x in self.resolve(items))
        if fn == "Split":
            sep, text = arg
            return _scalar_str(self.resolve(text)).split(sep)
        raise TemplateError(f"unsupported intrinsic Fn::{fn}")

    def _bool(self, value: Any) -> bool:
        resolved = self.resolve(value)
        if not isinstance(resolved, bool):
            raise TemplateError(f"{value!r} is not a condition")
        return resolved


def _scalar_str(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _bool_prop(value: Any, default: bool) -> bool:
    if value is None:
        return default
    if isinstance(value, str):
        return value.lower() == "true"
    return bool(value)


def _deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """SAM Globals semantics: maps merge recursively, the resource's scalars/lists win
    (except Layers, which SAM prepends from Globals)."""
    out = copy.deepcopy(dict(base))
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        elif k == "Layers" and isinstance(v, list) and isinstance(out.get(k), list):
            out[k] = out[k] + v
        else:
            out[k] = copy.deepcopy(v)
    return out


# --- materialization ------------------------------------------------------------------------------


class _Creator:
    def __init__(self, session: boto3.Session, region: str) -> None:
        self.ddb = session.client("dynamodb", region_name=region)
        self.kinesis = session.client("kinesis", region_name=region)
        self.sqs = session.client("sqs", region_name=region)
        self.account: str | None = None
        self.queue_url_by_arn: dict[str, str] = {}

    def _learn_account(self, arn: str) -> None:
        if self.account is None:
            parts = arn.split(":")
            if len(parts) > 4 and parts[4]:
                self.account = parts[4]

    def table(self, name: str, props: Mapping[str, Any]) -> dict[str, str]:
        kwargs: dict[str, Any] = {
            "TableName": name,
            "AttributeDefinitions": props["AttributeDefinitions"],
            "KeySchema": props["KeySchema"],
            "BillingMode": props.get("BillingMode", "PROVISIONED"),
        }
        if kwargs["BillingMode"] == "PROVISIONED":
            kwargs["ProvisionedThroughput"] = props["ProvisionedThroughput"]
        for key in ("GlobalSecondaryIndexes", "LocalSecondaryIndexes", "StreamSpecification"):
            if key in props:
                kwargs[key] = props[key]
        sse = props.get("SSESpecification")
        if sse is not None:  # CloudFormation spells it SSEEnabled, the API Enabled
            spec: dict[str, Any] = {"Enabled": _bool_prop(sse.get("SSEEnabled"), False)}
            if "SSEType" in sse:
                spec["SSEType"] = sse["SSEType"]
            if "KMSMasterKeyId" in sse:
                spec["KMSMasterKeyId"] = sse["KMSMasterKeyId"]
            kwargs["SSESpecification"] = spec
        if props.get("Tags"):
            kwargs["Tags"] = props["Tags"]
        try:
            desc = self.ddb.create_table(**kwargs)["TableDescription"]
        except ClientError as err:
            if err.response["Error"]["Code"] != "ResourceInUseException":
                raise
            desc = self.ddb.describe_table(TableName=name)["Table"]
        ttl = props.get("TimeToLiveSpecification")
        if ttl is not None and _bool_prop(ttl.get("Enabled"), False):
            self.ddb.update_time_to_live(
                TableName=name,
                TimeToLiveSpecification={"AttributeName": ttl["AttributeName"], "Enabled": True},
            )
        arn = desc["TableArn"]
        self._learn_account(arn)
        attrs = {"Arn": arn}
        if desc.get("LatestStreamArn"):
            attrs["StreamArn"] = desc["LatestStreamArn"]
        return attrs

    def stream(self, name: str, props: Mapping[str, Any]) -> dict[str, str]:
        kwargs: dict[str, Any] = {"StreamName": name}
        mode = (props.get("StreamModeDetails") or {}).get("StreamMode", "PROVISIONED")
        kwargs["StreamModeDetails"] = {"StreamMode": mode}
        if mode == "PROVISIONED":
            kwargs["ShardCount"] = int(props.get("ShardCount", 1))
        try:
            self.kinesis.create_stream(**kwargs)
        except ClientError as err:
            if err.response["Error"]["Code"] != "ResourceInUseException":
                raise
        summary = self._wait_active(name)
        if "RetentionPeriodHours" in props and int(props["RetentionPeriodHours"]) > 24:
            self.kinesis.increase_stream_retention_period(
                StreamName=name, RetentionPeriodHours=int(props["RetentionPeriodHours"])
            )
        enc = props.get("StreamEncryption")
        if enc is not None and summary.get("EncryptionType", "NONE") == "NONE":
            self.kinesis.start_stream_encryption(
                StreamName=name, EncryptionType=enc["EncryptionType"], KeyId=enc["KeyId"]
            )
            summary = self._wait_active(name)
        tags = {t["Key"]: _scalar_str(t["Value"]) for t in props.get("Tags", [])}
        if tags:
            self.kinesis.add_tags_to_stream(StreamName=name, Tags=tags)
        arn = summary["StreamARN"]
        self._learn_account(arn)
        return {"Arn": arn}

    def _wait_active(self, name: str, timeout_s: float = 60.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while True:
            summary: dict[str, Any] = dict(
                self.kinesis.describe_stream_summary(StreamName=name)["StreamDescriptionSummary"]
            )
            if summary["StreamStatus"] == "ACTIVE":
                return summary
            if time.monotonic() > deadline:
                raise TimeoutError(f"stream {name} not ACTIVE after {timeout_s} s")
            time.sleep(0.1)

    def queue(self, name: str, props: Mapping[str, Any]) -> dict[str, str]:
        attributes: dict[str, str] = {}
        for key in (
            "DelaySeconds", "MaximumMessageSize", "MessageRetentionPeriod",
            "ReceiveMessageWaitTimeSeconds", "VisibilityTimeout", "SqsManagedSseEnabled",
            "KmsMasterKeyId", "FifoQueue", "ContentBasedDeduplication",
        ):  # fmt: skip
            if key in props:
                attributes[key] = _scalar_str(props[key])
        if "RedrivePolicy" in props:
            attributes["RedrivePolicy"] = json.dumps(props["RedrivePolicy"])
        url = self.sqs.create_queue(QueueName=name, Attributes=cast(Any, attributes))["QueueUrl"]
        arn = self.sqs.get_queue_attributes(QueueUrl=url, AttributeNames=["QueueArn"])[
            "Attributes"
        ]["QueueArn"]
        self._learn_account(arn)
        self.queue_url_by_arn[arn] = url
        return {"Ref": url, "Arn": arn, "QueueUrl": url, "QueueName": name}


def _physical_name(logical: str, rtype: str, props: Mapping[str, Any], stack: str) -> str | None:
    explicit = {
        "AWS::DynamoDB::Table": "TableName",
        "AWS::Kinesis::Stream": "Name",
        "AWS::SQS::Queue": "QueueName",
        "AWS::Serverless::Function": "FunctionName",
        "AWS::Lambda::Function": "FunctionName",
    }.get(rtype)
    if explicit is not None and explicit in props:
        return None  # resolved from the property
    return f"{stack}-{logical}"


def materialize(
    template: Mapping[str, Any],
    parameters: Mapping[str, str],
    stack_name: str,
    region: str,
    session: boto3.Session,
) -> DeployedStack:
    """Create the template's tables, streams and queues through ``session`` and describe its
    functions. Physical names are ``{stack_name}-{LogicalId}`` unless the template names them."""
    resources: dict[str, Any] = dict(template.get("Resources") or {})
    creator = _Creator(session, region)

    def account() -> str:
        if creator.account is None:
            creator.account = session.client("sts", region_name=region).get_caller_identity()[
                "Account"
            ]
        return creator.account

    r = _Resolver(template, parameters, stack_name, region, account)
    active = {
        lid: res
        for lid, res in resources.items()
        if "Condition" not in res or r.condition(res["Condition"])
    }
    template_dir = Path(str(template.get("__path__", "template.yaml"))).resolve().parent

    # Names first (Ref of a table/stream/function is its name), then creation in dependency
    # order: a resource whose properties need an attribute not yet known is retried later.
    pending: dict[str, Any] = {}
    for lid, res in active.items():
        rtype = res["Type"]
        props = res.get("Properties") or {}
        fixed = _physical_name(lid, rtype, props, stack_name)
        if rtype == "AWS::SQS::Queue":
            pass  # Ref of a queue is its URL, known only once created
        elif rtype in ("AWS::Serverless::LayerVersion", "AWS::Lambda::LayerVersion"):
            r.refs[lid] = f"arn:aws:lambda:{region}:{{account}}:layer:{stack_name}-{lid}:1"
        elif fixed is not None:
            r.refs[lid] = fixed
        pending[lid] = res

    created: dict[str, dict[str, Any]] = {}
    while True:
        progress = False
        for lid in list(pending):
            res = pending[lid]
            rtype = res["Type"]
            try:
                props = r.resolve(res.get("Properties") or {})
            except _Unresolved:
                continue
            if rtype in _SUPPORTED:
                name_prop = {
                    "AWS::DynamoDB::Table": "TableName",
                    "AWS::Kinesis::Stream": "Name",
                    "AWS::SQS::Queue": "QueueName",
                }[rtype]
                name = props.get(name_prop) or f"{stack_name}-{lid}"
                if rtype == "AWS::DynamoDB::Table":
                    attrs = creator.table(name, props)
                    r.refs[lid] = name
                elif rtype == "AWS::Kinesis::Stream":
                    attrs = creator.stream(name, props)
                    r.refs[lid] = name
                else:
                    attrs = creator.queue(name, props)
                    r.refs[lid] = attrs.pop("Ref")
                for attr, value in attrs.items():
                    r.attrs[(lid, attr)] = value
            elif rtype in ("AWS::Serverless::Function", "AWS::Lambda::Function"):
                name = r.refs[lid] if "FunctionName" not in props else str(props["FunctionName"])
                r.refs[lid] = name
                r.attrs[(lid, "Arn")] = f"arn:aws:lambda:{region}:{account()}:function:{name}"
            created[lid] = props
            del pending[lid]
            progress = True
        if not pending:
            break
        if not progress:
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
        merged = _deep_merge(globals_fn, res.get("Properties") or {})
        props = r.resolve(merged)
        functions[lid] = _function_spec(lid, r.refs[lid], props, template_dir, r, creator)

    outputs: dict[str, str] = {}
    for name, out in (template.get("Outputs") or {}).items():
        if "Condition" in out and not r.condition(out["Condition"]):
            continue
        outputs[name] = _scalar_str(r.resolve(out["Value"]))

    return DeployedStack(
        stack_name=stack_name,
        region=region,
        account_id=account(),
        parameters=dict(r.params),
        outputs=outputs,
        functions=functions,
        physical_ids=dict(r.refs),
    )


def _function_spec(
    lid: str,
    name: str,
    props: Mapping[str, Any],
    template_dir: Path,
    r: _Resolver,
    creator: _Creator,
) -> FunctionSpec:
    def queue_url(dest: Mapping[str, Any] | None) -> str | None:
        if not dest:
            return None
        on_failure = dest.get("OnFailure") or {}
        arn = on_failure.get("Destination")
        if arn is None:
            return None
        if arn not in creator.queue_url_by_arn:
            raise TemplateError(f"{lid}: on-failure destination {arn} is not a queue of the stack")
        return creator.queue_url_by_arn[arn]

    eic = props.get("EventInvokeConfig")
    event_invoke = (
        EventInvokeSpec(
            max_retry_attempts=int(eic.get("MaximumRetryAttempts", 2)),
            max_event_age_s=int(eic.get("MaximumEventAgeInSeconds", 21600)),
            on_failure_queue_url=queue_url(eic.get("DestinationConfig")),
        )
        if eic
        else None
    )
    arn_to_stream = {
        arn: r.refs[k]
        for (k, attr), arn in r.attrs.items()
        if attr == "Arn" and r.template["Resources"][k]["Type"] == "AWS::Kinesis::Stream"
    }
    sources: list[EsmSpec] = []
    for ev_name, ev in (props.get("Events") or {}).items():
        if ev.get("Type") != "Kinesis":
            continue
        p = ev.get("Properties") or {}
        arn = p["Stream"]
        if arn not in arn_to_stream:
            raise TemplateError(f"{lid}.{ev_name}: stream {arn} is not a stream of the stack")
        sources.append(
            EsmSpec(
                stream_name=arn_to_stream[arn],
                stream_arn=arn,
                batch_size=int(p.get("BatchSize", 100)),
                max_batching_window_s=int(p.get("MaximumBatchingWindowInSeconds", 0)),
                starting_position=str(p.get("StartingPosition", "LATEST")),
                report_batch_item_failures="ReportBatchItemFailures"
                in (p.get("FunctionResponseTypes") or []),
                bisect_on_error=_bool_prop(p.get("BisectBatchOnFunctionError"), False),
                max_retry_attempts=int(p.get("MaximumRetryAttempts", -1)),
                max_record_age_s=int(p.get("MaximumRecordAgeInSeconds", -1)),
                on_failure_queue_url=queue_url(p.get("DestinationConfig")),
                enabled=_bool_prop(p.get("Enabled"), True),
            )
        )
    env = (props.get("Environment") or {}).get("Variables") or {}
    code_uri = props.get("CodeUri")
    if not isinstance(code_uri, str):
        raise TemplateError(f"{lid}: only a local CodeUri directory is supported")
    reserved = props.get("ReservedConcurrentExecutions")
    return FunctionSpec(
        logical_id=lid,
        name=name,
        handler=str(props["Handler"]),
        code_dir=(template_dir / code_uri).resolve(),
        runtime=str(props.get("Runtime", "")),
        timeout_s=int(props.get("Timeout", 3)),
        memory_mb=int(props.get("MemorySize", 128)),
        reserved_concurrency=None if reserved is None else int(reserved),
        environment={k: _scalar_str(v) for k, v in env.items()},
        event_invoke_config=event_invoke,
        kinesis_sources=tuple(sources),
        layers=tuple(str(x) for x in props.get("Layers") or ()),
    )


def resource_names(outputs: Mapping[str, str]) -> ResourceNames:
    """The driver's view of a stack, from its outputs (docs/ARCHITECTURE.md names)."""
    missing = sorted(set(CONTRACT_OUTPUTS) - set(outputs))
    if missing:
        raise TemplateError(f"stack outputs lack {missing}")
    streams: dict[str, str] = {}
    for pair in outputs["SignalStreams"].split(","):
        signal, sep, stream = pair.partition("=")
        if not sep or not signal or not stream:
            raise TemplateError(f"bad SignalStreams entry {pair!r}")
        streams[signal.strip()] = stream.strip()
    return ResourceNames(
        trajectory_table=outputs["TrajectoryTableName"],
        advisory_table=outputs["AdvisoryTableName"],
        history_table=outputs["SignalHistoryTableName"],
        intersection_table=outputs["IntersectionTableName"],
        assigner_function=outputs["PlatoonAssignerName"],
        optimizer_function=outputs["PlatoonOptimizerName"],
        spat_failure_queue_url=outputs["SpatFailureQueueUrl"],
        optimizer_failure_queue_url=outputs["OptimizerFailureQueueUrl"],
        tile_size_m=float(outputs["TileSizeM"]),
        signal_streams=streams,
    )

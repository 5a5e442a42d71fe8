"""The Lambda control-plane reads of the local runtime, in botocore's shapes (rest-json).

``GET /2015-03-31/functions`` (ListFunctions), ``.../functions/{name}`` (GetFunction),
``.../functions/{name}/configuration`` (GetFunctionConfiguration),
``/2015-03-31/event-source-mappings`` (ListEventSourceMappings, filters ``FunctionName`` and
``EventSourceArn``) and ``.../event-source-mappings/{UUID}`` (GetEventSourceMapping): the calls
a user makes first (``aws lambda list-functions``, ``get-function``,
``list-event-source-mappings``), answered from the template's function specs and the Kinesis
mappings the emulator runs. Field names and types follow botocore's service model (a test
parses every answer with boto3); what the local runtime does not have is reported as what it
is (``TracingConfig`` PassThrough: no X-Ray here). Writes (CreateFunction, UpdateFunction...)
are not served: the stacks are the templates' (``cvadvisory local up`` redeploys them).
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import parse_qs, unquote

from .esm_model import EsmLike
from .lambda_env import ACCOUNT_ID, INVOKE_PATH, FunctionLike, function_arn, iso_now

MAPPINGS_PATH = "/2015-03-31/event-source-mappings"
_PAGE = 50  # MaxItems default of both List calls


class ApiError(Exception):
    def __init__(self, status: int, code: str, message: str) -> None:
        super().__init__(message)
        self.status, self.code, self.message = status, code, message


class MappingLike(EsmLike, Protocol):
    """What the API reports of a Kinesis event source mapping: what the emulator runs, and
    whether it is on (specs.EsmSpec)."""

    @property
    def enabled(self) -> bool: ...


@dataclass(frozen=True)
class Registered:
    """A function as the API describes it: its spec and the endpoints the runtime gives it."""

    spec: FunctionLike
    endpoint_env: Mapping[str, str]  # AWS_ENDPOINT_URL_* the runtime sets
    added_at: float


@dataclass(frozen=True)
class RegisteredMapping:
    uuid: str
    spec: MappingLike
    function_name: str
    added_at: float


def _function_name(ref: str) -> str:
    """NAME, NAME:qualifier, or arn:aws:lambda:region:account:function:NAME[:qualifier]."""
    parts = unquote(ref).split(":")
    return parts[6] if parts[0] == "arn" and len(parts) > 6 else parts[0]


def queue_arn_of_url(region: str, url: str) -> str:
    """SQS queue URL (``.../<account>/<name>``) -> its ARN."""
    account, name = url.rstrip("/").split("/")[-2:]
    return f"arn:aws:sqs:{region}:{account}:{name}"


def _code_digest(code_dir: Path) -> tuple[int, str]:
    """(bytes, base64 SHA-256) of the function's code directory, as Lambda reports a package."""
    import base64

    digest = hashlib.sha256()
    size = 0
    for path in sorted(p for p in code_dir.rglob("*") if p.is_file()):
        if "__pycache__" in path.parts:
            continue
        data = path.read_bytes()
        digest.update(path.relative_to(code_dir).as_posix().encode() + b"\0" + data)
        size += len(data)
    return size, base64.b64encode(digest.digest()).decode()


def function_configuration(fn: Registered, region: str) -> dict[str, Any]:
    spec = fn.spec
    size, sha = _code_digest(spec.code_dir)
    env = {k: str(v) for k, v in spec.environment.items()}
    env.update(fn.endpoint_env)
    layers: Sequence[str] = getattr(spec, "layers", ())
    last = iso_now(fn.added_at)
    return {
        "FunctionName": spec.name,
        "FunctionArn": function_arn(region, spec.name),
        "Runtime": getattr(spec, "runtime", "") or "python3.12",
        "Role": f"arn:aws:iam::{ACCOUNT_ID}:role/{spec.name}-role",
        "Handler": spec.handler,
        "CodeSize": size,
        "Description": "",
        "Timeout": int(spec.timeout_s),
        "MemorySize": int(spec.memory_mb),
        # FunctionConfiguration.LastModified is a string: ISO 8601 with a +0000 offset.
        "LastModified": last[:-1] + "+0000",
        "CodeSha256": sha,
        "Version": "$LATEST",
        "Environment": {"Variables": env},
        "TracingConfig": {"Mode": "PassThrough"},
        "RevisionId": hashlib.md5((sha + spec.name).encode(), usedforsecurity=False).hexdigest(),
        "Layers": [{"Arn": arn, "CodeSize": 0} for arn in layers],
        "State": "Active",
        "LastUpdateStatus": "Successful",
        "PackageType": "Zip",
        "Architectures": ["x86_64"],
        "EphemeralStorage": {"Size": 512},
        "LoggingConfig": {"LogFormat": "Text", "LogGroup": f"/aws/lambda/{spec.name}"},
    }


def mapping_arn(region: str, uuid: str) -> str:
    return f"arn:aws:lambda:{region}:{ACCOUNT_ID}:event-source-mapping:{uuid}"


def mapping_configuration(m: RegisteredMapping, region: str) -> dict[str, Any]:
    s = m.spec
    out: dict[str, Any] = {
        "UUID": m.uuid,
        "StartingPosition": s.starting_position,
        "BatchSize": s.batch_size,
        "MaximumBatchingWindowInSeconds": int(s.max_batching_window_s),
        "ParallelizationFactor": 1,
        "EventSourceArn": s.stream_arn,
        "FunctionArn": function_arn(region, m.function_name),
        "LastModified": m.added_at,  # a timestamp: epoch seconds in rest-json
        "LastProcessingResult": "OK",
        "State": "Enabled" if s.enabled else "Disabled",
        "StateTransitionReason": "USER_INITIATED",
        "DestinationConfig": {},
        "MaximumRecordAgeInSeconds": s.max_record_age_s,
        "BisectBatchOnFunctionError": s.bisect_on_error,
        "MaximumRetryAttempts": s.max_retry_attempts,
        "TumblingWindowInSeconds": 0,
        "FunctionResponseTypes": ["ReportBatchItemFailures"]
        if s.report_batch_item_failures
        else [],
        "EventSourceMappingArn": mapping_arn(region, m.uuid),
    }
    if s.on_failure_queue_url:
        dest = queue_arn_of_url(region, s.on_failure_queue_url)
        out["DestinationConfig"] = {"OnFailure": {"Destination": dest}}
    return out


def _page(items: list[dict[str, Any]], query: Mapping[str, list[str]], key: str) -> dict[str, Any]:
    try:
        start = int(query.get("Marker", ["0"])[0] or 0)
        size = int(query.get("MaxItems", [str(_PAGE)])[0])
    except ValueError as err:
        raise ApiError(
            400, "InvalidParameterValueException", f"bad Marker/MaxItems: {err}"
        ) from err
    if not 1 <= size <= 10000 or start < 0:
        raise ApiError(400, "InvalidParameterValueException", "MaxItems must be 1-10000")
    out: dict[str, Any] = {key: items[start : start + size]}
    if start + size < len(items):
        out["NextMarker"] = str(start + size)
    return out


class ReadApi:
    """The read calls over the functions and mappings a LambdaService serves."""

    def __init__(self, region: str) -> None:
        self.region = region
        self.functions: dict[str, Registered] = {}
        self.mappings: dict[str, RegisteredMapping] = {}

    def add_function(self, spec: FunctionLike, endpoint_env: Mapping[str, str]) -> None:
        self.functions[spec.name] = Registered(spec, dict(endpoint_env), time.time())

    def add_mapping(self, uuid: str, spec: MappingLike, function_name: str) -> None:
        self.mappings[uuid] = RegisteredMapping(uuid, spec, function_name, time.time())

    def handles(self, method: str, route: str) -> bool:
        if method != "GET":
            return False
        return route.rstrip("/") in (INVOKE_PATH.rstrip("/"), MAPPINGS_PATH) or (
            route.startswith((INVOKE_PATH, MAPPINGS_PATH + "/"))
            and not route.endswith("/invocations")
        )

    def get(self, route: str, query_string: str) -> dict[str, Any]:
        """The JSON body of a read call; ApiError for an unknown resource or route."""
        query = parse_qs(query_string)
        route = route.rstrip("/")
        if route == INVOKE_PATH.rstrip("/"):
            configs = [function_configuration(f, self.region) for f in self._sorted_functions()]
            return _page(configs, query, "Functions")
        if route == MAPPINGS_PATH:
            return _page(self._mappings(query), query, "EventSourceMappings")
        if route.startswith(MAPPINGS_PATH + "/"):
            uuid = unquote(route[len(MAPPINGS_PATH) + 1 :])
            m = self.mappings.get(uuid)
            if m is None:
                raise ApiError(
                    404, "ResourceNotFoundException", "The resource you requested does not exist."
                )
            return mapping_configuration(m, self.region)
        rest = route[len(INVOKE_PATH) :]
        ref, _, tail = rest.partition("/")
        fn = self._function(ref)
        if tail == "configuration":
            return function_configuration(fn, self.region)
        if tail:
            raise ApiError(404, "UnknownOperationException", f"no route GET {route}")
        reply: dict[str, Any] = {
            "Configuration": function_configuration(fn, self.region),
            "Code": {"RepositoryType": "Local", "Location": fn.spec.code_dir.as_uri()},
            "Tags": {"lambda:createdBy": "cvadvisory local cloud"},
        }
        if fn.spec.reserved_concurrency is not None:
            reply["Concurrency"] = {"ReservedConcurrentExecutions": fn.spec.reserved_concurrency}
        return reply

    def _sorted_functions(self) -> Iterable[Registered]:
        return (self.functions[k] for k in sorted(self.functions))

    def _function(self, ref: str) -> Registered:
        name = _function_name(ref)
        fn = self.functions.get(name)
        if fn is None:
            arn = function_arn(self.region, name)
            raise ApiError(404, "ResourceNotFoundException", f"Function not found: {arn}")
        return fn

    def _mappings(self, query: Mapping[str, list[str]]) -> list[dict[str, Any]]:
        fn = query.get("FunctionName", [""])[0]
        src = query.get("EventSourceArn", [""])[0]
        name = _function_name(fn) if fn else ""
        if name and name not in self.functions:
            arn = function_arn(self.region, name)
            raise ApiError(404, "ResourceNotFoundException", f"Function not found: {arn}")
        out = []
        for uuid in sorted(self.mappings):
            m = self.mappings[uuid]
            if (name and m.function_name != name) or (src and m.spec.stream_arn != src):
                continue
            out.append(mapping_configuration(m, self.region))
        return out

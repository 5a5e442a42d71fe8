"""What every part of the local Lambda runtime shares: the function spec it reads, the
environment and context a handler gets, handler loading and calling, and invoke results.

Imports only the standard library: the worker process (lambda_worker.py) loads it before the
handler, so a worker's cold start is the handler's own.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import time
import traceback
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

ACCOUNT_ID = "123456789012"  # moto's default account
INVOKE_PATH = "/2015-03-31/functions/"
LAMBDA_MAX_PAYLOAD = 6 * 1024 * 1024  # synchronous request/response limit
EVENT_MAX_PAYLOAD = 256 * 1024  # asynchronous (Event) request limit

# The variables Lambda itself sets; never taken from the user's shell.
_PASSTHROUGH = ("PATH", "HOME", "LANG", "LC_ALL", "TMPDIR", "PYTHONPATH", "VIRTUAL_ENV", "TZ")


class EventInvokeLike(Protocol):
    @property
    def max_retry_attempts(self) -> int: ...
    @property
    def max_event_age_s(self) -> int: ...
    @property
    def on_failure_queue_url(self) -> str | None: ...


class FunctionLike(Protocol):
    """What the runtime needs of a function of template.yaml (specs.FunctionSpec)."""

    @property
    def name(self) -> str: ...
    @property
    def handler(self) -> str: ...
    @property
    def code_dir(self) -> Path: ...
    @property
    def timeout_s(self) -> float: ...
    @property
    def memory_mb(self) -> int: ...
    @property
    def reserved_concurrency(self) -> int | None: ...
    @property
    def environment(self) -> Mapping[str, str]: ...
    @property
    def event_invoke_config(self) -> EventInvokeLike | None: ...


def function_arn(region: str, name: str) -> str:
    return f"arn:aws:lambda:{region}:{ACCOUNT_ID}:function:{name}"


def iso_now(t: float | None = None) -> str:
    """Lambda's timestamp format: ISO 8601, milliseconds, Z."""
    dt = datetime.fromtimestamp(time.time() if t is None else t, UTC)
    return dt.strftime("%Y-%m-%dT%H:%M:%S.") + f"{dt.microsecond // 1000:03d}Z"


def lambda_environment(
    spec: FunctionLike, region: str, endpoints: Mapping[str, str]
) -> dict[str, str]:
    """The process environment of one function: template Environment + Lambda's own variables.

    ``endpoints`` maps service (dynamodb, kinesis, sqs, lambda) to an endpoint URL; empty for
    the inproc transport, where moto intercepts the default AWS endpoints.
    """
    env = {k: os.environ[k] for k in _PASSTHROUGH if k in os.environ}
    env.update(
        {
            "AWS_REGION": region,
            "AWS_DEFAULT_REGION": region,
            "AWS_ACCESS_KEY_ID": "testing",
            "AWS_SECRET_ACCESS_KEY": "testing",
            "AWS_SESSION_TOKEN": "testing",
            "AWS_EC2_METADATA_DISABLED": "true",
            "AWS_LAMBDA_FUNCTION_NAME": spec.name,
            "AWS_LAMBDA_FUNCTION_VERSION": "$LATEST",
            "AWS_LAMBDA_FUNCTION_MEMORY_SIZE": str(spec.memory_mb),
            "AWS_LAMBDA_LOG_GROUP_NAME": f"/aws/lambda/{spec.name}",
            "AWS_LAMBDA_LOG_STREAM_NAME": f"local/[$LATEST]{uuid.uuid4().hex}",
            "AWS_LAMBDA_INITIALIZATION_TYPE": "on-demand",
            "AWS_EXECUTION_ENV": "AWS_Lambda_python3.12",
            "LAMBDA_TASK_ROOT": str(spec.code_dir),
            # No X-Ray daemon listens here: Powertools' Tracer is off (as under `sam local`,
            # which sets AWS_SAM_LOCAL too) and the X-Ray SDK ignores a missing segment.
            "AWS_SAM_LOCAL": "true",
            "POWERTOOLS_TRACE_DISABLED": "true",
            "AWS_XRAY_CONTEXT_MISSING": "IGNORE_ERROR",
            "PYTHONUNBUFFERED": "1",
            # One BLAS thread per execution environment: a Lambda of 1 GB has ~0.6 vCPU, and
            # several workers with a BLAS pool each oversubscribe a 2-core laptop.
            "OMP_NUM_THREADS": "1",
            "OPENBLAS_NUM_THREADS": "1",
            "MKL_NUM_THREADS": "1",
        }
    )
    env.update({k: str(v) for k, v in spec.environment.items()})
    # The runtime's endpoints win over the template's (empty) AWS_ENDPOINT_URL_* declarations,
    # as `sam local invoke --env-vars` overrides them.
    for service, url in endpoints.items():
        env[f"AWS_ENDPOINT_URL_{service.upper()}"] = url
    return env


class LambdaContext:
    """The context object of the Python runtime (the attributes Powertools reads)."""

    def __init__(
        self,
        function_name: str,
        memory_mb: int,
        arn: str,
        request_id: str,
        deadline: float,
        log_group: str = "",
        log_stream: str = "",
    ) -> None:
        self.function_name = function_name
        self.function_version = "$LATEST"
        self.invoked_function_arn = arn
        self.memory_limit_in_mb = memory_mb
        self.aws_request_id = request_id
        self.log_group_name = log_group or f"/aws/lambda/{function_name}"
        self.log_stream_name = log_stream
        self.identity = None
        self.client_context = None
        self._deadline = deadline

    def get_remaining_time_in_millis(self) -> int:
        return max(0, int((self._deadline - time.time()) * 1000.0))


def error_payload(exc: BaseException) -> dict[str, Any]:
    """The body Lambda returns for an exception escaping a Python handler."""
    # Like Lambda's bootstrap: the runtime's own frames are not part of the handler's trace.
    tb = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename != __file__]
    return {
        "errorMessage": str(exc),
        "errorType": type(exc).__name__,
        "requestId": "",
        "stackTrace": [
            line.rstrip("\n")
            for line in traceback.format_list(traceback.StackSummary.from_list(tb))
        ],
    }


def load_handler(handler: str, code_dir: Path, module_name: str) -> Callable[[Any, Any], Any]:
    """Import ``module.function`` from code_dir by file path, under a unique module name."""
    module_path, _, func_name = handler.rpartition(".")
    path = code_dir / (module_path.replace(".", "/") + ".py")
    if str(code_dir) not in sys.path:
        sys.path.insert(0, str(code_dir))
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"Unable to import module '{module_path}': no {path}")
    module: ModuleType = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(module_name, None)
        raise
    fn = getattr(module, func_name, None)
    if not callable(fn):
        raise AttributeError(f"Handler '{func_name}' missing on module '{module_path}'")
    return fn  # type: ignore[no-any-return]


def timed_out(request_id: str, timeout_s: float) -> str:
    return f"{iso_now()} {request_id} Task timed out after {timeout_s:.2f} seconds"


def marshal(result: Any) -> bytes:
    return json.dumps(result).encode()


@dataclass(frozen=True)
class InvokeResult:
    """Outcome of one execution, as the Invoke API reports it."""

    payload: bytes  # JSON document (the result, or the error body)
    function_error: str | None = None  # "Unhandled" when the function failed
    request_id: str = ""
    duration_s: float = 0.0


class FunctionExecutor(Protocol):
    concurrency: int

    def invoke(self, payload: bytes, request_id: str, *, block: bool) -> InvokeResult | None:
        """Run one invocation; None when all ``concurrency`` slots are busy and not block."""
        ...

    def close(self) -> None: ...


def run_handler(
    handler: Callable[[Any, Any], Any], payload: str, ctx: LambdaContext
) -> dict[str, Any]:
    """Call the handler; the reply carries the JSON result or Lambda's error body."""
    try:
        event = json.loads(payload) if payload else {}
        result = handler(event, ctx)
    except Exception as exc:
        traceback.print_exc()
        body = error_payload(exc)
        body["requestId"] = ctx.aws_request_id
        return {"error": True, "payload": json.dumps(body)}
    try:
        return {"error": False, "payload": json.dumps(result)}
    except (TypeError, ValueError) as exc:
        body = {
            "errorMessage": f"Unable to marshal response: {exc}",
            "errorType": "Runtime.MarshalError",
            "requestId": ctx.aws_request_id,
            "stackTrace": [],
        }
        return {"error": True, "payload": json.dumps(body)}

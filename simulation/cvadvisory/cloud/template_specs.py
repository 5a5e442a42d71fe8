"""A template's resources and a stack's outputs, read into what the local clouds and driver use.

:func:`function_spec` / :func:`esm_spec`: a function's or event source mapping's spec from its
resolved properties; the local and in-process clouds build their Lambda runtime and Kinesis
mapping emulator from them, so nothing restates a schema by hand. :func:`resource_names`: the
driver's view of a core stack, from its contract outputs. No boto3 here: ``template.materialize``
resolves the properties, creates the resources and passes in the queue-URL lookup.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from advisory_cloud.naming import stream_name, stream_of_arn

from .api import ResourceNames
from .cfn import TemplateError, bool_prop, scalar_str
from .specs import EsmSpec, EventInvokeSpec, FunctionSpec

# URL of a queue by ARN (creator.Creator.queue_url): where an on-failure destination delivers.
QueueUrl = Callable[[str], str]

# --- the local clouds' view ---------------------------------------------------------------------


def _on_failure_url(lid: str, dest: Mapping[str, Any] | None, queue_url: QueueUrl) -> str | None:
    arn = ((dest or {}).get("OnFailure") or {}).get("Destination")
    if arn is None:
        return None
    try:
        return queue_url(str(arn))
    except ValueError as err:
        raise TemplateError(f"{lid}: on-failure destination: {err}") from err


def esm_spec(lid: str, p: Mapping[str, Any], queue_url: QueueUrl, uuid_: str = "") -> EsmSpec:
    """An event source mapping's spec, from its resolved properties."""
    arn = str(p["EventSourceArn"])
    try:
        name = stream_of_arn(arn)
    except ValueError as err:
        raise TemplateError(f"{lid}: only Kinesis event sources are emulated ({err})") from err
    consumer = arn if "/consumer/" in arn else None  # a mapping on an enhanced fan-out consumer
    return EsmSpec(
        stream_name=name,
        stream_arn=arn.split("/consumer/")[0],
        consumer_arn=consumer,
        batch_size=int(p.get("BatchSize", 100)),
        max_batching_window_s=int(p.get("MaximumBatchingWindowInSeconds", 0)),
        starting_position=str(p.get("StartingPosition", "LATEST")),
        report_batch_item_failures="ReportBatchItemFailures"
        in (p.get("FunctionResponseTypes") or []),
        bisect_on_error=bool_prop(p.get("BisectBatchOnFunctionError"), False),
        max_retry_attempts=int(p.get("MaximumRetryAttempts", -1)),
        max_record_age_s=int(p.get("MaximumRecordAgeInSeconds", -1)),
        on_failure_queue_url=_on_failure_url(lid, p.get("DestinationConfig"), queue_url),
        enabled=bool_prop(p.get("Enabled"), True),
        uuid=uuid_,
    )


def function_spec(
    lid: str, name: str, props: Mapping[str, Any], template_dir: Path, queue_url: QueueUrl
) -> FunctionSpec:
    """A function's spec, from its resolved properties (Globals merged) and physical name."""
    if props.get("Events"):
        raise TemplateError(
            f"{lid}: SAM Events are not emulated; declare AWS::Lambda::EventSourceMapping"
        )
    eic = props.get("EventInvokeConfig")
    event_invoke = (
        EventInvokeSpec(
            max_retry_attempts=int(eic.get("MaximumRetryAttempts", 2)),
            max_event_age_s=int(eic.get("MaximumEventAgeInSeconds", 21600)),
            on_failure_queue_url=_on_failure_url(lid, eic.get("DestinationConfig"), queue_url),
        )
        if eic
        else None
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
        environment={k: scalar_str(v) for k, v in env.items()},
        event_invoke_config=event_invoke,
        kinesis_sources=(),
        layers=tuple(str(x) for x in props.get("Layers") or ()),
    )


# --- the driver's view ------------------------------------------------------------------------

# Core stack outputs the driver reads (docs/ARCHITECTURE.md): their names are a contract.
CONTRACT_OUTPUTS = (
    "TrajectoryTableName", "AdvisoryTableName", "SignalHistoryTableName", "IntersectionTableName",
    "PlatoonAssignerName", "PlatoonOptimizerName", "SpatFailureQueueUrl",
    "OptimizerFailureQueueUrl", "TileSizeM", "TrajectoryBucketS", "SpatStreamPrefix",
    "VehicleIdentityPoolId", "VehicleLoginProvider", "VehicleRoleArn", "EnrollmentRoleArn",
)  # fmt: skip
# Signal stack outputs the driver reads.
SIGNAL_CONTRACT_OUTPUTS = ("StreamName", "ControllerRoleArn")


def resource_names(
    outputs: Mapping[str, str],
    signal_ids: tuple[str, ...] = (),
    controller_roles: Mapping[str, str] | None = None,
) -> ResourceNames:
    """The driver's view of a core stack and the signals it serves (stream names from the
    ``SpatStreamPrefix`` output, naming.stream_name; ``controller_roles``: signal id ->
    ControllerRoleArn of its signal stack)."""
    missing = sorted(set(CONTRACT_OUTPUTS) - set(outputs))
    if missing:
        raise TemplateError(f"stack outputs lack {missing}")
    prefix = outputs["SpatStreamPrefix"]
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
        signal_streams={sid: stream_name(prefix, sid) for sid in signal_ids},
        trajectory_bucket_s=float(outputs["TrajectoryBucketS"]),
        spat_stream_prefix=prefix,
        vehicle_identity_pool=outputs["VehicleIdentityPoolId"],
        vehicle_login_provider=outputs["VehicleLoginProvider"],
        vehicle_role_arn=outputs["VehicleRoleArn"],
        enrollment_role_arn=outputs["EnrollmentRoleArn"],
        signal_controller_roles={
            sid: role for sid, role in (controller_roles or {}).items() if sid in signal_ids
        },
    )

"""Resource specs shaped like cloud.specs.FunctionSpec / EsmSpec, and a deploy for LocalCloud."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cvadvisory.cloud.api import ResourceNames

RECORDER_DIR = Path(__file__).parent / "recorder"


@dataclass(frozen=True)
class EventInvoke:
    max_retry_attempts: int = 2
    max_event_age_s: int = 60
    on_failure_queue_url: str | None = None


@dataclass(frozen=True)
class Esm:
    stream_name: str
    stream_arn: str
    batch_size: int = 10
    max_batching_window_s: float = 0.0
    starting_position: str = "LATEST"
    report_batch_item_failures: bool = True
    bisect_on_error: bool = True
    max_retry_attempts: int = 2
    max_record_age_s: int = -1
    on_failure_queue_url: str | None = None


@dataclass(frozen=True)
class Function:
    name: str
    handler: str = "app.lambda_handler"
    code_dir: Path = RECORDER_DIR
    runtime: str = "python3.12"
    timeout_s: float = 3.0
    memory_mb: int = 256
    reserved_concurrency: int | None = None
    environment: dict[str, str] = field(default_factory=dict)
    event_invoke_config: EventInvoke | None = None
    kinesis_sources: list[Esm] = field(default_factory=list)


@dataclass(frozen=True)
class Deployed:
    names: ResourceNames
    functions: dict[str, Function]
    queues: dict[str, str]
    streams: dict[str, str]


def deploy_fixture(session: Any) -> Deployed:
    """Tables calls/counters, streams fail/age, queues esm-dest/async-dest, two functions."""
    ddb = session.client("dynamodb")
    for table, key in (("calls", "call"), ("counters", "id")):
        ddb.create_table(
            TableName=table,
            KeySchema=[{"AttributeName": key, "KeyType": "HASH"}],
            AttributeDefinitions=[{"AttributeName": key, "AttributeType": "S"}],
            BillingMode="PAY_PER_REQUEST",
        )
    kin = session.client("kinesis")
    arns = {}
    for s in ("fail", "age"):
        kin.create_stream(StreamName=s, ShardCount=1)
        arns[s] = kin.describe_stream_summary(StreamName=s)["StreamDescriptionSummary"]["StreamARN"]
    sqs = session.client("sqs")
    queues = {q: sqs.create_queue(QueueName=q)["QueueUrl"] for q in ("esm-dest", "async-dest")}
    env = {"CALLS_TABLE": "calls", "COUNTER_TABLE": "counters", "GREETING": "hello"}
    recorder = Function(
        name="recorder",
        environment=env,
        reserved_concurrency=2,
        kinesis_sources=[
            Esm("fail", arns["fail"], on_failure_queue_url=queues["esm-dest"]),
            Esm(
                "age",
                arns["age"],
                bisect_on_error=False,
                max_retry_attempts=-1,
                # > 2 polls of the 1 Hz cadence (delivery.py): the record is retried at least once
                max_record_age_s=3,
                on_failure_queue_url=queues["esm-dest"],
            ),
        ],
    )
    crasher = Function(
        name="crasher",
        environment=env,
        timeout_s=1.0,
        reserved_concurrency=1,
        event_invoke_config=EventInvoke(1, 60, queues["async-dest"]),
    )
    names = ResourceNames(
        trajectory_table="calls",
        advisory_table="calls",
        history_table="calls",
        intersection_table="calls",
        assigner_function="recorder",
        optimizer_function="crasher",
        spat_failure_queue_url=queues["esm-dest"],
        optimizer_failure_queue_url=queues["async-dest"],
        tile_size_m=100.0,
        signal_streams={"F": "fail", "A": "age"},
    )
    return Deployed(names, {"Recorder": recorder, "Crasher": crasher}, queues, dict(arns))

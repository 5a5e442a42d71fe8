"""What the local runtime and the Kinesis mapping emulator need of a template's functions and
event source mappings (template_specs.py builds them for template.materialize; esm.py /
lambda_runtime.py read them through their own Protocols)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class EventInvokeSpec:
    max_retry_attempts: int
    max_event_age_s: int
    on_failure_queue_url: str | None


@dataclass(frozen=True)
class EsmSpec:
    """A Kinesis event source mapping (an AWS::Lambda::EventSourceMapping resource)."""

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
    uuid: str = ""  # the mapping's Ref (its UUID), as the signal stack's MappingId output
    consumer_arn: str | None = None  # set: the mapping reads an enhanced fan-out consumer


@dataclass(frozen=True)
class MappingSpec:
    """An event source mapping resource: the function it feeds (name or ARN) and its source."""

    logical_id: str
    function: str
    source: EsmSpec

    @property
    def function_name(self) -> str:
        """``arn:aws:lambda:r:a:function:NAME[:qualifier]`` or NAME -> NAME."""
        if self.function.startswith("arn:"):
            return self.function.split(":")[6]
        return self.function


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
    kinesis_sources: tuple[EsmSpec, ...]  # filled from the session's MappingSpecs (stacks.py)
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
class DescribedResource:
    """A resource resolved but not created (IAM): what a policy test can inspect."""

    logical_id: str
    type: str
    physical_id: str
    properties: Mapping[str, Any]

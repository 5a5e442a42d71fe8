"""What the Kinesis mapping emulator (esm.py) reads and keeps: the mapping's settings as
template.yaml declares them, the records it reads, each shard's buffer and the counters."""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Protocol

from .esm_destination import FailureSends


class EsmLike(Protocol):
    """What the emulator needs of a mapping of template.yaml (specs.EsmSpec)."""

    @property
    def stream_name(self) -> str: ...
    @property
    def stream_arn(self) -> str: ...
    @property
    def batch_size(self) -> int: ...
    @property
    def max_batching_window_s(self) -> float: ...
    @property
    def starting_position(self) -> str: ...
    @property
    def report_batch_item_failures(self) -> bool: ...
    @property
    def bisect_on_error(self) -> bool: ...
    @property
    def max_retry_attempts(self) -> int: ...
    @property
    def max_record_age_s(self) -> int: ...
    @property
    def on_failure_queue_url(self) -> str | None: ...


@dataclass(frozen=True)
class StreamRecord:
    sequence_number: str
    partition_key: str
    data: bytes
    arrival: float  # epoch s (ApproximateArrivalTimestamp)


@dataclass
class ShardState:
    shard_id: str
    iterator: str | None
    buffer: deque[StreamRecord] = field(default_factory=deque)
    first_seen: float | None = None  # when the oldest buffered record was read
    sends: FailureSends | None = None  # the OnFailure records it holds (None: no destination)


@dataclass
class MappingStats:
    invocations: int = 0
    records_ok: int = 0
    retries: int = 0
    bisections: int = 0
    destination_messages: int = 0
    destination_failures: int = 0  # failed SendMessage calls (each record kept and resent)
    records_discarded: Counter[str] = field(default_factory=Counter)  # by condition

"""Kinesis event source mapping emulator: GetRecords polling with Lambda's batch semantics.

One :class:`KinesisMapping` per mapping of template.yaml. It reads every shard of the stream
with GetRecords (iterator at the mapping's StartingPosition when it starts), forms batches of at
most BatchSize records (waiting up to MaximumBatchingWindowInSeconds for a full batch), invokes
the function synchronously with Lambda's Kinesis event, and disposes of each batch like Lambda:

- ReportBatchItemFailures: the lowest failed sequence number is the checkpoint; the records
  from there on are retried (an invalid or unknown item identifier fails the whole batch);
- BisectBatchOnFunctionError: a failed batch is split in two halves, each retried in order
  (splitting does not count towards the retry quota);
- MaximumRetryAttempts (-1 = forever) and MaximumRecordAgeInSeconds (-1 = forever): records
  that exhaust them are skipped and described on the OnFailure SQS queue (Lambda's Kinesis
  failure record with ``KinesisBatchInfo``, esm_destination.py). When that send fails, the
  failure record is kept and the shard holds (no later batch is invoked) until it is sent. A
  batch leaves the shard's buffer only once disposed of, so an error of the emulator itself (an
  invoke that raised) redelivers it instead of dropping it.

Shards are processed in order, one batch at a time (ParallelizationFactor 1). ``pump`` runs
everything available in the caller's thread (inproc transport); ``start`` runs one poller
thread per shard (local transport) that re-polls at once after a non-empty read and otherwise
waits as the mapping's :class:`~.delivery.Delivery` says: ``poll`` (a mapping on the stream):
until the next instant of its 1 s cadence; ``push`` (on an enhanced fan-out consumer): for the
next put (long-polling the moto wrapper's put counter, stream_wait.py), then until ~70 ms after
the record's arrival; ``immediate`` (the default, for tests): for the next put, no added delay.
"""

from __future__ import annotations

import base64
import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .delivery import Delivery
from .esm_destination import FailureSends, kinesis_failure_record
from .esm_model import EsmLike, MappingStats, ShardState, StreamRecord
from .lambda_env import InvokeResult
from .stream_wait import PutWaiter

if TYPE_CHECKING:
    from mypy_boto3_kinesis.client import KinesisClient
    from mypy_boto3_sqs.client import SQSClient
else:
    KinesisClient = Any
    SQSClient = Any

Invoke = Callable[[bytes], InvokeResult]

log = logging.getLogger(__name__)


class KinesisMapping:
    def __init__(
        self,
        spec: EsmLike,
        function_name: str,
        function_arn: str,
        invoke: Invoke,
        kinesis: KinesisClient,
        sqs: SQSClient | None,
        region: str,
        *,
        retry_backoff_s: float = 0.0,
        idle_poll_s: float = 0.25,
        waiter_factory: Callable[[str], PutWaiter] | None = None,
        clock: Callable[[], float] = time.time,
        delivery: Delivery | None = None,
    ) -> None:
        self.spec = spec
        self._function = function_name
        self._function_arn = function_arn
        self._invoke = invoke
        self._kinesis = kinesis
        self._sqs = sqs
        self._region = region
        self._backoff = retry_backoff_s
        self._idle = idle_poll_s
        self._waiter_factory = waiter_factory
        self._clock = clock
        self.delivery = delivery or Delivery("immediate")
        self._role_arn = f"arn:aws:iam::{function_arn.split(':')[4]}:role/{function_name}-role"
        self._shards: list[ShardState] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.stats = MappingStats()
        self._stats_lock = threading.Lock()

    # Shard iterators -------------------------------------------------------------------------
    def open(self) -> KinesisMapping:
        """List the shards and take iterators at the starting position (LATEST: from now)."""
        kind = self.spec.starting_position.upper()
        if kind not in ("LATEST", "TRIM_HORIZON"):
            raise ValueError(f"starting position {kind} is not supported")
        shards: list[dict[str, Any]] = []
        kwargs: dict[str, Any] = {"StreamName": self.spec.stream_name}
        while True:
            page = self._kinesis.list_shards(**kwargs)
            shards.extend(page["Shards"])  # type: ignore[arg-type]
            token = page.get("NextToken")
            if not token:
                break
            kwargs = {"NextToken": token}
        for sh in shards:
            it = self._kinesis.get_shard_iterator(
                StreamName=self.spec.stream_name,
                ShardId=sh["ShardId"],
                ShardIteratorType=kind,  # type: ignore[arg-type]
            )["ShardIterator"]
            shard = ShardState(sh["ShardId"], it)
            dest = self.spec.on_failure_queue_url
            if dest and self._sqs is not None:
                where = f"{self.spec.stream_name} {shard.shard_id}"
                shard.sends = FailureSends(self._sqs, dest, where, self._clock)
            self._shards.append(shard)
        return self

    def _fetch(self, shard: ShardState) -> int:
        if shard.iterator is None:  # closed shard, fully read
            return 0
        resp = self._kinesis.get_records(ShardIterator=shard.iterator, Limit=10000)
        shard.iterator = resp.get("NextShardIterator")
        now = self._clock()
        for r in resp["Records"]:
            ts = r["ApproximateArrivalTimestamp"]
            shard.buffer.append(
                StreamRecord(
                    r["SequenceNumber"], r["PartitionKey"], bytes(r["Data"]), ts.timestamp()
                )
            )
        if resp["Records"] and shard.first_seen is None:
            shard.first_seen = now
        return len(resp["Records"])

    def _ready(self, shard: ShardState, flush: bool) -> bool:
        if not shard.buffer:
            return False
        if flush or len(shard.buffer) >= self.spec.batch_size:
            return True
        waited = self._clock() - (shard.first_seen or self._clock())
        return waited >= self.spec.max_batching_window_s

    def _process(self, shard: ShardState, flush: bool) -> int:
        batches = 0
        while not self._stop.is_set():
            if shard.sends and not self._send_held(shard):
                break  # the failure queue refuses: hold the shard until it is recorded
            if not self._ready(shard, flush):
                break
            n = min(self.spec.batch_size, len(shard.buffer))
            batch = [shard.buffer[i] for i in range(n)]
            self._dispose(shard, batch)  # raises: the batch stays buffered and is redelivered
            if self._stop.is_set():
                break
            for _ in range(n):
                shard.buffer.popleft()
            shard.first_seen = self._clock() if shard.buffer else None
            batches += 1
        return batches

    # Events ----------------------------------------------------------------------------------
    def event(self, shard_id: str, records: list[StreamRecord]) -> dict[str, Any]:
        """Lambda's Kinesis event for a batch."""
        return {
            "Records": [
                {
                    "kinesis": {
                        "kinesisSchemaVersion": "1.0",
                        "partitionKey": r.partition_key,
                        "sequenceNumber": r.sequence_number,
                        "data": base64.b64encode(r.data).decode(),
                        "approximateArrivalTimestamp": r.arrival,
                    },
                    "eventSource": "aws:kinesis",
                    "eventVersion": "1.0",
                    "eventID": f"{shard_id}:{r.sequence_number}",
                    "eventName": "aws:kinesis:record",
                    "invokeIdentityArn": self._role_arn,
                    "awsRegion": self._region,
                    "eventSourceARN": self.spec.stream_arn,
                }
                for r in records
            ]
        }

    def _failed_from(self, res: InvokeResult, batch: list[StreamRecord]) -> int | None:
        """Index of the checkpoint in ``batch`` (None: the whole batch succeeded).

        Only called for a response without function error and ReportBatchItemFailures on.
        """
        try:
            doc = json.loads(res.payload)
        except ValueError:
            return None
        if not isinstance(doc, dict):
            return None
        failures = doc.get("batchItemFailures")
        if not failures:
            return None  # null, absent or empty: success
        index = {r.sequence_number: i for i, r in enumerate(batch)}
        found: list[int] = []
        for f in failures if isinstance(failures, list) else [failures]:
            ident = f.get("itemIdentifier") if isinstance(f, dict) else None
            if not isinstance(ident, str) or ident not in index:
                return 0  # invalid identifier: Lambda treats it as a complete failure
            found.append(index[ident])
        return min(found)

    def _dispose(self, shard: ShardState, records: list[StreamRecord]) -> None:
        """Invoke until every record of the batch succeeded or was sent to the destination."""
        # (sub-batch, failed attempts so far, invocations that included it, last result)
        work: deque[tuple[list[StreamRecord], int, int, InvokeResult | None]] = deque(
            [(records, 0, 0, None)]
        )
        while work and not self._stop.is_set():
            batch, retries, invokes, last = work.popleft()
            max_age = self.spec.max_record_age_s
            if max_age >= 0:
                now = self._clock()
                expired = [r for r in batch if now - r.arrival > max_age]
                if expired:
                    self._to_destination(shard, expired, "RecordAgeExceeded", invokes, last)
                    batch = [r for r in batch if now - r.arrival <= max_age]
                    if not batch:
                        continue
            res = self._invoke(json.dumps(self.event(shard.shard_id, batch)).encode())
            invokes += 1
            with self._stats_lock:
                self.stats.invocations += 1
            if res.function_error is None:
                cut = (
                    self._failed_from(res, batch) if self.spec.report_batch_item_failures else None
                )
                if cut is None:
                    with self._stats_lock:
                        self.stats.records_ok += len(batch)
                    continue
                with self._stats_lock:
                    self.stats.records_ok += cut
                batch = batch[cut:]  # checkpoint: redeliver from the lowest failed record
            elif self.spec.bisect_on_error and len(batch) > 1:
                half = len(batch) // 2
                work.appendleft((batch[half:], retries, invokes, res))
                work.appendleft((batch[:half], retries, invokes, res))
                with self._stats_lock:
                    self.stats.bisections += 1
                continue
            retries += 1
            limit = self.spec.max_retry_attempts
            if limit >= 0 and retries > limit:
                self._to_destination(shard, batch, "RetryAttemptsExhausted", invokes, res)
                continue
            with self._stats_lock:
                self.stats.retries += 1
            work.appendleft((batch, retries, invokes, res))
            if self._backoff > 0:
                self._stop.wait(self._backoff)

    def _to_destination(
        self,
        shard: ShardState,
        records: list[StreamRecord],
        condition: str,
        invokes: int,
        last: InvokeResult | None,
    ) -> None:
        with self._stats_lock:
            self.stats.records_discarded[condition] += len(records)
        if shard.sends is None:
            log.warning(
                "esm %s %s: %d records %s..%s discarded (%s), no OnFailure destination",
                self.spec.stream_name,
                shard.shard_id,
                len(records),
                records[0].sequence_number,
                records[-1].sequence_number,
                condition,
            )
            return
        doc = kinesis_failure_record(
            function_arn=self._function_arn,
            stream_arn=self.spec.stream_arn,
            shard_id=shard.shard_id,
            records=records,
            condition=condition,
            invokes=invokes,
            last=last,
            now=self._clock(),
        )
        shard.sends.add(doc)
        self._send_held(shard)

    def _send_held(self, shard: ShardState) -> bool:
        """Send the shard's held failure records; False while the queue refuses them."""
        sends = shard.sends
        if sends is None:
            return True
        sent, refused = sends.sent, sends.refused
        ok = sends.send()
        with self._stats_lock:
            self.stats.destination_messages += sends.sent - sent
            self.stats.destination_failures += sends.refused - refused
        return ok

    # Drivers ---------------------------------------------------------------------------------
    def pump(self) -> int:
        """Read and process everything available now, in this thread; batches invoked."""
        batches = 0
        for shard in self._shards:
            while self._fetch(shard):
                pass
            batches += self._process(shard, flush=True)
        return batches

    def start(self) -> KinesisMapping:
        for shard in self._shards:
            t = threading.Thread(
                target=self._poll_loop,
                args=(shard,),
                name=f"esm-{self.spec.stream_name}-{shard.shard_id}",
                daemon=True,
            )
            t.start()
            self._threads.append(t)
        return self

    def _poll_loop(self, shard: ShardState) -> None:
        polling = self.delivery.mode == "poll"
        factory = None if polling else self._waiter_factory  # a poller does not hear puts
        waiter = factory(self.spec.stream_name) if factory else None
        marker = waiter.wait(-1, 0.0) if waiter else 0
        try:
            while not self._stop.is_set():
                try:
                    got = self._fetch(shard)
                    if self.delivery.mode == "push" and shard.buffer:
                        # pushed over the consumer's HTTP/2 connection ~70 ms after arrival
                        due = shard.buffer[0].arrival + self.delivery.push_delay_s
                        self._stop.wait(max(0.0, due - self._clock()))
                    self._process(shard, flush=False)
                except Exception as exc:  # endpoint gone or transient: back off, keep polling
                    if self._stop.is_set():
                        break
                    log.warning("esm %s %s: %r", self.spec.stream_name, shard.shard_id, exc)
                    self._stop.wait(self._idle)
                    continue
                if shard.sends:  # held on the failure queue: no hot loop of GetRecords
                    wait = max(0.0, shard.sends.next_try_at - self._clock())
                    self._stop.wait(min(self._idle, wait))
                    continue
                if got:
                    continue  # more may be waiting: re-poll at once
                if shard.buffer:  # inside a batching window
                    self._stop.wait(min(0.005, self.spec.max_batching_window_s))
                elif polling:  # an idle shard is polled on the mapping's 1 s cadence
                    now = self._clock()
                    self._stop.wait(self.delivery.next_poll(now) - now)
                elif waiter is not None:
                    marker = waiter.wait(marker, self._idle)
                else:
                    self._stop.wait(self._idle)
        finally:
            if waiter is not None:
                waiter.close()

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join()
        self._threads.clear()
        for shard in self._shards:
            if shard.sends is not None:
                shard.sends.log_unsent()

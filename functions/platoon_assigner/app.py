"""PlatoonAssigner: Kinesis batch of SPaT records -> platoons, leader advisories, optimizer invokes.

One shared function serves every signal: each signal stack's event source mapping feeds it
its stream, and the signal is the stream's (``eventSourceARN`` minus ``SPAT_STREAM_PREFIX``,
advisory_cloud.naming); its MAP comes from the intersection table.

Per record (paper §3.1): parse -> admission (the stream's signal, the arrival window;
advisory_cloud.admission) -> MAP (cached) -> redelivery check -> Query the MAP's tiles of the
trajectory location index for the buckets of the BSM age window -> ``plan_intersection`` ->
leader advisories (BatchWriteItem, append-only items keyed vehicle+tick) -> one async optimizer
invoke per platoon with followers -> the tick's history row (one PutItem, written last: its
existence marks the tick as assigned, and it names the record it was assigned from).

Error classes (decided per class, so a poison record never blocks the shard):
- malformed record (bad base64/JSON/UTF-8, SPaT schema and bounds), a stream that is not a
  signal stream of this stack (``unknown_stream``), a SPaT of another signal than its stream's
  (``signal_mismatch``), a timestamp outside the window around the record's Kinesis arrival
  (``spat_ahead_of_arrival``, ``spat_behind_arrival``), unknown signal (no MAP), corrupt MAP
  item (or one covering too many
  tiles), SPaT that does not fit its MAP, an exception of the pure core on validated input, an
  AWS error about the request itself (advisory_cloud.errors): logged rejection with its reason +
  ``RejectedRecords`` metric; the record *succeeds* (retrying cannot fix it), so it is not a
  batch item failure;
- late tick: logged rejection ``late_tick`` + ``LateTicks``, no history row (the driver reports
  the tick as incomplete). A SPaT is late when the batch holds an admitted SPaT of its signal
  that fits the MAP and is newer by more than the planner's future tolerance (1 s) and at most
  ``admission.SUPERSEDE_WINDOW_S``: the batch
  is a backlog (retries after throttling), the vehicles' BSMs are newer than this tick can use,
  and the newest tick plans with where they are now; or when most vehicles read reported more
  than 1 s after it (planner.LateTickError: a replay, or a backlog the batch does not show).
  Rejecting them also lets the shard catch up at once;
- duplicate = a redelivery of the same record (its event id earlier in this batch, or the
  tick's history row written from this record or a later one of the stream): logged,
  ``DuplicateRecords``, success. A second record of the same tick is *not* a duplicate: it is
  processed (docs/SECURITY.md);
- transient AWS errors (botocore errors, throttling, exhausted UnprocessedItems retries,
  non-202 invokes): raised -> batch item failure; the mapping retries from that record
  (MaximumRetryAttempts 2, bisect, then the SpatFailureQueue). A retry redoes the whole tick,
  which is safe: every item of a tick (advisory, history row, completion row) has a key of its
  own that a rerun rewrites with the same content.
Corrupt trajectory items are skipped and counted (``RejectedBSMs``), never the record's fault.
Environment is read once, when ``Deps`` is first built (cold start).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from aws_lambda_powertools.utilities.batch import (
    BatchProcessor,
    EventType,
    process_partial_response,
)
from aws_lambda_powertools.utilities.batch.types import PartialItemFailureResponse
from aws_lambda_powertools.utilities.data_classes.kinesis_stream_event import KinesisStreamRecord
from aws_lambda_powertools.utilities.typing import LambdaContext
from pydantic import ValidationError

from advisory.intersection_map import IntersectionMap
from advisory.messages import SPaT
from advisory.planner import LateTickError, plan_intersection
from advisory.tiles import tiles_for_map
from advisory_cloud.admission import SUPERSEDE_WINDOW_S, ArrivalWindow, admit, already_assigned
from advisory_cloud.errors import is_permanent
from advisory_cloud.invoker import OptimizerInvoker, lambda_client
from advisory_cloud.naming import signal_of_stream, stream_of_arn
from advisory_cloud.observability import (
    Metric,
    annotate_tick,
    correlation_id,
    count,
    instruments,
)
from advisory_cloud.repositories import (
    AdvisoryRepository,
    HistoryRepository,
    IntersectionRepository,
    TickRecord,
    dynamodb_client,
)
from advisory_cloud.settings import Settings
from advisory_cloud.spat_records import SpatBatch, parse_spat
from advisory_cloud.trajectories import TrajectoryRepository

_obs = instruments()
logger, metrics, tracer = _obs.logger, _obs.metrics, _obs.tracer


@dataclass
class Deps:
    """Everything the handler touches outside the pure core (tests inject their own)."""

    settings: Settings
    intersections: IntersectionRepository
    trajectories: TrajectoryRepository
    advisories: AdvisoryRepository
    history: HistoryRepository
    invoker: OptimizerInvoker
    clock: Callable[[], float] = time.time
    _tiles: dict[tuple[str, int], tuple[str, ...] | str] = field(
        default_factory=dict
    )  # str: refusal

    @classmethod
    def from_env(
        cls,
        env: Mapping[str, str],
        dynamodb: Any | None = None,
        lambda_: Any | None = None,
    ) -> Deps:
        settings = Settings.from_env(env)
        if settings.optimizer_function is None:
            raise ValueError("OPTIMIZER_FUNCTION must be set for the platoon assigner")
        if settings.spat_stream_prefix is None:
            raise ValueError("SPAT_STREAM_PREFIX must be set for the platoon assigner")
        ddb = dynamodb if dynamodb is not None else dynamodb_client()
        lam = lambda_ if lambda_ is not None else lambda_client()
        pool = ThreadPoolExecutor(max_workers=16, thread_name_prefix="assigner")
        return cls(
            settings=settings,
            intersections=IntersectionRepository(
                ddb, settings.intersection_table, speed_limit_cap=settings.speed_limit_cap
            ),
            trajectories=TrajectoryRepository(
                ddb, settings.trajectory_table, pool, bucket_s=settings.trajectory_bucket_s
            ),
            advisories=AdvisoryRepository(ddb, settings.advisory_table),
            history=HistoryRepository(ddb, settings.history_table),
            invoker=OptimizerInvoker(lam, settings.optimizer_function, pool),
        )

    def stream_signal(self, record: KinesisStreamRecord) -> str | None:
        """The signal whose stream delivered the record; None if not one of this stack's."""
        return self.signal_of_arn(record.event_source_arn or "")

    def signal_of_arn(self, stream_arn: str) -> str | None:
        try:
            return signal_of_stream(
                self.settings.spat_stream_prefix or "", stream_of_arn(stream_arn)
            )
        except ValueError:
            return None

    @property
    def window(self) -> ArrivalWindow:
        return ArrivalWindow(self.settings.spat_max_lead_s, self.settings.spat_max_lag_s)

    def read_until(self, spat: SPaT) -> float:
        """End of the BSM read window: the present (server clock), at most SUPERSEDE_WINDOW_S
        after the SPaT. Vehicles keep only their newest BSM, so a tick processed late (retries,
        a backlog) must look up to now to see that they moved on and be rejected as late
        instead of completing empty."""
        return min(self.clock(), spat.timestamp + SUPERSEDE_WINDOW_S)

    def tiles(self, signal_id: str, imap: IntersectionMap) -> tuple[str, ...]:
        """Tiles of the MAP (cached per MAP object, as is a refusal); ValueError if it covers
        too many."""
        key = (signal_id, id(imap))
        hit = self._tiles.get(key)
        if hit is None:
            tolerance = self.settings.advisory_params().lateral_tolerance_m
            try:
                hit = tiles_for_map(imap, self.settings.tile_size_m, tolerance)
            except ValueError as err:
                hit = str(err)
            # A re-cached MAP is a new object: forget the tiles of the signal's old one.
            self._tiles = {k: v for k, v in self._tiles.items() if k[0] != signal_id}
            self._tiles[key] = hit
        if isinstance(hit, str):  # a fresh error each time: a re-raised one grows its traceback
            raise ValueError(hit)
        return hit


def _reject(
    reason: str,
    record: KinesisStreamRecord,
    detail: str,
    metric: Metric | None = Metric.REJECTED_RECORDS,
) -> None:
    if metric is not None:
        count(metric)
    logger.warning(
        "rejected SPaT record",
        extra={
            "reason": reason,
            "detail": detail[:1000],
            "sequence_number": record.kinesis.sequence_number,
            "event_source_arn": record.event_source_arn,
        },
    )


@tracer.capture_method(capture_response=False)
def process_record(record: KinesisStreamRecord, deps: Deps, batch: SpatBatch) -> None:
    """One SPaT record; returns normally on success, rejection or duplicate; raises if transient."""
    try:
        _process(record, deps, batch)
    except Exception as err:
        code = is_permanent(err)
        if code is not None:
            _reject("aws_rejected_request", record, f"{code}: {err}")
            return
        # The batch processor turns this into a batch item failure; log why first.
        logger.exception(
            "transient failure, record will be retried",
            extra={"sequence_number": record.kinesis.sequence_number},
        )
        raise


def _process(record: KinesisStreamRecord, deps: Deps, batch: SpatBatch) -> None:
    started = time.perf_counter()
    logger.set_correlation_id(None)
    spat_or_error = batch.parsed.get(record.kinesis.sequence_number)
    if spat_or_error is None:  # not seen by the pre-scan (no sequence number there)
        spat_or_error = parse_spat(record.raw_event)
    if isinstance(spat_or_error, ValidationError):
        _reject("invalid_record", record, str(spat_or_error))
        return
    spat = spat_or_error
    seen = batch.seen
    arrival = record.kinesis.approximate_arrival_timestamp
    refused = admit(spat, deps.stream_signal(record), arrival, deps.window)
    if refused is not None:
        _reject(refused.reason, record, refused.detail)
        return
    seq = record.kinesis.sequence_number
    # The tick's correlation id; its optimizer tasks carry signal_id and tick, so their logs
    # have the same one (observability.CORRELATION_ID_PATH).
    logger.set_correlation_id(correlation_id(spat.signal_id, spat.tick))
    annotate_tick(tracer, spat.signal_id, spat.tick)
    if record.event_id in seen:
        count(Metric.DUPLICATE_RECORDS)
        logger.info("record redelivered in batch", extra={"sequence_number": seq})
        return
    try:
        imap = deps.intersections.get(spat.signal_id)
    except (ValueError, ValidationError) as err:
        _reject("corrupt_map", record, str(err))
        return
    if imap is None:
        _reject("unknown_signal", record, f"no MAP for signal {spat.signal_id!r}")
        return
    try:
        tiles = deps.tiles(spat.signal_id, imap)
    except ValueError as err:
        _reject("corrupt_map", record, str(err))
        return
    newer = batch.superseded_by(spat, imap)
    if newer is not None:
        count(Metric.LATE_TICKS)
        _reject(
            "late_tick",
            record,
            f"superseded by the SPaT of {newer - spat.timestamp:.3f} s later in this batch",
            metric=None,
        )
        return
    state = deps.history.tick_state(spat.signal_id, spat.tick)
    assigned_from = state.assigned_from
    if already_assigned(assigned_from, seq):
        seen.add(record.event_id)
        count(Metric.DUPLICATE_RECORDS)
        logger.info(
            "record already assigned",
            extra={"sequence_number": seq, "assigned_from": assigned_from},
        )
        return
    if assigned_from is not None:  # a later record of an assigned tick: its writes replace
        logger.info("tick reassigned", extra={"sequence_number": seq, "from": assigned_from})

    params = deps.settings.advisory_params()
    read = deps.trajectories.nearby(
        tiles, spat.timestamp, params.max_bsm_age_s, until=deps.read_until(spat)
    )
    try:
        plan = plan_intersection(spat, imap, read.bsms, params, saturated_at=state.saturated_at)
    except LateTickError as err:
        count(Metric.LATE_TICKS)
        _reject("late_tick", record, str(err), metric=None)
        return
    except ValueError as err:
        _reject("spat_does_not_fit_map", record, str(err))
        return
    except Exception as err:  # the core is pure: the same input fails the same way on retry
        count(Metric.CORE_ERRORS)
        logger.exception("planner failed on a valid SPaT")
        _reject("planner_error", record, repr(err))
        return

    now = deps.clock()
    ttl = int(now + deps.settings.history_ttl_s)
    written = deps.advisories.write(plan.advisories, written_at=now, ttl=ttl)
    leaders_written_at = deps.clock()
    deps.invoker.invoke_all(plan.tasks)
    if plan.saturated:  # before the tick row: a failure here retries the whole tick
        deps.history.mark_saturated(spat.signal_id, spat.tick, spat.signal_clock, ttl)
    deps.history.record_tick(
        TickRecord(
            signal_id=spat.signal_id,
            tick=spat.tick,
            spat_timestamp=spat.timestamp,
            distances=plan.distances(),
            platoons=len(plan.platoons),
            optimizers_expected=len(plan.tasks),
            optimizer_platoons=tuple(task.platoon_id for task in plan.tasks),
            leaders_written_at=leaders_written_at,
            assigner_done_at=deps.clock(),
            ttl=ttl,
            source_seq=seq,
        )
    )
    seen.add(record.event_id)

    elapsed_ms = (time.perf_counter() - started) * 1000.0
    count(Metric.PROCESSING_MS, elapsed_ms)
    count(Metric.CVS, len(plan.matched))
    count(Metric.PLATOONS, len(plan.platoons))
    count(Metric.REJECTED_BSMS, len(plan.rejected) + read.invalid_items)
    logger.info(
        "tick assigned",
        extra={
            "cvs": len(plan.matched),
            "platoons": len(plan.platoons),
            "optimizers": len(plan.tasks),
            "leaders_written": written.written,
            "rejected_bsms": len(plan.rejected),
            "invalid_items": read.invalid_items,
            "items_read": read.items_read,
            "processing_ms": round(elapsed_ms, 2),
        },
    )


def handle(
    event: dict[str, Any], context: LambdaContext | None, deps: Deps
) -> PartialItemFailureResponse:
    """The handler body with explicit dependencies (what tests and the local runtime call)."""
    processor = BatchProcessor(event_type=EventType.KinesisDataStreams)
    return process_partial_response(
        event=event,
        record_handler=partial(
            process_record, deps=deps, batch=SpatBatch.of(event, deps.signal_of_arn, deps.window)
        ),
        processor=processor,
        context=context,
    )


_deps: Deps | None = None


def get_deps() -> Deps:
    """Build the dependencies once per execution environment (cold start)."""
    global _deps
    if _deps is None:
        _deps = Deps.from_env(os.environ)
    return _deps


# A batch may hold several signals' ticks: the correlation id is set per record (_process).
@logger.inject_lambda_context(clear_state=True)
@tracer.capture_lambda_handler(capture_response=False)
@metrics.log_metrics(capture_cold_start_metric=True)
def lambda_handler(event: dict[str, Any], context: LambdaContext) -> PartialItemFailureResponse:
    return handle(event, context, get_deps())

"""DynamoDB adapters of the intersection, advisory and history tables (trajectories.py holds the
trajectory table's, batch.py the BatchWriteItem retries): with invoker.py the only boto3 code.

Every repository takes a boto3 DynamoDB *client* (thread-safe, unlike resources) and a table
name, so tests and the local cloud inject their own clients. Errors from AWS propagate as
``botocore`` exceptions: the handlers treat them as transient and let the caller retry.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import boto3
from botocore.config import Config

from advisory.intersection_map import IntersectionMap
from advisory.messages import Advisory, PlanPhase

from .batch import Put, batch_put
from .models import (
    CorruptItemError,
    Item,
    advisory_to_item,
    cap_speed_limits,
    completion_sort_key,
    distances_value,
    intersection_to_item,
    item_to_advisory,
    item_to_intersection,
    num,
    s,
    tick_sort_key,
)
from .trajectories import UnprocessedKeysError

if TYPE_CHECKING:
    from mypy_boto3_dynamodb.client import DynamoDBClient
else:
    DynamoDBClient = Any

Clock = Callable[[], float]

# --- intersections --------------------------------------------------------------------------


class IntersectionRepository:
    """MAP per signal, cached across warm invocations (MAPs change only on re-survey).

    The cached MAP object is returned unchanged while it is fresh, so the planner's matcher
    cache (keyed by object identity) stays warm too. ``speed_limit_cap`` (optional, None = off)
    caps every approach's speed limit.
    """

    def __init__(
        self,
        client: DynamoDBClient,
        table: str,
        speed_limit_cap: float | None = None,
        cache_ttl_s: float = 300.0,
        monotonic: Clock = time.monotonic,
    ) -> None:
        self._client = client
        self._table = table
        self._cap = speed_limit_cap
        self._ttl = cache_ttl_s
        self._monotonic = monotonic
        self._cache: dict[str, tuple[float, IntersectionMap | str]] = {}  # str: why corrupt
        self._lock = threading.Lock()

    def get(self, signal_id: str) -> IntersectionMap | None:
        """The signal's MAP, or None if the table has none (misses are not cached).

        Raises ``ValueError`` (models.CorruptItemError, ValidationError) when the stored item
        is corrupt; that answer is cached like a MAP (a corrupt item is not parsed every tick).
        """
        now = self._monotonic()
        with self._lock:
            hit = self._cache.get(signal_id)
        if hit is not None and now - hit[0] < self._ttl:
            if isinstance(
                hit[1], str
            ):  # a fresh error each time: a re-raised one grows its traceback
                raise CorruptItemError(hit[1])
            return hit[1]
        response = self._client.get_item(
            TableName=self._table, Key={"signal_id": s(signal_id)}, ConsistentRead=True
        )
        raw = response.get("Item")
        if raw is None:
            return None
        try:
            imap, _plan = item_to_intersection(cast(Item, raw))
            if imap.signal_id != signal_id:
                raise ValueError(
                    f"intersection item {signal_id!r} holds the MAP of {imap.signal_id!r}"
                )
        except ValueError as err:
            with self._lock:
                self._cache[signal_id] = (now, str(err))
            raise
        imap = cap_speed_limits(imap, self._cap)
        with self._lock:
            self._cache[signal_id] = (now, imap)
        return imap

    def put(self, imap: IntersectionMap, plan: Sequence[PlanPhase], updated_at: float) -> None:
        item = intersection_to_item(imap, tuple(plan), updated_at)
        self._client.put_item(TableName=self._table, Item=cast(Any, item))
        with self._lock:
            self._cache.pop(imap.signal_id, None)


# --- advisories -----------------------------------------------------------------------------


@dataclass(frozen=True)
class AdvisoryWrite:
    written: int
    calls: int  # BatchWriteItem calls made, retries included


class AdvisoryRepository:
    """Append-only advisories keyed (vehicle_id, tick): a write never replaces another tick's
    item, so an older tick cannot hide a newer advisory; readers take the newest tick."""

    def __init__(
        self,
        client: DynamoDBClient,
        table: str,
        *,
        max_attempts: int = 8,
        base_delay_s: float = 0.02,
        max_delay_s: float = 0.5,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self._client = client
        self._table = table
        self._max_attempts = max_attempts
        self._base = base_delay_s
        self._cap = max_delay_s
        self._sleep = sleep

    @property
    def table(self) -> str:
        return self._table

    def write(
        self,
        advisories: Sequence[Advisory],
        written_at: float,
        ttl: int,
        *,
        last: Callable[[], Sequence[Put]] | None = None,
    ) -> AdvisoryWrite:
        """BatchWriteItem the advisories (chunks of 25); ``last`` as in ``batch_put``."""
        unique: dict[tuple[str, int], Advisory] = {}
        for adv in advisories:  # one key per request: a repeated (vehicle, tick) keeps the last
            unique[(adv.vehicle_id, adv.tick)] = adv
        puts = [(self._table, advisory_to_item(a, written_at, ttl)) for a in unique.values()]
        calls = batch_put(
            self._client,
            puts,
            last=last,
            max_attempts=self._max_attempts,
            base_delay_s=self._base,
            max_delay_s=self._cap,
            sleep=self._sleep,
        )
        return AdvisoryWrite(written=len(puts), calls=calls)

    def latest(self, vehicle_id: str) -> Advisory | None:
        """The vehicle's newest advisory (one Query, newest tick first, Limit 1)."""
        response = self._client.query(
            TableName=self._table,
            KeyConditionExpression="vehicle_id = :v",
            ExpressionAttributeValues={":v": s(vehicle_id)},
            ScanIndexForward=False,
            Limit=1,
            ConsistentRead=True,
        )
        items = response.get("Items", [])
        return item_to_advisory(cast(Item, items[0])) if items else None


# --- signal history -------------------------------------------------------------------------


@dataclass(frozen=True)
class TickRecord:
    """The assigner's row of a tick (each optimizer writes its own completion row)."""

    signal_id: str
    tick: int
    spat_timestamp: float
    distances: Mapping[str, float]
    platoons: int
    optimizers_expected: int
    leaders_written_at: float
    assigner_done_at: float
    ttl: int
    # Platoon ids of the optimizers invoked: a reader derives the completion rows' keys from
    # them and reads the tick with GetItem/BatchGetItem instead of a Query.
    optimizer_platoons: tuple[str, ...] = ()
    # Sequence number of the Kinesis record the tick was assigned from (admission.py).
    source_seq: str = ""


# The signal's state row beside its tick rows (tick sort keys are digits, so no tick's
# BETWEEN range reaches it): the id and signal clock of its last saturated tick
# (planner.saturation_held).
STATE_SORT_KEY = "state"


@dataclass(frozen=True)
class TickState:
    assigned_from: str | None  # see HistoryRepository.assigned_from
    saturated_at: float | None  # signal clock of the last saturated tick (None: none)


class HistoryRepository:
    def __init__(
        self,
        client: DynamoDBClient,
        table: str,
        max_attempts: int = 5,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self._client = client
        self._table = table
        self._max_attempts = max_attempts
        self._sleep = sleep

    def tick_state(self, signal_id: str, tick: int) -> TickState:
        """``assigned_from`` of the tick and the signal's state row, in one consistent
        BatchGetItem (UnprocessedKeys retried)."""
        keys = [
            {"signal_id": s(signal_id), "sk": s(tick_sort_key(tick))},
            {"signal_id": s(signal_id), "sk": s(STATE_SORT_KEY)},
        ]
        request: dict[str, Any] = {
            self._table: {
                "Keys": keys,
                "ConsistentRead": True,
                "ProjectionExpression": "sk, assigner_done_at, source_seq, saturated_at",
            }
        }
        items: dict[str, Mapping[str, Any]] = {}
        for attempt in range(self._max_attempts):
            resp = self._client.batch_get_item(RequestItems=request)
            for raw in resp.get("Responses", {}).get(self._table, []):
                items[str(raw["sk"]["S"])] = raw
            request = dict(resp.get("UnprocessedKeys") or {})
            if not request:
                row = items.get(tick_sort_key(tick), {})
                sat = items.get(STATE_SORT_KEY, {}).get("saturated_at", {}).get("N")
                seq = str(row.get("source_seq", {}).get("S", ""))
                return TickState(
                    seq if "assigner_done_at" in row else None,
                    None if sat is None else float(sat),
                )
            self._sleep(min(1.0, 0.02 * 2**attempt))
        raise UnprocessedKeysError(f"BatchGetItem of {self._table} left keys unprocessed")

    def mark_saturated(self, signal_id: str, tick: int, signal_clock: float, ttl: int) -> None:
        """Record a saturated tick (its id and ``SPaT.signal_clock``) in the signal's state row;
        a later tick already there wins (ticks of one signal may be processed out of order
        after retries). Ordered by tick id, so a controller whose clock restarted is marked."""
        with contextlib.suppress(self._client.exceptions.ConditionalCheckFailedException):
            self._client.put_item(
                TableName=self._table,
                Item={
                    "signal_id": s(signal_id),
                    "sk": s(STATE_SORT_KEY),
                    "saturated_tick": num(tick),
                    "saturated_at": num(signal_clock),
                    "ttl": num(ttl),
                },
                ConditionExpression="attribute_not_exists(saturated_tick) OR saturated_tick < :t",
                ExpressionAttributeValues={":t": num(tick)},
            )

    def assigned_from(self, signal_id: str, tick: int) -> str | None:
        """Sequence number of the record an assigner completed this tick from ("" for a row
        that names none), None if no assigner completed it."""
        return self.tick_state(signal_id, tick).assigned_from

    def record_tick(self, rec: TickRecord) -> None:
        """PutItem of the assigner's row, after its invokes: its existence means 'assigned'."""
        item: Item = {
            "signal_id": s(rec.signal_id),
            "sk": s(tick_sort_key(rec.tick)),
            "tick": num(rec.tick),
            "spat_timestamp": num(rec.spat_timestamp),
            "distances": distances_value(rec.distances),
            "platoons": num(rec.platoons),
            "optimizers_expected": num(rec.optimizers_expected),
            "optimizer_platoons": {"L": [s(p) for p in rec.optimizer_platoons]},
            "leaders_written_at": num(rec.leaders_written_at),
            "assigner_done_at": num(rec.assigner_done_at),
            "ttl": num(rec.ttl),
        }
        if rec.source_seq:
            item["source_seq"] = s(rec.source_seq)
        self._client.put_item(TableName=self._table, Item=cast(Any, item))

    def completion(
        self,
        signal_id: str,
        tick: int,
        platoon_id: str,
        written_at: float,
        statuses: Mapping[str, int],
        ttl: int,
    ) -> Put:
        """An optimizer's completion row (a PutRequest for ``batch_put``), status counts in
        ``statuses`` (solver status -> advisories)."""
        item: Item = {
            "signal_id": s(signal_id),
            "sk": s(completion_sort_key(tick, platoon_id)),
            "tick": num(tick),
            "platoon_id": s(platoon_id),
            "written_at": num(written_at),
            "statuses": {"M": {k: num(v) for k, v in statuses.items()}},
            "ttl": num(ttl),
        }
        return self._table, item


def dynamodb_client(region: str | None = None) -> DynamoDBClient:
    """DynamoDB client for a handler: short timeouts (a tick lasts 1 s), standard retries,
    a connection pool as large as the thread pool. Endpoints come from AWS_ENDPOINT_URL_*."""
    config = Config(
        connect_timeout=2,
        read_timeout=5,
        retries={"mode": "standard", "max_attempts": 3},
        max_pool_connections=32,
    )
    return boto3.client("dynamodb", region_name=region, config=config)

"""DynamoDB adapters: the only boto3 code of the handlers besides ``invoker.py``.

Every repository takes a boto3 DynamoDB *client* (thread-safe, unlike resources) and a table
name, so tests and the local cloud inject their own clients. Errors from AWS propagate as
``botocore`` exceptions: the handlers treat them as transient and let the caller retry.
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import boto3
from advisory.messages import BSM, Advisory, IntersectionMap, PlanPhase
from botocore.config import Config
from botocore.exceptions import ClientError
from pydantic import ValidationError

from .models import (
    Item,
    advisory_to_item,
    bsm_to_item,
    cap_speed_limits,
    distances_value,
    done_attribute,
    intersection_to_item,
    item_to_bsm,
    item_to_intersection,
    num,
    s,
)

if TYPE_CHECKING:
    from mypy_boto3_dynamodb.client import DynamoDBClient
else:
    DynamoDBClient = Any

Clock = Callable[[], float]

TRANSACT_MAX_ITEMS = 100  # TransactWriteItems limit
BATCH_WRITE_MAX_ITEMS = 25  # BatchWriteItem limit

# Never-older rule: an advisory replaces the stored one only if its tick is not older.
NEVER_OLDER = "attribute_not_exists(vehicle_id) OR #tick <= :tick"


class UnprocessedItemsError(RuntimeError):
    """BatchWriteItem still returned UnprocessedItems after the bounded retries."""


class TransactionRetriesExhausted(RuntimeError):
    """TransactWriteItems kept being cancelled for reasons other than the never-older rule."""


def _backoff(attempt: int, base_s: float, cap_s: float) -> float:
    """Full-jitter exponential backoff (AWS architecture blog recommendation)."""
    return random.uniform(0.0, min(cap_s, base_s * (2.0**attempt)))


# --- trajectories ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryRead:
    bsms: tuple[BSM, ...]
    invalid_items: int  # stored items that do not parse as a BSM (skipped, counted)
    queries: int


class TrajectoryRepository:
    """Reads the CVs near an intersection: one Query per MAP tile, never a Scan."""

    def __init__(self, client: DynamoDBClient, table: str, executor: ThreadPoolExecutor) -> None:
        self._client = client
        self._table = table
        self._executor = executor

    def _query_tile(self, tile: str) -> tuple[list[BSM], int, int]:
        bsms: list[BSM] = []
        invalid = 0
        queries = 0
        kwargs: dict[str, Any] = {
            "TableName": self._table,
            "KeyConditionExpression": "tile = :tile",
            "ExpressionAttributeValues": {":tile": s(tile)},
            # A BSM uploaded just before the SPaT must be seen by this tick.
            "ConsistentRead": True,
        }
        while True:
            page = self._client.query(**kwargs)
            queries += 1
            for raw in page.get("Items", []):
                try:
                    bsms.append(item_to_bsm(cast(Item, raw)))
                except (KeyError, TypeError, ValueError, ArithmeticError, ValidationError):
                    invalid += 1
            last = page.get("LastEvaluatedKey")
            if not last:
                return bsms, invalid, queries
            kwargs["ExclusiveStartKey"] = last

    def nearby(self, tiles: Sequence[str]) -> TrajectoryRead:
        """Every valid BSM stored under the given tiles (tiles queried in parallel)."""
        if len(tiles) <= 1:
            results = [self._query_tile(t) for t in tiles]
        else:
            results = list(self._executor.map(self._query_tile, tiles))
        bsms = tuple(b for r in results for b in r[0])
        return TrajectoryRead(
            bsms=bsms,
            invalid_items=sum(r[1] for r in results),
            queries=sum(r[2] for r in results),
        )


def batch_write_items(
    client: DynamoDBClient,
    table: str,
    items: Iterable[Item],
    key_names: Sequence[str],
    *,
    max_attempts: int = 8,
    base_delay_s: float = 0.02,
    max_delay_s: float = 1.0,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """PutRequest every item in BatchWriteItem calls of 25, retrying UnprocessedItems.

    Items with the same key are collapsed to the last one (BatchWriteItem rejects duplicate keys
    in one request). Returns the number of items written; raises ``UnprocessedItemsError`` when
    some are still unprocessed after ``max_attempts`` calls of exponential backoff.
    """
    unique: dict[tuple[str, ...], Item] = {}
    for item in items:
        key = tuple(str(item[k]) for k in key_names)
        unique[key] = item
    todo = list(unique.values())
    for start in range(0, len(todo), BATCH_WRITE_MAX_ITEMS):
        chunk = todo[start : start + BATCH_WRITE_MAX_ITEMS]
        request: dict[str, Any] = {table: [{"PutRequest": {"Item": it}} for it in chunk]}
        for attempt in range(max_attempts):
            response = client.batch_write_item(RequestItems=request)
            request = dict(response.get("UnprocessedItems") or {})
            if not request:
                break
            if attempt + 1 < max_attempts:
                sleep(_backoff(attempt, base_delay_s, max_delay_s))
        else:
            left = sum(len(v) for v in request.values())
            raise UnprocessedItemsError(f"{left} items of {table} still unprocessed")
    return len(todo)


def put_trajectories(
    client: DynamoDBClient, table: str, bsms: Iterable[BSM], tile_size_m: float, ttl_s: float
) -> int:
    """Upload BSMs to the trajectory table (what a CV, or the simulation driver, does)."""
    items = (bsm_to_item(b, tile_size_m, ttl_s) for b in bsms)
    return batch_write_items(client, table, items, key_names=("tile", "vehicle_id"))


# --- intersections --------------------------------------------------------------------------


class IntersectionRepository:
    """MAP per signal, cached across warm invocations (MAPs change only on re-survey).

    The cached MAP object is returned unchanged while it is fresh, so the planner's matcher
    cache (keyed by object identity) stays warm too. ``speed_limit_cap`` (the corridor S_max)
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
        self._cache: dict[str, tuple[float, IntersectionMap]] = {}
        self._lock = threading.Lock()

    def get(self, signal_id: str) -> IntersectionMap | None:
        """The signal's MAP, or None if the table has none (misses are not cached).

        Raises ``ValueError``/``ValidationError`` when the stored item is corrupt.
        """
        now = self._monotonic()
        with self._lock:
            hit = self._cache.get(signal_id)
        if hit is not None and now - hit[0] < self._ttl:
            return hit[1]
        response = self._client.get_item(
            TableName=self._table, Key={"signal_id": s(signal_id)}, ConsistentRead=True
        )
        raw = response.get("Item")
        if raw is None:
            return None
        imap, _plan = item_to_intersection(cast(Item, raw))
        if imap.signal_id != signal_id:
            raise ValueError(f"intersection item {signal_id!r} holds the MAP of {imap.signal_id!r}")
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
    stale_dropped: int  # a newer advisory was already stored (never-older rule)
    transactions: int  # TransactWriteItems calls made, retries included


class AdvisoryRepository:
    """Conditional advisory writes: an older tick never overwrites a newer advisory."""

    def __init__(
        self,
        client: DynamoDBClient,
        table: str,
        *,
        max_attempts: int = 5,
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

    def _put(self, item: Item) -> dict[str, Any]:
        return {
            "Put": {
                "TableName": self._table,
                "Item": item,
                "ConditionExpression": NEVER_OLDER,
                "ExpressionAttributeNames": {"#tick": "tick"},
                "ExpressionAttributeValues": {":tick": item["tick"]},
            }
        }

    def _write_chunk(self, items: list[Item]) -> AdvisoryWrite:
        pending = items
        stale = 0
        calls = 0
        for attempt in range(self._max_attempts):
            if not pending:
                break
            calls += 1
            try:
                self._client.transact_write_items(
                    TransactItems=cast(Any, [self._put(it) for it in pending])
                )
                return AdvisoryWrite(len(pending), stale, calls)
            except ClientError as err:
                if err.response.get("Error", {}).get("Code") != "TransactionCanceledException":
                    raise
                reasons = cast(list[dict[str, Any]], err.response.get("CancellationReasons", []))
                if len(reasons) != len(pending):
                    raise
                codes = [str(r.get("Code", "None")) for r in reasons]
                keep = [
                    it
                    for it, c in zip(pending, codes, strict=True)
                    if c != "ConditionalCheckFailed"
                ]
                stale += len(pending) - len(keep)
                pending = keep
                # Items cancelled only because a sibling failed its condition ("None") are
                # resent at once; conflicts/throttling get a backoff first.
                if any(c not in ("None", "ConditionalCheckFailed") for c in codes):
                    self._sleep(_backoff(attempt, self._base, self._cap))
        if pending:
            raise TransactionRetriesExhausted(
                f"{len(pending)} advisories of {self._table} not written after {calls} attempts"
            )
        return AdvisoryWrite(0, stale, calls)

    def write(self, advisories: Sequence[Advisory], written_at: float, ttl: int) -> AdvisoryWrite:
        """Write the advisories in transactions of <= 100 items."""
        newest: dict[str, Advisory] = {}
        for adv in advisories:  # one operation per item and transaction: keep the newest tick
            cur = newest.get(adv.vehicle_id)
            if cur is None or adv.tick >= cur.tick:
                newest[adv.vehicle_id] = adv
        items = [advisory_to_item(a, written_at, ttl) for a in newest.values()]
        chunks = [
            items[i : i + TRANSACT_MAX_ITEMS] for i in range(0, len(items), TRANSACT_MAX_ITEMS)
        ]
        # Sequential on purpose: > 100 advisories per tick is rare (50 CVs per module), and
        # moto's TransactWriteItems deep-copies the table unlocked, so concurrent transactions
        # on one table crash it ("dictionary changed size during iteration").
        results = [self._write_chunk(c) for c in chunks]
        return AdvisoryWrite(
            written=sum(r.written for r in results),
            stale_dropped=sum(r.stale_dropped for r in results),
            transactions=sum(r.transactions for r in results),
        )


# --- signal history -------------------------------------------------------------------------


@dataclass(frozen=True)
class TickRecord:
    """The assigner's part of a history row (the optimizers add their ``done_*``)."""

    signal_id: str
    tick: int
    spat_timestamp: float
    distances: Mapping[str, float]
    platoons: int
    optimizers_expected: int
    leaders_written_at: float
    assigner_done_at: float
    ttl: int


class HistoryRepository:
    def __init__(self, client: DynamoDBClient, table: str) -> None:
        self._client = client
        self._table = table

    def _key(self, signal_id: str, tick: int) -> dict[str, Any]:
        return {"signal_id": s(signal_id), "tick": num(tick)}

    def assigner_done(self, signal_id: str, tick: int) -> bool:
        """Whether an assigner already completed this tick (one consistent GetItem)."""
        response = self._client.get_item(
            TableName=self._table,
            Key=self._key(signal_id, tick),
            ConsistentRead=True,
            ProjectionExpression="assigner_done_at",
        )
        return "assigner_done_at" in response.get("Item", {})

    def record_tick(self, rec: TickRecord) -> None:
        """UpdateItem SET of the assigner's attributes: ``done_*`` of optimizers that finished
        first are left alone (a PutItem would clobber them)."""
        self._client.update_item(
            TableName=self._table,
            Key=self._key(rec.signal_id, rec.tick),
            UpdateExpression=(
                "SET spat_timestamp = :ts, distances = :d, platoons = :p,"
                " optimizers_expected = :oe, leaders_written_at = :lw,"
                " assigner_done_at = :ad, #ttl = :ttl"
            ),
            ExpressionAttributeNames={"#ttl": "ttl"},
            ExpressionAttributeValues={
                ":ts": num(rec.spat_timestamp),
                ":d": distances_value(rec.distances),
                ":p": num(rec.platoons),
                ":oe": num(rec.optimizers_expected),
                ":lw": num(rec.leaders_written_at),
                ":ad": num(rec.assigner_done_at),
                ":ttl": num(rec.ttl),
            },
        )

    def mark_done(
        self, signal_id: str, tick: int, platoon_id: str, done_at: float, ttl: int
    ) -> None:
        """An optimizer's completion mark; may land before the assigner's row exists."""
        self._client.update_item(
            TableName=self._table,
            Key=self._key(signal_id, tick),
            UpdateExpression="SET #done = :now, #ttl = if_not_exists(#ttl, :ttl)",
            ExpressionAttributeNames={"#done": done_attribute(platoon_id), "#ttl": "ttl"},
            ExpressionAttributeValues={":now": num(done_at), ":ttl": num(ttl)},
        )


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

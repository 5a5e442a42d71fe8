"""CloudClient: the driver's CloudSession on every transport (boto3 calls only).

It is a client of the cloud like a CV or an RSU would be: BSMs go to the trajectory table, SPaT
to the signal's Kinesis stream, advisories are read back with BatchGetItem and the cloud-side
timing of each tick from the signal history table. The item mappings are the adapters' pure
mappers (advisory_cloud.models), so the driver and the handlers agree on the items.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import boto3
from advisory.messages import BSM, Advisory, IntersectionMap, PlanPhase, SPaT
from advisory_cloud.models import bsm_to_item, intersection_to_item, item_to_advisory
from advisory_cloud.repositories import batch_write_items
from botocore.config import Config

from .api import ResourceNames, TickTiming, Timed

if TYPE_CHECKING:
    from mypy_boto3_dynamodb.client import DynamoDBClient
    from mypy_boto3_kinesis.client import KinesisClient
else:
    DynamoDBClient = Any
    KinesisClient = Any

BATCH_GET_MAX_KEYS = 100  # BatchGetItem limit
DONE_PREFIX = "done_"


def tick_timing(
    signal_id: str, tick: int, put_at: float, item: Mapping[str, Any] | None
) -> TickTiming:
    """TickTiming of one history row (low-level item; None = no row yet)."""
    if item is None:
        return TickTiming(signal_id, tick, put_at, False, None, 0, 0, 0, 0)

    def n(name: str) -> float | None:
        v = item.get(name)
        return float(v["N"]) if v and "N" in v else None

    done = [float(v["N"]) for k, v in item.items() if k.startswith(DONE_PREFIX) and "N" in v]
    expected = int(n("optimizers_expected") or 0)
    assigner_done = n("assigner_done_at") is not None
    writes = [t for t in [n("leaders_written_at"), *done] if t is not None]
    distances = item.get("distances", {}).get("M", {})
    return TickTiming(
        signal_id=signal_id,
        tick=tick,
        spat_put_at=put_at,
        complete=assigner_done and len(done) == expected,
        last_write_at=max(writes) if writes else None,
        platoons=int(n("platoons") or 0),
        optimizers_expected=expected,
        optimizers_done=len(done),
        cvs=len(distances),
    )


class CloudClient:
    """CloudSession over boto3; ``after_put_spat`` lets inproc deliver the record at once."""

    def __init__(
        self,
        session: boto3.Session,
        names: ResourceNames,
        *,
        endpoints: Mapping[str, str] | None = None,
        bsm_ttl_s: float = 600.0,
        poll_interval_s: float = 0.02,
        after_put_spat: Callable[[str], None] | None = None,
        on_close: Callable[[], None] | None = None,
    ) -> None:
        self.names = names
        ep = dict(endpoints or {})
        config = Config(
            retries={"mode": "standard", "max_attempts": 5},
            max_pool_connections=16,
            connect_timeout=5,
            read_timeout=30,
        )
        self._ddb: DynamoDBClient = session.client(
            "dynamodb", endpoint_url=ep.get("dynamodb"), config=config
        )
        self._kinesis: KinesisClient = session.client(
            "kinesis", endpoint_url=ep.get("kinesis"), config=config
        )
        self._ttl = bsm_ttl_s
        self._poll = poll_interval_s
        self._after_put = after_put_spat
        self._on_close = on_close

    def load_intersections(
        self, maps: Sequence[IntersectionMap], plans: Mapping[str, Sequence[PlanPhase]]
    ) -> None:
        now = time.time()
        for imap in maps:
            item = intersection_to_item(imap, tuple(plans.get(imap.signal_id, ())), now)
            self._ddb.put_item(TableName=self.names.intersection_table, Item=cast(Any, item))

    def put_bsms(self, bsms: Sequence[BSM]) -> Timed[int]:
        t0 = time.perf_counter()
        items = [bsm_to_item(b, self.names.tile_size_m, self._ttl) for b in bsms]
        written = batch_write_items(
            self._ddb, self.names.trajectory_table, items, key_names=("tile", "vehicle_id")
        )
        return Timed(written, time.perf_counter() - t0)

    def put_spat(self, spat: SPaT) -> Timed[float]:
        stream = self.names.signal_streams[spat.signal_id]
        t0 = time.perf_counter()
        self._kinesis.put_record(
            StreamName=stream, Data=spat.model_dump_json().encode(), PartitionKey=spat.signal_id
        )
        put_at = time.time()
        elapsed = time.perf_counter() - t0
        if self._after_put is not None:
            self._after_put(spat.signal_id)
        return Timed(put_at, elapsed)

    def get_advisories(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, Advisory]]:
        t0 = time.perf_counter()
        table = self.names.advisory_table
        unique = list(dict.fromkeys(vehicle_ids))
        out: dict[str, Advisory] = {}
        for start in range(0, len(unique), BATCH_GET_MAX_KEYS):
            keys = [{"vehicle_id": {"S": v}} for v in unique[start : start + BATCH_GET_MAX_KEYS]]
            request: dict[str, Any] = {table: {"Keys": keys, "ConsistentRead": True}}
            for attempt in range(10):
                resp = self._ddb.batch_get_item(RequestItems=request)
                for item in resp.get("Responses", {}).get(table, []):
                    adv = item_to_advisory(cast(Any, item))
                    out[adv.vehicle_id] = adv
                request = dict(resp.get("UnprocessedKeys") or {})
                if not request:
                    break
                time.sleep(min(0.5, 0.01 * 2**attempt))
        return Timed(out, time.perf_counter() - t0)

    def _history_rows(self, ticks: Mapping[str, tuple[int, float]]) -> dict[str, Any]:
        table = self.names.history_table
        keys = [{"signal_id": {"S": s}, "tick": {"N": str(t)}} for s, (t, _) in ticks.items()]
        rows: dict[str, Any] = {}
        for start in range(0, len(keys), BATCH_GET_MAX_KEYS):
            request: dict[str, Any] = {
                table: {"Keys": keys[start : start + BATCH_GET_MAX_KEYS], "ConsistentRead": True}
            }
            while request:
                resp = self._ddb.batch_get_item(RequestItems=request)
                for item in resp.get("Responses", {}).get(table, []):
                    rows[item["signal_id"]["S"]] = item  # type: ignore[index]
                request = dict(resp.get("UnprocessedKeys") or {})
        return rows

    def wait_for_ticks(
        self, ticks: Mapping[str, tuple[int, float]], timeout_s: float
    ) -> dict[str, TickTiming]:
        end = time.monotonic() + timeout_s
        pending = dict(ticks)
        out: dict[str, TickTiming] = {}
        while True:
            rows = self._history_rows(pending) if pending else {}
            for sid, (tick, put_at) in list(pending.items()):
                row = rows.get(sid)
                # The row of another tick of the same signal is not this one.
                if row is not None and int(row["tick"]["N"]) != tick:
                    row = None
                timing = tick_timing(sid, tick, put_at, row)
                out[sid] = timing
                if timing.complete:
                    del pending[sid]
            if not pending or time.monotonic() >= end:
                return out
            time.sleep(self._poll)

    def close(self) -> None:
        self._ddb.close()
        self._kinesis.close()
        if self._on_close is not None:
            self._on_close()

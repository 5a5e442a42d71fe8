"""CloudClient: the driver's CloudSession on every transport (boto3 calls only).

It is a client of the cloud like CVs and roadside units would be, each call made as the
principal that would make it (docs/SECURITY.md): each CV is enrolled at departure and then
writes its own trajectory item (its newest BSM), reads its own newest advisory and deletes its
item at trip end, each request signed with its own VehicleRole session (vehicles.py); each
signal's SPaT goes to its Kinesis stream under that signal's ControllerRole. The testbed's own
instruments use the session's credentials: loading the MAPs (the operator) and reading the
cloud-side timing of each tick from the signal history table (BatchGetItem of the tick's row
and its completion rows). The item mappings are the adapters' pure mappers
(advisory_cloud.models), so the driver and the handlers agree on the items.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import boto3
from botocore.config import Config
from botocore.credentials import Credentials

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, PlanPhase, SPaT
from advisory_cloud.models import (
    completion_sort_key,
    intersection_to_item,
    item_distances,
    tick_sort_key,
)
from advisory_cloud.naming import encode_signal_id

from .api import ResourceNames, TickTiming, Timed
from .apicount import HARNESS_AGENT
from .principals import acting_as, assumed_role, sign_as_caller
from .vehicles import Fleet

if TYPE_CHECKING:
    from mypy_boto3_dynamodb.client import DynamoDBClient
    from mypy_boto3_kinesis.client import KinesisClient
else:
    DynamoDBClient = Any
    KinesisClient = Any

BATCH_GET_MAX_KEYS = 100  # BatchGetItem limit


def optimizer_platoons(row: Mapping[str, Any]) -> list[str]:
    """Platoon ids of the optimizers an assigner row lists."""
    return [str(v["S"]) for v in row.get("optimizer_platoons", {}).get("L", [])]


def tick_timing(
    signal_id: str,
    tick: int,
    put_at: float,
    items: Iterable[Mapping[str, Any]],
    delivery_ms: float = 0.0,
) -> TickTiming:
    """TickTiming of one tick from its history items (the assigner's row + completion rows).

    Completion rows count only if the row lists their platoon (a rerun of the tick with other
    platoons must not count the first run's marks)."""
    head = tick_sort_key(tick)
    row: Mapping[str, Any] | None = None
    marks: dict[str, float] = {}
    for item in items:
        sk = item["sk"]["S"]
        if sk == head:
            row = item
        elif sk.startswith(head + "#") and "N" in item.get("written_at", {}):
            marks[sk] = float(item["written_at"]["N"])
    if row is None:
        return TickTiming(signal_id, tick, put_at, False, None, 0, 0, 0, 0, delivery_ms)
    listed = {completion_sort_key(tick, p) for p in optimizer_platoons(row)}
    done = [t for sk, t in marks.items() if sk in listed]

    def n(name: str) -> float | None:
        v = row.get(name) if row is not None else None
        return float(v["N"]) if v and "N" in v else None

    expected = int(n("optimizers_expected") or 0)
    writes = [t for t in [n("leaders_written_at"), *done] if t is not None]
    distances = item_distances(row) if "distances" in row else {}
    return TickTiming(
        signal_id=signal_id,
        tick=tick,
        spat_put_at=put_at,
        complete=n("assigner_done_at") is not None and len(done) == expected,
        last_write_at=max(writes) if writes else None,
        platoons=int(n("platoons") or 0),
        optimizers_expected=expected,
        optimizers_done=len(done),
        cvs=len(distances),
        delivery_ms=delivery_ms,
    )


class CloudClient:
    """CloudSession over boto3; ``after_put_spat`` lets inproc deliver the record at once."""

    def __init__(
        self,
        session: boto3.Session,
        names: ResourceNames,
        *,
        endpoints: Mapping[str, str] | None = None,
        poll_interval_s: float = 0.02,
        after_put_spat: Callable[[str], None] | None = None,
        on_close: Callable[[], None] | None = None,
        modeled_delivery_s: Callable[[str, int], float] | None = None,
        vehicle_workers: int = 16,
    ) -> None:
        self.names = names
        ep = dict(endpoints or {})
        config = Config(
            retries={"mode": "standard", "max_attempts": 5},
            max_pool_connections=16,
            connect_timeout=5,
            read_timeout=30,
        )
        self._session = session
        self._endpoints = ep
        self._config = config
        self._ddb: DynamoDBClient = session.client(
            "dynamodb", endpoint_url=ep.get("dynamodb"), config=config
        )
        # SPaT is put as the signal's controller when the stack names its role.
        self._kinesis: KinesisClient = sign_as_caller(
            session.client("kinesis", endpoint_url=ep.get("kinesis"), config=config),
            required=False,
        )
        # The tick timing reads (history polling) measure the system and are not part of it:
        # tagged, so API counts and capacity meters leave them out (apicount.HARNESS_AGENT).
        self._harness_ddb: DynamoDBClient = session.client(
            "dynamodb",
            endpoint_url=ep.get("dynamodb"),
            config=config.merge(Config(user_agent_extra=HARNESS_AGENT)),
        )
        self._poll = poll_interval_s
        self._after_put = after_put_spat
        self._on_close = on_close
        # (signal, tick) -> Kinesis delivery time not spent in wall time (inproc: delivery.py)
        self._modeled_delivery = modeled_delivery_s
        self.spat_bytes_put = 0  # data + partition key of every SPaT put (cost: usage.py)
        self._vehicle_workers = vehicle_workers
        self._fleet: Fleet | None = None
        self._controllers: dict[str, Credentials] = {}

    @property
    def fleet(self) -> Fleet:
        """The run's vehicles (created at the first enrollment: it signs in the enrollment
        backend)."""
        if self._fleet is None:
            self._fleet = Fleet(
                self._session,
                self.names,
                endpoints=self._endpoints,
                workers=self._vehicle_workers,
                config=self._config,
            )
        return self._fleet

    def _controller(self, signal_id: str) -> Credentials | None:
        role = self.names.signal_controller_roles.get(signal_id)
        if role is None:
            return None
        if signal_id not in self._controllers:
            sts = self._session.client(
                "sts", endpoint_url=self._endpoints.get("sts"), config=self._config
            )
            name = f"signal-{encode_signal_id(signal_id)}"
            self._controllers[signal_id] = assumed_role(sts, role, name)
        return self._controllers[signal_id]

    def load_intersections(
        self, maps: Sequence[IntersectionMap], plans: Mapping[str, Sequence[PlanPhase]]
    ) -> None:
        now = time.time()
        for imap in maps:
            item = intersection_to_item(imap, tuple(plans.get(imap.signal_id, ())), now)
            self._ddb.put_item(TableName=self.names.intersection_table, Item=cast(Any, item))

    def enroll_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, str]]:
        t0 = time.perf_counter()
        identities = self.fleet.enroll(vehicle_ids)
        return Timed(identities, time.perf_counter() - t0)

    def put_bsms(self, bsms: Sequence[BSM]) -> Timed[int]:
        t0 = time.perf_counter()
        written = self.fleet.put(bsms)
        return Timed(written, time.perf_counter() - t0)

    def remove_vehicles(self, vehicle_ids: Sequence[str]) -> Timed[int]:
        t0 = time.perf_counter()
        removed = self.fleet.remove(vehicle_ids) if self._fleet is not None else 0
        return Timed(removed, time.perf_counter() - t0)

    def put_spat(self, spat: SPaT) -> Timed[float]:
        stream = self.names.signal_streams.get(spat.signal_id)
        if stream is None:
            raise KeyError(f"signal {spat.signal_id!r} is not served by this session")
        controller = self._controller(spat.signal_id)
        t0 = time.perf_counter()
        data = spat.model_dump_json().encode()
        with acting_as(controller) if controller is not None else contextlib.nullcontext():
            self._kinesis.put_record(StreamName=stream, Data=data, PartitionKey=spat.signal_id)
        self.spat_bytes_put += len(data) + len(spat.signal_id.encode())  # Kinesis's record size
        put_at = time.time()
        elapsed = time.perf_counter() - t0
        if self._after_put is not None:
            self._after_put(spat.signal_id)
        return Timed(put_at, elapsed)

    def _batch_get(
        self, table: str, keys: Sequence[Mapping[str, Any]], client: DynamoDBClient | None = None
    ) -> list[dict[str, Any]]:
        """BatchGetItem (consistent) of the keys, <= 100 per call, UnprocessedKeys retried."""
        ddb = client or self._ddb
        out: list[dict[str, Any]] = []
        for start in range(0, len(keys), BATCH_GET_MAX_KEYS):
            request: dict[str, Any] = {
                table: {
                    "Keys": list(keys[start : start + BATCH_GET_MAX_KEYS]),
                    "ConsistentRead": True,
                }
            }
            for attempt in range(10):
                resp = ddb.batch_get_item(RequestItems=request)
                out.extend(cast(list[dict[str, Any]], resp.get("Responses", {}).get(table, [])))
                request = dict(resp.get("UnprocessedKeys") or {})
                if not request:
                    break
                time.sleep(min(0.5, 0.01 * 2**attempt))
            else:
                raise RuntimeError(f"BatchGetItem of {table} left keys unprocessed")
        return out

    def get_advisories(self, vehicle_ids: Sequence[str]) -> Timed[dict[str, Advisory]]:
        """Each vehicle's newest advisory, read by the vehicle itself (its own partition)."""
        t0 = time.perf_counter()
        out = self.fleet.latest(vehicle_ids) if vehicle_ids else {}
        return Timed(out, time.perf_counter() - t0)

    def wait_for_ticks(
        self, ticks: Mapping[str, tuple[int, float]], timeout_s: float
    ) -> dict[str, TickTiming]:
        """Poll with one BatchGetItem for all signals: each tick's row until it exists, then
        the completion rows of the optimizers it lists (keys known, so no Query: moto's Query
        sorts the whole table, its cost grows with every tick stored)."""
        end = time.monotonic() + timeout_s
        table = self.names.history_table
        pending = dict(ticks)
        rows: dict[str, dict[str, Any]] = {}  # signal -> the assigner's row
        done: dict[str, dict[str, dict[str, Any]]] = {sid: {} for sid in ticks}  # sk -> item
        out: dict[str, TickTiming] = {}
        while True:
            lookup = True
            while lookup:  # a row just read names completion rows: read them at once
                keys: list[dict[str, Any]] = []
                for sid, (tick, _) in pending.items():
                    row = rows.get(sid)
                    wanted = (
                        [tick_sort_key(tick)]
                        if row is None
                        else [completion_sort_key(tick, p) for p in optimizer_platoons(row)]
                    )
                    keys += [
                        {"signal_id": {"S": sid}, "sk": {"S": sk}}
                        for sk in wanted
                        if sk not in done[sid]
                    ]
                lookup = False
                found = self._batch_get(table, keys, self._harness_ddb) if keys else []
                for item in found:
                    sid, sk = item["signal_id"]["S"], item["sk"]["S"]
                    if sk == tick_sort_key(pending[sid][0]):
                        rows[sid] = item
                        lookup = lookup or bool(optimizer_platoons(item))
                    else:
                        done[sid][sk] = item
            for sid, (tick, put_at) in list(pending.items()):
                row = rows.get(sid)
                items = [*([row] if row is not None else []), *done[sid].values()]
                modeled = self._modeled_delivery(sid, tick) if self._modeled_delivery else 0.0
                timing = tick_timing(sid, tick, put_at, items, modeled * 1000.0)
                out[sid] = timing
                if timing.complete:
                    del pending[sid]
            if not pending or time.monotonic() >= end:
                return out
            time.sleep(self._poll)

    def close(self) -> None:
        if self._fleet is not None:
            self._fleet.close()
        self._ddb.close()
        self._harness_ddb.close()
        self._kinesis.close()
        if self._on_close is not None:
            self._on_close()

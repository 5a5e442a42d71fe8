"""What both fuzz suites share: the handlers' real entry points with injected dependencies, a
capture of the handlers' log lines (rejection reasons), the counts they report, and the bounds
every stored advisory must keep.

The layout-specific calls (how a trajectory item is built, how the assigner reads BSMs) live
here and only here, so a change of the trajectory table's layout is adapted in one place.
"""

from __future__ import annotations

import logging
import math
import time
import uuid
from collections import Counter
from collections.abc import Hashable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, SPaT
from advisory_cloud.models import Item, bsm_to_item, item_to_advisory, location_keys
from advisory_cloud.trajectories import put_trajectories
from cvadvisory.cloud.lambda_runtime import LambdaContext
from cvadvisory.cloud.motoserver import speed_up_dynamodb_items


def context(function_name: str) -> LambdaContext:
    return LambdaContext(
        function_name,
        1024,
        f"arn:aws:lambda:us-east-1:123456789012:function:{function_name}",
        str(uuid.uuid4()),
        time.time() + 10.0,
    )


def call(module: Any, deps: Any, event: Any, function_name: str) -> Any:
    """``lambda_handler`` of a handler module (the real entry point: the Powertools metrics
    decorator, the context) with the test's dependencies in place of the cold-start ones."""
    module._deps = deps
    try:
        return module.lambda_handler(event, context(function_name))
    finally:
        module._deps = None


class LogCapture(logging.Handler):
    """The handlers' Powertools log records (extra keys are record attributes)."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)

    def take(self) -> list[logging.LogRecord]:
        out, self.records = self.records, []
        return out


@contextmanager
def fast_moto() -> Iterator[None]:
    """moto's DynamoDB results serialized with json.dumps (what the local clouds run with:
    motoserver.speed_up_dynamodb_items); moto's own shape walk is most of a fuzz run's time."""
    undo = speed_up_dynamodb_items()
    try:
        yield
    finally:
        undo()


@contextmanager
def captured_logs() -> Iterator[LogCapture]:
    """Log records of both handlers (each module has its own Powertools logger)."""
    from conftest import ASSIGNER, OPTIMIZER

    cap = LogCapture()
    loggers = {id(m.logger): m.logger for m in (ASSIGNER, OPTIMIZER)}.values()
    for lg in loggers:
        lg.addHandler(cap)
    try:
        yield cap
    finally:
        for lg in loggers:
            lg.removeHandler(cap)


# Larger than the template's default: a MAP then spans 2 tiles, not 8, and a fuzz run makes
# a quarter of the Queries (moto's take ~7 ms each in-process). The handler gets it as
# TILE_SIZE_M; the fuzz writes its items with it.
TILE_SIZE_M = 2000.0
BUCKET_S = 5.0  # the template's TrajectoryBucketS default
HANDLER_ENV = {"TILE_SIZE_M": str(TILE_SIZE_M), "TRAJECTORY_BUCKET_S": str(BUCKET_S)}


def trajectory_item(bsm: BSM) -> Item:
    """The trajectory item of a BSM as the driver writes it (trajectory layout: adapt here)."""
    return bsm_to_item(bsm, TILE_SIZE_M, BUCKET_S)


def put_bsms(ddb: Any, table: str, bsms: Sequence[BSM]) -> None:
    """Upload BSMs as the driver does (trajectory layout: adapt here)."""
    put_trajectories(ddb, table, bsms, TILE_SIZE_M, BUCKET_S)


def assigner_reads(deps: Any, spat: SPaT, imap: IntersectionMap) -> tuple[BSM, ...]:
    """The BSMs the assigner reads for this SPaT (trajectory layout: adapt here)."""
    max_age = deps.settings.advisory_params().max_bsm_age_s
    tiles = deps.tiles(spat.signal_id, imap)
    read = deps.trajectories.nearby(tiles, spat.timestamp, max_age, until=deps.read_until(spat))
    bsms: tuple[BSM, ...] = read.bsms
    return bsms


def read_key(deps: Any, spat: SPaT, imap: IntersectionMap) -> Hashable:
    """What decides which items ``assigner_reads`` returns (trajectory layout: adapt here):
    the location-index partitions of the MAP's tiles for the SPaT's BSM age window."""
    max_age = deps.settings.advisory_params().max_bsm_age_s
    tiles = deps.tiles(spat.signal_id, imap)
    end = max(deps.read_until(spat), spat.timestamp + 1.0)
    return location_keys(tiles, spat.timestamp - max_age - 1.0, end, BUCKET_S)


@dataclass
class Tally:
    """The figures a fuzz run reports (issue 9: all 0 but the inputs)."""

    handler: str
    inputs: int = 0
    valid: int = 0
    crashes: int = 0  # unhandled exceptions and core errors on validated input
    poison_as_failure: int = 0  # invalid records reported as batch item failures
    poison_accepted: int = 0  # inputs invalid by construction that were processed
    valid_lost: int = 0  # valid inputs whose advisories were not (all) written
    out_of_range: int = 0  # stored advisories not finite or outside [0, lane limit]
    advisories_checked: int = 0
    kinds: Counter[str] = field(default_factory=Counter)
    examples: list[str] = field(default_factory=list)

    def bad(self, counter: str, detail: str) -> None:
        setattr(self, counter, getattr(self, counter) + 1)
        if len(self.examples) < 12:
            self.examples.append(f"{counter}: {detail[:600]}")

    def line(self) -> str:
        return (
            f"fuzz {self.handler}: inputs={self.inputs} valid={self.valid} "
            f"crashes={self.crashes} poison_as_failure={self.poison_as_failure} "
            f"poison_accepted={self.poison_accepted} "
            f"valid_lost={self.valid_lost} out_of_range={self.out_of_range} "
            f"advisories_checked={self.advisories_checked}"
        )

    def assert_clean(self) -> None:
        zero = (
            self.crashes,
            self.poison_as_failure,
            self.poison_accepted,
            self.valid_lost,
            self.out_of_range,
        )
        assert zero == (0, 0, 0, 0, 0), "\n".join([self.line(), *self.examples])


def check_advisories(
    items: Sequence[Mapping[str, Any]], limit_of: Mapping[str, float], tally: Tally
) -> None:
    """Every stored advisory is finite and within [0, the limit of its platoon's lane]."""
    for item in items:
        try:
            adv: Advisory = item_to_advisory(dict(item))
        except ValueError as err:
            tally.bad("out_of_range", f"unreadable advisory item {item}: {err}")
            continue
        tally.advisories_checked += 1
        limit = limit_of.get(adv.platoon_id)
        if limit is None:
            tally.bad("out_of_range", f"advisory of unknown platoon {adv.platoon_id}")
        elif not (math.isfinite(adv.speed) and 0.0 <= adv.speed <= limit + 1e-9):
            tally.bad("out_of_range", f"{adv.vehicle_id} {adv.speed} m/s, limit {limit}")


def batch_get(ddb: Any, table: str, keys: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for i in range(0, len(keys), 100):
        request: dict[str, Any] = {table: {"Keys": list(keys[i : i + 100]), "ConsistentRead": True}}
        while request:
            resp = ddb.batch_get_item(RequestItems=request)
            out.extend(resp["Responses"].get(table, []))
            request = resp.get("UnprocessedKeys") or {}
    return out


def scan(ddb: Any, table: str) -> list[dict[str, Any]]:
    """A whole table (test-only)."""
    items: list[dict[str, Any]] = []
    for page in ddb.get_paginator("scan").paginate(TableName=table):
        items.extend(page["Items"])
    return items

"""The assigner's view of one Kinesis batch of SPaT records: each record parsed once (Powertools
Parser models), and the batch's admitted SPaTs, which decide whether a tick is superseded
(admission.superseded_by; the error classes: functions/platoon_assigner/app.py)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from aws_lambda_powertools.utilities.parser.models import (
    KinesisDataStreamRecord,
    KinesisDataStreamRecordPayload,
)
from pydantic import Json, ValidationError

from advisory.intersection_map import IntersectionMap
from advisory.messages import SPaT

from .admission import ArrivalWindow, admit, superseded_by


class SpatPayload(KinesisDataStreamRecordPayload):
    # The parent's validator base64-decodes ``data``; Json then parses it into a SPaT.
    data: Json[SPaT]  # type: ignore[assignment]


class SpatRecord(KinesisDataStreamRecord):
    """A Kinesis Data Streams record whose decoded data validates as a SPaT."""

    kinesis: SpatPayload


def parse_spat(raw: Mapping[str, Any]) -> SPaT | ValidationError:
    """The record's SPaT, or why it is not one."""
    try:
        return SpatRecord.model_validate(raw).kinesis.data
    except ValidationError as err:
        return err


@dataclass
class SpatBatch:
    """What one invocation knows across its records."""

    parsed: dict[str, SPaT | ValidationError]  # sequence number -> the record's SPaT
    # signal -> the batch's valid SPaTs that admission lets in, in record order: only those may
    # supersede another (a forged future tick must not make the real one late)
    by_signal: dict[str, list[SPaT]]
    seen: set[str] = field(default_factory=set)  # event ids (shard:sequence number) done

    @classmethod
    def of(
        cls,
        event: Mapping[str, Any],
        signal_of_arn: Callable[[str], str | None],
        window: ArrivalWindow,
    ) -> SpatBatch:
        """Parse every record once; only admitted SPaTs (their stream's signal, dated near
        their arrival) can supersede."""
        parsed: dict[str, SPaT | ValidationError] = {}
        by_signal: dict[str, list[SPaT]] = {}
        records = event.get("Records") if isinstance(event, Mapping) else None
        for raw in records if isinstance(records, list) else []:
            try:
                seq = str(raw["kinesis"]["sequenceNumber"])
            except (KeyError, TypeError):
                continue  # the batch processor reports what it cannot read
            try:
                record = SpatRecord.model_validate(raw)
            except ValidationError as err:
                parsed[seq] = err
                continue
            spat = parsed[seq] = record.kinesis.data
            bound = signal_of_arn(str(raw.get("eventSourceARN") or ""))
            if admit(spat, bound, record.kinesis.approximateArrivalTimestamp, window) is None:
                by_signal.setdefault(spat.signal_id, []).append(spat)
        return cls(parsed, by_signal)

    def superseded_by(self, spat: SPaT, imap: IntersectionMap) -> float | None:
        """Timestamp of the newest SPaT of the batch that supersedes ``spat`` (None: none)."""
        return superseded_by(spat, self.by_signal.get(spat.signal_id, ()), fits_map(imap))


def fits_map(imap: IntersectionMap) -> Callable[[SPaT], bool]:
    """Whether a SPaT fits the MAP (its groups and lanes)."""

    def fits(spat: SPaT) -> bool:
        try:
            imap.check_spat(spat)
        except ValueError:
            return False
        return True

    return fits

"""Which SPaT records the assigner admits, and which ones are duplicates (pure; no I/O).

docs/SECURITY.md ("SPaT bound to its producer") gives the reasons. In short:

- a record belongs to the signal whose stream delivered it (only that signal's controller
  role may put there), and its SPaT must name that signal;
- its timestamp must lie in ``[arrival - max_lag_s, arrival + max_lead_s]`` around the
  record's Kinesis ``approximateArrivalTimestamp``, a server clock the producer does not set:
  a SPaT dated ahead of its own arrival (an "early" tick) or long behind it (a replay) is
  rejected;
- a duplicate is a redelivery of the same record (its stream's sequence number), never a
  second record of the same tick: that one is processed, so no record, forged or early, can
  make the real SPaT of a tick be dropped.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from advisory.messages import SPaT
from advisory.planner import FUTURE_TOLERANCE_S

# A newer SPaT of the signal later in the batch supersedes one at most this much older (a SPaT
# far in the future, e.g. a bad clock, must not supersede good ones).
SUPERSEDE_WINDOW_S = 60.0


@dataclass(frozen=True)
class Rejection:
    reason: str
    detail: str


@dataclass(frozen=True)
class ArrivalWindow:
    """Allowed offsets of a SPaT's timestamp from its record's arrival time (s)."""

    max_lead_s: float
    max_lag_s: float

    def check(self, spat_time: float, arrival: float) -> Rejection | None:
        offset = spat_time - arrival
        if offset > self.max_lead_s:
            return Rejection(
                "spat_ahead_of_arrival",
                f"timestamp {spat_time} is {offset:.3f} s after its arrival {arrival} "
                f"(allowed {self.max_lead_s} s)",
            )
        if -offset > self.max_lag_s:
            return Rejection(
                "spat_behind_arrival",
                f"timestamp {spat_time} is {-offset:.3f} s before its arrival {arrival} "
                f"(allowed {self.max_lag_s} s)",
            )
        return None


def admit(
    spat: SPaT, stream_signal: str | None, arrival: float, window: ArrivalWindow
) -> Rejection | None:
    """None if the record may be processed for ``stream_signal``, else why not."""
    if stream_signal is None:
        return Rejection("unknown_stream", "not a signal stream of this stack")
    if spat.signal_id != stream_signal:
        return Rejection(
            "signal_mismatch", f"SPaT of {spat.signal_id!r} on the stream of {stream_signal!r}"
        )
    return window.check(spat.timestamp, arrival)


def superseded_by(
    spat: SPaT, admitted: Iterable[SPaT], fits: Callable[[SPaT], bool]
) -> float | None:
    """Timestamp of the newest of ``admitted`` (the batch's admitted SPaTs of the signal) that
    supersedes ``spat``: newer by more than the planner's future tolerance and at most
    SUPERSEDE_WINDOW_S, and fitting the MAP (``fits``). None: none does."""
    later = [
        other.timestamp
        for other in admitted
        if FUTURE_TOLERANCE_S < other.timestamp - spat.timestamp <= SUPERSEDE_WINDOW_S
        and fits(other)
    ]
    return max(later) if later else None


def _sequence(seq: str) -> int | None:
    """A Kinesis sequence number as an integer (decimal digits), None if it is not one."""
    return int(seq) if seq.isdigit() else None


def already_assigned(assigned_from: str | None, seq: str) -> bool:
    """Whether a tick whose row was written from record ``assigned_from`` (None: no row yet)
    needs no processing of record ``seq`` of the same stream.

    True for a redelivery of the same record, or of an earlier one once a later record of the
    tick was processed (records of a stream arrive in sequence order, so only a redelivery can
    be earlier). False for a later record of the tick: it is processed, and its writes replace
    the earlier record's, item by item. A row of unknown origin ("") never blocks a record.
    """
    if not assigned_from:
        return False
    stored, mine = _sequence(assigned_from), _sequence(seq)
    if stored is None or mine is None:
        return assigned_from == seq
    return stored >= mine

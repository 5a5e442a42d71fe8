"""advisory_cloud.admission: the arrival window's edges, which newer SPaT supersedes a tick, and
what counts as a redelivery."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from advisory.messages import SPaT
from advisory.planner import FUTURE_TOLERANCE_S
from advisory_cloud.admission import (
    SUPERSEDE_WINDOW_S,
    ArrivalWindow,
    admit,
    already_assigned,
    superseded_by,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

import cv_fixtures as fx

WINDOW = ArrivalWindow(max_lead_s=0.5, max_lag_s=2.0)


def spat(t: float) -> SPaT:
    return fx.j1_spat(t)


@pytest.mark.parametrize(
    ("offset", "reason"),
    [
        (0.0, None),
        (0.5, None),  # the edges are inside
        (-2.0, None),
        (0.5001, "spat_ahead_of_arrival"),
        (1.4, "spat_ahead_of_arrival"),
        (-2.0001, "spat_behind_arrival"),
        (-60.0, "spat_behind_arrival"),
    ],
)
def test_window_around_arrival(offset: float, reason: str | None) -> None:
    arrival = 1_767_225_600.0
    got = admit(spat(arrival + offset), "J1", arrival, WINDOW)
    assert (got.reason if got else None) == reason


def test_binding_comes_before_the_window() -> None:
    far = spat(1.0)
    assert admit(far, None, 1e9, WINDOW).reason == "unknown_stream"  # type: ignore[union-attr]
    assert admit(far, "J2", 1e9, WINDOW).reason == "signal_mismatch"  # type: ignore[union-attr]


def test_only_redeliveries_are_duplicates() -> None:
    first, later = "49590338271490256608559692538361571095921575989136588898", "4959" + "9" * 52
    assert not already_assigned(None, first)  # no row: process
    assert not already_assigned("", first)  # a row that names no record: process
    assert already_assigned(first, first)  # the same record again
    assert not already_assigned(first, later)  # a later record of the tick: process it
    assert already_assigned(later, first)  # an earlier one after a later one: redelivery
    assert already_assigned("shard-x", "shard-x") and not already_assigned("a", "b")


@pytest.mark.parametrize(
    ("later_s", "superseded"),
    [
        (FUTURE_TOLERANCE_S, False),  # within the planner's tolerance: the same moment
        (FUTURE_TOLERANCE_S + 0.01, True),
        (SUPERSEDE_WINDOW_S, True),
        (SUPERSEDE_WINDOW_S + 0.01, False),  # too far ahead: a bad clock, not a newer tick
        (-5.0, False),  # an older SPaT never supersedes
    ],
)
def test_a_newer_spat_supersedes_within_its_window(later_s: float, superseded: bool) -> None:
    t = 1_767_225_600.0
    got = superseded_by(spat(t), [spat(t + later_s)], lambda _s: True)
    assert got == (t + later_s if superseded else None)


def test_the_newest_fitting_spat_supersedes() -> None:
    t = 1_767_225_600.0
    others = [spat(t + 3.0), spat(t + 5.0), spat(t + 9.0)]
    assert superseded_by(spat(t), others, lambda s: s.timestamp < t + 8.0) == t + 5.0
    assert superseded_by(spat(t), others, lambda _s: False) is None

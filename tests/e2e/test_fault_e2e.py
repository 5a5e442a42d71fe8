"""A SUMO run through the local cloud while DynamoDB throttles every request for 6 s: the
simulator keeps running, its per-signal rows show the ticks left incomplete, and the cloud
recovers (issue 9)."""

from __future__ import annotations

import contextlib
import csv
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from cvadvisory.cloud import faults
from cvadvisory.cloud.transports import Session, open_cloud
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario, ensure_corridor_net

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

ROUTES = """<routes>
  <vType id="cv" vClass="passenger" sigma="0.5" accel="2.6" decel="4.5" length="5" minGap="2"/>
  <flow id="cv_eb" type="cv" begin="0" number="8" period="4" departLane="best" departSpeed="max">
    <route edges="W_J1 J1_J2"/></flow>
</routes>
"""


def test_driver_keeps_running_through_a_throttling_window(tmp_path: Path) -> None:
    routes = tmp_path / "short.rou.xml"
    routes.write_text(ROUTES)
    sc = Scenario(name="short", net=ensure_corridor_net(), routes=(routes,), end_s=150.0)
    injected = threading.Event()

    @contextlib.contextmanager
    def faulty_cloud(signal_ids: Sequence[str]) -> Iterator[Session]:
        with open_cloud("local", workdir=tmp_path / "cloud", signal_ids=signal_ids) as cloud:
            assert cloud.local is not None
            endpoint = cloud.local.endpoints["dynamodb"]

            def inject() -> None:
                faults.inject(endpoint, "dynamodb", "throttle", duration_s=6.0)
                injected.set()

            timer = threading.Timer(4.0, inject)
            timer.start()
            try:
                yield cloud
            finally:
                timer.cancel()

    out = tmp_path / "run"
    res = run(
        RunConfig(
            scenario=sc,
            controller="cloud",
            seed=1,
            out=out,
            cv_types=frozenset({"cv"}),
            progress=False,
            end_s=150.0,
            transport="local",
        ),
        faulty_cloud,
    )
    assert injected.is_set() and res.finished == res.cvs == 8
    with (out / "signals.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    gap = [r for r in rows if r["complete"] == "0"]
    assert gap, "the throttling window left no incomplete tick"
    last = max(int(r["tick"]) for r in gap)
    after = [r for r in rows if int(r["tick"]) > last]
    assert after and all(r["complete"] == "1" for r in after[-10:])  # recovered
    print(f"\nfault e2e: {len(rows)} signal ticks, {len(gap)} incomplete during the window")

"""The SPaT the driver sends: actuated signals' ranges, program switches, dark signals."""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path

from advisory.messages import SPaT
from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario, builtin_sumocfg, ensure_corridor_net

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

from fake_session import ROUTES, FakeSession, factory_of


def listen(scenario: Scenario, out: Path, fake: FakeSession | None = None) -> FakeSession:
    """Run `scenario` for 400 s against a cloud that gives no advice (the signals run on
    their own); returns it with the SPaTs it received."""
    fake = fake or FakeSession()
    fake.silent_after = -1
    run(
        RunConfig(scenario=scenario, controller="cloud", seed=1, out=out,
                  cv_types=frozenset({"cv"}), progress=False, end_s=400.0),
        factory_of(fake),  # type: ignore[arg-type]
    )  # fmt: skip
    return fake


def switches(spats: Sequence[SPaT], group: str) -> Iterator[tuple[SPaT, float]]:
    """Each SPaT of one signal (one a tick) with the signal clock of the first later tick that
    shows `group` in another state: when its current state really ended (none: never seen)."""
    states = [(s.signal_clock, s.movements[group].state) for s in spats]
    for i, s in enumerate(spats[:-1]):
        now = s.movements[group].state
        switch = next((t for t, st in states[i + 1 :] if st is not now), None)
        if switch is not None:
            yield s, switch


def test_actuated_signals_send_the_range_their_greens_can_end_in(tmp_path: Path) -> None:
    """On actuated signals each SPaT's [min_end, max_end] holds the switch that happens."""
    fake = FakeSession()
    fake.names = replace(fake.names, signal_streams={f"K{k}": f"s{k}" for k in range(1, 6)})
    listen(Scenario.from_sumocfg(builtin_sumocfg("actuated", "high")), tmp_path / "out", fake)
    spats = [s for s in fake.spats if s.signal_id == "K3"]
    assert [s.signal_clock for s in spats] == [float(k) for k in range(1, len(spats) + 1)]
    checked = widened = 0
    for group in spats[0].movements:
        for s, switch in switches(spats, group):
            mv = s.movements[group]
            lo, hi = (s.signal_clock + e - s.timestamp for e in (mv.min_end, mv.max_end))
            assert lo - 1.0 <= switch <= hi + 1.0, (group, s.signal_clock, lo, switch, hi)
            checked += 1
            widened += hi - lo > 5.0
    assert checked > 1000 and widened > 100


TIME_OF_DAY = """<additional>
  <tlLogic id="J1" type="static" programID="side" offset="0">
    <phase duration="30" state="rrrGGGgrrrGGGg"/><phase duration="4" state="rrryyyyrrryyyy"/>
    <phase duration="2" state="rrrrrrrrrrrrrr"/><phase duration="48" state="GGgrrrrGGgrrrr"/>
    <phase duration="4" state="yyyrrrryyyrrrr"/><phase duration="2" state="rrrrrrrrrrrrrr"/>
  </tlLogic>
  <WAUT startProg="0" refTime="0" id="tod">
    <wautSwitch time="200" to="side"/><wautSwitch time="300" to="off"/>
  </WAUT>
  <wautJunction wautID="tod" junctionID="J1"/>
</additional>
"""


def test_a_program_switch_changes_the_spat_and_a_dark_signal_sends_none(tmp_path: Path) -> None:
    """A time-of-day plan (WAUT) switches J1 to another split at 200 s and off at 300 s: the
    SPaTs describe the program that runs, and the signal falls silent once it is off."""
    routes = tmp_path / "long.rou.xml"
    routes.write_text(ROUTES.replace('number="3"', 'number="100"'))
    tod = tmp_path / "tod.add.xml"
    tod.write_text(TIME_OF_DAY)
    scenario = Scenario(name="tod", net=ensure_corridor_net(), routes=(routes,),
                        additionals=(tod,), end_s=400.0)  # fmt: skip
    fake = listen(scenario, tmp_path / "out")
    j1 = [s for s in fake.spats if s.signal_id == "J1"]
    greens = {tuple(p.green_s for p in s.plan) for s in j1}
    assert greens == {(50.0, 28.0), (30.0, 48.0)}
    assert max(s.signal_clock for s in j1 if s.plan[0].green_s == 50.0) < 201.0
    assert min(s.signal_clock for s in j1 if s.plan[0].green_s == 30.0) > 200.0
    assert 299.0 < max(s.signal_clock for s in j1) < 301.0  # off: no SPaT, no advice
    assert max(s.signal_clock for s in fake.spats if s.signal_id == "J2") > 390.0
    # after the switch each predicted end of the main street's green is the one that happens
    side = [s for s in j1 if s.plan[0].green_s == 30.0]
    checked = 0
    for s, switch in switches(side, "3"):
        assert abs(s.signal_clock + s.movements["3"].likely_end - s.timestamp - switch) <= 1.0
        checked += 1
    assert checked > 50

"""BSM and SPaT built from a running corridor simulation."""

from __future__ import annotations

import math
from pathlib import Path

import libsumo
import pytest
from pydantic import ValidationError

from advisory.limits import MAX_MOVEMENT_EVENTS
from advisory.messages import MovementEvent, MovementState, SignalState, SPaT
from cvadvisory.sumo.intersections import ProgramPhase, link_class, plan_from_phases
from cvadvisory.sumo.maps import maps_from_net
from cvadvisory.sumo.programs import read_programs
from cvadvisory.sumo.scenario import (
    Scenario,
    builtin_sumocfg,
    corridor_sumocfg,
    ensure_corridor_net,
)
from cvadvisory.sumo.v2x import build_bsm, program_from_logic

T0 = 1.7e9
STEP = 0.2


@pytest.fixture
def sim() -> object:
    libsumo.start(
        ["sumo", "-c", str(corridor_sumocfg("medium")), "--step-length", str(STEP),
         "--seed", "3", "--no-step-log", "true"]
    )  # fmt: skip
    yield libsumo
    libsumo.close()


def test_spat_end_times_match_the_program(sim: object) -> None:
    programs = read_programs(libsumo)
    assert sorted(programs) == ["J1", "J2", "J3"]
    maps = {m.signal_id: m for m in maps_from_net(ensure_corridor_net())}
    checks = 0
    for _ in range(int(40 / STEP)):
        libsumo.simulationStep()
    for sample in range(4):
        now = libsumo.simulation.getTime()
        spats = {}
        for sid, prog in programs.items():
            phase = libsumo.trafficlight.getPhase(sid)
            nxt = libsumo.trafficlight.getNextSwitch(sid)
            spat = prog.spat(T0 + now, phase, nxt - now)
            maps[sid].check_spat(spat)
            state = libsumo.trafficlight.getRedYellowGreenState(sid)
            for g, mv in spat.movements.items():
                assert mv.state == link_class(state[int(g)])
                assert mv.min_end == mv.likely_end == mv.max_end  # fixed-time program
            spats[sid] = spat
        assert spats["J1"].cycle_s == pytest.approx(90.0)
        # step on and observe when each group's class really changes
        pending = {(sid, g): mv for sid, s in spats.items() for g, mv in s.movements.items()}
        first_switch = (
            min(mv.likely_end for s in spats.values() for mv in s.movements.values()) - T0
        )
        assert first_switch == pytest.approx(
            min(libsumo.trafficlight.getNextSwitch(sid) for sid in programs)
        )
        t_end = now + 95.0
        while pending and libsumo.simulation.getTime() < t_end:
            libsumo.simulationStep()
            t = libsumo.simulation.getTime()
            for sid in programs:
                state = libsumo.trafficlight.getRedYellowGreenState(sid)
                for key in [k for k in pending if k[0] == sid]:
                    if link_class(state[int(key[1])]) != pending[key].state:
                        # the switch at next_switch is applied in the step that starts then
                        assert t - STEP == pytest.approx(pending[key].likely_end - T0, abs=1e-6)
                        del pending[key]
                        checks += 1
        assert not pending
        for _ in range(int((17 + 13 * sample) / STEP)):
            libsumo.simulationStep()
    assert checks >= 4 * 3 * 14


def test_bsm_from_vehicle(sim: object) -> None:
    for _ in range(int(20 / STEP)):
        libsumo.simulationStep()
    ids = [v for v in libsumo.vehicle.getIDList() if v.startswith("cv_")]
    assert ids
    for vid in ids:
        x, y = libsumo.vehicle.getPosition(vid)
        bsm = build_bsm(
            vid,
            T0 + libsumo.simulation.getTime(),
            (x, y),
            libsumo.vehicle.getSpeed(vid),
            libsumo.vehicle.getAngle(vid),
            libsumo.vehicle.getAcceleration(vid),
            libsumo.vehicle.getLength(vid),
        )
        assert (bsm.x, bsm.y) == (x, y)
        assert bsm.length == 5.0
        eastbound = vid.startswith("cv_eb")
        assert bsm.heading_deg == pytest.approx(90.0 if eastbound else 270.0, abs=1.0)
        assert (y < 0) == eastbound  # right-hand traffic: eastbound lanes south of the axis


def test_link_classes() -> None:
    assert link_class("G") is SignalState.GREEN and link_class("g") is SignalState.GREEN
    assert link_class("y") is SignalState.YELLOW
    assert link_class("r") is SignalState.RED and link_class("u") is SignalState.RED


# A Bologna-like program: link 0 is green in two separated stages, link 1 across two phases,
# link 2 once; phases of one state class follow each other (merged into one event).
SEPARATED = (
    ProgramPhase("GGr", 20, 20, 20),
    ProgramPhase("yGr", 3, 3, 3),
    ProgramPhase("ryr", 2, 2, 2),
    ProgramPhase("rrr", 1, 1, 1),
    ProgramPhase("GrG", 15, 15, 15),
    ProgramPhase("yry", 3, 3, 3),
    ProgramPhase("rrr", 2, 2, 2),
)
G, Y, R = SignalState.GREEN, SignalState.YELLOW, SignalState.RED


def _events(mv: MovementState) -> list[tuple[SignalState, float, float]]:
    return [(e.state, e.start, e.end) for e in mv.upcoming]


@pytest.mark.parametrize("t, offset", [(1000.0, 20.0), (1010.0, 10.0)])
def test_upcoming_events_of_separated_greens(t: float, offset: float) -> None:
    prog = program_from_logic("s", SEPARATED)
    assert prog.cycle_s == 46.0 and sorted(prog.groups) == ["0", "1", "2"]
    spat = prog.spat(t, 0, offset)
    m0, m1, m2 = (spat.movements[g] for g in "012")
    assert (m0.state, m0.likely_end) == (G, 1020.0)
    # one full cycle (to t + 46) plus the green after it
    assert _events(m0) == [
        (Y, 1020, 1023), (R, 1023, 1026), (G, 1026, 1041), (Y, 1041, 1044), (R, 1044, 1046),
        (G, 1046, 1066),
    ]  # fmt: skip
    assert (m1.state, m1.likely_end) == (G, 1023.0)  # green over two phases
    assert _events(m1) == [(Y, 1023, 1025), (R, 1025, 1046), (G, 1046, 1069)]
    assert (m2.state, m2.likely_end) == (R, 1026.0)
    assert _events(m2) == [(G, 1026, 1041), (Y, 1041, 1044), (R, 1044, 1072), (G, 1072, 1087)]
    # the wire model round-trips them
    again = SPaT.model_validate_json(spat.model_dump_json())
    assert again == spat


def test_upcoming_events_are_bounded() -> None:
    # a link that flips every second: 40 state changes per cycle
    flips = tuple(ProgramPhase("G" if i % 2 == 0 else "r", 1, 1, 1) for i in range(40))
    mv = program_from_logic("s", flips).spat(0.0, 0, 1.0).movements["0"]
    assert len(mv.upcoming) == MAX_MOVEMENT_EVENTS
    # a permanent green has no upcoming change
    always = (ProgramPhase("Gr", 30, 30, 30), ProgramPhase("Gy", 3, 3, 3))
    spat = program_from_logic("s", always).spat(0.0, 0, 30.0)
    assert spat.movements["0"].state is G and spat.movements["0"].upcoming == ()
    assert spat.movements["0"].likely_end >= 33.0 * 3


def test_movement_events_are_validated() -> None:
    ok = MovementState(
        state=G, min_end=10.0, max_end=10.0, likely_end=10.0,
        upcoming=(MovementEvent(state=Y, start=10.0, end=13.0),),
    )  # fmt: skip
    assert ok.upcoming[0].end == 13.0
    bad = [
        [MovementEvent(state=Y, start=9.0, end=13.0)],  # starts before the current state ends
        [MovementEvent(state=G, start=10.0, end=13.0)],  # repeats the state it follows
        [MovementEvent(state=Y, start=10.0, end=13.0),
         MovementEvent(state=R, start=12.0, end=20.0)],  # overlaps
        [MovementEvent(state=Y if i % 2 == 0 else R, start=10.0 + i, end=11.0 + i)
         for i in range(33)],  # too many
    ]  # fmt: skip
    for upcoming in bad:
        with pytest.raises(ValidationError):
            MovementState(state=G, min_end=10.0, max_end=10.0, likely_end=10.0, upcoming=upcoming)
    for start, end in [(5.0, 5.0), (5.0, 4.0), (math.nan, 5.0), (-1.0, 5.0)]:
        with pytest.raises(ValidationError):
            MovementEvent(state=R, start=start, end=end)
    # uncertain ends: the likely end lies between them, the earliest never before the
    # previous state's earliest end
    for lo, hi in [(14.0, None), (None, 12.0), (math.nan, None)]:
        with pytest.raises(ValidationError):
            MovementEvent(state=Y, start=10.0, end=13.0, min_end=lo, max_end=hi)
    with pytest.raises(ValidationError):
        MovementState(
            state=G, min_end=10.0, max_end=10.0, likely_end=10.0,
            upcoming=(MovementEvent(state=Y, start=10.0, end=13.0, min_end=9.0),),
        )  # fmt: skip
    ranged = MovementEvent(state=Y, start=10.0, end=13.0, min_end=11.0, max_end=20.0)
    assert (ranged.earliest_end, ranged.latest_end) == (11.0, 20.0)


def test_plan_of_separated_greens() -> None:
    """What the eq 4 plan keeps of such a program: stages in order, the cycle exact."""
    plan = plan_from_phases(SEPARATED)
    assert [(p.green_groups, p.green_s, p.yellow_s, p.all_red_s) for p in plan] == [
        (("0", "1"), 20.0, 0.0, 0.0),
        (("1",), 3.0, 2.0, 1.0),
        (("0", "2"), 15.0, 3.0, 2.0),
    ]
    assert sum(p.green_s + p.yellow_s + p.all_red_s for p in plan) == 46.0
    # consecutive phases with the same green links are one stage
    split = (ProgramPhase("Gr", 21, 21, 21), ProgramPhase("Gr", 5, 5, 5),
             ProgramPhase("yr", 3, 3, 3), ProgramPhase("rG", 30, 30, 30),
             ProgramPhase("ry", 3, 3, 3))  # fmt: skip
    folded = [(p.green_s, p.yellow_s) for p in plan_from_phases(split)]
    assert folded == [(26.0, 3.0), (30.0, 3.0)]


def _observe_events(sids: list[str], seconds: float) -> None:
    """Predicted states and events of every group equal what SUMO then shows, to the step."""
    programs = read_programs(libsumo)
    now = libsumo.simulation.getTime()
    predicted: dict[tuple[str, int], tuple[float, list[tuple[SignalState, float]]]] = {}
    for sid in sids:
        prog = programs[sid]
        spat = prog.spat(
            T0 + now,
            libsumo.trafficlight.getPhase(sid),
            libsumo.trafficlight.getNextSwitch(sid) - now,
        )
        for g, mv in spat.movements.items():
            changes = [(mv.state, now)] + [(e.state, e.start - T0) for e in mv.upcoming]
            known = (mv.upcoming[-1].end if mv.upcoming else mv.likely_end) - T0
            if mv.upcoming:  # one full cycle plus the green after it
                assert known >= now + prog.cycle_s and mv.upcoming[-1].state is G
            predicted[(sid, prog.groups[g])] = (known, changes)
    seen: dict[tuple[str, int], list[tuple[SignalState, float]]] = {
        key: [(link_class(libsumo.trafficlight.getRedYellowGreenState(key[0])[key[1]]), now)]
        for key in predicted
    }
    while libsumo.simulation.getTime() < now + seconds - 1e-6:
        libsumo.simulationStep()
        t = libsumo.simulation.getTime()
        for (sid, link), changes in seen.items():
            cls = link_class(libsumo.trafficlight.getRedYellowGreenState(sid)[link])
            if cls != changes[-1][0]:
                changes.append((cls, t - STEP))  # applied in the step that starts at the switch
    checked = 0
    for key, (known, changes) in predicted.items():
        got = [c for c in seen[key] if c[1] < min(known, now + seconds)]
        want = [c for c in changes if c[1] < min(known, now + seconds)]
        assert [c[0] for c in got] == [c[0] for c in want], key
        assert [c[1] for c in got] == pytest.approx([c[1] for c in want], abs=1e-6), key
        checked += len(want) - 1
    assert checked >= 2 * len(predicted)


def test_upcoming_events_match_sumo_on_the_arterial() -> None:
    cfg = builtin_sumocfg("arterial", "low")
    libsumo.start(["sumo", "-n", str(Scenario.from_sumocfg(cfg).net), "--step-length", str(STEP),
                   "--no-step-log", "true"])  # fmt: skip
    try:
        for _ in range(int(23 / STEP)):
            libsumo.simulationStep()
        _observe_events(["K1", "K2", "K3", "K4", "K5"], 125.0)
    finally:
        libsumo.close()


PASUBIO = Path(__file__).resolve().parents[2] / ".." / "shared" / "scenarios" / "bologna-pasubio"


def test_upcoming_events_match_sumo_in_bologna() -> None:
    """The real multi-phase programs (a link green in several non-contiguous phases)."""
    if not (PASUBIO / "pasubio_tls.add.xml").exists():
        pytest.skip("../shared/scenarios/bologna-pasubio is absent")
    libsumo.start(
        ["sumo", "-n", str(PASUBIO / "pasubio_buslanes.net.xml"), "-a",
         str(PASUBIO / "pasubio_tls.add.xml"), "--step-length", str(STEP), "--no-step-log", "true"]
    )  # fmt: skip
    try:
        sids = sorted(read_programs(libsumo))
        assert len(sids) == 8
        for _ in range(int(37 / STEP)):
            libsumo.simulationStep()
        _observe_events(sids, 130.0)
    finally:
        libsumo.close()


def test_a_teleporting_vehicle_sends_no_bsm() -> None:
    from cvadvisory.sumo.v2x import INVALID_DOUBLE, on_road

    assert on_road((10.0, -5.0), -7.5)
    assert not on_road((INVALID_DOUBLE, INVALID_DOUBLE), INVALID_DOUBLE)


# SUMO's default actuated program (netconvert --tls.default-type actuated): greens 5..50 s
ACTUATED = (
    ProgramPhase("Gr", 40, 10, 50),
    ProgramPhase("yr", 5, 5, 5),
    ProgramPhase("rG", 40, 5, 50),
    ProgramPhase("ry", 5, 5, 5),
)


def test_actuated_spat_bounds_every_end_by_min_and_max_durations() -> None:
    prog = program_from_logic("s", ACTUATED, actuated=True)
    # 12 s into the first green; SUMO's next switch (the earliest end) is 1 s away
    spat = prog.spat(1000.0, 0, 1.0, 5000.0, spent_s=12.0)
    m0, m1 = spat.movements["0"], spat.movements["1"]
    # the green may end in 1 s, is likely to at its duration (988 + 40), at the latest 988 + 50
    assert (m0.state, m0.min_end, m0.likely_end, m0.max_end) == (G, 1001.0, 1028.0, 1038.0)
    ev = [(e.state, e.start, e.end, e.earliest_end, e.latest_end) for e in m0.upcoming]
    assert ev[:3] == [
        (Y, 1028, 1033, 1006, 1043),
        (R, 1033, 1078, 1016, 1098),  # the other green (5..50) and its yellow
        (G, 1078, 1118, 1026, 1148),
    ]
    # the red group: its red lasts as long as the green and yellow before it
    assert (m1.state, m1.min_end, m1.likely_end, m1.max_end) == (R, 1006.0, 1033.0, 1043.0)
    assert SPaT.model_validate_json(spat.model_dump_json()) == spat
    # without the time spent in the phase nothing bounds its end but the next switch
    plain = prog.spat(1000.0, 0, 1.0).movements["0"]
    assert (plain.min_end, plain.likely_end, plain.max_end) == (1001.0, 1001.0, 1001.0)


def test_fixed_time_programs_ignore_min_and_max_durations() -> None:
    # a static tlLogic may carry minDur/maxDur (SUMO ignores them): every end is certain
    spat = program_from_logic("s", ACTUATED).spat(1000.0, 0, 28.0, spent_s=12.0)
    for mv in spat.movements.values():
        assert mv.min_end == mv.likely_end == mv.max_end
        assert all(e.min_end is None and e.max_end is None for e in mv.upcoming)
    assert spat.movements["0"].likely_end == 1028.0
    # a program its offset started mid-phase: 1 s spent, 18 s to go of a 40 s phase
    started = program_from_logic("s", ACTUATED).spat(1000.0, 0, 18.0, spent_s=1.0)
    assert {mv.likely_end for mv in started.movements.values()} == {1018.0, 1023.0}

"""MAP and timing plan derivation from the corridor net and SUMO programs."""

from __future__ import annotations

import pytest

from cvadvisory.sumo.intersections import (
    ProgramPhase,
    approach_length,
    maps_from_net,
    plan_from_phases,
)
from cvadvisory.sumo.scenario import ensure_corridor_net


def test_corridor_maps() -> None:
    maps = {m.signal_id: m for m in maps_from_net(ensure_corridor_net())}
    assert sorted(maps) == ["J1", "J2", "J3"]
    j1 = maps["J1"]
    approaches = {a.approach_id: a for a in j1.approaches}
    assert sorted(approaches) == ["J2_J1", "N1_J1", "S1_J1", "W_J1"]
    west = approaches["W_J1"]
    assert west.speed_limit == pytest.approx(15.646)
    assert approaches["N1_J1"].speed_limit == pytest.approx(11.176)
    lanes = {ln.lane_id: ln for ln in west.lanes}
    # right lane: right turn (link 10) + straight (11) -> straight; left lane: 12 (s), 13 (l)
    assert lanes["W_J1_0"].signal_group == "11"
    assert lanes["W_J1_1"].signal_group == "12"
    for ln in west.lanes:
        (x0, _), (x1, _) = ln.polyline[0], ln.polyline[-1]
        assert x0 == pytest.approx(0.0)
        assert 585.0 < x1 < 600.0  # ends at the stop line, before the junction centre at x = 600
    east = {ln.lane_id: ln for ln in approaches["J2_J1"].lanes}
    assert east["J2_J1_0"].polyline[-1][0] > 600.0  # westbound stop line lies east of J1
    assert 550.0 < approach_length(j1) < 600.0


def test_corridor_plan() -> None:
    main, side = "rrrGGGgrrrGGGg", "GGgrrrrGGgrrrr"
    phases = [
        ProgramPhase(main, 50, 50, 50),
        ProgramPhase("rrryyyyrrryyyy", 4, 4, 4),
        ProgramPhase("r" * 14, 2, 2, 2),
        ProgramPhase(side, 28, 28, 28),
        ProgramPhase("yyyrrrryyyrrrr", 4, 4, 4),
        ProgramPhase("r" * 14, 2, 2, 2),
    ]
    plan = plan_from_phases(phases)
    assert len(plan) == 2
    assert (plan[0].green_s, plan[0].yellow_s, plan[0].all_red_s) == (50, 4, 2)
    assert (plan[1].green_s, plan[1].yellow_s, plan[1].all_red_s) == (28, 4, 2)
    assert set(plan[0].green_groups) == {"3", "4", "5", "6", "10", "11", "12", "13"}
    assert set(plan[1].green_groups) == {"0", "1", "2", "7", "8", "9"}
    # a program that starts in yellow is rotated to start at its first green
    rotated = plan_from_phases(phases[1:] + phases[:1])
    assert [p.green_s for p in rotated] == [28, 50]
    assert [p.yellow_s + p.all_red_s for p in rotated] == [6, 6]


def test_plan_needs_a_green() -> None:
    with pytest.raises(ValueError):
        plan_from_phases([ProgramPhase("rr", 10, 10, 10)])

"""Report on hand-made records: summary.json numbers and reductions are known in advance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cvadvisory.report import RunData, load_run, seed_reductions, summarize, write_report


def cv(sd: float, tt: float, tit: float = 0.0, fuel: float = 100.0) -> dict[str, float]:
    # time loss: the travel time beyond 150 s of free flow
    return {"stopped_delay_s": sd, "travel_time_s": tt, "time_loss_s": tt - 150.0, "tit_s2": tit,
            "fuel_g": fuel}  # fmt: skip


def runs() -> list[RunData]:
    return [
        RunData("none", "low", 1, "corridor", [cv(10, 200, 1.0), cv(30, 220, 3.0)]),
        RunData("none", "low", 2, "corridor", [cv(20, 210, 2.0)]),
        RunData("none", "high", 1, "corridor", [cv(40, 300, 4.0, 200.0)]),
        RunData("cloud", "low", 1, "corridor", [cv(5, 190, 1.0), cv(15, 210, 1.0)],
                processing_ms=[float(x) for x in range(1, 101)], e2e_ms=[10.0, 20.0]),
        RunData("cloud", "low", 2, "corridor", [cv(10, 200, 1.0)]),
        RunData("cloud", "low", 3, "corridor", [cv(0, 100, 0.0)]),  # no `none` run: unpaired
        RunData("cloud", "high", 1, "corridor", [cv(20, 330, 2.0, 150.0)]),
        RunData("none-obey", "low", 1, "corridor", [cv(12, 195), cv(28, 215)]),
    ]  # fmt: skip


def test_summary_numbers() -> None:
    s = summarize(runs())
    assert s["scenario"] == "corridor"
    low = s["controllers"]["none"]["low"]
    assert (low["runs"], low["cvs"]) == (2, 3)
    assert low["stopped_delay_s"] == pytest.approx(20.0)  # (10 + 30 + 20) / 3, per CV
    assert low["travel_time_s"] == pytest.approx(210.0)
    assert low["tit_s2"] == pytest.approx(2.0)
    assert low["time_loss_s"] == pytest.approx(60.0)
    assert low["processing_ms_p95"] is None and low["e2e_ms_p95"] is None
    c_low = s["controllers"]["cloud"]["low"]
    assert (c_low["runs"], c_low["cvs"]) == (3, 4)
    assert c_low["stopped_delay_s"] == pytest.approx(7.5)
    # stats.percentile (nearest rank), the benchmarks' percentile too
    assert c_low["processing_ms_p95"] == 95.0
    assert c_low["e2e_ms_p95"] == 20.0
    mean = s["controllers"]["none"]["mean"]
    assert mean["stopped_delay_s"] == pytest.approx(30.0)  # mean of the groups (20, 40)
    assert (mean["runs"], mean["cvs"]) == (3, 4)


def test_reductions_pair_seeds() -> None:
    red = summarize(runs())["reductions_pct"]["cloud"]
    # low, seeds 1-2 only: none 20 s; cloud (5 + 15 + 10) / 3 = 10 s -> 50 %
    assert red["low"]["stopped_delay"] == pytest.approx(50.0)
    assert red["low"]["travel_time"] == pytest.approx(100 * (210 - 200) / 210)
    assert red["low"]["tit"] == pytest.approx(50.0)
    assert red["high"]["stopped_delay"] == pytest.approx(50.0)
    assert red["high"]["travel_time"] == pytest.approx(-10.0)  # worse is negative
    assert red["mean"]["travel_time"] == pytest.approx((100 * 10 / 210 - 10.0) / 2)
    # time loss: none 60 s, cloud 50 s on the paired seeds -> 16.7 %
    assert red["low"]["time_loss"] == pytest.approx(100 * 10 / 60)
    obey = summarize(runs())["reductions_pct"]["none-obey"]["low"]  # seed 1 only
    assert obey["travel_time"] == pytest.approx(100 * (210 - 205) / 210)
    assert "none" not in summarize(runs())["reductions_pct"]
    assert seed_reductions(runs(), "cloud", "low", "stopped_delay_s") == pytest.approx([50.0, 50.0])


def test_write_report(tmp_path: Path) -> None:
    text = write_report(runs(), tmp_path)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summarize(runs())))
    assert "Table 2" in text and "Table 3" in text
    assert "| cloud | stopped_delay | 50.0 ± 0.0 |" in text
    assert "| cloud | time_loss |" in text and "| none-obey | travel_time |" in text
    # controllers in a fixed order: the baselines first
    assert text.index("| none-obey | stopped_delay") < text.index("| cloud | stopped_delay")
    assert (tmp_path / "fig6_delays.png").stat().st_size > 1000
    assert (tmp_path / "fig7_moes.png").stat().st_size > 1000


def test_group_labels_carry_the_demand() -> None:
    from cvadvisory.plots import group_label

    rs = [RunData("none", "low", 1, "corridor", [], meta={"demand_veh_h_lane": 633.0})]
    assert group_label(rs, "low") == "low\n633 veh/h/lane"
    assert group_label(rs, "high") == "high"


def test_teleports_and_unfinished_cvs_are_counted_and_flagged(tmp_path: Path) -> None:
    rs = runs()
    assert "teleports" not in write_report(rs, tmp_path / "clean", figures=False).split("Per-CV")[0]
    rs[4].teleports, rs[6].teleports, rs[6].unfinished = 3, 1, 2  # cloud low 2, cloud high 1
    s = summarize(rs)["controllers"]["cloud"]
    assert (s["low"]["teleports"], s["low"]["runs_teleported"], s["low"]["unfinished"]) == (3, 1, 0)
    assert (s["mean"]["teleports"], s["mean"]["runs_teleported"], s["mean"]["unfinished"]) == (
        4, 2, 2)  # fmt: skip
    assert summarize(rs)["controllers"]["none"]["mean"]["teleports"] == 0
    text = write_report(rs, tmp_path / "jam", figures=False)
    assert "2 of 8 runs had teleports" in text
    assert "cloud high seed 1 (1), cloud low seed 2 (3)" in text
    assert "| cloud | high | 1 | 1 | 20.00 | 330.00 | 180.00 | 2.000 | 150.0 | 2 | 1 |" in text


def test_load_run_reads_teleports_and_unfinished_cvs(tmp_path: Path) -> None:
    (tmp_path / "run.json").write_text(json.dumps(
        {"controller": "cloud", "group": "low", "seed": 1, "teleports": 2}))  # fmt: skip
    (tmp_path / "cv.csv").write_text(
        "vehicle_id,finished,travel_time_s\na,1,100\nb,0,\nc,0,\n")  # fmt: skip
    r = load_run(tmp_path)
    assert (r.teleports, r.unfinished, len(r.cvs)) == (2, 2, 1)


def test_runs_whose_vehicles_drove_other_routes_than_under_none_are_named(
    tmp_path: Path,
) -> None:
    """SUMO routes trips at insertion on the current travel times: a controller can change a
    vehicle's route, and the report says in which runs (route keys from cv.csv)."""
    (tmp_path / "run.json").write_text(json.dumps({"controller": "none", "group": "low",
                                                   "seed": 1}))  # fmt: skip
    (tmp_path / "cv.csv").write_text(
        "vehicle_id,finished,route\na,1,0badf00d\nb,1,\nc,0,12345678\n")  # fmt: skip
    assert load_run(tmp_path).routes == {"a": "0badf00d"}  # finished, with a route
    rs = runs()
    for r in rs:  # every run's vehicles a, b, c on the same routes
        r.routes = {"a": "r1", "b": "r2", "c": "r3"}
    assert "other routes" not in write_report(rs, tmp_path / "same", figures=False)
    rs[4].routes = {"a": "r1", "b": "r4", "c": "r1"}  # cloud low 2: b and c rerouted
    rs[6].routes = {"a": "r2", "d": "r9"}  # cloud high 1: a rerouted; d not in `none`
    rs[5].routes = {"a": "r7"}  # cloud low 3 has no `none` run: not compared
    text = write_report(rs, tmp_path / "r", figures=False)
    assert "**In 2 of 4 runs measured vehicles drove other routes than `none`'s" in text
    assert "cloud high seed 1 (1), cloud low seed 2 (2)." in text


def test_the_share_of_ticks_complete_is_reported_beside_their_timings(tmp_path: Path) -> None:
    """Processing times exist only for the ticks that finished in their budget: the report says
    how many did, even for a run where none did (so it has no timings at all)."""
    (tmp_path / "run.json").write_text(
        json.dumps({"controller": "cloud", "group": "low", "seed": 1})
    )
    (tmp_path / "cv.csv").write_text("vehicle_id,finished\n")
    (tmp_path / "signals.csv").write_text(
        "time_s,signal_id,tick,complete,processing_ms\n1,J1,1,1,300\n2,J1,2,0,\n3,J1,3,0,\n"
        "4,J1,4,1,500\n")  # fmt: skip
    r = load_run(tmp_path)
    assert (r.ticks, r.ticks_complete, r.processing_ms) == (4, 2, [300.0, 500.0])
    rs = runs()
    rs[3].ticks, rs[3].ticks_complete = 10, 9  # cloud low 1
    rs[4].ticks, rs[4].ticks_complete = 10, 5  # cloud low 2
    rs[6].ticks = 20  # cloud high 1: no tick complete, no timings
    s = summarize(rs)["controllers"]["cloud"]
    assert s["low"]["ticks_complete_pct"] == pytest.approx(70.0)
    assert s["high"]["ticks_complete_pct"] == 0.0
    assert s["mean"]["ticks_complete_pct"] == pytest.approx(35.0)
    assert summarize(rs)["controllers"]["none"]["low"]["ticks_complete_pct"] is None
    text = write_report(rs, tmp_path / "r", figures=False)
    assert "| cloud | signal ticks complete within budget (%) | 70.0 | 0.0 | 35.0 |" in text
    assert "| none | signal ticks" not in text
    # runs under 95 % are named with their share and transport
    assert "**3 of 8 runs completed fewer than 95 % of their signal ticks within budget**" in text
    assert "cloud high seed 1 (0 %, transport not recorded), cloud low seed 1 (90 %," in text
    rs[3].ticks_complete, rs[4].ticks_complete, rs[6].ticks_complete = 10, 10, 19  # 95 % passes
    assert "within budget**" not in write_report(rs, tmp_path / "ok", figures=False)

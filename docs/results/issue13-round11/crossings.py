"""Per westbound CV of the reference corridor: when (s after the green's onset) and how fast
(share of its desired speed) it enters J3, J2 and J1; TUNING "Eleventh round".

    .venv/bin/python docs/results/issue13-round11/crossings.py [--params JSON] [--seeds 3]

Runs `none` and `cloud` (direct core, scripts/tune_direct.py's runner) at medium density and
prints, per junction, the crossings in 5-s bins of green: count / mean speed share.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import defaultdict
from pathlib import Path
from tempfile import mkdtemp

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "scripts"))

import libsumo  # noqa: E402
import tune_direct  # noqa: E402

from advisory.messages import AdvisoryParams  # noqa: E402
from cvadvisory.sumo.scenario import builtin_sumocfg  # noqa: E402

OFFSETS = {"J1": 0.0, "J2": 25.0, "J3": 55.0}  # corridor.tll.xml; cycle 90 s, main green first
CYCLE_S = 90.0


def crossings(controller: str, seed: int, params: str, out: Path) -> list[tuple[str, float, float]]:
    """(junction, s into its green, speed / allowed speed) of each westbound CV crossing."""
    rows: list[tuple[str, float, float]] = []
    last: dict[str, str] = {}
    step = libsumo.simulationStep

    def watched(*a: object) -> object:
        r = step(*a)
        t = libsumo.simulation.getTime()
        for v in libsumo.vehicle.getIDList():
            if not v.startswith("cv_wb"):
                continue
            road = libsumo.vehicle.getRoadID(v)
            if road.startswith(":J") and not last.get(v, ":").startswith(":"):
                j = road[1:].split("_")[0]
                share = libsumo.vehicle.getSpeed(v) / libsumo.vehicle.getAllowedSpeed(v)
                rows.append((j, (t - OFFSETS[j]) % CYCLE_S, share))
            last[v] = road
        return r

    libsumo.simulationStep = watched
    try:
        cfg = builtin_sumocfg("corridor", "medium")
        job = ("corridor", "medium", str(cfg), seed, controller, str(out / f"{controller}{seed}"),
               params, "cv", None, None, True)  # fmt: skip
        tune_direct.one(job)
    finally:
        libsumo.simulationStep = step
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--params", default="{}", help="AdvisoryParams overrides (JSON)")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    params = AdvisoryParams.model_validate_json(args.params).model_dump_json()
    out = Path(mkdtemp(prefix="crossings-"))
    for controller in ("none", "cloud"):
        bins: dict[str, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
        into: dict[str, list[float]] = defaultdict(list)
        for seed in range(1, args.seeds + 1):
            for j, t, share in crossings(controller, seed, params, out):
                bins[j][int(t // 5) * 5].append(share)
                if t < 50.0:
                    into[j].append(t)
        for j in ("J3", "J2", "J1"):
            cells = " ".join(f"{b}-{b + 5}s: {len(x)}/{statistics.fmean(x):.2f}"
                             for b, x in sorted(bins[j].items()))  # fmt: skip
            print(
                f"{controller:5s} {j}  mean {statistics.fmean(into[j]):4.1f} s into green  {cells}"
            )


if __name__ == "__main__":
    main()

"""Run `none` seeds one after another in this one process and hash each run's outputs: a seed
whose hashes differ from its first run depends on what ran before it in the process.

Usage: .venv/bin/python reused_process.py SUMOCFG SEEDS [END_S]   (SEEDS e.g. 4,3,4,4)
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

from cvadvisory.sumo.driver import run
from cvadvisory.sumo.runconfig import RunConfig
from cvadvisory.sumo.scenario import Scenario


def digest(lines: list[str]) -> str:
    return hashlib.md5("".join(lines).encode()).hexdigest()[:8]


def main(sumocfg: Path, seeds: list[int], end_s: float) -> None:
    sc = Scenario.from_sumocfg(sumocfg, name="x")
    with tempfile.TemporaryDirectory() as tmp:
        for i, seed in enumerate(seeds):
            out = Path(tmp) / str(i)
            cfg = RunConfig(
                scenario=sc, controller="none", seed=seed, out=out, progress=False, end_s=end_s
            )
            run(cfg, None)
            lines = (out / "tripinfo.xml").read_text().splitlines(keepends=True)
            trips = [ln for ln in lines if "<tripinfo " in ln]
            emissions = [ln for ln in lines if "<emissions " in ln]
            cvs = (out / "cv.csv").read_text().splitlines(keepends=True)
            print(
                f"seed {seed}: trips {digest(trips)} emissions {digest(emissions)} cv {digest(cvs)}"
            )


if __name__ == "__main__":
    end = float(sys.argv[3]) if len(sys.argv) > 3 else 900.0
    main(Path(sys.argv[1]), [int(s) for s in sys.argv[2].split(",")], end)

"""SIGTERM stops a study and everything it started (the pool's workers, each run's local cloud).

Before, the default SIGTERM killed only the parent: the running runs went on in the workers,
each with its moto server and Lambda workers.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from cvadvisory.termination import TERMINATED_EXIT


def _children() -> dict[int, int]:
    """pid -> parent pid of every live, non-zombie process."""
    out: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z":
            out[int(entry.name)] = int(fields[1])
    return out


def _descendants(root: int) -> set[int]:
    parents = _children()
    found: set[int] = set()
    frontier = {root}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def test_sigterm_stops_the_study_and_its_local_clouds(tmp_path: Path) -> None:
    argv = [
        sys.executable, "-m", "cvadvisory.cli", "experiment", "--densities", "low,medium",
        "--seeds", "1", "--controllers", "cloud", "--transport", "local", "--jobs", "2",
        "--quiet", "--out", str(tmp_path / "study"),
    ]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Wait until both runs have their cloud up: worker -> moto server or Lambda worker.
        deadline = time.monotonic() + 240.0
        seen: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            seen |= _descendants(proc.pid)
            grandchildren = {p for p in seen if _children().get(p) in seen}
            if len(grandchildren) >= 2:
                break
            time.sleep(0.5)
        time.sleep(5.0)  # into the runs
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        seen |= _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == TERMINATED_EXIT, err[-2000:]
    assert "terminated" in err
    deadline = time.monotonic() + 10.0
    while (alive := seen & set(_children())) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not alive, f"left running: {sorted(alive)}"
    assert not list((tmp_path / "study" / "runs").rglob("run.json"))  # nothing finished

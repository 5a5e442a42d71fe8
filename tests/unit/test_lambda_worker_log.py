"""The local Lambda workers share one unbuffered log file: every line must stay whole."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_WRITER = """
import json, logging, sys
from cvadvisory.cloud.lambda_worker import _platform_line
h = logging.StreamHandler(sys.stdout)  # as Powertools' Logger writes: one line per record
log = logging.getLogger("w"); log.addHandler(h); log.setLevel(logging.INFO)
for i in range(int(sys.argv[1])):
    _platform_line(f"START RequestId: {i} Version: $LATEST")
    log.info(json.dumps({"level": "WARNING", "message": "late_tick", "sequence_number": str(i)}))
    _platform_line(f"END RequestId: {i}")
"""


def test_concurrent_workers_never_merge_lines(tmp_path: Path) -> None:
    log = tmp_path / "fn.log"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}  # as lambda_env starts the workers
    with log.open("ab") as out:
        procs = [
            subprocess.Popen([sys.executable, "-c", _WRITER, "1500"], stdout=out, env=env)
            for _ in range(4)
        ]
        assert all(p.wait(timeout=60) == 0 for p in procs)
    lines = log.read_text().splitlines()
    assert len(lines) == 4 * 1500 * 3
    for line in lines:
        if not line.startswith(("START RequestId: ", "END RequestId: ")):
            assert json.loads(line)["message"] == "late_tick"
        else:
            assert "{" not in line

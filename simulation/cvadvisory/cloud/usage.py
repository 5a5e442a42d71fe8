"""What a local or in-process cloud was used for: the measured input of ``cvadvisory cost``.

:func:`collect` reads a Session (transports.py) after a run: AWS API calls by operation (the
testbed's own measuring calls apart), DynamoDB capacity units per table and index as AWS bills
them (capacity.py), Lambda executions with their durations and configured memory, the bytes the
functions logged (what CloudWatch Logs would ingest), and Kinesis records and bytes put.
``usage.json`` holds it (schema below, one object); ``bench scale`` writes it into its JSON and
``simulate``/``experiment`` into each cloud run's ``cloud/usage.json``.

    {"wall_s", "signal_ticks", "signals", "api_calls": {op: n}, "capacity": {table: {...}},
     "functions": {name: {"invocations", "duration_ms_mean", "duration_ms_p95",
                          "billed_ms_mean", "memory_mb", "log_bytes_per_invocation"}},
     "kinesis": {"records", "bytes"}, "tables": {logical: physical}}
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..stats import percentile
from .apicount import HARNESS_PREFIX

# Lambda's own lines per invocation in CloudWatch Logs (text format): START ~70 B, END ~52 B,
# REPORT ~140 B (Duration, Billed Duration, Memory Size, Max Memory Used). The local runtime
# writes shorter ones and inproc none, so handler lines are measured and these added.
PLATFORM_LOG_BYTES = 262
_PLATFORM = (b"START RequestId:", b"END RequestId:", b"REPORT RequestId:")


def log_bytes(path: Path, start: int = 0) -> tuple[int, int, int]:
    """(bytes of handler output after ``start``, of which INFO records, file size now) of a
    function log. Powertools writes one JSON record per line; EMF metric blobs have no level."""
    if not path.is_file():
        return 0, 0, 0
    data = path.read_bytes()
    body = info = 0
    for line in data[start:].splitlines(keepends=True):
        if line.startswith(_PLATFORM):
            continue
        body += len(line)
        if line.startswith(b'{"level":"INFO"') or line.startswith(b'{"level":"DEBUG"'):
            info += len(line)
    return body, info, len(data)


@dataclass
class LogMark:
    """Function log sizes at a point in time (to measure what a window of a run logged)."""

    sizes: dict[str, int] = field(default_factory=dict)

    @classmethod
    def take(cls, logs: Path, names: Sequence[str]) -> LogMark:
        return cls({n: log_bytes(logs / f"{n}.log")[2] for n in names})


def function_usage(
    durations_s: Sequence[float], memory_mb: int, handler_log_bytes: int, info_log_bytes: int = 0
) -> dict[str, Any]:
    n = len(durations_s)
    ms = [d * 1000.0 for d in durations_s]
    return {
        "invocations": n,
        "duration_ms_mean": sum(ms) / n if n else 0.0,
        "duration_ms_p95": percentile(ms, 0.95) if n else 0.0,
        "billed_ms_mean": sum(math.ceil(x) for x in ms) / n if n else 0.0,  # 1 ms granularity
        "memory_mb": memory_mb,
        "log_bytes_per_invocation": (handler_log_bytes / n if n else 0.0) + PLATFORM_LOG_BYTES,
        "info_log_bytes_per_invocation": info_log_bytes / n if n else 0.0,
    }


def collect(
    session: Any,
    logs: Path,
    mark: LogMark,
    *,
    wall_s: float,
    signal_ticks: int,
    signals: int,
    kinesis_bytes: int = 0,
) -> dict[str, Any]:
    """Usage of ``session`` (a transports.Session) since its counts were last reset."""
    counts = dict(session.api_counts())
    service = session.service
    deployment = session.deployment
    functions: dict[str, Any] = {}
    specs = {f.name: f for f in deployment.functions.values()} if deployment is not None else {}
    for name, spec in specs.items():
        durations = list(service.durations.get(name, ())) if service is not None else []
        body, info, _ = log_bytes(logs / f"{name}.log", mark.sizes.get(name, 0))
        functions[spec.logical_id] = {
            "name": name,
            **function_usage(durations, spec.memory_mb, body, info),
        }
    records = counts.get("kinesis:PutRecord", 0) + counts.get("kinesis:PutRecords", 0)
    return {
        "wall_s": wall_s,
        "signal_ticks": signal_ticks,
        "signals": signals,
        "api_calls": {k: v for k, v in sorted(counts.items()) if not k.startswith(HARNESS_PREFIX)},
        "harness_calls": {k: v for k, v in sorted(counts.items()) if k.startswith(HARNESS_PREFIX)},
        "capacity": session.capacity(),
        "functions": functions,
        "kinesis": {"records": records, "bytes": kinesis_bytes},
        "tables": _tables(session),
    }


def _tables(session: Any) -> dict[str, str]:
    n = session.names
    return {
        "TrajectoryTable": n.trajectory_table,
        "AdvisoryTable": n.advisory_table,
        "SignalHistoryTable": n.history_table,
        "IntersectionTable": n.intersection_table,
    }


def write(path: Path, usage: Mapping[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(usage, indent=1, sort_keys=True, default=float))


def read(path: Path) -> dict[str, Any]:
    return dict(json.loads(path.read_text()))


@contextlib.contextmanager
def recording(cloud: AbstractContextManager[Any], workdir: Path, signals: int) -> Iterator[Any]:
    """Open ``cloud`` (open_cloud(...)) and, when the run ends, write what it used to
    ``workdir/usage.json`` (local and inproc; a deployed stack is billed by AWS itself)."""
    with cloud as session:
        start = time.monotonic()
        try:
            yield session
        finally:
            if getattr(session, "transport", "aws") in ("local", "inproc"):
                try:
                    calls = session.api_counts()
                    usage = collect(
                        session,
                        workdir / "logs",
                        LogMark(),
                        wall_s=time.monotonic() - start,
                        signal_ticks=int(calls.get("kinesis:PutRecord", 0)),
                        signals=signals,
                        kinesis_bytes=int(getattr(session, "spat_bytes_put", 0)),
                    )
                    write(workdir / "usage.json", usage)
                except Exception as err:  # the run's own results matter more: say why, go on
                    print(f"usage.json not written: {err!r}", file=sys.stderr)

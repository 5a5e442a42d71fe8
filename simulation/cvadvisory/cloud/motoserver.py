"""moto's server app in a child process, wrapped to count API calls and to wake stream pollers.

``motoprocess.MotoProcess`` starts it: ``python -m cvadvisory.cloud.motoserver`` binds 127.0.0.1
on a free port, prints ``READY <port>`` on stdout and serves until its stdin closes (so it dies with
its parent). A separate process gives moto its own GIL on a 2-core laptop. The wrapper adds
control endpoints that real AWS does not have and that only the local cloud's own code calls:

- ``GET /_cvadvisory/counts`` -> ``{"dynamodb:Query": n, ...}`` (the testbed's own measuring
  calls as ``harness:...``); ``POST`` the same path resets (counts, CPU, capacity);
  ``GET /_cvadvisory/cpu`` -> CPU seconds spent in moto by operation;
  ``GET /_cvadvisory/capacity`` -> DynamoDB capacity units per table as AWS would bill them
  (capacity.py; harness calls excluded).
- ``GET /_cvadvisory/wait?stream=S&after=N&timeout=T`` returns ``{"puts": M}`` as soon as the
  stream has had more than N PutRecord(s) calls (or after T s). The Kinesis mapping emulator
  long-polls it between empty GetRecords, so an idle shard costs no CPU and a put is seen at once.
- ``GET /_cvadvisory/ttl`` -> ``{"expired": n, "sweeps": m}``: items deleted by the TTL sweeper
  (ttl.py, every ``--ttl-sweep-s``); ``POST`` runs a sweep now. ``GET /_cvadvisory/memory`` ->
  ``{"rss_mb": x}`` of this process.
- ``/_cvadvisory/faults``: throttling and 5xx windows for fault-injection tests (faults.py).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import sys
import threading
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Iterator
from typing import Any
from urllib.parse import parse_qs

from werkzeug.serving import make_server

from .apicount import HARNESS_AGENT, HARNESS_PREFIX
from .motometer import METERED, metered_call, moto_meter
from .motopatches import (
    memoize_backend_dispatch,
    query_one_partition,
    speed_up_dynamodb_items,
    untrack_model_instances,
)
from .retention import LOCAL_RETENTION_S

StartResponse = Callable[..., Any]
WsgiApp = Callable[[dict[str, Any], StartResponse], Iterable[bytes]]

_SCOPE = re.compile(r"Credential=[^/]+/[^/]+/[^/]+/([^/]+)/")
_SERIALIZED = ("Kinesis_",)
_DYNAMODB = "DynamoDB_"
_PUT_TARGETS = {"Kinesis_20131202.PutRecord", "Kinesis_20131202.PutRecords"}


def operation_label(environ: dict[str, Any], body: bytes) -> str:
    """``service:Operation`` of one request (JSON protocols name it in X-Amz-Target)."""
    auth = environ.get("HTTP_AUTHORIZATION", "")
    m = _SCOPE.search(auth)
    service = m.group(1) if m else "unknown"
    target = environ.get("HTTP_X_AMZ_TARGET")
    if target:
        return f"{service}:{target.rsplit('.', 1)[-1]}"
    params = parse_qs(environ.get("QUERY_STRING", ""))
    if "Action" not in params and body:
        params = parse_qs(body.decode("utf-8", "replace"))
    action = params.get("Action", [environ.get("REQUEST_METHOD", "?")])[0]
    return f"{service}:{action}"


def _stream_of(body: bytes) -> str | None:
    try:
        doc = json.loads(body)
    except ValueError:
        return None
    name = doc.get("StreamName")
    if not name and doc.get("StreamARN"):
        name = str(doc["StreamARN"]).rsplit("/", 1)[-1]
    return str(name) if name else None


class SharedLock:
    """Many shared holders or one exclusive holder; a waiting exclusive holder goes first."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._shared = 0
        self._exclusive = False
        self._waiting = 0

    @contextlib.contextmanager
    def shared(self) -> Iterator[None]:
        with self._cond:
            self._cond.wait_for(lambda: not self._exclusive and not self._waiting)
            self._shared += 1
        try:
            yield
        finally:
            with self._cond:
                self._shared -= 1
                self._cond.notify_all()

    @contextlib.contextmanager
    def exclusive(self) -> Iterator[None]:
        with self._cond:
            self._waiting += 1
            self._cond.wait_for(lambda: not self._exclusive and not self._shared)
            self._waiting -= 1
            self._exclusive = True
        try:
            yield
        finally:
            with self._cond:
                self._exclusive = False
                self._cond.notify_all()


class CountingApp:
    """WSGI middleware: per-operation counters, per-stream put counters with long-poll waits."""

    def __init__(self, app: WsgiApp, retention_s: float = LOCAL_RETENTION_S) -> None:
        self._app = app
        # DynamoDB requests share it, the TTL sweeper takes it alone: a sweep never deletes
        # from a table dict that a request is iterating.
        self.dynamodb_lock = SharedLock()
        self.expired = 0
        self.sweeps = 0
        self.retention_s = retention_s
        self.trimmed: Counter[str] = Counter()  # stream records and CloudWatch datums dropped
        self._lock = threading.Condition()
        self._counts: Counter[str] = Counter()
        self._puts: Counter[str] = Counter()
        self._backend_lock = threading.Lock()
        self._cpu: dict[str, float] = defaultdict(float)  # CPU s spent in moto, by operation
        self.meter = moto_meter()  # DynamoDB capacity units as AWS would bill them

    def __call__(self, environ: dict[str, Any], start_response: StartResponse) -> Iterable[bytes]:
        path = environ.get("PATH_INFO", "")
        if path.startswith("/_cvadvisory/"):
            return self._control(path, environ, start_response)
        length = int(environ.get("CONTENT_LENGTH") or 0)
        body = environ["wsgi.input"].read(length) if length else b""
        environ["wsgi.input"] = io.BytesIO(body)
        label = operation_label(environ, body)
        target = environ.get("HTTP_X_AMZ_TARGET", "")
        if HARNESS_AGENT in environ.get("HTTP_USER_AGENT", ""):
            label = HARNESS_PREFIX + label  # the testbed measuring itself: counted apart, unmetered
        elif target.startswith(_DYNAMODB) and label.rsplit(":", 1)[-1] in METERED:
            return self._metered(
                label.rsplit(":", 1)[-1], label, target, body, environ, start_response
            )
        t0 = time.thread_time()
        if target.startswith(_SERIALIZED):
            # moto's Kinesis shard keeps its records in one OrderedDict that GetRecords iterates
            # while PutRecord inserts ("mutated during iteration"): a stream's requests run one
            # at a time. DynamoDB needs no lock: no two writers share an item (append-only
            # advisories, one history item per writer), so moto's per-item dict stores suffice.
            with self._backend_lock:
                result = self._app(environ, start_response)
        elif target.startswith(_DYNAMODB):
            with self.dynamodb_lock.shared():
                result = self._app(environ, start_response)
        else:
            result = self._app(environ, start_response)
        self._account(label, target, body, time.thread_time() - t0)
        return result

    def _metered(
        self,
        op: str,
        label: str,
        target: str,
        body: bytes,
        environ: dict[str, Any],
        start_response: StartResponse,
    ) -> Iterable[bytes]:
        """A DynamoDB request through the capacity meter (motometer.metered_call)."""
        t0 = time.thread_time()
        with self.dynamodb_lock.shared():
            out = metered_call(self.meter, op, body, self._app, environ, start_response)
        self._account(label, target, body, time.thread_time() - t0)
        return [out]

    def _account(self, label: str, target: str, body: bytes, cpu: float) -> None:
        with self._lock:
            self._counts[label] += 1
            self._cpu[label] += cpu
            if target in _PUT_TARGETS:
                stream = _stream_of(body)
                if stream:
                    self._puts[stream] += 1
                    self._lock.notify_all()

    def sweep(self) -> int:
        """Delete expired TTL items now (ttl.sweep_expired) with DynamoDB requests held off,
        and trim stream records and CloudWatch datums past the local retention (retention.py)
        with Kinesis requests held off."""
        from .retention import trim
        from .ttl import sweep_expired

        with self.dynamodb_lock.exclusive():
            n = sweep_expired()
        with self._backend_lock:
            trimmed = trim(self.retention_s)
        with self._lock:
            self.expired += n
            self.sweeps += 1
            self.trimmed.update(trimmed)
        return n

    def _control(
        self, path: str, environ: dict[str, Any], start_response: StartResponse
    ) -> Iterable[bytes]:
        doc: dict[str, Any]
        if path == "/_cvadvisory/ttl":
            if environ.get("REQUEST_METHOD") == "POST":
                self.sweep()
            with self._lock:
                doc = {"expired": self.expired, "sweeps": self.sweeps, **self.trimmed}
        elif path == "/_cvadvisory/memory":
            doc = {"rss_mb": round(rss_mb(), 3)}
        elif path == "/_cvadvisory/counts":
            with self._lock:
                doc = dict(self._counts)
                if environ.get("REQUEST_METHOD") == "POST":
                    self._counts.clear()
                    self._cpu.clear()
                    self.meter.reset()
        elif path == "/_cvadvisory/capacity":
            doc = self.meter.snapshot()
        elif path == "/_cvadvisory/cpu":
            with self._lock:
                cpu_doc = {k: round(v, 6) for k, v in self._cpu.items()}
            payload = json.dumps(cpu_doc).encode()
            start_response("200 OK", [("Content-Type", "application/json")])
            return [payload]
        elif path == "/_cvadvisory/wait":
            q = parse_qs(environ.get("QUERY_STRING", ""))
            stream = q.get("stream", [""])[0]
            after = int(q.get("after", ["-1"])[0])
            timeout = min(30.0, float(q.get("timeout", ["1"])[0]))
            with self._lock:
                self._lock.wait_for(lambda: self._puts[stream] > after, timeout=timeout)
                doc = {"puts": self._puts[stream]}
        else:
            start_response("404 Not Found", [("Content-Type", "application/json")])
            return [b"{}"]
        payload = json.dumps(doc).encode()
        start_response(
            "200 OK",
            [("Content-Type", "application/json"), ("Content-Length", str(len(payload)))],
        )
        return [payload]


def rss_mb() -> float:
    """Resident set size of this process (Linux /proc; peak RSS elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        import resource

        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3


def _sweep_loop(app: CountingApp, interval_s: float) -> None:
    while True:
        time.sleep(interval_s)
        try:
            app.sweep()
        except Exception as err:  # a failed sweep must not end the server; say why
            print(f"ttl sweep failed: {err!r}", file=sys.stderr, flush=True)


def _watch_parent() -> None:
    """Exit when the parent closes our stdin (or dies): never outlive the local cloud."""
    try:
        while sys.stdin.buffer.read(1024):
            pass
    finally:
        os._exit(0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument(
        "--moto-serializer", action="store_true", help="keep moto's slow DynamoDB serializer"
    )
    parser.add_argument(
        "--ttl-sweep-s", type=float, default=10.0, help="TTL sweep period (s); 0 = never"
    )
    parser.add_argument(
        "--retention-s",
        type=float,
        default=LOCAL_RETENTION_S,
        help="local stream retention (s): older Kinesis records are trimmed at each sweep",
    )
    args = parser.parse_args(argv)

    from moto.moto_server.werkzeug_app import (
        DomainDispatcherApplication,
        MotoRequestHandler,
        create_backend_app,
    )

    class QuietHandler(MotoRequestHandler):  # type: ignore[misc]
        def log_request(self, *a: Any, **k: Any) -> None:  # one line per request is noise
            pass

    if not args.moto_serializer:
        speed_up_dynamodb_items()
    untrack_model_instances()
    query_one_partition()
    memoize_backend_dispatch()
    from .faults import FaultInjector

    counting = CountingApp(DomainDispatcherApplication(create_backend_app), args.retention_s)
    app = FaultInjector(counting, operation_label)
    server = make_server(args.host, args.port, app, threaded=True, request_handler=QuietHandler)
    threading.Thread(target=_watch_parent, daemon=True).start()
    if args.ttl_sweep_s > 0:
        threading.Thread(target=_sweep_loop, args=(counting, args.ttl_sweep_s), daemon=True).start()
    print(f"READY {server.server_address[1]}", flush=True)
    server.serve_forever()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Worker processes of the local Lambda runtime (the ``local`` transport's executor).

:class:`ProcessFunction` keeps a pool of worker processes per function (one execution
environment per process: exactly the template's Environment plus the Lambda runtime variables),
at most ``concurrency`` of them busy, each loading the handler by file path and serving invokes
over a pipe; a handler past its Timeout is killed like Lambda does.

Run as ``python -m cvadvisory.cloud.lambda_worker --worker CONFIG`` this module is a worker. It
imports nothing heavy (lambda_env is standard library only), so a worker's cold start is the
handler's own.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from multiprocessing.connection import Connection, Pipe
from pathlib import Path
from typing import Any

from .lambda_env import (
    FunctionLike,
    InvokeResult,
    LambdaContext,
    error_payload,
    function_arn,
    load_handler,
    marshal,
    run_handler,
    timed_out,
)


@dataclass(eq=False)
class _Worker:
    proc: subprocess.Popen[bytes]
    conn: Connection
    invocations: int = 0


class ProcessFunction:
    """One function's execution environments: worker processes, spawned on demand (cold start)
    up to ``concurrency``, reused while warm; stdout/stderr of all go to ``log_path``."""

    def __init__(
        self,
        spec: FunctionLike,
        env: Mapping[str, str],
        log_path: Path,
        concurrency: int,
        region: str,
        init_timeout_s: float = 60.0,
    ) -> None:
        self.spec = spec
        self.concurrency = max(1, concurrency)
        self._env = dict(env)
        self._log_path = log_path
        self._arn = function_arn(region, spec.name)
        self._init_timeout = init_timeout_s
        self._slots = threading.BoundedSemaphore(self.concurrency)
        self._lock = threading.Lock()
        self._idle: list[_Worker] = []
        self._live: set[_Worker] = set()
        self._spawning = 0
        self._closed = False
        self.cold_starts = 0
        log_path.parent.mkdir(parents=True, exist_ok=True)

    # Spawning ------------------------------------------------------------------------------
    def _spawn(self) -> _Worker | InvokeResult:
        """Start a worker and wait for its init (import of the handler module)."""
        parent, child = Pipe(duplex=True)
        config = {
            "fd": child.fileno(),
            "handler": self.spec.handler,
            "code_dir": str(self.spec.code_dir),
            "module": f"cvadvisory_fn_{self.spec.name.replace('-', '_')}",
            "function_name": self.spec.name,
            "memory_mb": self.spec.memory_mb,
            "arn": self._arn,
        }
        with open(self._log_path, "ab") as log:
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "cvadvisory.cloud.lambda_worker",
                    "--worker",
                    json.dumps(config),
                ],
                env=self._env,
                cwd=str(self.spec.code_dir),
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                pass_fds=(child.fileno(),),
                start_new_session=True,  # Ctrl-C reaches the parent, which stops us cleanly
            )
        child.close()
        worker = _Worker(proc, parent)
        try:
            ready = parent.poll(self._init_timeout)
            msg = json.loads(parent.recv_bytes()) if ready else None
        except (EOFError, OSError):
            msg = None
        if msg is None or not msg.get("ready"):
            self._kill(worker)
            err = (msg or {}).get("error") or {
                "errorMessage": f"init of {self.spec.name} failed or timed out",
                "errorType": "Runtime.Unknown",
            }
            return InvokeResult(marshal(err), "Unhandled")
        self.cold_starts += 1
        return worker

    def _kill(self, worker: _Worker) -> None:
        with contextlib.suppress(OSError):
            worker.conn.close()
        if worker.proc.poll() is None:
            worker.proc.kill()
        worker.proc.wait()
        with self._lock:
            self._live.discard(worker)

    def prewarm(self, n: int = 1) -> None:
        """Start up to n idle workers now (concurrently with the caller)."""
        for _ in range(n):
            with self._lock:
                if self._closed or len(self._live) + self._spawning >= self.concurrency:
                    return
                self._spawning += 1
            try:
                w = self._spawn()
            finally:
                with self._lock:
                    self._spawning -= 1
            if isinstance(w, _Worker):
                with self._lock:
                    if self._closed:
                        closed = True
                    else:
                        closed = False
                        self._live.add(w)
                        self._idle.append(w)
                if closed:
                    self._kill(w)

    # Invoking ------------------------------------------------------------------------------
    def invoke(self, payload: bytes, request_id: str, *, block: bool) -> InvokeResult | None:
        if not self._slots.acquire(blocking=block):
            return None
        try:
            return self._invoke_in_slot(payload, request_id)
        finally:
            self._slots.release()

    def _invoke_in_slot(self, payload: bytes, request_id: str) -> InvokeResult:
        with self._lock:
            if self._closed:
                raise RuntimeError("function runtime is closed")
            worker = self._idle.pop() if self._idle else None
            if worker is None:
                self._spawning += 1
        if worker is None:
            try:
                spawned = self._spawn()
            finally:
                with self._lock:
                    self._spawning -= 1
            if isinstance(spawned, InvokeResult):
                return InvokeResult(spawned.payload, spawned.function_error, request_id)
            worker = spawned
            with self._lock:
                self._live.add(worker)
        t0 = time.time()
        deadline = t0 + self.spec.timeout_s
        try:
            worker.conn.send_bytes(
                json.dumps(
                    {"id": request_id, "deadline": deadline, "payload": payload.decode()}
                ).encode()
            )
            # Grace for the pipe round trip; the handler itself sees the exact deadline.
            if not worker.conn.poll(self.spec.timeout_s + 0.05):
                self._kill(worker)
                msg = timed_out(request_id, self.spec.timeout_s)
                return InvokeResult(
                    marshal({"errorMessage": msg}), "Unhandled", request_id, time.time() - t0
                )
            reply = json.loads(worker.conn.recv_bytes())
        except (EOFError, OSError, BrokenPipeError):
            code = worker.proc.poll()
            self._kill(worker)
            body = {
                "errorMessage": f"RequestId: {request_id} Error: Runtime exited with error: "
                f"exit status {code}",
                "errorType": "Runtime.ExitError",
            }
            return InvokeResult(marshal(body), "Unhandled", request_id, time.time() - t0)
        worker.invocations += 1
        with self._lock:
            if self._closed:
                closing = True
            else:
                closing = False
                self._idle.append(worker)
        if closing:
            self._kill(worker)
        err = reply.get("error")
        return InvokeResult(
            reply["payload"].encode(),
            "Unhandled" if err else None,
            request_id,
            time.time() - t0,
        )

    def kill_workers(self) -> int:
        """SIGKILL every live worker now, busy or idle, as a crashing execution environment
        would die (fault-injection tests); the invocations they ran fail with
        Runtime.ExitError and the next ones cold-start. Returns how many were killed."""
        with self._lock:
            workers = list(self._live)
        for w in workers:
            if w.proc.poll() is None:
                w.proc.kill()
        return len(workers)

    def close(self) -> None:
        with self._lock:
            self._closed = True
            workers = list(self._live)
            self._idle.clear()
        for w in workers:  # EOF on the pipe makes an idle worker exit by itself
            with contextlib.suppress(OSError):
                w.conn.close()
        for w in workers:
            try:
                w.proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                w.proc.kill()
                w.proc.wait()
        with self._lock:
            self._live.clear()


def _worker_main(config: dict[str, Any]) -> int:
    """A worker: init (import the handler), then serve invokes from the pipe until EOF."""
    conn = Connection(int(config["fd"]))
    code_dir = Path(config["code_dir"])
    try:
        handler = load_handler(config["handler"], code_dir, config["module"])
    except BaseException as exc:  # init error: report it like Lambda (Runtime.ImportModuleError)
        body = error_payload(exc)
        if isinstance(exc, ImportError | SyntaxError):
            body["errorType"] = "Runtime.ImportModuleError"
            body["errorMessage"] = f"Unable to import module '{config['handler']}': {exc}"
        traceback.print_exc()
        conn.send_bytes(json.dumps({"ready": False, "error": body}).encode())
        return 1
    conn.send_bytes(b'{"ready": true}')
    log_stream = os.environ.get("AWS_LAMBDA_LOG_STREAM_NAME", "")
    while True:
        try:
            msg = json.loads(conn.recv_bytes())
        except (EOFError, OSError):
            return 0
        rid = msg["id"]
        ctx = LambdaContext(
            config["function_name"],
            int(config["memory_mb"]),
            config["arn"],
            rid,
            float(msg["deadline"]),
            log_stream=log_stream,
        )
        _platform_line(f"START RequestId: {rid} Version: $LATEST")
        t0 = time.perf_counter()
        reply = run_handler(handler, msg["payload"], ctx)
        ms = (time.perf_counter() - t0) * 1000.0
        _platform_line(f"END RequestId: {rid}")
        _platform_line(f"REPORT RequestId: {rid}\tDuration: {ms:.2f} ms")
        conn.send_bytes(json.dumps(reply).encode())


def _platform_line(text: str) -> None:
    """One write per line: the workers share one unbuffered log file (O_APPEND), and print()
    writes the text and its newline separately, so another worker's line could land between."""
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        raise SystemExit(_worker_main(json.loads(sys.argv[2])))
    print("usage: python -m cvadvisory.cloud.lambda_worker --worker CONFIG", file=sys.stderr)
    raise SystemExit(2)

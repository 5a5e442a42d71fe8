"""The local cloud's side of moto's server: starts ``python -m cvadvisory.cloud.motoserver`` as
a child process, waits for its ``READY <port>`` line, reads its control endpoints, stops it."""

from __future__ import annotations

import contextlib
import json
import os
import select
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any


class MotoProcess:
    """moto's server (wrapped by motoserver.CountingApp) in a child process (port 0: a free
    one)."""

    def __init__(
        self,
        log_path: Path,
        start_timeout_s: float = 60.0,
        ttl_sweep_s: float = 10.0,
        port: int = 0,
        host: str = "127.0.0.1",
    ) -> None:
        self._log_path = log_path
        self._timeout = start_timeout_s
        self._ttl_sweep_s = ttl_sweep_s
        self._port = port
        self._host = host
        self._proc: subprocess.Popen[bytes] | None = None
        self.url = ""

    def start(self) -> MotoProcess:
        self._log_path.parent.mkdir(parents=True, exist_ok=True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("AWS_")}
        env["PYTHONUNBUFFERED"] = "1"
        with open(self._log_path, "ab") as log:
            self._proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "cvadvisory.cloud.motoserver",
                    "--host",
                    self._host,
                    "--port",
                    str(self._port),
                    "--ttl-sweep-s",
                    str(self._ttl_sweep_s),
                ],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=log,
                env=env,
                start_new_session=True,
            )
        assert self._proc.stdout is not None
        end = time.monotonic() + self._timeout
        line = b""
        while time.monotonic() < end and not line.endswith(b"\n"):
            ready, _, _ = select.select([self._proc.stdout], [], [], 0.1)
            if ready:
                chunk = os.read(self._proc.stdout.fileno(), 256)
                if not chunk:
                    break
                line += chunk
        if not line.startswith(b"READY "):
            self.stop()
            raise RuntimeError(f"moto server did not start (see {self._log_path})")
        self.url = f"http://{_client_host(self._host)}:{int(line.split()[1])}"
        return self

    @property
    def pid(self) -> int | None:
        """The server's process id (fault-injection tests pause it with SIGSTOP)."""
        return self._proc.pid if self._proc is not None else None

    def get_json(self, path: str, method: str = "GET") -> Any:
        req = urllib.request.Request(
            self.url + path, method=method, data=b"" if method == "POST" else None
        )
        with urllib.request.urlopen(req, timeout=10) as resp:
            return json.loads(resp.read() or b"{}")

    def stop(self) -> None:
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.stdin is not None:
            with contextlib.suppress(OSError):
                proc.stdin.close()  # the server exits when its stdin closes
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()


def _client_host(bind: str) -> str:
    """Where a client on this machine reaches a server bound to ``bind``."""
    return "127.0.0.1" if bind in ("0.0.0.0", "") else bind

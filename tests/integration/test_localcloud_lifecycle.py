"""Start/stop the local cloud twice in one process: no thread, port or child process left."""

from __future__ import annotations

import os
import socket
import sys
import threading
from pathlib import Path
from urllib.parse import urlsplit

import boto3

from cvadvisory.cloud.localcloud import LocalCloud

sys.path.insert(0, str(Path(__file__).parent))
from handlers_fixture.specs import deploy_fixture  # type: ignore[import-not-found]


def children() -> set[int]:
    me = str(os.getpid())
    out = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if stat.rsplit(")", 1)[1].split()[1] == me:
            out.add(int(pid))
    return out


def port_open(url: str) -> bool:
    parts = urlsplit(url)
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex((parts.hostname or "", parts.port or 0)) == 0


def test_start_stop_twice_leaves_nothing_behind(tmp_path: Path) -> None:
    threads_before = set(threading.enumerate())
    children_before = children()
    for round_ in range(2):
        with LocalCloud(deploy=deploy_fixture, workdir=tmp_path / str(round_)) as cloud:
            urls = dict(cloud.endpoints)
            env = cloud.client_env()
            lam = boto3.client(
                "lambda",
                endpoint_url=env["AWS_ENDPOINT_URL_LAMBDA"],
                region_name="us-east-1",
                aws_access_key_id="testing",
                aws_secret_access_key="testing",
            )
            # a keep-alive connection stays open across the stop
            assert lam.invoke(FunctionName="recorder", Payload=b"{}")["StatusCode"] == 200
            assert len(children()) > len(children_before)  # moto server + workers
            assert all(port_open(u) for u in urls.values())
        assert not any(port_open(u) for u in urls.values())
        assert children() == children_before
        leftover = [t for t in threading.enumerate() if t not in threads_before and t.is_alive()]
        assert leftover == []

"""Requests per second of the local cloud's moto server: as shipped (werkzeug's threaded dev
server, which closes every connection) against the same WSGI app under waitress (keep-alive,
a thread pool). 16 client threads PutItem + GetItem on one table; prints throughput and CPU.

Usage (waitress is not a project dependency: ``pip install waitress`` first for ``waitress``):
    .venv/bin/python keepalive_bench.py werkzeug|waitress [REQUESTS]
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import threading
import time
from typing import Any

import boto3
from botocore.config import Config

THREADS = 16
WAITRESS = """
from waitress import create_server
from moto.moto_server.werkzeug_app import DomainDispatcherApplication, create_backend_app
from cvadvisory.cloud import motopatches as p
from cvadvisory.cloud.faults import FaultInjector
from cvadvisory.cloud.motoserver import CountingApp, operation_label
p.speed_up_dynamodb_items(); p.untrack_model_instances(); p.query_one_partition()
p.memoize_backend_dispatch()
app = FaultInjector(CountingApp(DomainDispatcherApplication(create_backend_app)), operation_label)
srv = create_server(app, host="127.0.0.1", port=0, threads=32)
print(f"READY {srv.effective_port}", flush=True)
srv.run()
"""


def start(mode: str) -> tuple[subprocess.Popen[str], int]:
    if mode == "werkzeug":
        cmd = [sys.executable, "-m", "cvadvisory.cloud.motoserver", "--ttl-sweep-s", "0"]
    else:
        cmd = [sys.executable, "-c", WAITRESS]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("READY"):
            return proc, int(line.split()[1])
    raise RuntimeError("the server did not start")


def main(mode: str, requests: int) -> None:
    proc, port = start(mode)
    client: Any = boto3.client(
        "dynamodb",
        endpoint_url=f"http://127.0.0.1:{port}",
        region_name="us-east-1",
        aws_access_key_id="x",
        aws_secret_access_key="y",
        config=Config(max_pool_connections=2 * THREADS),
    )
    client.create_table(
        TableName="t",
        BillingMode="PAY_PER_REQUEST",
        AttributeDefinitions=[{"AttributeName": "k", "AttributeType": "S"}],
        KeySchema=[{"AttributeName": "k", "KeyType": "HASH"}],
    )
    per_thread = requests // (2 * THREADS)

    def work(i: int) -> None:
        for j in range(per_thread):
            key = {"k": {"S": f"{i}-{j % 50}"}}
            client.put_item(TableName="t", Item={**key, "v": {"N": str(j)}})
            client.get_item(TableName="t", Key=key)

    t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    threads = [threading.Thread(target=work, args=(i,)) for i in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall, r1 = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF)
    n = 2 * THREADS * per_thread
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    with open(f"/proc/{proc.pid}/stat") as fh:
        fields = fh.read().split()
    server_cpu = (int(fields[13]) + int(fields[14])) / os.sysconf("SC_CLK_TCK")
    print(
        f"{mode}: {n} requests in {wall:.1f} s = {n / wall:.0f}/s; client CPU"
        f" {cpu / n * 1e3:.2f} ms/request; server CPU {server_cpu / n * 1e3:.2f} ms/request"
        " (its start-up included)"
    )
    proc.terminate()


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 6400)

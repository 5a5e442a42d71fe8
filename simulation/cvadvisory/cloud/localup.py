"""``cvadvisory local up``: one local cloud, in the foreground, for every client.

    cvadvisory local up [--port P] [--bind ADDR] [--sumocfg F | --scenario S | --signals a,b]

Provisions the core stack and one signal stack per traffic light of the scenario, registers
them in moto's CloudFormation (registry.py), loads the scenario's MAPs and timing plans into
the intersection table, serves moto (DynamoDB, Kinesis, SQS, CloudFormation, STS) on port P and
the Lambda API on P+1 (default 4580/4581: stable across restarts; ``--port 0`` picks free
ones), prints the variables a client needs and writes them to WORKDIR/env.sh (``source`` it)
and WORKDIR/env.json (what ``cvadvisory local env-vars`` reads), then runs until Ctrl-C or
SIGTERM and removes both files. Clients attach with ``--transport aws --stack-name S`` (the
variables set) or ``--transport local --endpoint URL``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import signal
import socket
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from advisory.intersection_map import IntersectionMap
from advisory.messages import PlanPhase

from .client import CloudClient
from .localcloud import LocalCloud, local_parameters, parse_parameters
from .signals import CloudSetupError
from .stacks import DEFAULT_TEMPLATE

DEFAULT_PORT = 4580  # moto; the Lambda API on DEFAULT_PORT + 1
DEFAULT_WORKDIR = Path("out/local-cloud")
ENV_SH = "env.sh"
ENV_JSON = "env.json"


def check_ports_free(host: str, ports: Sequence[int]) -> None:
    """CloudSetupError naming the first port of ``ports`` something already listens on."""
    for port in ports:
        if port == 0:
            continue
        with socket.socket() as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((host, port))
            except OSError as err:
                raise CloudSetupError(
                    f"port {port} on {host} is in use ({err.strerror}): is another "
                    "`cvadvisory local up` running? Stop it, or pick other ports with --port"
                ) from err


def scenario_intersections(
    sumocfg: Path, workdir: Path, range_m: float
) -> tuple[list[str], list[IntersectionMap], dict[str, tuple[PlanPhase, ...]]]:
    """(signal ids, MAPs, timing plans) of a scenario, as a run derives them (SUMO is started
    on its configuration for the running programs; no step is simulated)."""
    import sumolib

    from ..sumo.maps import maps_for_programs
    from ..sumo.mapview import running_programs
    from ..sumo.scenario import Scenario
    from ..sumo.signal_ids import scenario_signal_ids

    sc = Scenario.from_sumocfg(sumocfg)
    ids = scenario_signal_ids(sc)
    programs = running_programs(sc, workdir / "sumo")
    net = sumolib.net.readNet(str(sc.net), withInternal=True)
    maps = maps_for_programs(net, programs, range_m)[0]
    plans = {m.signal_id: tuple(programs[m.signal_id].plan) for m in maps}
    return ids, maps, plans


def cloud_document(cloud: LocalCloud, maps_loaded: Sequence[str]) -> dict[str, Any]:
    """What env.json holds: endpoints, client variables, names and each function's
    environment (by logical id) of the running cloud."""
    assert cloud.stack is not None
    n = cloud.names
    return {
        "stack_name": cloud.stack_name,
        "region": cloud.region,
        "bind": cloud.host,
        "endpoints": dict(cloud.endpoints),
        "client_env": cloud.client_env(),
        "signals": dict(n.signal_streams),
        "maps_loaded": list(maps_loaded),
        "functions": {
            lid: {"name": spec.name, "environment": dict(spec.environment)}
            for lid, spec in cloud.stack.functions.items()
        },
        "logs": str(cloud.workdir / "logs"),
        "pid": os.getpid(),
        "started_at": time.time(),
    }


def env_sh(client_env: Mapping[str, str]) -> str:
    lines = ["# cvadvisory local cloud: `source` this file to point boto3 / the AWS CLI at it"]
    lines += [f"export {k}={shlex.quote(v)}" for k, v in client_env.items()]
    return "\n".join(lines) + "\n"


def write_env_files(workdir: Path, doc: Mapping[str, Any]) -> tuple[Path, Path]:
    workdir.mkdir(parents=True, exist_ok=True)
    sh, js = workdir / ENV_SH, workdir / ENV_JSON
    sh.write_text(env_sh(doc["client_env"]))
    js.write_text(json.dumps(doc, indent=2) + "\n")
    return sh, js


def _banner(cloud: LocalCloud, doc: Mapping[str, Any], sh: Path, scenario: str) -> str:
    n = cloud.names
    eps = cloud.endpoints
    signals = ", ".join(n.signal_streams) or "none"
    cfg = scenario
    stack = shlex.quote(cloud.stack_name)
    out = [
        f"# cvadvisory local cloud up: stack {cloud.stack_name} ({cloud.region}), "
        f"signals {signals}; MAPs loaded for {len(doc['maps_loaded'])}",
        f"#   moto (DynamoDB, Kinesis, SQS, CloudFormation, STS): {eps['dynamodb']}",
        f"#   Lambda API (Invoke, ListFunctions, GetFunction, ListEventSourceMappings): "
        f"{eps['lambda']}",
        f"# In another terminal: source {sh}   (these variables:)",
    ]
    out += [f"export {k}={shlex.quote(v)}" for k, v in doc["client_env"].items()]
    out += [
        "# then, e.g.:",
        f"#   aws lambda list-functions; aws cloudformation describe-stacks --stack-name {stack}",
        f"#   cvadvisory simulate --controller cloud --transport aws --stack-name {stack} "
        f"{cfg} --out out/aws-run",
        f"#   cvadvisory simulate --controller cloud --transport local --endpoint "
        f"{eps['dynamodb']} {cfg} --out out/local-run",
        f"# tables: {n.trajectory_table} {n.advisory_table} {n.history_table} "
        f"{n.intersection_table}; functions: {n.assigner_function} {n.optimizer_function}",
        f"# logs: {cloud.workdir / 'logs'}; Ctrl-C stops",
    ]
    return "\n".join(out)


def build_parser() -> argparse.ArgumentParser:
    from ..sumo.maps import DEFAULT_RANGE_M
    from ..sumo.scenario import BUILTIN_SCENARIOS

    p = argparse.ArgumentParser(
        prog="cvadvisory local up",
        description="Run the embedded local cloud in the foreground, for any number of clients.",
    )
    p.add_argument("--template", type=Path, default=DEFAULT_TEMPLATE)
    p.add_argument("--parameter", "-p", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--stack-name", default="cvadvisory")
    p.add_argument("--region", default="us-east-1")
    p.add_argument("--workdir", type=Path, default=DEFAULT_WORKDIR, help="logs and env files")
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"moto's port; the Lambda API listens on the next one (default {DEFAULT_PORT}; "
        "0: free ports)",
    )
    p.add_argument(
        "--bind",
        default="127.0.0.1",
        help="address to listen on (0.0.0.0 lets Docker containers reach it; docs/SAM.md)",
    )
    p.add_argument("--concurrency", type=int, default=4, help="default reserved concurrency")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--sumocfg", type=Path, help="provision and load every signal of this")
    src.add_argument("--scenario", choices=BUILTIN_SCENARIOS, help="a built-in scenario")
    src.add_argument("--signals", default="", help="comma-separated signal ids (no MAPs)")
    p.add_argument(
        "--map-range", type=float, default=DEFAULT_RANGE_M, help="advisory range of the MAPs (m)"
    )
    return p


def up_main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    sumocfg: Path | None = args.sumocfg
    scenario = f"--sumocfg {shlex.quote(str(sumocfg))}" if sumocfg else "--sumocfg <your .sumocfg>"
    if args.scenario is not None:
        scenario = f"--scenario {args.scenario}"
        from ..sumo.scenario import builtin_sumocfg

        sumocfg = builtin_sumocfg(args.scenario, "medium")  # signals and MAPs: any density
    maps: list[IntersectionMap] = []
    plans: dict[str, tuple[PlanPhase, ...]] = {}
    if sumocfg is not None:
        if not sumocfg.is_file():
            raise CloudSetupError(f"no such scenario file: {sumocfg}")
        signal_ids, maps, plans = scenario_intersections(sumocfg, args.workdir, args.map_range)
    else:
        signal_ids = [v.strip() for v in args.signals.split(",") if v.strip()]
    ports = (args.port, args.port + 1) if args.port else (0, 0)
    check_ports_free(args.bind, ports)
    stop = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    files: tuple[Path, ...] = ()
    try:
        with LocalCloud(
            args.template,
            local_parameters(args.template, parse_parameters(args.parameter)),
            signal_ids=signal_ids,
            stack_name=args.stack_name,
            region=args.region,
            workdir=args.workdir,
            default_concurrency=args.concurrency,
            moto_port=ports[0],
            lambda_port=ports[1],
            host=args.bind,
        ) as cloud:
            assert cloud.session is not None
            if maps:
                client = CloudClient(cloud.session, cloud.names, endpoints=cloud.endpoints)
                try:
                    client.load_intersections(maps, plans)
                finally:
                    client.close()
            doc = cloud_document(cloud, [m.signal_id for m in maps])
            files = write_env_files(args.workdir, doc)
            print(_banner(cloud, doc, files[0], scenario), flush=True)
            stop.wait()
            print("# stopping", flush=True)
    finally:
        for f in files:
            with contextlib.suppress(OSError):
                f.unlink()
        for s, h in old.items():
            signal.signal(s, h)
    return 0


def read_cloud_document(workdir: Path) -> dict[str, Any]:
    """env.json of the local cloud running with this workdir; CloudSetupError if none."""
    path = workdir / ENV_JSON
    try:
        doc: dict[str, Any] = json.loads(path.read_text())
    except FileNotFoundError as err:
        raise CloudSetupError(
            f"no local cloud is running with workdir {workdir} ({path} is missing): start one "
            "with `cvadvisory local up --sumocfg <your .sumocfg>`"
        ) from err
    return doc


if __name__ == "__main__":
    raise SystemExit(up_main())

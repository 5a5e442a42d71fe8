"""The embedded local cloud: moto (DynamoDB, Kinesis, SQS) + our Lambda runtime + Kinesis ESMs.

Everything listens on 127.0.0.1 (free ports unless given) and is reached only through the
standard boto3 endpoint variables (``AWS_ENDPOINT_URL_DYNAMODB`` …), so neither the handlers nor
the driver know they are not on AWS. Resources come from template.yaml (the core) and signal.yaml
(one stack per signal) through ``stacks.deploy_stacks``; each stack is then registered in
moto's CloudFormation with its outputs and exports (registry.py), so clients that read a
deployed stack (``--transport aws``, the AWS CLI) read this cloud the same way.

    with LocalCloud(template, parameters, signal_ids=["J1", "J2"], workdir=...) as cloud:
        cloud.client_env()   # the variables a boto3 client / the AWS CLI needs

``cvadvisory local up`` (localup.py) runs one in the foreground, on fixed ports, for any number
of clients.
"""

from __future__ import annotations

import argparse
import tempfile
import threading
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Protocol

import boto3
from botocore.config import Config

from .api import ResourceNames
from .apicount import HARNESS_AGENT
from .delivery import Delivery
from .esm import KinesisMapping
from .esm_model import EsmLike
from .lambda_runtime import (
    FunctionLike,
    LambdaHttpServer,
    LambdaService,
    ProcessFunction,
    function_arn,
    lambda_environment,
)
from .motoprocess import MotoProcess
from .registry import register_deployment
from .stacks import DEFAULT_SIGNAL_TEMPLATE, DEFAULT_TEMPLATE, Deployment
from .stream_wait import PutWaiter

if TYPE_CHECKING:
    from mypy_boto3_sqs.client import SQSClient
else:
    SQSClient = Any

SERVICES = ("dynamodb", "kinesis", "sqs")  # what the functions call (besides Lambda)
# What materializing the templates, the vehicles' and controllers' sign-in and the clients that
# read the stacks (registry.py) call: the same moto server serves them, so nothing ever falls
# through to a real AWS endpoint. The Lambda API is ours (lambda_http.py).
CONTROL_SERVICES = ("iam", "sts", "logs", "cognito-identity", "cloudformation")
ALL_SERVICES = (*SERVICES, *CONTROL_SERVICES)
DUMMY_CREDENTIALS = {
    "AWS_ACCESS_KEY_ID": "testing",
    "AWS_SECRET_ACCESS_KEY": "testing",
    "AWS_SESSION_TOKEN": "testing",
}


class FunctionWithSources(FunctionLike, Protocol):
    @property
    def kinesis_sources(self) -> Sequence[EsmLike]: ...


class DeployedLike(Protocol):
    @property
    def names(self) -> ResourceNames: ...
    @property
    def functions(self) -> Mapping[str, FunctionWithSources]: ...


Deploy = Callable[[boto3.Session], DeployedLike]


# HistoryTtlS of local and inproc runs unless the caller sets one: advisories and history rows
# are read within seconds, and a short lifetime bounds what the TTL sweeper keeps in memory.
LOCAL_HISTORY_TTL_S = 120


def local_parameters(template: Path, parameters: Mapping[str, str]) -> dict[str, str]:
    """The parameters with HistoryTtlS defaulted to LOCAL_HISTORY_TTL_S (if the template has it)."""
    params = dict(parameters)
    if "HistoryTtlS" not in params:
        from .cfn import load_template

        if "HistoryTtlS" in (load_template(template).get("Parameters") or {}):
            params["HistoryTtlS"] = str(LOCAL_HISTORY_TTL_S)
    return params


def template_deploy(
    template: Path,
    parameters: Mapping[str, str],
    stack_name: str,
    region: str,
    signal_ids: Sequence[str] = (),
    signal_template: Path = DEFAULT_SIGNAL_TEMPLATE,
    signal_parameters: Mapping[str, str] | None = None,
) -> Deploy:
    """Materialize the core stack and one signal stack per id through the given session."""

    def deploy(session: boto3.Session) -> DeployedLike:
        from .stacks import deploy_stacks

        return deploy_stacks(  # type: ignore[return-value]
            session,
            stack_name=stack_name,
            region=region,
            signal_ids=signal_ids,
            parameters=parameters,
            template=template,
            signal_template=signal_template,
            signal_parameters=signal_parameters,
        )

    return deploy


class EndpointSession(boto3.Session):
    """A boto3 session whose clients default to the given per-service endpoints."""

    def __init__(self, endpoints: Mapping[str, str], region: str) -> None:
        super().__init__(
            aws_access_key_id="testing",
            aws_secret_access_key="testing",
            aws_session_token="testing",
            region_name=region,
        )
        self.endpoints = dict(endpoints)

    def client(self, service_name: str, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        if "endpoint_url" not in kwargs or kwargs["endpoint_url"] is None:
            kwargs["endpoint_url"] = self.endpoints.get(service_name)
        return super().client(service_name, *args, **kwargs)  # type: ignore[call-overload]

    def resource(self, service_name: str, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        if "endpoint_url" not in kwargs or kwargs["endpoint_url"] is None:
            kwargs["endpoint_url"] = self.endpoints.get(service_name)
        return super().resource(service_name, *args, **kwargs)  # type: ignore[call-overload]


class LocalCloud:
    """The local transport's cloud; a context manager that leaves no thread, port or process."""

    def __init__(
        self,
        template: Path = DEFAULT_TEMPLATE,
        parameters: Mapping[str, str] | None = None,
        *,
        signal_ids: Sequence[str] = (),
        stack_name: str = "cvadvisory",
        region: str = "us-east-1",
        workdir: Path | None = None,
        deploy: Deploy | None = None,
        default_concurrency: int = 4,
        max_concurrency: int = 8,
        prewarm: bool = True,
        retry_backoff_s: float = 0.1,
        esm_idle_poll_s: float = 1.0,  # a shard waiting for puts re-reads this often anyway
        esm_wake_on_put: bool = True,
        lambda_port: int = 0,
        ttl_sweep_s: float = 10.0,
        moto_port: int = 0,
        host: str = "127.0.0.1",
        faithful_delivery: bool = True,
    ) -> None:
        self.region = region
        self.stack_name = stack_name
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="cvadvisory-local-")
            workdir = Path(self._tmp.name)
        self.workdir = Path(workdir)
        self._deploy = deploy or template_deploy(
            template, dict(parameters or {}), stack_name, region, signal_ids
        )
        self._default_concurrency = default_concurrency
        self._max_concurrency = max_concurrency
        self._prewarm = prewarm
        self._backoff = retry_backoff_s
        self._idle_poll = esm_idle_poll_s
        self._wake = esm_wake_on_put
        self._lambda_port = lambda_port
        self._moto_port = moto_port
        self.host = host
        self._ttl_sweep_s = ttl_sweep_s
        self._faithful = faithful_delivery
        self._moto: MotoProcess | None = None
        self._http: LambdaHttpServer | None = None
        self.service: LambdaService | None = None
        self.mappings: list[KinesisMapping] = []
        self.stack: DeployedLike | None = None
        self.endpoints: dict[str, str] = {}
        self.session: EndpointSession | None = None

    @property
    def names(self) -> ResourceNames:
        assert self.stack is not None, "start() first"
        return self.stack.names

    def start(self) -> LocalCloud:
        try:
            self._start()
        except BaseException:
            self.stop()
            raise
        return self

    def _start(self) -> None:
        logs = self.workdir / "logs"
        self._moto = MotoProcess(
            logs / "moto.log", ttl_sweep_s=self._ttl_sweep_s, port=self._moto_port, host=self.host
        ).start()
        self.endpoints = {s: self._moto.url for s in ALL_SERVICES}
        self.session = EndpointSession(self.endpoints, self.region)
        self.stack = self._deploy(self.session)
        if isinstance(self.stack, Deployment):
            register_deployment(self.session.client("cloudformation"), self.stack)
        sqs: SQSClient = self.session.client("sqs")
        self.service = LambdaService(self.region, sqs, retry_backoff_s=self._backoff)
        self._http = LambdaHttpServer(self.service, self.host, self._lambda_port).start()
        self.endpoints["lambda"] = self._http.url
        fn_endpoints = {s: self.endpoints[s] for s in (*SERVICES, "lambda")}
        for spec in self.stack.functions.values():
            conc = min(
                spec.reserved_concurrency or self._default_concurrency, self._max_concurrency
            )
            env = lambda_environment(spec, self.region, fn_endpoints)
            self.service.add(
                spec, ProcessFunction(spec, env, logs / f"{spec.name}.log", conc, self.region), env
            )
        if self._prewarm:  # cold starts now, in parallel, not in the first tick
            threads = [
                threading.Thread(target=self.service.executor(n).prewarm, args=(1,))  # type: ignore[attr-defined]
                for n in self.service.names()
            ]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
        config = Config(max_pool_connections=32, retries={"mode": "standard"})
        kinesis = self.session.client("kinesis", config=config)
        # A mapping on an enhanced fan-out consumer gets its records pushed on AWS; the
        # emulator's GetRecords stand in for that push and are counted as testbed calls.
        pushed = self.session.client(
            "kinesis", config=config.merge(Config(user_agent_extra=HARNESS_AGENT))
        )
        moto_url = self._moto.url
        service = self.service
        for spec in self.stack.functions.values():
            for src in spec.kinesis_sources:
                name = spec.name
                mapping = KinesisMapping(
                    src,
                    name,
                    function_arn(self.region, name),
                    lambda payload, name=name: _must(service.invoke_sync(name, payload)),  # type: ignore[misc]
                    pushed if getattr(src, "consumer_arn", None) else kinesis,
                    sqs,
                    self.region,
                    retry_backoff_s=self._backoff,
                    idle_poll_s=self._idle_poll,
                    waiter_factory=(lambda stream: PutWaiter(moto_url, stream))
                    if self._wake
                    else None,
                    delivery=self._delivery(src),
                )
                self.mappings.append(mapping.open().start())
                uuid = getattr(src, "uuid", "") or f"{name}/{src.stream_name}"
                service.add_mapping(uuid, src, name)  # type: ignore[arg-type]

    def _delivery(self, src: EsmLike) -> Delivery | None:
        """AWS's delivery term for the mapping (delivery.py), unless ``faithful_delivery`` is
        off (then records are invoked as soon as they are put)."""
        if not self._faithful:
            return None
        return Delivery.for_mapping(src.stream_name, getattr(src, "consumer_arn", None))

    def client_env(self) -> dict[str, str]:
        """What a boto3 client or the AWS CLI needs to talk to this cloud."""
        env = {
            f"AWS_ENDPOINT_URL_{s.upper().replace('-', '_')}": url
            for s, url in self.endpoints.items()
        }
        env.update(DUMMY_CREDENTIALS)
        env["AWS_DEFAULT_REGION"] = self.region
        env["AWS_REGION"] = self.region
        return env

    def api_counts(self) -> Counter[str]:
        """AWS API calls so far: moto's by ``service:Operation``, plus our Lambda Invokes."""
        out: Counter[str] = Counter()
        if self._moto is not None:
            out.update({k: int(v) for k, v in self._moto.get_json("/_cvadvisory/counts").items()})
        if self.service is not None:
            out.update(self.service.counts)
        return out

    def capacity(self) -> dict[str, Any]:
        """DynamoDB capacity units per table since the last reset (capacity.py)."""
        if self._moto is None:
            return {}
        return dict(self._moto.get_json("/_cvadvisory/capacity"))

    @property
    def moto(self) -> MotoProcess | None:
        return self._moto

    def moto_cpu(self) -> dict[str, float]:
        """CPU seconds the moto server spent per operation since the last reset."""
        if self._moto is None:
            return {}
        return {k: float(v) for k, v in self._moto.get_json("/_cvadvisory/cpu").items()}

    def sweep_ttl(self) -> dict[str, int]:
        """Run the moto server's TTL sweep now; totals ``{"expired": n, "sweeps": m}``."""
        assert self._moto is not None, "start() first"
        return {k: int(v) for k, v in self._moto.get_json("/_cvadvisory/ttl", "POST").items()}

    def moto_rss_mb(self) -> float:
        """Resident memory of the moto server process (MB)."""
        assert self._moto is not None, "start() first"
        return float(self._moto.get_json("/_cvadvisory/memory")["rss_mb"])

    def reset_counts(self) -> None:
        if self._moto is not None:
            self._moto.get_json("/_cvadvisory/counts", method="POST")
        if self.service is not None:
            self.service.counts.clear()
            self.service.executions.clear()
            self.service.durations.clear()

    def stop(self) -> None:
        for m in self.mappings:
            m.stop()
        self.mappings.clear()
        if self._http is not None:
            self._http.stop()
            self._http = None
        if self.service is not None:
            self.service.close()
            self.service = None
        if self._moto is not None:
            self._moto.stop()
            self._moto = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> LocalCloud:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


def _must(res: Any) -> Any:
    assert res is not None  # block=True never throttles
    return res


def parse_parameters(pairs: Sequence[str]) -> dict[str, str]:
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise argparse.ArgumentTypeError(f"parameter {pair!r} is not KEY=VALUE")
        out[key] = value
    return out

"""The three transports behind one CloudSession: ``inproc``, ``local`` and ``aws``.

All three run the same handlers of functions/ through the same boto3 calls; only where the
calls land differs:

- ``inproc``: moto in this process (``mock_aws``); the Kinesis mapping logic of esm.py runs
  synchronously right after each ``put_spat`` and the Event invokes it causes are run before
  ``put_spat`` returns, so a study is deterministic and fast (handlers run one at a time); the
  mapping's delivery delay (1 Hz polling or ~70 ms push, delivery.py) is added to each tick's
  timing as ``TickTiming.delivery_ms`` instead of being waited for;
- ``local``: the embedded local cloud (localcloud.LocalCloud) on 127.0.0.1; with ``endpoint``
  (the URL ``cvadvisory local up`` printed) a running one, read like a deployed stack;
- ``aws``: a deployed stack, names read from its CloudFormation outputs.

``inproc`` and ``local`` provision the core stack and one signal stack per id of
``signal_ids`` (stacks.deploy_stacks), and expire TTL items (ttl.py) so that memory stays flat;
``aws`` checks that every id has its stream (signals.require_signals) before anything runs.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import boto3
from botocore.config import Config

from .apicount import HARNESS_AGENT, CallCounter, installed
from .client import CloudClient
from .delivery import Delivery
from .esm import KinesisMapping
from .lambda_runtime import (
    InprocFunction,
    LambdaService,
    function_arn,
    install_invoke_hook,
    lambda_environment,
)
from .localcloud import ALL_SERVICES as LOCAL_SERVICES
from .localcloud import (
    Deploy,
    DeployedLike,
    EndpointSession,
    LocalCloud,
    local_parameters,
    template_deploy,
)
from .motometer import installed_meter, moto_meter
from .motopatches import query_one_partition, speed_up_dynamodb_items, untrack_model_instances
from .stacks import DEFAULT_SIGNAL_TEMPLATE, DEFAULT_TEMPLATE
from .ttl import Sweeper

Transport = Literal["inproc", "local", "aws"]


class Session(CloudClient):
    """A CloudClient that also reports the transport's API call counts (for benchmarks)."""

    transport: Transport = "aws"
    local: LocalCloud | None = None  # the local transport's cloud
    service: LambdaService | None = None  # the Lambda runtime (local and inproc)
    mappings: Mapping[str, list[KinesisMapping]] | None = None  # inproc: stream -> mappings
    sweeper: Sweeper | None = None  # inproc: the TTL sweeper (local: in the moto server)
    deployment: DeployedLike | None = None  # local and inproc: the stacks materialized
    _counts: Callable[[], Counter[str]] | None = None
    _reset: Callable[[], None] | None = None
    _capacity: Callable[[], dict[str, Any]] | None = None

    def api_counts(self) -> Counter[str]:
        return self._counts() if self._counts else Counter()

    def capacity(self) -> dict[str, Any]:
        """DynamoDB capacity units per table as AWS would bill them (local, inproc; {} on aws)."""
        return self._capacity() if self._capacity else {}

    def reset_counts(self) -> None:
        if self._reset:
            self._reset()


def _session(
    base: boto3.Session,
    names: Any,
    transport: Transport,
    endpoints: Mapping[str, str] | None = None,
    after_put_spat: Callable[[str], None] | None = None,
    counts: Callable[[], Counter[str]] | None = None,
    reset: Callable[[], None] | None = None,
    **client_options: Any,
) -> Session:
    s = Session(base, names, endpoints=endpoints, after_put_spat=after_put_spat, **client_options)
    s.transport = transport
    s._counts = counts
    s._reset = reset
    return s


@contextlib.contextmanager
def open_cloud(
    transport: Transport,
    *,
    signal_ids: Sequence[str] | None = None,
    template: Path = DEFAULT_TEMPLATE,
    signal_template: Path = DEFAULT_SIGNAL_TEMPLATE,
    parameters: Mapping[str, str] | None = None,
    signal_parameters: Mapping[str, str] | None = None,
    stack_name: str = "cvadvisory",
    region: str = "us-east-1",
    workdir: Path | None = None,
    deploy: Deploy | None = None,
    local_options: Mapping[str, Any] | None = None,
    client_options: Mapping[str, Any] | None = None,
    endpoint: str | None = None,
) -> Iterator[Session]:
    """A CloudSession on the given transport serving ``signal_ids``; everything it started is
    stopped on exit.

    ``inproc``/``local`` provision one signal stack per id (None: none); ``aws`` raises
    ``signals.MissingSignalsError`` (one line, with the deploy command) when an id has no
    stream, and serves every signal stream of the stack when ``signal_ids`` is None.
    ``signal_parameters`` go to every signal stack on ``inproc``/``local`` (e.g.
    ``EnhancedFanOut``; on ``aws`` they were chosen by ``signals deploy``). ``local_options``
    go to LocalCloud (default_concurrency, max_concurrency, prewarm, retry_backoff_s,
    esm_idle_poll_s, esm_wake_on_put, lambda_port, ttl_sweep_s, faithful_delivery);
    ``client_options`` to CloudClient (poll_interval_s). ``deploy`` replaces template
    materialization (tests). The ``aws`` transport uses the default credential chain.
    ``endpoint`` (``local`` only) attaches to a running local cloud instead of starting one:
    its stack is read from the CloudFormation there, as ``aws`` reads a deployed one.
    """
    ids = list(dict.fromkeys(signal_ids or ()))
    copts = dict(client_options or {})
    if transport == "local" and endpoint:
        with _aws(stack_name, region, signal_ids, copts, endpoint=endpoint) as s:
            yield s
    elif transport == "local":
        params = local_parameters(template, parameters or {})
        with LocalCloud(
            template,
            params,
            signal_ids=ids,
            stack_name=stack_name,
            region=region,
            workdir=workdir,
            deploy=deploy
            or template_deploy(
                template, params, stack_name, region, ids, signal_template, signal_parameters
            ),
            **dict(local_options or {}),
        ) as cloud:
            assert cloud.session is not None
            s = _session(
                cloud.session,
                cloud.names,
                "local",
                endpoints=cloud.endpoints,
                counts=cloud.api_counts,
                reset=cloud.reset_counts,
                **copts,
            )
            s.local = cloud
            s._capacity = cloud.capacity
            s.service = cloud.service
            s.deployment = cloud.stack
            try:
                yield s
            finally:
                s.close()
    elif transport == "inproc":
        params = local_parameters(template, parameters or {})
        deploy = deploy or template_deploy(
            template, params, stack_name, region, ids, signal_template, signal_parameters
        )
        with _inproc(deploy, region, workdir, copts, dict(local_options or {})) as s:
            yield s
    elif transport == "aws":
        with _aws(stack_name, region, signal_ids, copts) as s:
            yield s
    else:
        raise ValueError(f"unknown transport {transport!r}")


@contextlib.contextmanager
def _aws(
    stack_name: str,
    region: str,
    signal_ids: Sequence[str] | None,
    client_options: Mapping[str, Any],
    endpoint: str | None = None,
) -> Iterator[Session]:
    """A deployed stack (``endpoint`` None: AWS, or wherever AWS_ENDPOINT_URL_* point) or the
    stacks of a running local cloud at ``endpoint``; names from the CloudFormation outputs."""
    from .setup_errors import explained
    from .signals import controller_roles, core_outputs, require_signals, served_signals
    from .template_specs import resource_names

    endpoints = {svc: endpoint for svc in LOCAL_SERVICES} if endpoint else None
    base = EndpointSession(endpoints, region) if endpoints else boto3.Session(region_name=region)
    with explained(stack_name, region, endpoint):
        cfn = base.client("cloudformation")
        outputs = core_outputs(cfn, stack_name)
        kinesis = base.client("kinesis")
        prefix = outputs["SpatStreamPrefix"]
        if signal_ids is None:
            ids = list(served_signals(kinesis, prefix))
        else:
            ids = list(dict.fromkeys(signal_ids))
            require_signals(kinesis, stack_name, region, prefix, ids)
        roles = controller_roles(cfn, stack_name, ids)
    names = resource_names(outputs, tuple(ids), roles)
    # An attached cloud is used like a deployed stack: shared, its usage not this run's alone.
    s = _session(base, names, "aws", endpoints=endpoints, **client_options)
    try:
        yield s
    finally:
        s.close()


@contextlib.contextmanager
def _no_endpoint_variables() -> Iterator[None]:
    """inproc is moto in this process: endpoint variables the shell exports (the env.sh of a
    running `cvadvisory local up`) must not divert its clients to another cloud."""
    saved = {k: os.environ.pop(k) for k in list(os.environ) if k.startswith("AWS_ENDPOINT_URL")}
    try:
        yield
    finally:
        os.environ.update(saved)


@contextlib.contextmanager
def _inproc(
    deploy: Deploy,
    region: str,
    workdir: Path | None,
    client_options: Mapping[str, Any],
    options: Mapping[str, Any],
) -> Iterator[Session]:
    from moto import mock_aws

    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="cvadvisory-")))
        stack.enter_context(_no_endpoint_variables())
        stack.enter_context(mock_aws())
        stack.callback(speed_up_dynamodb_items())
        stack.callback(untrack_model_instances())
        stack.callback(query_one_partition())
        counter = stack.enter_context(installed(CallCounter(skip_services=("lambda",))))
        meter = stack.enter_context(installed_meter(moto_meter()))
        base = boto3.Session(  # created after the counter: its clients are counted too
            aws_access_key_id="testing",
            aws_secret_access_key="testing",
            aws_session_token="testing",
            region_name=region,
        )
        deployed = deploy(base)
        names, functions = deployed.names, deployed.functions
        sqs = base.client("sqs")
        service = LambdaService(region, sqs, deferred=True)
        for spec in functions.values():
            env = lambda_environment(spec, region, {})  # moto intercepts the AWS endpoints
            log = workdir / "logs" / f"{spec.name}.log"
            service.add(spec, InprocFunction(spec, env, region, log))
        stack.callback(service.close)
        stack.enter_context(install_invoke_hook(service))
        kinesis = base.client("kinesis")
        # reads standing in for an enhanced fan-out push: testbed calls (see localcloud.py)
        pushed = base.client("kinesis", config=Config(user_agent_extra=HARNESS_AGENT))
        by_stream: dict[str, list[KinesisMapping]] = {}
        deliveries: dict[str, Delivery] = {}
        for spec in functions.values():
            for src in spec.kinesis_sources:
                name = spec.name

                def invoke(payload: bytes, name: str = name) -> Any:
                    res = service.invoke_sync(name, payload)
                    assert res is not None
                    return res

                reader = pushed if getattr(src, "consumer_arn", None) else kinesis
                m = KinesisMapping(
                    src, name, function_arn(region, name), invoke, reader, sqs, region
                )
                by_stream.setdefault(src.stream_name, []).append(m.open())
                deliveries[src.stream_name] = Delivery.for_mapping(
                    src.stream_name, getattr(src, "consumer_arn", None)
                )

        sweeper = Sweeper(float(options.get("ttl_sweep_s", 10.0)))

        def deliver(signal_id: str) -> None:
            stream = names.signal_streams[signal_id]
            while True:  # the record, then the Event invokes it caused, until all is quiet
                work = sum(m.pump() for m in by_stream.get(stream, []))
                work += service.drain()
                if not work:
                    break
            sweeper.maybe_sweep()  # nothing runs now: handlers run one at a time, in here

        def counts() -> Counter[str]:
            out = counter.snapshot()
            out.update(service.counts)
            return out

        def reset() -> None:
            counter.reset()
            meter.reset()
            service.counts.clear()
            service.executions.clear()
            service.durations.clear()

        def modeled_delivery(signal_id: str, tick: int) -> float:
            """The mapping's poll or push delay, which inproc does not wait for: from the
            SPaT's own time (tick ms), so a study stays deterministic (delivery.py)."""
            d = deliveries.get(names.signal_streams.get(signal_id, ""))
            return d.modeled_delay_s(tick / 1000.0) if d is not None else 0.0

        s = _session(
            base,
            names,
            "inproc",
            after_put_spat=deliver,
            counts=counts,
            reset=reset,
            modeled_delivery_s=modeled_delivery,
            **client_options,
        )
        stack.callback(s.close)
        s._capacity = meter.snapshot
        s.mappings = by_stream
        s.service = service
        s.sweeper = sweeper
        s.deployment = deployed
        yield s

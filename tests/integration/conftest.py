"""moto stacks materialized from template.yaml (the core) and signal.yaml (signal J1), handler
modules loaded by file path, and a capture of the Lambda Invoke calls at the boto3 boundary (a
botocore ``before-call`` hook)."""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, cast

import boto3
import pytest
from botocore.awsrequest import AWSResponse, HTTPHeaders
from moto import mock_aws

from advisory.messages import PlatoonTask
from advisory_cloud.observability import metrics
from advisory_cloud.repositories import IntersectionRepository
from advisory_cloud.trajectories import put_trajectories
from cvadvisory.cloud.cfn import load_template
from cvadvisory.cloud.stacks import Deployment, deploy_stacks

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))

import cv_fixtures as fx  # noqa: E402

__all__ = [
    "ASSIGNER",
    "OPTIMIZER",
    "REGION",
    "ROOT",
    "STACK",
    "Cloud",
    "fx",
    "metric_total",
    "read_event",
]

REGION = "us-east-1"
STACK = "cvadvisory"
FIXTURE_BUCKET_S = 5
TEMPLATE = ROOT / "template.yaml"
SIGNAL_TEMPLATE = ROOT / "signal.yaml"


@pytest.fixture(scope="module")
def tpl() -> dict[str, Any]:
    """template.yaml (the core stack), parsed."""
    return load_template(TEMPLATE)


@pytest.fixture(scope="module")
def sig() -> dict[str, Any]:
    """signal.yaml (one signal's stack), parsed."""
    return load_template(SIGNAL_TEMPLATE)


def load_handler(function_dir: str) -> ModuleType:
    """Import functions/<dir>/app.py by file path, as the local Lambda runtime does."""
    path = ROOT / "functions" / function_dir / "app.py"
    name = f"_handler_{function_dir}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


ASSIGNER = load_handler("platoon_assigner")
OPTIMIZER = load_handler("platoon_optimizer")


@dataclass
class CapturedInvoke:
    function_name: str
    invocation_type: str
    payload: bytes

    @property
    def task(self) -> PlatoonTask:
        return PlatoonTask.model_validate_json(self.payload)


@dataclass
class InvokeCapture:
    """Answers Lambda Invoke at the boto3 boundary: records the serialized request and replies
    202, or the error that ``fail`` returns for a payload (e.g. throttling)."""

    calls: list[CapturedInvoke] = field(default_factory=list)
    fail: Callable[[PlatoonTask], str | None] | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def __call__(self, params: dict[str, Any], **_: Any) -> tuple[AWSResponse, dict[str, Any]]:
        headers = params["headers"]
        call = CapturedInvoke(
            function_name=params["url_path"].split("/")[3],
            invocation_type=headers.get("X-Amz-Invocation-Type", "RequestResponse"),
            payload=params["body"],
        )
        error = self.fail(call.task) if self.fail is not None else None
        if error is not None:
            http = AWSResponse("https://lambda", 429, HTTPHeaders(), None)
            return http, {"Error": {"Code": error, "Message": "Rate exceeded"}}
        with self._lock:
            self.calls.append(call)
        return AWSResponse("https://lambda", 202, HTTPHeaders(), None), {"StatusCode": 202}

    def tasks(self) -> list[PlatoonTask]:
        return [c.task for c in self.calls]


@dataclass
class Cloud:
    deployment: Deployment
    session: boto3.Session
    ddb: Any  # the test's own client
    handler_ddb: Any  # injected into the handlers: refuses Scan
    lam: Any
    invokes: InvokeCapture

    @property
    def stack(self) -> Deployment:
        """The core stack and its signal stacks (``.core`` is the core's DeployedStack)."""
        return self.deployment

    @property
    def assigner_env(self) -> dict[str, str]:
        return dict(self.deployment.functions["PlatoonAssigner"].environment)

    @property
    def optimizer_env(self) -> dict[str, str]:
        return dict(self.deployment.functions["PlatoonOptimizer"].environment)

    def assigner_deps(self, **env_overrides: str) -> Any:
        env = self.assigner_env | env_overrides
        return ASSIGNER.Deps.from_env(env, dynamodb=self.handler_ddb, lambda_=self.lam)

    def optimizer_deps(self) -> Any:
        return OPTIMIZER.Deps.from_env(self.optimizer_env, dynamodb=self.handler_ddb)

    def put_bsms(self, bsms: list[Any]) -> None:
        n = self.deployment.names
        put_trajectories(self.ddb, n.trajectory_table, bsms, n.tile_size_m, n.trajectory_bucket_s)

    def advisories(self) -> dict[str, dict[str, Any]]:
        """Every vehicle's newest advisory (what readers get) with its item."""
        from advisory_cloud.models import item_to_advisory

        out: dict[str, Any] = {}
        for item in self.advisory_items():
            adv = item_to_advisory(item)
            cur = out.get(adv.vehicle_id)
            if cur is None or adv.tick > cur["advisory"].tick:
                out[adv.vehicle_id] = {"advisory": adv, "item": item}
        return out

    def advisory_items(self) -> list[dict[str, Any]]:
        """All stored advisory items, every tick (a test-only Scan)."""
        items: list[dict[str, Any]] = []
        for page in self.ddb.get_paginator("scan").paginate(
            TableName=self.stack.names.advisory_table
        ):
            items.extend(page["Items"])
        return items

    def history(self, signal_id: str, tick: int) -> dict[str, Any] | None:
        """The assigner's row of a tick."""
        from advisory_cloud.models import tick_sort_key

        item: dict[str, Any] | None = self.ddb.get_item(
            TableName=self.stack.names.history_table,
            Key={"signal_id": {"S": signal_id}, "sk": {"S": tick_sort_key(tick)}},
            ConsistentRead=True,
        ).get("Item")
        return item

    def completions(self, signal_id: str, tick: int) -> dict[str, dict[str, Any]]:
        """The optimizers' completion rows of a tick, by platoon id."""
        from advisory_cloud.models import tick_sort_key

        resp = self.ddb.query(
            TableName=self.stack.names.history_table,
            KeyConditionExpression="signal_id = :s AND begins_with(sk, :p)",
            ExpressionAttributeValues={
                ":s": {"S": signal_id},
                ":p": {"S": tick_sort_key(tick) + "#"},
            },
            ConsistentRead=True,
        )
        return {it["platoon_id"]["S"]: it for it in resp["Items"]}


def _no_scan(**_: Any) -> None:
    raise AssertionError("the handlers must never Scan a table")


@pytest.fixture
def cloud(monkeypatch: pytest.MonkeyPatch) -> Iterator[Cloud]:
    for var in list(os.environ):
        if var.startswith("AWS_ENDPOINT_URL") or var == "AWS_PROFILE":
            monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "testing")
    monkeypatch.setenv("AWS_SECRET_ACCESS_KEY", "testing")
    monkeypatch.setenv("AWS_DEFAULT_REGION", REGION)
    with mock_aws():
        session = boto3.Session(region_name=REGION)
        # 5 s buckets: the fixtures' stale CV (events/, 10 s old) then sits in an older bucket
        # than the fresh ones, which the bucket tests rely on (the template default is 30 s).
        deployment = deploy_stacks(
            session,
            stack_name=STACK,
            region=REGION,
            signal_ids=["J1"],
            parameters={"TrajectoryBucketS": str(FIXTURE_BUCKET_S)},
        )
        stack = deployment.core
        ddb = session.client("dynamodb")
        handler_ddb = session.client("dynamodb")
        handler_ddb.meta.events.register("before-call.dynamodb.Scan", _no_scan)
        lam = session.client("lambda")
        capture = InvokeCapture()
        # A before-call handler that returns (http, parsed) short-circuits the HTTP request.
        lam.meta.events.register("before-call.lambda.Invoke", cast(Any, capture))
        IntersectionRepository(ddb, stack.names.intersection_table).put(
            fx.j1_map(), fx.j1_plan(), updated_at=fx.T0
        )
        metrics.clear_metrics()
        yield Cloud(
            deployment=deployment,
            session=session,
            ddb=ddb,
            handler_ddb=handler_ddb,
            lam=lam,
            invokes=capture,
        )
        metrics.clear_metrics()


def metric_total(name: str) -> float:
    """Sum of the values recorded for a metric since the fixture cleared them."""
    entry = metrics.metric_set.get(name)
    return float(sum(entry["Value"])) if entry else 0.0


def read_event(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((ROOT / "events" / name).read_text())
    return doc

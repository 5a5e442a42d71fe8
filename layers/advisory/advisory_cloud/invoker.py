"""Asynchronous platoon-optimizer invokes (Lambda ``InvocationType=Event``).

Each Invoke is a network round trip of tens of ms, so a tick's tasks are sent concurrently on a
thread pool (boto3 clients are thread-safe). Lambda queues the event and retries/expires it per
the function's EventInvokeConfig, so a 202 here is the assigner's whole obligation.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import boto3
from botocore.config import Config

from advisory.messages import PlatoonTask

if TYPE_CHECKING:
    from mypy_boto3_lambda.client import LambdaClient
else:
    LambdaClient = Any


class InvokeRejected(RuntimeError):
    """Lambda answered an Event invoke with a status other than 202."""


class OptimizerInvoker:
    def __init__(
        self, client: LambdaClient, function_name: str, executor: ThreadPoolExecutor
    ) -> None:
        self._client = client
        self._function = function_name
        self._executor = executor

    def _invoke(self, task: PlatoonTask) -> None:
        response = self._client.invoke(
            FunctionName=self._function,
            InvocationType="Event",
            Payload=task.model_dump_json().encode(),
        )
        status = response.get("StatusCode")
        if status != 202:
            raise InvokeRejected(f"optimizer invoke for {task.platoon_id} returned {status}")

    def invoke_all(self, tasks: Sequence[PlatoonTask]) -> int:
        """Invoke one optimizer per task; re-raises the first failure after all have returned."""
        if len(tasks) <= 1:
            for t in tasks:
                self._invoke(t)
            return len(tasks)
        futures = [self._executor.submit(self._invoke, t) for t in tasks]
        errors = [f.exception() for f in futures]
        for err in errors:
            if err is not None:
                raise err
        return len(tasks)


def lambda_client(region: str | None = None) -> LambdaClient:
    """Lambda client for Event invokes (202 returns fast; a long read timeout is never needed)."""
    config = Config(
        connect_timeout=2,
        read_timeout=5,
        retries={"mode": "standard", "max_attempts": 3},
        max_pool_connections=32,
    )
    return boto3.client("lambda", region_name=region, config=config)

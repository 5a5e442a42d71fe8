"""Test handler: records every Kinesis batch, fails records on demand, echoes direct invokes.

Kinesis record data is JSON: ``{"id": str, "crash": bool, "fail_times": int}``. A ``crash``
record raises (a function error); a record with ``fail_times`` n is reported in
batchItemFailures on its first n deliveries (counted in the COUNTER_TABLE).
"""

import base64
import json
import os
import time
import uuid
from typing import Any

import boto3

_ddb = boto3.client("dynamodb")
CALLS = os.environ["CALLS_TABLE"]
COUNTERS = os.environ["COUNTER_TABLE"]
COLD_START_ENV = dict(os.environ)


def _kinesis(event: dict[str, Any], context: Any) -> dict[str, Any]:
    docs = [json.loads(base64.b64decode(r["kinesis"]["data"])) for r in event["Records"]]
    _ddb.put_item(
        TableName=CALLS,
        Item={
            "call": {"S": str(uuid.uuid4())},
            "fn": {"S": context.function_name},
            "t": {"N": repr(time.time())},
            "ids": {"L": [{"S": d["id"]} for d in docs]},
            "event": {"S": json.dumps(event)},
        },
    )
    for d in docs:
        if d.get("crash"):
            raise RuntimeError(f"poison record {d['id']}")
    failures: list[dict[str, str]] = []
    for rec, d in zip(event["Records"], docs, strict=True):
        if d.get("fail_times"):
            out = _ddb.update_item(
                TableName=COUNTERS,
                Key={"id": {"S": d["id"]}},
                UpdateExpression="ADD n :one",
                ExpressionAttributeValues={":one": {"N": "1"}},
                ReturnValues="UPDATED_NEW",
            )
            if int(out["Attributes"]["n"]["N"]) <= d["fail_times"]:
                failures.append({"itemIdentifier": rec["kinesis"]["sequenceNumber"]})
    return {"batchItemFailures": failures}


def lambda_handler(event: dict[str, Any], context: Any) -> dict[str, Any]:
    if isinstance(event, dict) and "Records" in event:
        return _kinesis(event, context)
    if event.get("crash"):
        raise ValueError(f"boom {event.get('n')}")
    if event.get("sleep_s"):
        time.sleep(event["sleep_s"])
    return {
        "echo": event,
        "function_name": context.function_name,
        "memory_limit_in_mb": context.memory_limit_in_mb,
        "invoked_function_arn": context.invoked_function_arn,
        "aws_request_id": context.aws_request_id,
        "remaining_ms": context.get_remaining_time_in_millis(),
        "pid": os.getpid(),
        "env": {
            k: COLD_START_ENV.get(k)
            for k in (
                "GREETING",
                "AWS_LAMBDA_FUNCTION_NAME",
                "AWS_ENDPOINT_URL_DYNAMODB",
                "AWS_REGION",
            )
        },
    }

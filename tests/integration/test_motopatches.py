"""The local clouds' changes to moto (cloud/motopatches.py, retention.py) keep moto's answers:
a Query reading only its partition returns what moto's full-table Query returns, the server's
backend lookup per host finds the backend moto's own lookup finds, and the retention trim drops
old stream records but never the newest one (moto numbers from it)."""

from __future__ import annotations

import random
import time
from collections.abc import Iterator
from typing import Any

import boto3
import pytest
from moto import mock_aws

from cvadvisory.cloud.motopatches import memoize_backend_dispatch, query_one_partition
from cvadvisory.cloud.retention import trim

REGION = "us-east-1"


@pytest.fixture
def ddb() -> Iterator[Any]:
    with mock_aws():
        session = boto3.Session(
            region_name=REGION, aws_access_key_id="x", aws_secret_access_key="y"
        )
        client = session.client("dynamodb")
        client.create_table(
            TableName="t",
            BillingMode="PAY_PER_REQUEST",
            AttributeDefinitions=[
                {"AttributeName": "vehicle_id", "AttributeType": "S"},
                {"AttributeName": "tick", "AttributeType": "N"},
                {"AttributeName": "tb", "AttributeType": "S"},
            ],
            KeySchema=[
                {"AttributeName": "vehicle_id", "KeyType": "HASH"},
                {"AttributeName": "tick", "KeyType": "RANGE"},
            ],
            GlobalSecondaryIndexes=[
                {
                    "IndexName": "ByTile",
                    "KeySchema": [
                        {"AttributeName": "tb", "KeyType": "HASH"},
                        {"AttributeName": "vehicle_id", "KeyType": "RANGE"},
                    ],
                    "Projection": {"ProjectionType": "KEYS_ONLY"},
                }
            ],
        )
        rng = random.Random(7)
        for _i in range(300):
            item = {
                "vehicle_id": {"S": f"v{rng.randrange(40)}"},
                "tick": {"N": str(rng.randrange(1000))},
                "x": {"N": str(rng.random())},
            }
            if rng.random() < 0.8:  # some items are not in the index at all
                item["tb"] = {"S": f"T{rng.randrange(6)}"}
            client.put_item(TableName="t", Item=item)
        yield client


QUERIES: list[dict[str, Any]] = [
    {"KeyConditionExpression": "vehicle_id = :v", "ExpressionAttributeValues": {":v": {"S": "v3"}}},
    {
        "KeyConditionExpression": "vehicle_id = :v AND tick BETWEEN :a AND :b",
        "ExpressionAttributeValues": {":v": {"S": "v5"}, ":a": {"N": "100"}, ":b": {"N": "700"}},
        "ScanIndexForward": False,
    },
    {
        "KeyConditionExpression": "vehicle_id = :v",
        "ExpressionAttributeValues": {":v": {"S": "v9"}},
        "ScanIndexForward": False,
        "Limit": 1,
    },
    {
        "IndexName": "ByTile",
        "KeyConditionExpression": "tb = :t",
        "ExpressionAttributeValues": {":t": {"S": "T2"}},
    },
    {
        "IndexName": "ByTile",
        "KeyConditionExpression": "tb = :t AND vehicle_id > :v",
        "ExpressionAttributeValues": {":t": {"S": "T4"}, ":v": {"S": "v2"}},
        "Limit": 3,
    },
    {
        "IndexName": "ByTile",
        "KeyConditionExpression": "tb = :t",
        "ExpressionAttributeValues": {":t": {"S": "nope"}},
    },
]


def _all_pages(client: Any, query: dict[str, Any]) -> list[list[dict[str, Any]]]:
    pages, kwargs = [], dict(query)
    while True:
        resp = client.query(TableName="t", **kwargs)
        pages.append(resp["Items"])
        if "LastEvaluatedKey" not in resp or len(pages) > 50:
            return pages
        kwargs["ExclusiveStartKey"] = resp["LastEvaluatedKey"]


@pytest.mark.parametrize("query", QUERIES)
def test_query_one_partition_answers_like_moto(ddb: Any, query: dict[str, Any]) -> None:
    expected = _all_pages(ddb, query)
    undo = query_one_partition()
    try:
        got = _all_pages(ddb, query)
    finally:
        undo()
    assert got == expected
    assert _all_pages(ddb, query) == expected  # undone


def test_retention_trims_old_records_and_keeps_the_newest() -> None:
    with mock_aws():
        kinesis = boto3.client(
            "kinesis", region_name=REGION, aws_access_key_id="x", aws_secret_access_key="y"
        )
        kinesis.create_stream(StreamName="s", ShardCount=1)
        for i in range(5):
            kinesis.put_record(StreamName="s", Data=f"r{i}".encode(), PartitionKey="k")
        it = kinesis.get_shard_iterator(
            StreamName="s", ShardId="shardId-000000000000", ShardIteratorType="LATEST"
        )["ShardIterator"]
        assert trim(retention_s=60.0)["records"] == 0  # nothing old yet
        dropped = trim(retention_s=60.0, now=time.time() + 3600.0)
        assert dropped["records"] == 4 and dropped["datums"] == 10  # moto's 2 datums per put
        kinesis.put_record(StreamName="s", Data=b"next", PartitionKey="k")
        got = kinesis.get_records(ShardIterator=it)["Records"]
        assert [r["Data"] for r in got] == [b"next"]  # numbering continued after the trim


# Hosts as the server sees them: moto's service names, inferred AWS hosts of every service
# the template and the testbed call, and one no backend serves.
HOSTS = [
    None,
    "moto_api",
    "dynamodb",
    "s3",
    *(
        f"{svc}.{REGION}.amazonaws.com"
        for svc in ("dynamodb", "kinesis", "lambda", "sts", "sqs", "logs", "cognito-identity")
    ),
    "cloudformation.us-west-2.amazonaws.com",
    "iam.amazonaws.com",
    "no-such-service.example.org",
]


def test_backend_lookup_per_host_finds_what_moto_finds(monkeypatch: pytest.MonkeyPatch) -> None:
    from moto import backends
    from moto.moto_server.werkzeug_app import DomainDispatcherApplication, create_backend_app

    app = DomainDispatcherApplication(create_backend_app)
    expected = [app.get_backend_for_host(h) for h in HOSTS]
    assert expected[HOSTS.index(f"dynamodb.{REGION}.amazonaws.com")] == "dynamodb"
    listings = 0
    listing = backends.list_of_moto_modules

    def counted() -> Any:
        nonlocal listings
        listings += 1
        return listing()

    monkeypatch.setattr(backends, "list_of_moto_modules", counted)
    undo = memoize_backend_dispatch()
    try:
        assert [app.get_backend_for_host(h) for h in HOSTS] == expected
        first = listings
        assert [app.get_backend_for_host(h) for h in HOSTS * 3] == expected * 3
        assert listings == first  # the package directory is listed once per host, not per request
    finally:
        undo()
    assert [app.get_backend_for_host(h) for h in HOSTS] == expected
    assert listings > first  # undone: moto lists it again

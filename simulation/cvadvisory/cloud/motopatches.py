"""The changes the local clouds make to moto (docs/ARCHITECTURE.md, "moto in the local cloud"):
a fast serializer for DynamoDB results, Queries that look only at their partition, and no
tracking of per-request model objects; and, for tests that enforce IAM, the resources each
request acts on (docs/SECURITY.md); and, in the moto server, a backend lookup per host instead
of per request. Each returns an undo function; the moto server applies all but the IAM one at
start, ``inproc`` the first three per session."""

from __future__ import annotations

import base64
import json
import threading
from collections.abc import Callable
from datetime import datetime
from typing import Any


def _json_default(obj: Any) -> Any:
    if isinstance(obj, bytes | bytearray):
        return base64.b64encode(obj).decode()
    if isinstance(obj, datetime):
        return obj.timestamp()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


def speed_up_dynamodb_items() -> Callable[[], None]:
    """Serialize moto's item-carrying DynamoDB results with json.dumps.

    moto 5.2 walks botocore's shape model for every attribute value it returns: a Query of 150
    compact trajectory items (5 attributes) costs ~90 ms with it, ~13 ms without. A DynamoDB
    JSON 1.0 success body *is* the result dict (AttributeValues are already in wire form; B
    values are bytes -> base64, timestamps -> epoch seconds), so we emit it directly. Errors
    keep moto's own serializer.
    """
    from moto.dynamodb import responses

    original = responses.DynamoResult.execute_result

    def execute_result(self: Any, context: Any) -> Any:
        if isinstance(self.result, BaseException):
            return original(self, context)
        body = json.dumps(self.result, default=_json_default, separators=(",", ":"))
        return 200, {"Content-Type": "application/x-amz-json-1.0"}, body

    responses.DynamoResult.execute_result = execute_result  # type: ignore[method-assign]

    def undo() -> None:
        responses.DynamoResult.execute_result = original  # type: ignore[method-assign]

    return undo


class _Untracked(list[Any]):
    """An ``instances_tracked`` list that keeps nothing."""

    def append(self, _obj: Any) -> None:
        pass


def untrack_model_instances() -> Callable[[], None]:
    """Stop moto from keeping every DynamoDB item and Kinesis record it ever created alive.

    moto's ``BaseModel.__new__`` appends each model object to its class's ``instances_tracked``
    list (read only by moto's /moto-api dashboard and reset), so an overwritten trajectory item
    or a TTL-deleted advisory is never freed: measured on the local cloud, 3 signals x 50 CVs
    grew the server by 0.5 MB/s with the TTL sweeper deleting everything expired. The
    per-request models stop being tracked; tables, streams and queues still are.
    """
    from moto.cloudwatch.models import MetricAggregatedDatum, MetricDatum
    from moto.dynamodb.models.dynamo_type import Item
    from moto.dynamodb.models.table import StreamRecord
    from moto.kinesis.models import Record

    # CloudWatch datums: moto's Kinesis PutRecord emits two per record (retention.py trims them)
    classes: list[Any] = [Item, StreamRecord, Record, MetricDatum, MetricAggregatedDatum]
    saved = [c.instances_tracked for c in classes]
    for c in classes:
        c.instances_tracked = _Untracked()

    def undo() -> None:
        for c, old in zip(classes, saved, strict=True):
            c.instances_tracked = old

    return undo


def query_one_partition() -> Callable[[], None]:
    """Make a Query read only the items of its partition instead of the whole table.

    moto 5.2's ``Table.query`` starts from ``all_items()``, which lists *and sorts* every item
    of the table, then keeps those matching the partition key: each Query costs O(n log n) in
    the table size (a GSI Query of 50 trajectory items in a table of 2000 costs ~45 ms), so on
    the local cloud a signal's tick grows with every other signal's vehicles. For a Query with
    a single partition-key equality (on the table or on an index), ``all_items`` returns only
    the items carrying that key value, in the same order; moto's own code does the rest, so
    results, pagination and projections are unchanged (tests/integration/test_motopatches.py).
    """
    from moto.dynamodb.models.table import Table

    original_query = Table.query
    original_all_items = Table.all_items
    local = threading.local()

    def query(self: Any, hash_key: Any, *args: Any, **kwargs: Any) -> Any:
        index_name = kwargs.get("index_name", args[6] if len(args) > 6 else None)
        conditions = kwargs.get("hash_key_conditions") or []
        key: tuple[str, Any] | None = None
        if index_name:
            if len(conditions) == 1:
                key = (str(conditions[0][0]), conditions[0][1])
        elif hash_key is not None and not conditions[1:]:
            key = (str(self.hash_key_attr), hash_key)
        if key is None:
            return original_query(self, hash_key, *args, **kwargs)
        local.key = (self, *key)
        try:
            return original_query(self, hash_key, *args, **kwargs)
        finally:
            local.key = None

    def all_items(self: Any) -> Any:
        key = getattr(local, "key", None)
        if key is None or key[0] is not self:
            return original_all_items(self)
        _, attr, value = key
        if attr == self.hash_key_attr:
            entry = self.items.get(value)
            found = (
                [] if entry is None else (list(entry.values()) if self.range_key_attr else [entry])
            )
        else:
            found = []
            for entry in self.items.values():
                for item in entry.values() if self.range_key_attr else (entry,):
                    v = item.attrs.get(attr)
                    if v is not None and v.type == value.type and v.value == value.value:
                        found.append(item)
        return sorted(found, key=lambda x: (x.hash_key, x.range_key) if x.range_key else x.hash_key)

    Table.query = query  # type: ignore[method-assign]
    Table.all_items = all_items  # type: ignore[method-assign]

    def undo() -> None:
        Table.query = original_query  # type: ignore[method-assign]
        Table.all_items = original_all_items  # type: ignore[method-assign]

    return undo


def memoize_backend_dispatch() -> Callable[[], None]:
    """Resolve each request's backend once per host instead of on every request.

    moto 5.2's server dispatcher (``DomainDispatcherApplication.get_application``) looks up the
    backend under one process-wide lock, and the lookup lists moto's package directory (an
    ``isdir`` per service) and tries every service's URL patterns: ~1 ms per request, serialized.
    With ~300 CVs each uploading and reading once a second that lock alone is the server's
    ceiling (py-spy: 40 % of its threads' time waiting on it). The answer depends only on the
    host string, whose patterns and module list never change while the server runs, so one
    cache per host gives the same backend (tests/integration/test_motopatches.py).
    """
    from moto.moto_server.werkzeug_app import DomainDispatcherApplication

    original = DomainDispatcherApplication.get_backend_for_host
    cache: dict[tuple[int, str | None], Any] = {}

    def get_backend_for_host(self: Any, host: str | None) -> Any:
        key = (id(self), host)
        try:
            return cache[key]
        except KeyError:
            backend = cache[key] = original(self, host)
            return backend

    DomainDispatcherApplication.get_backend_for_host = get_backend_for_host  # type: ignore[method-assign]

    def undo() -> None:
        DomainDispatcherApplication.get_backend_for_host = original  # type: ignore[method-assign]
        cache.clear()

    return undo


def _dynamodb_resources(region: str, account: str, body: dict[str, Any]) -> list[str]:
    table = f"arn:aws:dynamodb:{region}:{account}:table/"

    def arn(name: str, index: str | None = None) -> str:
        base = name if name.startswith("arn:") else table + name
        return f"{base}/index/{index}" if index else base

    if "TableName" in body:
        return [arn(str(body["TableName"]), body.get("IndexName"))]
    if "RequestItems" in body:  # BatchGetItem / BatchWriteItem: every table they touch
        return [arn(str(name)) for name in body["RequestItems"]]
    if "TransactItems" in body:
        return [
            arn(str(inner["TableName"]))
            for entry in body["TransactItems"]
            for inner in entry.values()
            if isinstance(inner, dict) and "TableName" in inner
        ]
    return ["*"]


def _kinesis_resources(region: str, account: str, body: dict[str, Any]) -> list[str]:
    if body.get("ConsumerARN"):
        return [str(body["ConsumerARN"])]
    if body.get("StreamARN"):
        return [str(body["StreamARN"])]
    if body.get("StreamName"):
        return [f"arn:aws:kinesis:{region}:{account}:stream/{body['StreamName']}"]
    return ["*"]


def _cognito_resources(region: str, account: str, body: dict[str, Any]) -> list[str]:
    pool = body.get("IdentityPoolId")
    if pool:
        return [f"arn:aws:cognito-identity:{region}:{account}:identitypool/{pool}"]
    return ["*"]


def authorize_resources() -> Callable[[], None]:
    """Let moto's IAM enforcement see the resources of DynamoDB, Kinesis and Cognito identity
    requests (for tests that enable it; the local clouds do not enforce IAM).

    Their moto handlers name no resource, so moto authorizes every request against ``"*"``: a
    statement scoped to a table, a stream or an identity pool never matches, and a least-privilege
    role is denied everything. This gives each request the ARNs AWS authorizes it on: the table
    (``.../index/<name>`` for an index Query or Scan) and every table of a batch or transaction,
    the stream (or consumer), the identity pool, each checked like moto checks any resource.
    moto still does not evaluate condition keys such as ``dynamodb:LeadingKeys`` (docs/SECURITY.md
    says which tests cover those).
    """
    import json

    from moto.cognitoidentity.responses import CognitoIdentityResponse
    from moto.dynamodb.responses import DynamoHandler
    from moto.kinesis.responses import KinesisResponse

    resolvers: dict[type, Callable[[str, str, dict[str, Any]], list[str]]] = {
        DynamoHandler: _dynamodb_resources,
        KinesisResponse: _kinesis_resources,
        CognitoIdentityResponse: _cognito_resources,
    }
    name = "_authenticate_and_authorize_normal_action"
    for cls in resolvers:
        if name in cls.__dict__:
            raise RuntimeError(f"moto's {cls.__name__} authorizes by itself now: drop this patch")

    def patched(resolve: Callable[[str, str, dict[str, Any]], list[str]]) -> Any:
        def authorize(self: Any, resource: str = "*") -> None:
            try:
                body = json.loads(self.raw_body or b"{}")
            except ValueError:
                body = {}
            base = super(type(self), self)
            for arn in resolve(self.region, self.current_account, body):
                getattr(base, name)(arn)

        return authorize

    for cls, resolve in resolvers.items():
        setattr(cls, name, patched(resolve))

    def undo() -> None:
        for cls in resolvers:
            delattr(cls, name)

    return undo

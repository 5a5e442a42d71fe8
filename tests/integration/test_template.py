"""template.yaml: its contract (outputs, parameters, policies) and its materialization on moto."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import boto3
import pytest
from conftest import REGION, ROOT, STACK, Cloud
from moto import mock_aws

from advisory.messages import AdvisoryParams
from advisory_cloud.settings import Settings
from cvadvisory.cloud.template import (
    TemplateError,
    load_template,
    materialize,
    resource_names,
)

TEMPLATE = ROOT / "template.yaml"

CONTRACT_OUTPUTS = {
    "TrajectoryTableName",
    "AdvisoryTableName",
    "SignalHistoryTableName",
    "IntersectionTableName",
    "PlatoonAssignerName",
    "PlatoonOptimizerName",
    "SpatFailureQueueUrl",
    "OptimizerFailureQueueUrl",
    "TileSizeM",
    "SignalStreams",
}
CONTRACT_ENV = {
    "TRAJECTORY_TABLE",
    "ADVISORY_TABLE",
    "HISTORY_TABLE",
    "INTERSECTION_TABLE",
    "TILE_SIZE_M",
    "HISTORY_TTL_S",
    "A_ACC",
    "A_BRK",
    "TIME_GAP_S",
    "STANDSTILL_GAP_M",
    "LEADER_MIN_OFFSET_MPS",
    "DT_S",
    "MAX_BSM_AGE_S",
    "ADVISORY_VALIDITY_S",
    "MAX_PLATOON_SIZE",
    "PLATOON_SPLIT_HEADWAY_S",
    "DISCHARGE_HEADWAY_S",
    "MAX_GREEN_WINDOWS",
}


@pytest.fixture(scope="module")
def tpl() -> dict[str, Any]:
    return load_template(TEMPLATE)


def test_short_form_tags_become_long_form(tpl: dict[str, Any]) -> None:
    env = tpl["Globals"]["Function"]["Environment"]["Variables"]
    assert env["TRAJECTORY_TABLE"] == {"Ref": "TrajectoryTable"}
    assert tpl["AWSTemplateFormatVersion"] == "2010-09-09"  # not a date
    events = tpl["Resources"]["PlatoonAssigner"]["Properties"]["Events"]
    assert events["Signal1Spat"]["Properties"]["Stream"] == {"Fn::GetAtt": ["Stream1", "Arn"]}
    reserved = tpl["Resources"]["PlatoonOptimizer"]["Properties"]["ReservedConcurrentExecutions"]
    assert reserved["Fn::If"][0] == "HasOptimizerReservedConcurrency"
    assert tpl["Outputs"]["SignalStreams"]["Value"]["Fn::Sub"].startswith("${Signal1Id}=")


def test_template_shape(tpl: dict[str, Any]) -> None:
    assert tpl["Transform"] == "AWS::Serverless-2016-10-31"
    fn_globals = tpl["Globals"]["Function"]
    assert fn_globals["Runtime"] == "python3.12" and fn_globals["Architectures"] == ["x86_64"]
    res = tpl["Resources"]
    layer = res["AdvisoryLayer"]
    assert layer["Metadata"]["BuildMethod"] == "python3.12"
    assert layer["Properties"]["ContentUri"] == "layers/advisory/"
    assert (ROOT / "layers/advisory/requirements.txt").is_file()
    for lid, code in (
        ("PlatoonAssigner", "platoon_assigner"),
        ("PlatoonOptimizer", "platoon_optimizer"),
    ):
        props = res[lid]["Properties"]
        assert props["Handler"] == "app.lambda_handler"
        assert props["CodeUri"] == f"functions/{code}/"
    tables = {k: v for k, v in res.items() if v["Type"] == "AWS::DynamoDB::Table"}
    assert set(tables) == {
        "TrajectoryTable",
        "AdvisoryTable",
        "SignalHistoryTable",
        "IntersectionTable",
    }
    for lid, t in tables.items():
        p = t["Properties"]
        assert p["BillingMode"] == "PAY_PER_REQUEST" and p["SSESpecification"]["SSEEnabled"] is True
        has_ttl = "TimeToLiveSpecification" in p
        assert has_ttl == (lid != "IntersectionTable")
    streams = {k: v for k, v in res.items() if v["Type"] == "AWS::Kinesis::Stream"}
    assert set(streams) == {"Stream1", "Stream2", "Stream3"}
    for s in streams.values():
        assert s["Properties"]["ShardCount"] == 1
        assert s["Properties"]["StreamEncryption"] == {
            "EncryptionType": "KMS",
            "KeyId": "alias/aws/kinesis",
        }
    assert "Fn::ForEach" not in str(res)


def test_tunable_parameter_defaults_are_the_core_defaults(tpl: dict[str, Any]) -> None:
    """The template's defaults, as the functions receive them, give AdvisoryParams()."""
    params = tpl["Parameters"]
    assert [params[f"Signal{i}Id"]["Default"] for i in (1, 2, 3)] == ["J1", "J2", "J3"]
    assert params["SpeedLimitMps"]["Default"] == pytest.approx(35 * 0.44704)
    assert params["TileSizeM"]["Default"] == 500
    assert params["OptimizerReservedConcurrency"]["Default"] == 0
    env = {
        k: str(params[v["Ref"]]["Default"])
        for k, v in tpl["Globals"]["Function"]["Environment"]["Variables"].items()
        if isinstance(v, dict) and v.get("Ref") in params
    }
    env |= {"TRAJECTORY_TABLE": "t", "ADVISORY_TABLE": "a", "HISTORY_TABLE": "h"}
    env |= {"INTERSECTION_TABLE": "i"}
    assert Settings.from_env(env).advisory_params() == AdvisoryParams()


def test_policies_are_scoped_sam_templates(tpl: dict[str, Any]) -> None:
    allowed = {
        "DynamoDBReadPolicy": "TableName",
        "DynamoDBWritePolicy": "TableName",
        "DynamoDBCrudPolicy": "TableName",
        "LambdaInvokePolicy": "FunctionName",
        "SQSSendMessagePolicy": "QueueName",
        "KinesisStreamReadPolicy": "StreamName",
    }
    for lid in ("PlatoonAssigner", "PlatoonOptimizer"):
        for policy in tpl["Resources"][lid]["Properties"]["Policies"]:
            assert isinstance(policy, dict) and len(policy) == 1, policy
            ((name, args),) = policy.items()
            assert name in allowed, f"{lid}: {name} is not a scoped policy template"
            target = args[allowed[name]]
            assert isinstance(target, dict) and ("Ref" in target or "Fn::GetAtt" in target)
            assert "*" not in str(target)
    assigner = tpl["Resources"]["PlatoonAssigner"]["Properties"]["Policies"]
    assert {"LambdaInvokePolicy": {"FunctionName": {"Ref": "PlatoonOptimizer"}}} in assigner


def test_materialize_creates_the_resources_as_declared(cloud: Cloud) -> None:
    names = cloud.stack.names
    ddb = cloud.ddb
    keys = {
        names.trajectory_table: [("tile", "HASH"), ("vehicle_id", "RANGE")],
        names.advisory_table: [("vehicle_id", "HASH"), ("tick", "RANGE")],
        names.history_table: [("signal_id", "HASH"), ("sk", "RANGE")],
        names.intersection_table: [("signal_id", "HASH")],
    }
    for table, schema in keys.items():
        desc = ddb.describe_table(TableName=table)["Table"]
        assert [(k["AttributeName"], k["KeyType"]) for k in desc["KeySchema"]] == schema
        assert desc["BillingModeSummary"]["BillingMode"] == "PAY_PER_REQUEST"
        assert desc["SSEDescription"]["Status"] == "ENABLED"
        ttl = ddb.describe_time_to_live(TableName=table)["TimeToLiveDescription"]
        if table == names.intersection_table:
            assert ttl["TimeToLiveStatus"] == "DISABLED"
        else:
            assert ttl == {"TimeToLiveStatus": "ENABLED", "AttributeName": "ttl"}
    assert table.startswith(f"{STACK}-")
    kinesis = cloud.session.client("kinesis")
    assert set(names.signal_streams) == {"J1", "J2", "J3"}
    for stream in names.signal_streams.values():
        summary = kinesis.describe_stream_summary(StreamName=stream)["StreamDescriptionSummary"]
        assert summary["EncryptionType"] == "KMS" and summary["KeyId"] == "alias/aws/kinesis"
        assert summary["OpenShardCount"] == 1
    sqs = cloud.session.client("sqs")
    for url in (names.spat_failure_queue_url, names.optimizer_failure_queue_url):
        attrs = sqs.get_queue_attributes(QueueUrl=url, AttributeNames=["All"])["Attributes"]
        assert attrs["MessageRetentionPeriod"] == "1209600"
    outputs = set(cloud.stack.outputs)
    assert outputs >= CONTRACT_OUTPUTS
    assert outputs - CONTRACT_OUTPUTS == {"Stream1Name", "Stream2Name", "Stream3Name"}
    assert names == resource_names(cloud.stack.outputs)


def test_function_specs_are_complete(cloud: Cloud) -> None:
    names = cloud.stack.names
    fns = cloud.stack.functions
    assert set(fns) == {"PlatoonAssigner", "PlatoonOptimizer"}
    assigner, optimizer = fns["PlatoonAssigner"], fns["PlatoonOptimizer"]
    assert assigner.name == names.assigner_function and optimizer.name == names.optimizer_function
    for spec in (assigner, optimizer):
        assert spec.handler == "app.lambda_handler" and spec.runtime == "python3.12"
        assert spec.module_path.is_file() and spec.code_dir.is_absolute()
        assert spec.timeout_s == 10 and spec.memory_mb == 1024
        assert set(spec.environment) >= CONTRACT_ENV
        assert spec.environment["TRAJECTORY_TABLE"] == names.trajectory_table
        assert all(isinstance(v, str) for v in spec.environment.values())
    assert assigner.environment["OPTIMIZER_FUNCTION"] == names.optimizer_function
    assert "OPTIMIZER_FUNCTION" not in optimizer.environment
    assert assigner.environment["POWERTOOLS_SERVICE_NAME"] == "platoon-assigner"
    assert optimizer.reserved_concurrency is None  # parameter 0 -> AWS::NoValue

    eic = optimizer.event_invoke_config
    assert eic is not None and assigner.event_invoke_config is None
    assert (eic.max_retry_attempts, eic.max_event_age_s) == (1, 60)
    assert eic.on_failure_queue_url == names.optimizer_failure_queue_url

    assert optimizer.kinesis_sources == ()
    by_stream = {s.stream_name: s for s in assigner.kinesis_sources}
    assert set(by_stream) == set(names.signal_streams.values())
    for src in assigner.kinesis_sources:
        assert src.stream_arn.endswith(f":stream/{src.stream_name}")
        assert (src.batch_size, src.max_batching_window_s, src.starting_position) == (
            10,
            0,
            "LATEST",
        )
        assert src.report_batch_item_failures and src.bisect_on_error
        assert (src.max_retry_attempts, src.max_record_age_s) == (2, 60)
        assert src.on_failure_queue_url == names.spat_failure_queue_url


def _session() -> boto3.Session:
    return boto3.Session(
        region_name=REGION, aws_access_key_id="testing", aws_secret_access_key="testing"
    )


def test_parameters_flow_into_names_specs_and_conditions(tpl: dict[str, Any]) -> None:
    with mock_aws():
        stack = materialize(
            tpl,
            {"Signal2Id": "Main_and_2nd", "OptimizerReservedConcurrency": "7", "TileSizeM": "250"},
            "other",
            REGION,
            _session(),
        )
    assert stack.names.signal_streams["Main_and_2nd"] == "other-Stream2"
    assert stack.names.tile_size_m == 250.0
    assert stack.functions["PlatoonOptimizer"].reserved_concurrency == 7
    assert stack.functions["PlatoonAssigner"].environment["TILE_SIZE_M"] == "250"
    assert stack.parameters["Signal1Id"] == "J1"


def test_parameter_validation(tpl: dict[str, Any]) -> None:
    with mock_aws():
        with pytest.raises(TemplateError, match="unknown parameters"):
            materialize(tpl, {"Nope": "1"}, "s", REGION, _session())
        with pytest.raises(TemplateError, match="not in"):
            materialize(tpl, {"LogLevel": "LOUD"}, "s", REGION, _session())
        with pytest.raises(TemplateError, match="MinValue"):
            materialize(tpl, {"TileSizeM": "1"}, "s", REGION, _session())


def test_intrinsics_on_a_synthetic_template(tmp_path: Path) -> None:
    (tmp_path / "fn").mkdir()
    (tmp_path / "t.yaml").write_text(
        """
AWSTemplateFormatVersion: "2010-09-09"
Parameters:
  Env: {Type: String, Default: prod}
  Csv: {Type: String, Default: "a,b,c"}
Conditions:
  IsProd: !Equals [!Ref Env, prod]
  NotProd: !Not [!Condition IsProd]
  Both: !And [!Condition IsProd, !Or [!Condition NotProd, !Equals ["x", "x"]]]
Resources:
  Q:
    Type: AWS::SQS::Queue
    Properties:
      QueueName: !Sub "${AWS::StackName}-${Env}-q"
  Skipped:
    Type: AWS::SQS::Queue
    Condition: NotProd
  T:
    Type: AWS::DynamoDB::Table
    Properties:
      TableName: !Join ["-", [!Select [1, !Split [",", !Ref Csv]], !GetAtt Q.QueueName]]
      BillingMode: PAY_PER_REQUEST
      AttributeDefinitions: [{AttributeName: k, AttributeType: S}]
      KeySchema: [{AttributeName: k, KeyType: HASH}]
  F:
    Type: AWS::Serverless::Function
    Properties:
      CodeUri: fn/
      Handler: app.handler
      Runtime: python3.12
      Environment:
        Variables:
          A: !If [IsProd, !Ref T, !Ref AWS::NoValue]
          B: !If [NotProd, "x", !Ref AWS::NoValue]
          C: !Sub ["${X}:${!Literal}:${AWS::Region}", {X: !GetAtt T.Arn}]
          D: !If [Both, yes-both, no]
Outputs:
  QueueUrl: {Value: !Ref Q}
"""
    )
    with mock_aws():
        stack = materialize(load_template(tmp_path / "t.yaml"), {}, "syn", REGION, _session())
        assert boto3.client("sqs", region_name=REGION).list_queues()["QueueUrls"] == [
            stack.outputs["QueueUrl"]
        ]
    env = stack.functions["F"].environment
    assert env["A"] == "b-syn-prod-q"
    assert "B" not in env
    assert (
        env["C"]
        == f"arn:aws:dynamodb:{REGION}:123456789012:table/b-syn-prod-q:${{Literal}}:{REGION}"
    )
    assert env["D"] == "yes-both"
    assert stack.functions["F"].code_dir == (tmp_path / "fn").resolve()
    assert stack.functions["F"].timeout_s == 3 and stack.functions["F"].kinesis_sources == ()

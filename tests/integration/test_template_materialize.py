"""template.yaml and signal.yaml materialized on moto: the resources, function specs and
stacks they declare, their parameters' validation, and the intrinsics the materializer resolves."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import boto3
import pytest
from conftest import REGION, STACK, Cloud
from moto import mock_aws
from template_contract import CONTRACT_ENV, EXPECTED_OUTPUTS, EXPORTS, signal_role

from advisory_cloud.naming import stream_name
from cvadvisory.cloud.cfn import TemplateError, load_template
from cvadvisory.cloud.stacks import deploy_stacks
from cvadvisory.cloud.template import materialize
from cvadvisory.cloud.template_specs import CONTRACT_OUTPUTS, resource_names


def test_materialize_creates_the_resources_as_declared(cloud: Cloud) -> None:
    names = cloud.stack.names
    ddb = cloud.ddb
    keys = {
        names.trajectory_table: [("vehicle_id", "HASH")],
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
        if table in (names.intersection_table, names.trajectory_table):
            assert ttl["TimeToLiveStatus"] == "DISABLED"
        else:
            assert ttl == {"TimeToLiveStatus": "ENABLED", "AttributeName": "ttl"}
    assert table.startswith(f"{STACK}-")
    (gsi,) = ddb.describe_table(TableName=names.trajectory_table)["Table"]["GlobalSecondaryIndexes"]
    assert gsi["IndexName"] == "NearbyIndex"
    kinesis = cloud.session.client("kinesis")
    assert names.signal_streams == {"J1": f"{STACK}-spat-J1"}
    assert names.spat_stream_prefix == f"{STACK}-spat-" and names.trajectory_bucket_s == 5.0
    summary = kinesis.describe_stream_summary(StreamName="cvadvisory-spat-J1")[
        "StreamDescriptionSummary"
    ]
    assert summary["EncryptionType"] == "KMS" and summary["KeyId"] == "alias/aws/kinesis"
    assert summary["OpenShardCount"] == 1
    tags = kinesis.list_tags_for_stream(StreamName="cvadvisory-spat-J1")["Tags"]
    assert {"Key": "signal_id", "Value": "J1"} in tags
    sqs = cloud.session.client("sqs")
    for url in (names.spat_failure_queue_url, names.optimizer_failure_queue_url):
        attrs = sqs.get_queue_attributes(QueueUrl=url, AttributeNames=["All"])["Attributes"]
        assert attrs["MessageRetentionPeriod"] == "1209600"
    core = cloud.stack.core
    assert set(CONTRACT_OUTPUTS) == EXPECTED_OUTPUTS
    assert set(core.outputs) - EXPECTED_OUTPUTS == {"PlatoonAssignerArn", "SpatFailureQueueArn"}
    assert names.vehicle_role_arn == f"arn:aws:iam::123456789012:role/{STACK}-VehicleRole"
    assert names.signal_controller_roles == {"J1": signal_role("J1")}
    assert core.exports == {f"{STACK}-{e}": core.outputs[o] for o, e in EXPORTS.items()}
    assert names == resource_names(core.outputs, ("J1",), {"J1": signal_role("J1")})
    signal = cloud.stack.signals["J1"]
    assert signal.stack_name == f"{STACK}-signal-J1"
    assert signal.outputs["StreamName"] == "cvadvisory-spat-J1"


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
    assert assigner.environment["SPAT_STREAM_PREFIX"] == names.spat_stream_prefix
    assert "OPTIMIZER_FUNCTION" not in optimizer.environment
    assert assigner.environment["POWERTOOLS_SERVICE_NAME"] == "platoon-assigner"
    assert optimizer.reserved_concurrency is None  # parameter 0 -> AWS::NoValue

    eic = optimizer.event_invoke_config
    assert eic is not None and assigner.event_invoke_config is None
    assert (eic.max_retry_attempts, eic.max_event_age_s) == (1, 60)
    assert eic.on_failure_queue_url == names.optimizer_failure_queue_url

    assert optimizer.kinesis_sources == ()
    (src,) = assigner.kinesis_sources  # from the J1 signal stack's mapping
    assert src.stream_name == names.signal_streams["J1"]
    assert src.stream_arn.endswith(f":stream/{src.stream_name}")
    assert (src.batch_size, src.max_batching_window_s, src.starting_position) == (10, 0, "LATEST")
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
            {"OptimizerReservedConcurrency": "7", "TileSizeM": "250", "TrajectoryBucketS": "3"},
            "other",
            REGION,
            _session(),
        )
    assert stack.names.tile_size_m == 250.0 and stack.names.trajectory_bucket_s == 3.0
    assert stack.names.spat_stream_prefix == "other-spat-"
    assert stack.functions["PlatoonOptimizer"].reserved_concurrency == 7
    env = stack.functions["PlatoonAssigner"].environment
    assert env["TILE_SIZE_M"] == "250" and env["TRAJECTORY_BUCKET_S"] == "3"
    assert env["SPAT_STREAM_PREFIX"] == "other-spat-"


def test_any_signal_ids_become_signal_stacks() -> None:
    """Ids that are not stream-name safe are encoded; each id is one stack with one stream and
    one mapping to the shared assigner; the 128-character limit is checked up front."""
    ids = ["J1", "cluster_12_34", "gneJ5#2", "K 3", "Ü"]
    with mock_aws():
        session = _session()
        dep = deploy_stacks(session, stack_name="corr", region=REGION, signal_ids=[*ids, "J1"])
        streams = set(session.client("kinesis").list_streams()["StreamNames"])
        with pytest.raises(ValueError, match="128"):
            deploy_stacks(session, stack_name="other", region=REGION, signal_ids=["x" * 120])
    assert list(dep.signals) == ids
    assert dep.names.signal_streams == {sid: stream_name("corr-spat-", sid) for sid in ids}
    assert streams == set(dep.names.signal_streams.values())
    assert dep.signals["gneJ5#2"].parameters == {
        "CoreStackName": "corr",
        "SignalId": "gneJ5.232",
        "EnhancedFanOut": "true",
        "ControllerTrustedPrincipal": "",
    }
    (assigner,) = [f for f in dep.functions.values() if f.name == dep.names.assigner_function]
    assert {src.stream_name for src in assigner.kinesis_sources} == streams
    assert len({s.stack_name for s in dep.stacks}) == len(ids) + 1


def test_parameter_validation(tpl: dict[str, Any], sig: dict[str, Any]) -> None:
    with mock_aws():
        with pytest.raises(TemplateError, match="unknown parameters"):
            materialize(tpl, {"Nope": "1"}, "s", REGION, _session())
        with pytest.raises(TemplateError, match="not in"):
            materialize(tpl, {"LogLevel": "LOUD"}, "s", REGION, _session())
        with pytest.raises(TemplateError, match="MinValue"):
            materialize(tpl, {"TileSizeM": "1"}, "s", REGION, _session())
        for bad in ("a#b", "a.2", "a.2E"):  # not an encoded id
            with pytest.raises(TemplateError, match="does not match"):
                materialize(sig, {"CoreStackName": "s", "SignalId": bad}, "x", REGION, _session())
        with pytest.raises(TemplateError, match="no stack of this session exports"):
            materialize(sig, {"CoreStackName": "s", "SignalId": "J1"}, "x", REGION, _session())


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
  S:
    Type: AWS::Kinesis::Stream
    Properties: {ShardCount: 1}
  M:
    Type: AWS::Lambda::EventSourceMapping
    Properties:
      FunctionName: !GetAtt F.Arn
      EventSourceArn: !GetAtt S.Arn
      StartingPosition: TRIM_HORIZON
      DestinationConfig: {OnFailure: {Destination: !ImportValue shared-queue-arn}}
  R:
    Type: AWS::IAM::Role
    Properties:
      AssumeRolePolicyDocument:
        Version: "2012-10-17"
        Statement:
          - {Effect: Allow, Principal: {Service: lambda.amazonaws.com}, Action: "sts:AssumeRole"}
      Policies:
        - PolicyName: read
          PolicyDocument:
            Version: "2012-10-17"
            Statement: [{Effect: Allow, Action: "kinesis:GetRecords", Resource: !GetAtt S.Arn}]
Outputs:
  QueueUrl: {Value: !Ref Q}
  RoleArn:
    Value: !GetAtt R.Arn
    Export: {Name: !Sub "${AWS::StackName}-role"}
"""
    )
    with mock_aws():
        sqs = boto3.client("sqs", region_name=REGION)
        shared = sqs.create_queue(QueueName="shared")["QueueUrl"]
        arn = sqs.get_queue_attributes(QueueUrl=shared, AttributeNames=["QueueArn"])
        exports = {"shared-queue-arn": arn["Attributes"]["QueueArn"]}
        stack = materialize(
            load_template(tmp_path / "t.yaml"), {}, "syn", REGION, _session(), exports=exports
        )
        assert set(sqs.list_queues()["QueueUrls"]) == {stack.outputs["QueueUrl"], shared}
        iam = boto3.client("iam", region_name=REGION)
        (role,) = iam.list_roles()["Roles"]  # created, with its inline policy
        assert role["RoleName"] == "syn-R"
        inline = iam.get_role_policy(RoleName="syn-R", PolicyName="read")["PolicyDocument"]
        assert inline["Statement"][0]["Resource"].endswith(":stream/syn-S")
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
    (m,) = stack.mappings
    assert m.function_name == "syn-F" and m.source.stream_name == "syn-S"
    assert m.source.starting_position == "TRIM_HORIZON" and m.source.on_failure_queue_url == shared
    role = stack.described["R"]
    assert role.type == "AWS::IAM::Role" and role.physical_id == "syn-R"
    statement = role.properties["Policies"][0]["PolicyDocument"]["Statement"][0]
    assert statement["Resource"].endswith(":stream/syn-S")
    assert stack.outputs["RoleArn"] == "arn:aws:iam::123456789012:role/syn-R"
    assert exports["syn-role"] == stack.outputs["RoleArn"]  # published to the session
    assert stack.exports == {"syn-role": stack.outputs["RoleArn"]}

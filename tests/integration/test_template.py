"""template.yaml (the core) and signal.yaml (one signal): their contract (outputs, exports,
parameters, policies) and their materialization on moto."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import boto3
import pytest
from conftest import REGION, ROOT, STACK, Cloud
from moto import mock_aws

from advisory.messages import AdvisoryParams
from advisory_cloud.models import DEFAULT_TRAJECTORY_BUCKET_S
from advisory_cloud.naming import stream_name
from advisory_cloud.settings import Settings, tunable_env, tunable_parameter
from cvadvisory.cloud.cfn import TemplateError, load_template
from cvadvisory.cloud.stacks import deploy_stacks
from cvadvisory.cloud.template import materialize
from cvadvisory.cloud.template_specs import CONTRACT_OUTPUTS, resource_names

TEMPLATE = ROOT / "template.yaml"
SIGNAL_TEMPLATE = ROOT / "signal.yaml"

EXPECTED_OUTPUTS = {
    "VehicleIdentityPoolId",
    "VehicleLoginProvider",
    "VehicleRoleArn",
    "EnrollmentRoleArn",
    "TrajectoryTableName",
    "AdvisoryTableName",
    "SignalHistoryTableName",
    "IntersectionTableName",
    "PlatoonAssignerName",
    "PlatoonOptimizerName",
    "SpatFailureQueueUrl",
    "OptimizerFailureQueueUrl",
    "TileSizeM",
    "TrajectoryBucketS",
    "SpatStreamPrefix",
}
EXPORTS = {  # output -> export name (without the stack name)
    "PlatoonAssignerArn": "PlatoonAssignerArn",
    "SpatFailureQueueArn": "SpatFailureQueueArn",
    "SpatStreamPrefix": "SpatStreamPrefix",
}
CONTRACT_ENV = {
    "TRAJECTORY_TABLE",
    "ADVISORY_TABLE",
    "HISTORY_TABLE",
    "INTERSECTION_TABLE",
    "TILE_SIZE_M",
    "TRAJECTORY_BUCKET_S",
    "HISTORY_TTL_S",
    "SPEED_LIMIT_CAP_MPS",
    "A_ACC",
    "A_BRK",
    "TIME_GAP_S",
    "STANDSTILL_GAP_M",
    "LEADER_MIN_OFFSET",
    "DT_S",
    "MAX_BSM_AGE_S",
    "ADVISORY_VALIDITY_S",
    "MAX_PLATOON_SIZE",
    "PLATOON_SPLIT_HEADWAY_S",
    "DISCHARGE_HEADWAY_S",
    "MAX_GREEN_WINDOWS",
    "GREEN_RELEASE_S",
}


def signal_role(signal_id: str) -> str:
    """ARN of the controller role the materializer gives a signal stack of STACK."""
    return f"arn:aws:iam::123456789012:role/{STACK}-signal-{signal_id}-ControllerRole"


@pytest.fixture(scope="module")
def tpl() -> dict[str, Any]:
    return load_template(TEMPLATE)


@pytest.fixture(scope="module")
def sig() -> dict[str, Any]:
    return load_template(SIGNAL_TEMPLATE)


def test_short_form_tags_become_long_form(tpl: dict[str, Any], sig: dict[str, Any]) -> None:
    env = tpl["Globals"]["Function"]["Environment"]["Variables"]
    assert env["TRAJECTORY_TABLE"] == {"Ref": "TrajectoryTable"}
    assert tpl["AWSTemplateFormatVersion"] == "2010-09-09"  # not a date
    reserved = tpl["Resources"]["PlatoonOptimizer"]["Properties"]["ReservedConcurrentExecutions"]
    assert reserved["Fn::If"][0] == "HasOptimizerReservedConcurrency"
    export = tpl["Outputs"]["SpatStreamPrefix"]["Export"]["Name"]
    assert export == {"Fn::Sub": "${AWS::StackName}-SpatStreamPrefix"}
    mapping = sig["Resources"]["SpatMapping"]["Properties"]
    assert mapping["FunctionName"] == {
        "Fn::ImportValue": {"Fn::Sub": "${CoreStackName}-PlatoonAssignerArn"}
    }
    assert mapping["EventSourceArn"]["Fn::If"][2] == {"Fn::GetAtt": ["SpatStream", "Arn"]}


def test_core_template_is_generic(tpl: dict[str, Any]) -> None:
    """No signal ids, streams, mappings or SAM events in the core: signals are stacks."""
    assert not [p for p in tpl["Parameters"] if p.startswith("Signal")]
    types = {r["Type"] for r in tpl["Resources"].values()}
    assert "AWS::Kinesis::Stream" not in types
    assert "AWS::Lambda::EventSourceMapping" not in types
    for res in tpl["Resources"].values():
        assert "Events" not in (res.get("Properties") or {})
    assert "SignalStreams" not in tpl["Outputs"] and not [
        o for o in tpl["Outputs"] if o.startswith("Stream")
    ]


def test_template_shape(tpl: dict[str, Any], sig: dict[str, Any]) -> None:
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
        billing = "PAY_PER_REQUEST" if lid == "IntersectionTable" else {"Ref": "TableBillingMode"}
        assert p["BillingMode"] == billing and p["SSESpecification"]["SSEEnabled"] is True
        has_ttl = "TimeToLiveSpecification" in p
        assert has_ttl == (lid in ("AdvisoryTable", "SignalHistoryTable"))
    (gsi,) = tables["TrajectoryTable"]["Properties"]["GlobalSecondaryIndexes"]
    assert gsi["IndexName"] == "NearbyIndex"
    assert gsi["Projection"] == {"ProjectionType": {"Ref": "TrajectoryIndexProjection"}}
    assert tpl["Parameters"]["TrajectoryIndexProjection"]["Default"] == "KEYS_ONLY"
    assert tpl["Parameters"]["TableBillingMode"]["Default"] == "PAY_PER_REQUEST"
    assert [(k["AttributeName"], k["KeyType"]) for k in gsi["KeySchema"]] == [
        ("tb", "HASH"),
        ("vehicle_id", "RANGE"),
    ]
    stream = sig["Resources"]["SpatStream"]["Properties"]
    assert stream["ShardCount"] == 1 and stream["RetentionPeriodHours"] == 24
    assert stream["StreamEncryption"] == {"EncryptionType": "KMS", "KeyId": "alias/aws/kinesis"}
    assert set(sig["Parameters"]) == {
        "CoreStackName",
        "SignalId",
        "EnhancedFanOut",
        "ControllerTrustedPrincipal",
    }
    assert sig["Parameters"]["EnhancedFanOut"]["Default"] == "true"
    assert set(sig["Resources"]) == {"SpatStream", "SpatConsumer", "SpatMapping", "ControllerRole"}
    assert sig["Resources"]["SpatConsumer"]["Condition"] == "UseEnhancedFanOut"
    assert sig["Resources"]["SpatMapping"]["Properties"]["EventSourceArn"] == {
        "Fn::If": [
            "UseEnhancedFanOut",
            {"Fn::GetAtt": ["SpatConsumer", "ConsumerARN"]},
            {"Fn::GetAtt": ["SpatStream", "Arn"]},
        ]
    }
    assert "Fn::ForEach" not in str(tpl) and "Fn::ForEach" not in str(sig)


def test_signal_template_imports_only_what_the_core_exports(
    tpl: dict[str, Any], sig: dict[str, Any]
) -> None:
    exported = {
        out["Export"]["Name"]["Fn::Sub"].replace("${AWS::StackName}", "${CoreStackName}")
        for out in tpl["Outputs"].values()
        if "Export" in out
    }
    assert exported == {f"${{CoreStackName}}-{e}" for e in EXPORTS.values()}
    imported = set(re.findall(r"'Fn::ImportValue': \{'Fn::Sub': '([^']+)'\}", str(sig)))
    assert imported and imported <= exported
    for out, export in EXPORTS.items():
        assert tpl["Outputs"][out]["Export"]["Name"] == {"Fn::Sub": f"${{AWS::StackName}}-{export}"}


def test_tunable_parameter_defaults_are_the_core_defaults(tpl: dict[str, Any]) -> None:
    """Every tunable is an AdvisoryParams field: env var = FIELD, parameter = CamelCase(field);
    the template's defaults, as the functions receive them, give AdvisoryParams()."""
    params = tpl["Parameters"]
    assert params["SpeedLimitCapMps"]["Default"] == 0  # no corridor-wide cap
    assert params["TileSizeM"]["Default"] == 500
    assert params["TrajectoryBucketS"]["Default"] == DEFAULT_TRAJECTORY_BUCKET_S == 30
    assert params["OptimizerReservedConcurrency"]["Default"] == 0
    variables = tpl["Globals"]["Function"]["Environment"]["Variables"]
    tunables = {tunable_env(f): f for f in AdvisoryParams.model_fields}
    exposed = {k: v["Ref"] for k, v in variables.items() if k in tunables}
    assert len(exposed) >= 13
    for var, param in exposed.items():
        assert param == tunable_parameter(tunables[var]), (var, param)
    env = {
        k: str(params[v["Ref"]]["Default"])
        for k, v in variables.items()
        if isinstance(v, dict) and v.get("Ref") in params
    }
    env |= {"TRAJECTORY_TABLE": "t", "ADVISORY_TABLE": "a", "HISTORY_TABLE": "h"}
    env |= {"INTERSECTION_TABLE": "i"}
    settings = Settings.from_env(env)
    assert settings.advisory_params() == AdvisoryParams()
    assert settings.speed_limit_cap is None and settings.trajectory_bucket_s == 30.0


def test_functions_run_with_their_own_roles_and_log_groups(tpl: dict[str, Any]) -> None:
    """Each function names its execution role and log group; SAM policy templates (and the
    managed roles SAM would attach) are gone. What the roles grant: test_least_privilege.py."""
    res = tpl["Resources"]
    for lid in ("PlatoonAssigner", "PlatoonOptimizer"):
        props = res[lid]["Properties"]
        assert "Policies" not in props and "Events" not in props
        assert props["Role"] == {"Fn::GetAtt": [f"{lid}Role", "Arn"]}
        assert props["LoggingConfig"] == {"LogGroup": {"Ref": f"{lid}LogGroup"}}
        group = res[f"{lid}LogGroup"]
        assert group["Type"] == "AWS::Logs::LogGroup"
        assert group["Properties"]["RetentionInDays"] == {"Ref": "LogRetentionDays"}
    env = res["PlatoonAssigner"]["Properties"]["Environment"]["Variables"]
    assert env["SPAT_STREAM_PREFIX"] == {"Fn::Sub": "${AWS::StackName}-spat-"}
    assert tpl["Outputs"]["SpatStreamPrefix"]["Value"] == env["SPAT_STREAM_PREFIX"]
    assert env["SPAT_MAX_LEAD_S"] == {"Ref": "SpatMaxLeadS"}
    assert env["SPAT_MAX_LAG_S"] == {"Ref": "SpatMaxLagS"}


def test_arrival_window_defaults_are_the_settings_defaults(tpl: dict[str, Any]) -> None:
    """The window's parameters and Settings fields name the same defaults (declared twice,
    checked here)."""
    params = tpl["Parameters"]
    fields = Settings.model_fields
    assert float(params["SpatMaxLeadS"]["Default"]) == fields["spat_max_lead_s"].default
    assert float(params["SpatMaxLagS"]["Default"]) == fields["spat_max_lag_s"].default
    assert fields["spat_max_lead_s"].alias == "SPAT_MAX_LEAD_S"
    assert fields["spat_max_lag_s"].alias == "SPAT_MAX_LAG_S"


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

"""template.yaml (the core) and signal.yaml (one signal) as files: their contract (outputs,
exports, parameters, policies), read without deploying them."""

from __future__ import annotations

import re
from typing import Any

from conftest import ROOT
from template_contract import EXPORTS

from advisory.messages import AdvisoryParams
from advisory_cloud.models import DEFAULT_TRAJECTORY_BUCKET_S
from advisory_cloud.settings import Settings, tunable_env, tunable_parameter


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

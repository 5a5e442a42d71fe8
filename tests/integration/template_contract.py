"""What the core stack promises its signal stacks and functions: outputs, exports, the
environment every function gets, and the role a signal stack's controller is given."""

from __future__ import annotations

from conftest import STACK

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

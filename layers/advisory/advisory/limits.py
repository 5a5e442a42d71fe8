"""Bounds of every number and collection a wire message can carry (the ``MAX_*`` constants).

A schema-valid message never overflows arithmetic, a DynamoDB number (38 digits) or the history
table's sort key, and the work it causes stays bounded. The bounds are generous next to any real
value: J2735 ranges where J2735 has one (speed, lane and signal group counts), else physics or
the design (an advisory is planned over seconds, an approach over hundreds of metres). They live
apart from the models so that the messages and the MAP share them.
"""

from __future__ import annotations

MAX_EPOCH_S = 4_102_444_800.0  # 2100-01-01T00:00:00Z: ticks (epoch ms) keep 13 digits
MAX_ID_CHARS = 128
MAX_PLATOON_ID_CHARS = 2 * MAX_ID_CHARS + 32  # "<signal>:<lane>:<tick>:<n>"
MAX_COORD_M = 1e7  # |x|, |y| in the local metric frame
MAX_SPEED_MPS = 163.8  # J2735 Speed: 0.02 m/s units, 8190 the largest value
MAX_SPEED_LIMIT_MPS = 70.0
MAX_ACCEL_MPS2 = 100.0  # 10 g: beyond any road vehicle
MAX_VEHICLE_LENGTH_M = 30.0
MAX_LANE_LENGTH_M = 10_000.0  # one approach lane, stop line included
MAX_POLYLINE_POINTS = 2048
MAX_LANES = 255  # J2735 LaneID: lanes of one intersection (so approaches too)
MAX_SIGNAL_GROUPS = 255  # J2735 SignalGroupID
MAX_PLAN_PHASES = 64
MAX_PHASE_S = 86_400.0  # one interval of a timing plan
MAX_HORIZON_S = 60.0  # an advisory's ramp (the MPC step dt)
MAX_VALIDITY_S = 600.0  # valid_until - issued_at of an advisory
MAX_PLATOON_SIZE = 256  # leader included: the follower QP has up to 255 variables
MAX_GREEN_WINDOWS = 16
# Longest MovementEventList a SPaT may carry per group (a few cycles of a busy program).
MAX_MOVEMENT_EVENTS = 32


def tick_of(timestamp: float) -> int:
    return round(timestamp * 1000.0)


MAX_TICK = tick_of(MAX_EPOCH_S)

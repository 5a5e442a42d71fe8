"""Wire messages of the speed advisory: BSM, SPaT, Advisory, platoon task (MAP: intersection_map).

SI units inside (m, s, m/s, m/s^2); headings in degrees clockwise from north (J2735 and SUMO
agree on that). Times are absolute epoch seconds on the clock of the message sender. Every model
is strict: wrong types, NaN/inf, negative speeds or lengths and unknown signal groups raise
``pydantic.ValidationError``, whose ``loc`` names the offending field. Every number and
collection a message can carry is bounded by the ``MAX_*`` constants of ``limits``.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Self

from pydantic import Field, Strict, model_validator

from ._model import _Strict
from .limits import (
    MAX_ACCEL_MPS2,
    MAX_COORD_M,
    MAX_EPOCH_S,
    MAX_GREEN_WINDOWS,
    MAX_HORIZON_S,
    MAX_ID_CHARS,
    MAX_LANE_LENGTH_M,
    MAX_MOVEMENT_EVENTS,
    MAX_PHASE_S,
    MAX_PLAN_PHASES,
    MAX_PLATOON_ID_CHARS,
    MAX_PLATOON_SIZE,
    MAX_SIGNAL_GROUPS,
    MAX_SPEED_LIMIT_MPS,
    MAX_SPEED_MPS,
    MAX_TICK,
    MAX_VALIDITY_S,
    MAX_VEHICLE_LENGTH_M,
    tick_of,
)

# Stop-line tolerance for SPaT end times that lie a hair before the message timestamp.
_CLOCK_EPS_S = 1e-3

# Scalars are strict (no "5" -> 5.0, no bool -> number); containers stay lax so that JSON
# arrays validate into tuples and enum values into enums. allow_inf_nan=False on every model
# rejects NaN and +-inf; pydantic rejects strings that are not valid Unicode (lone surrogates).
Id = Annotated[
    str,
    Strict(),
    Field(min_length=1, max_length=MAX_ID_CHARS, pattern=r"^[^\x00-\x1f\x7f]+$"),
]
PlatoonId = Annotated[
    str,
    Strict(),
    Field(min_length=1, max_length=MAX_PLATOON_ID_CHARS, pattern=r"^[^\x00-\x1f\x7f]+$"),
]
Coord = Annotated[float, Strict(), Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]
Seconds = Annotated[float, Strict(), Field(ge=0.0, le=MAX_EPOCH_S)]  # epoch s or a duration
Duration = Annotated[float, Strict(), Field(ge=0.0, le=MAX_PHASE_S)]
Speed = Annotated[float, Strict(), Field(ge=0.0, le=MAX_SPEED_MPS)]
SpeedLimit = Annotated[float, Strict(), Field(gt=0.0, le=MAX_SPEED_LIMIT_MPS)]
Accel = Annotated[float, Strict(), Field(ge=-MAX_ACCEL_MPS2, le=MAX_ACCEL_MPS2)]
Meters = Annotated[float, Strict(), Field(ge=0.0, le=MAX_LANE_LENGTH_M)]
VehicleLength = Annotated[float, Strict(), Field(gt=0.0, le=MAX_VEHICLE_LENGTH_M)]
Tick = Annotated[int, Strict(), Field(ge=0, le=MAX_TICK)]


class BSM(_Strict):
    """Basic safety message (J2735 part I subset) in a local metric frame."""

    vehicle_id: Id
    timestamp: Seconds
    x: Coord
    y: Coord
    speed: Speed
    heading_deg: Annotated[float, Strict(), Field(ge=0.0, lt=360.0)]
    accel: Accel
    length: VehicleLength = 5.0


class SignalState(StrEnum):
    GREEN = "G"
    YELLOW = "Y"
    RED = "R"


class MovementEvent(_Strict):
    """A future state of a signal group (J2735 MovementEvent): likely start and end, epoch s.

    min_end / max_end: the earliest and latest end (J2735 TimeChangeDetails minEndTime /
    maxEndTime) where the controller decides it (actuated phases); None: ``end`` is certain.
    The state starts when the one before it ends, so its earliest start is that one's
    earliest end.
    """

    state: SignalState
    start: Seconds
    end: Seconds
    min_end: Seconds | None = None
    max_end: Seconds | None = None

    @model_validator(mode="after")
    def _positive(self) -> Self:
        if not self.end > self.start:
            raise ValueError("end must lie after start")
        if not self.earliest_end <= self.end <= self.latest_end:
            raise ValueError("end must lie in [min_end, max_end]")
        return self

    @property
    def earliest_end(self) -> float:
        return self.end if self.min_end is None else self.min_end

    @property
    def latest_end(self) -> float:
        return self.end if self.max_end is None else self.max_end


class MovementState(_Strict):
    """Current state of one signal group and when it is expected to end (absolute times).

    upcoming: the group's states after the current one, in time order (J2735
    MovementEventList), from likely_end on; the producer covers at least one full cycle plus
    the green after it. Empty when the producer does not know them. min_end / max_end bound
    the current state's end as the controller may still decide it (an actuated green between
    its minimum and maximum); equal to likely_end on a fixed-time signal.
    """

    state: SignalState
    min_end: Seconds
    max_end: Seconds
    likely_end: Seconds
    upcoming: tuple[MovementEvent, ...] = Field(default=(), max_length=MAX_MOVEMENT_EVENTS)

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if not (self.min_end <= self.likely_end <= self.max_end):
            raise ValueError("likely_end must lie in [min_end, max_end]")
        prev_end, prev_state = self.likely_end, self.state
        prev_lo = self.min_end
        for i, ev in enumerate(self.upcoming):
            if ev.start < prev_end - _CLOCK_EPS_S:
                raise ValueError(f"upcoming[{i}] starts before the previous state ends")
            if ev.state is prev_state and ev.start <= prev_end + _CLOCK_EPS_S:
                raise ValueError(f"upcoming[{i}] repeats the state it follows")
            if ev.earliest_end < prev_lo - _CLOCK_EPS_S:
                raise ValueError(f"upcoming[{i}].min_end lies before the previous state's")
            prev_end, prev_state, prev_lo = ev.end, ev.state, ev.earliest_end
        return self


class PlanPhase(_Strict):
    """One phase of the timing plan, in cycle order: the groups it serves and its intervals."""

    green_groups: tuple[Id, ...] = Field(min_length=1, max_length=MAX_SIGNAL_GROUPS)
    green_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_PHASE_S)]
    yellow_s: Duration
    all_red_s: Duration


class SPaT(_Strict):
    """Signal phase and timing of one intersection, plus the plan durations eq 4 needs.

    timestamp: when the message was sent (epoch s; the events' times are laid out from it).
    signal_time_s: the controller's own clock at that moment (s, monotonic, any origin), the
    clock its cycle runs on; the assigner's state across ticks (the saturation hold) counts in
    it. On a deployed signal both clocks advance together; a simulation faster or slower than
    real time stamps wall-clock time but runs its signals on simulation time. None: the
    timestamp.
    """

    signal_id: Id
    timestamp: Seconds
    movements: dict[Id, MovementState] = Field(min_length=1, max_length=MAX_SIGNAL_GROUPS)
    plan: tuple[PlanPhase, ...] = Field(min_length=1, max_length=MAX_PLAN_PHASES)
    signal_time_s: Seconds | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        served = {g for phase in self.plan for g in phase.green_groups}
        unknown = served - set(self.movements)
        if unknown:
            raise ValueError(f"plan names unknown signal groups {sorted(unknown)}")
        unserved = set(self.movements) - served
        if unserved:
            raise ValueError(f"movements {sorted(unserved)} are green in no plan phase")
        for group, mv in self.movements.items():
            if mv.likely_end < self.timestamp - _CLOCK_EPS_S:
                raise ValueError(f"movements.{group}.likely_end lies before timestamp")
        return self

    @property
    def tick(self) -> int:
        """Tick id of this message: its timestamp in integer milliseconds."""
        return tick_of(self.timestamp)

    @property
    def signal_clock(self) -> float:
        """The controller's clock (s): ``signal_time_s``, else the timestamp."""
        return self.timestamp if self.signal_time_s is None else self.signal_time_s

    @property
    def cycle_s(self) -> float:
        return sum(p.green_s + p.yellow_s + p.all_red_s for p in self.plan)


class Role(StrEnum):
    LEADER = "leader"
    FOLLOWER = "follower"


class SolverStatus(StrEnum):
    # No restriction: the vehicle reaches its green (or nothing it can do changes its outcome),
    # so it drives as it would without the system; ``speed`` then holds the speed limit for
    # display only and a vehicle must not be capped by it (docs/TUNING.md, "free vehicles").
    FREE = "free"
    # The speed limit, paper case I: the vehicle makes its green (or lets its platoon make it)
    # at the limit. A driver already faster than the limit is not slowed by it.
    CASE_I = "case_i"
    OPTIMAL = "optimal"  # leader eq 13/14 bounded optimum, or follower QP optimal
    SOFTENED = "softened"  # follower QP solved with eq 33 relaxed by penalised slack
    FALLBACK = "fallback"  # documented safe fallback (no QP solution)


def _check_window(issued_at: float, valid_until: float) -> None:
    if valid_until < issued_at:
        raise ValueError("valid_until lies before issued_at")
    if valid_until - issued_at > MAX_VALIDITY_S:
        raise ValueError(f"valid_until lies more than {MAX_VALIDITY_S} s after issued_at")


class Advisory(_Strict):
    vehicle_id: Id
    speed: Speed
    role: Role
    platoon_id: PlatoonId
    signal_id: Id
    tick: Tick
    issued_at: Seconds
    valid_until: Seconds
    status: SolverStatus
    # The advised speed is to be reached linearly over this time (the MPC step dt of eqs
    # 15-16), then held; vehicles apply it as a ramp, not a jump.
    horizon_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_HORIZON_S)] = 1.0

    @model_validator(mode="after")
    def _window(self) -> Self:
        _check_window(self.issued_at, self.valid_until)
        return self


class AdvisoryParams(_Strict):
    """The algorithm's tunables (SI units). Paper and scenario values where they are fixed
    (a_acc, a_brk, T_g, g_stand, the eq 14 floor); the rest are the algorithm's own, chosen on
    several scenarios (docs/TUNING.md, with an ablation of every extension to the paper).
    """

    # Bounds: a task carries these over the wire, so they are bounded like any message field.
    a_acc: Annotated[float, Strict(), Field(gt=0.0, le=20.0)] = 2.6
    a_brk: Annotated[float, Strict(), Field(ge=-20.0, lt=0.0)] = -4.5
    time_gap_s: Annotated[float, Strict(), Field(gt=0.0, le=10.0)] = 2.0  # T_g, CTG policy
    standstill_gap_m: Annotated[float, Strict(), Field(ge=0.0, le=20.0)] = 2.0  # g_stand
    # eq 14 floor: S_max - 10 mph
    leader_min_offset: Annotated[float, Strict(), Field(ge=0.0, le=MAX_SPEED_LIMIT_MPS)] = 4.4704
    # MPC prediction step of eqs 15-33 (the paper's "short period" dt). Advisories are re-planned
    # every message period (1 s) but predict over dt_s: a 1 s deadbeat step made the one-step
    # CTG controller oscillate under SUMO's Krauss drivers (and tripled fuel use).
    dt_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_HORIZON_S)] = 3.0
    max_bsm_age_s: Annotated[float, Strict(), Field(gt=0.0, le=60.0)] = 2.0
    advisory_validity_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_VALIDITY_S)] = 3.0
    max_platoon_size: Annotated[int, Strict(), Field(ge=1, le=MAX_PLATOON_SIZE)] = 50
    platoon_split_headway_s: Annotated[float, Strict(), Field(gt=0.0, le=MAX_PHASE_S)] = 5.0
    discharge_headway_s: Annotated[float, Strict(), Field(gt=0.0, le=60.0)] = 2.0
    max_green_windows: Annotated[int, Strict(), Field(ge=1, le=MAX_GREEN_WINDOWS)] = 4
    soft_gap_penalty: Annotated[float, Strict(), Field(gt=0.0, le=1e12)] = 1e4
    # Map matching: extra lateral slack beyond width / 2, and the largest angle between the
    # heading and the lane direction that still counts as travelling along the lane.
    lateral_tolerance_m: Annotated[float, Strict(), Field(ge=0.0, le=50.0)] = 0.5
    heading_tolerance_deg: Annotated[float, Strict(), Field(gt=0.0, lt=90.0)] = 45.0
    # Case II vehicle that would reach the stop line (its launch point, with arrival at speed)
    # before its green even at the eq 14 floor: cap its advisory at sqrt(2 b d), the speed from
    # which it still stops comfortably there (0 disables).
    red_approach_decel: Annotated[float, Strict(), Field(ge=0.0, le=20.0)] = 2.0
    # A case II vehicle whose green starts within this time is advised S_max: a cap would hold
    # the queue back at the green onset, and the red light itself still stops it.
    green_release_s: Annotated[float, Strict(), Field(ge=0.0, le=MAX_HORIZON_S)] = 1.5
    # Case II followers: cap the eq 27 upper bound at the speed that brings the follower to its
    # own planned arrival (leader's + headways), so it does not close up on a leader that waits.
    follower_arrival_caps: bool = True
    # -- extensions that keep advice from costing travel time (docs/TUNING.md, ablations) --
    # Vehicles whose outcome advice would not change are left free (status FREE, no cap):
    # False gives the paper's rule, every vehicle advised (case I: S_max).
    free_vehicles: bool = True
    # A vehicle whose planned arrival lies at most this much after its arrival without any
    # signal (free flow behind its predecessors) is left free.
    free_slack_s: Annotated[float, Strict(), Field(ge=0.0, le=MAX_HORIZON_S)] = 1.0
    # Arrival estimates from the observed speed: a vehicle already above S_max is expected to
    # keep its own speed (eq 2 with max(S_max, S) as cruise speed) instead of the limit.
    observed_speed_arrivals: bool = True
    # Headways at the stop line from the present spacing of moving vehicles (within
    # [min_time_gap_s + (l + g_stand) / S, discharge_headway_s]) instead of the discharge headway.
    observed_headways: bool = True
    # A vehicle that cannot stop at this deceleration when its green ends drives on in the
    # yellow: the current green's window 0 ends up to S / (2 b) later for it (0: green only).
    yellow_stop_decel: Annotated[float, Strict(), Field(ge=0.0, le=20.0)] = 4.5
    # Until a future green's onset a driver keeps the distance in which it can still stop at
    # yellow_stop_decel b (SUMO's Krauss driver brakes otherwise), so a vehicle planned into that
    # green crosses S / (2 b) after the onset, at speed (false: at the onset, as eq 1 plans).
    red_keeps_stopping_distance: bool = True
    # CTG target of eq 19 with the time gap the follower already keeps when that lies between
    # min_time_gap_s and T_g (min_time_gap_s >= time_gap_s: the paper's fixed T_g).
    min_time_gap_s: Annotated[float, Strict(), Field(gt=0.0, le=10.0)] = 1.0
    # Arrival at speed: a restricted vehicle cruises slower and accelerates at this rate so as
    # to reach the stop line at its target time at S_max instead of arriving there slowly (or
    # standing); the cruise part replaces the constant speed d / t_avail of eq 14 (0: eq 14).
    launch_accel: Annotated[float, Strict(), Field(ge=0.0, le=20.0)] = 1.5
    # A free vehicle below the limit with another close behind it is advised the limit (paper
    # case I: S_max) instead of leading its platoon at its own pace.
    lead_at_limit: bool = True
    # Every free vehicle below the limit is advised the limit (case I), not only one with
    # another close behind it.
    free_at_limit: bool = True
    # A vehicle that cannot make the next green (planned into a later window: the queue ahead
    # of it does not clear in one cycle) is left free: it stops in the queue anyway, and holding
    # it back upstream only wastes the storage and green it could use.
    free_beyond_next_green: bool = True
    # On a lane whose queue does not clear in the next green (a vehicle planned into a later
    # window) no vehicle is held at its launch point (red_approach_decel acts as 0 there): on a
    # saturated lane the storage and the green the held vehicle leaves empty are lost.
    hold_only_unsaturated: bool = True
    # A vehicle within this distance of its MAP lane's upstream end (just through the junction
    # behind it) is not restricted: slowing it there throttles the discharge of that junction,
    # the vehicles still crossing it behind (0: off).
    entry_buffer_m: Annotated[float, Strict(), Field(ge=0.0, le=10_000.0)] = 120.0
    # While any lane of the intersection is saturated (a vehicle planned beyond the next green)
    # every vehicle of the intersection is left free, none led at the limit: where queues do not
    # clear, the advice reorders who gets the scarce green (lane changers, spillback into the
    # junction upstream) and a saturated network pays for it every cycle (docs/TUNING.md).
    advise_unsaturated_only: bool = True
    # ... and for this many of its cycles after the last tick that found it saturated: the
    # finding flickers from tick to tick (vehicles changing lanes inside a queue move the
    # per-lane counts), and advice switched on and off each tick slows a queue's arrivals
    # without ever getting them through the green (0: only the ticks that find it saturated).
    saturation_hold_cycles: Annotated[float, Strict(), Field(ge=0.0, le=100.0)] = 1.0
    # Case II followers' arrival caps keep the eq 14 floor of their leader (no crawling: below
    # it they close up and queue as drivers do); False: caps may go down to 0.
    follower_floor: bool = True


class VehicleState(_Strict):
    """A matched CV as the optimizer sees it: distance to the stop line along its lane."""

    vehicle_id: Id
    distance: Meters  # to the stop line
    speed: Speed
    length: VehicleLength = 5.0
    max_speed: Speed | None = None  # planned-arrival cap on its advisory (None: speed limit)


class PlatoonTask(_Strict):
    """Payload of one async optimizer invoke: a platoon whose leader is already advised."""

    signal_id: Id
    tick: Tick
    platoon_id: PlatoonId
    lane_id: Id
    # 0 = current green (case I), k >= 1 = k-th next green
    window: Annotated[int, Strict(), Field(ge=0, le=MAX_GREEN_WINDOWS)]
    issued_at: Seconds
    valid_until: Seconds
    speed_limit: SpeedLimit
    leader: VehicleState
    leader_advisory: Speed
    followers: tuple[VehicleState, ...] = Field(min_length=1, max_length=MAX_PLATOON_SIZE - 1)
    params: AdvisoryParams = AdvisoryParams()

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        """What the follower advisories will need holds (they are built from these fields),
        and the platoon is one: each vehicle once, nearest first, within the size limit."""
        _check_window(self.issued_at, self.valid_until)
        if self.window > self.params.max_green_windows:
            raise ValueError(f"window {self.window} > max_green_windows")
        if self.leader_advisory > self.speed_limit + 1e-6:
            raise ValueError("leader_advisory exceeds speed_limit")
        if len(self.followers) + 1 > self.params.max_platoon_size:
            raise ValueError(f"{len(self.followers) + 1} vehicles > params.max_platoon_size")
        seen = {self.leader.vehicle_id}
        prev = self.leader.distance
        for i, f in enumerate(self.followers):
            if f.vehicle_id in seen:
                raise ValueError(f"followers[{i}] repeats vehicle {f.vehicle_id!r}")
            seen.add(f.vehicle_id)
            if f.distance < prev:
                raise ValueError(f"followers[{i}] is nearer the stop line than its predecessor")
            prev = f.distance
        return self

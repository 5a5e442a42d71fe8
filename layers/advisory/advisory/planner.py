"""One signal tick of the platoon assigner: BSMs + SPaT + MAP -> platoons, leader advisories, tasks.

Steps (paper §3.2.1-3.2.2, see windows.py, platoons.py and leader.py for the rules):
1. ``imap.check_spat`` (ValueError when the SPaT does not fit the MAP);
2. per vehicle id the newest BSM that is not more than ``FUTURE_TOLERANCE_S`` (1 s) ahead of
   the SPaT; it is rejected as ``stale`` when older than ``params.max_bsm_age_s`` (``future``
   when it has only future BSMs). Positions are used as reported (no extrapolation to the SPaT
   time). When more vehicles have only future BSMs than have usable ones, the tick itself is
   late (processed after throttling or retries, or replayed; the trajectory table keeps each
   vehicle's newest BSM only): ``LateTickError``, because planning it would advise few or none
   yet look done, and the signal's newer ticks supersede it. A minority of future vehicles
   (a vehicle clock running ahead) is rejected per vehicle, so one such vehicle cannot make
   every tick late;
3. map matching (mapmatch.py), unmatched vehicles rejected with the matcher's reason;
4. per lane: green windows of its signal group (the union with its other movements' groups,
   ``Lane.movement_groups``, and upstream of a ``Lane.branches`` node with the branch's too),
   nearest-first target arrivals and platoons;
5. free platoons (every vehicle passes as it would unadvised): one FREE advisory per vehicle
   (no restriction, see messages.SolverStatus); restricted platoons: the leader's advisory and
   one PlatoonTask when it has followers.
Nothing here reads a clock: all times derive from ``spat.timestamp``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, replace

from .intersection_map import IntersectionMap
from .leader import case_ii_speed, leader_speed
from .limits import tick_of
from .mapmatch import MatchedVehicle, PreparedMap
from .messages import (
    BSM,
    Advisory,
    AdvisoryParams,
    PlatoonTask,
    Role,
    SolverStatus,
    SPaT,
    VehicleState,
)
from .platoons import Platoon, Upstream, form_platoons
from .windows import GreenWindow, green_windows, union_windows

FUTURE_TOLERANCE_S = 1.0
REASON_STALE = "stale"
REASON_FUTURE = "future"


class LateTickError(ValueError):
    """Most vehicles read reported more than ``FUTURE_TOLERANCE_S`` after the SPaT."""


_CACHE_SIZE = 64
_prepared_cache: OrderedDict[int, PreparedMap] = OrderedDict()


@dataclass(frozen=True, slots=True)
class Rejection:
    vehicle_id: str
    reason: str


@dataclass(frozen=True, slots=True)
class IntersectionPlan:
    signal_id: str
    tick: int
    matched: tuple[MatchedVehicle, ...]
    platoons: tuple[Platoon, ...]
    advisories: tuple[Advisory, ...]  # what the assigner writes: leaders' and free vehicles'
    tasks: tuple[PlatoonTask, ...]
    rejected: tuple[Rejection, ...]
    saturated: bool = False  # some lane planned a vehicle beyond the next green this tick

    @property
    def leader_advisories(self) -> tuple[Advisory, ...]:
        return tuple(a for a in self.advisories if a.role is Role.LEADER)

    def distances(self) -> dict[str, float]:
        """Vehicle id -> m to the stop line (the §3.1 signal history row)."""
        return {v.vehicle_id: v.distance for v in self.matched}


def prepare_map(imap: IntersectionMap) -> PreparedMap:
    """PreparedMap of ``imap``, cached by object identity (MAP models are frozen)."""
    key = id(imap)
    hit = _prepared_cache.get(key)
    if hit is not None and hit.imap is imap:
        _prepared_cache.move_to_end(key)
        return hit
    prepared = PreparedMap(imap)
    _prepared_cache[key] = prepared
    while len(_prepared_cache) > _CACHE_SIZE:
        _prepared_cache.popitem(last=False)
    return prepared


def select_bsms(
    spat_timestamp: float, bsms: Sequence[BSM], max_age_s: float
) -> tuple[list[BSM], list[Rejection]]:
    """Newest usable BSM per vehicle (input order of first appearance) and the rejections."""
    newest: dict[str, BSM] = {}
    future: set[str] = set()
    for m in bsms:
        if m.timestamp > spat_timestamp + FUTURE_TOLERANCE_S:
            future.add(m.vehicle_id)
            continue
        cur = newest.get(m.vehicle_id)
        if cur is None or m.timestamp >= cur.timestamp:
            newest[m.vehicle_id] = m
    fresh: list[BSM] = []
    rejected: list[Rejection] = []
    for vid, m in newest.items():
        if m.timestamp < spat_timestamp - max_age_s:
            rejected.append(Rejection(vid, REASON_STALE))
        else:
            fresh.append(m)
    rejected.extend(Rejection(vid, REASON_FUTURE) for vid in sorted(future - newest.keys()))
    return fresh, rejected


def plan_intersection(
    spat: SPaT,
    imap: IntersectionMap,
    bsms: Sequence[BSM],
    params: AdvisoryParams,
    prepared: PreparedMap | None = None,
    saturated_at: float | None = None,
) -> IntersectionPlan:
    """Plan one tick of one signal (see the module docstring); ``saturated_at`` is the
    ``SPaT.signal_clock`` of this signal's last tick whose plan was ``saturated`` (None: none
    known)."""
    imap.check_spat(spat)
    pm = prepared if prepared is not None else prepare_map(imap)
    if pm.imap is not imap and pm.imap != imap:
        raise ValueError("prepared matcher belongs to another MAP")
    fresh, rejected = select_bsms(spat.timestamp, bsms, params.max_bsm_age_s)
    future = sum(r.reason == REASON_FUTURE for r in rejected)
    if future > len(fresh):
        newest = max(b.timestamp for b in bsms)
        raise LateTickError(
            f"tick {spat.tick} is late: {future} vehicles reported after it, {len(fresh)} at its "
            f"time (the newest {newest - spat.timestamp:.3f} s after the SPaT)"
        )
    matched, unmatched = pm.match(fresh, params)
    rejected.extend(Rejection(vid, reason) for vid, reason in unmatched)

    by_lane: dict[str, list[MatchedVehicle]] = {}
    for v in matched:
        by_lane.setdefault(v.lane_id, []).append(v)
    tick = spat.tick
    issued = spat.timestamp
    valid = issued + params.advisory_validity_s
    platoons: list[Platoon] = []
    leaders: list[Advisory] = []
    tasks: list[PlatoonTask] = []
    windows_of: dict[tuple[str, ...], tuple[GreenWindow, ...]] = {}
    planned: list[tuple[Platoon, ...]] = []

    def windows_for(key: tuple[str, ...]) -> tuple[GreenWindow, ...]:
        """The union of the groups' greens, once per set of groups."""
        if key not in windows_of:
            windows_of[key] = union_windows(
                [green_windows(spat, g, params.max_green_windows) for g in key],
                params.max_green_windows,
            )
        return windows_of[key]

    for lane in pm.lanes:
        vehicles = by_lane.get(lane.lane_id)
        if not vehicles:
            continue
        key = (lane.signal_group, *lane.movement_groups)
        upstream: list[Upstream] = []
        for distance, groups in sorted(lane.branches):
            key = (*key, *(g for g in groups if g not in key))
            upstream.append(Upstream(distance, windows_for(key), windows_for(groups)))
        planned.append(
            form_platoons(
                spat.signal_id,
                tick,
                lane.lane_id,
                lane.signal_group,
                lane.speed_limit,
                vehicles,
                windows_for((lane.signal_group, *lane.movement_groups)),
                params,
                lane.entries,
                upstream,
            )
        )
    saturated = any(pl.window >= 2 for lane_platoons in planned for pl in lane_platoons)
    withheld = saturated or saturation_held(spat, saturated_at, params)
    for lane_platoons in planned:
        lp = _lane_params(lane_platoons, params)
        if withheld and params.advise_unsaturated_only:
            lp = lp.model_copy(update={"free_at_limit": False, "lead_at_limit": False})
            lane_platoons = tuple(replace(pl, restricted=False) for pl in lane_platoons)
        for pl in lane_platoons:
            platoons.append(pl)
            if not pl.restricted:
                leaders.extend(_free(pl, spat.signal_id, tick, issued, valid, lp))
                continue
            lead = pl.leader
            speed, status = leader_speed(
                lead.distance, lead.speed, pl.speed_limit, pl.window, pl.target_arrival_s, lp
            )
            leaders.append(
                Advisory(
                    vehicle_id=lead.vehicle_id,
                    speed=speed,
                    role=Role.LEADER,
                    platoon_id=pl.platoon_id,
                    signal_id=spat.signal_id,
                    tick=tick,
                    issued_at=issued,
                    valid_until=valid,
                    status=status,
                    horizon_s=params.dt_s,
                )
            )
            if len(pl.vehicles) > 1:
                tasks.append(
                    PlatoonTask(
                        signal_id=spat.signal_id,
                        tick=tick,
                        platoon_id=pl.platoon_id,
                        lane_id=pl.lane_id,
                        window=pl.window,
                        issued_at=issued,
                        valid_until=valid,
                        speed_limit=pl.speed_limit,
                        leader=_state(lead),
                        leader_advisory=speed,
                        followers=tuple(
                            _state(f, _arrival_cap(pl, j, lp))
                            for j, f in enumerate(pl.followers, start=1)
                        ),
                        params=lp,
                    )
                )
    return IntersectionPlan(
        signal_id=spat.signal_id,
        tick=tick,
        matched=tuple(matched),
        platoons=tuple(platoons),
        advisories=tuple(leaders),
        tasks=tuple(tasks),
        rejected=tuple(rejected),
        saturated=saturated,
    )


def saturation_held(spat: SPaT, saturated_at: float | None, params: AdvisoryParams) -> bool:
    """Whether the intersection still counts as saturated at ``spat``: its last saturated
    tick (``saturated_at``, on the signal's clock) lies less than
    ``params.saturation_hold_cycles`` cycles back on that clock.

    The signal's clock, not the send time: the hold is a number of the signal's cycles, and a
    simulation running faster than real time stamps its messages with the wall clock. A mark
    ahead of the clock (the controller restarted) holds nothing. Compared in whole
    milliseconds: with float seconds, a tick exactly one cycle later would count as held or
    not depending on the clock's rounding."""
    if saturated_at is None:
        return False
    hold_ms = round(params.saturation_hold_cycles * spat.cycle_s * 1000.0)
    return 0 <= tick_of(spat.signal_clock) - tick_of(saturated_at) < hold_ms


def _lane_params(platoons: Sequence[Platoon], params: AdvisoryParams) -> AdvisoryParams:
    """The lane's parameters: no launch-point holds on a saturated lane (see AdvisoryParams)."""
    saturated = any(pl.window >= 2 for pl in platoons)
    if params.hold_only_unsaturated and params.red_approach_decel > 0.0 and saturated:
        return params.model_copy(update={"red_approach_decel": 0.0})
    return params


def _free(
    pl: Platoon, signal_id: str, tick: int, issued: float, valid: float, params: AdvisoryParams
) -> list[Advisory]:
    """Advisories of a platoon that passes as it would unadvised: every vehicle FREE, except
    one below the limit that holds the next vehicle close behind it (headway at most the
    discharge headway), which is advised the limit (paper case I: S_max), so that a platoon
    does not cross at its slowest driver's pace and reaches later greens sooner."""
    vs = pl.vehicles
    held = [False] * len(vs)
    if params.lead_at_limit:
        for j in range(len(vs) - (0 if params.free_at_limit else 1)):
            nxt = vs[j + 1] if j + 1 < len(vs) else None
            headway = (nxt.distance - vs[j].distance) / max(nxt.speed, 0.1) if nxt else float("inf")
            held[j] = vs[j].speed < pl.speed_limit - 0.5 and (
                params.free_at_limit or headway <= params.discharge_headway_s
            )
    return [
        Advisory(
            vehicle_id=v.vehicle_id,
            speed=pl.speed_limit,
            role=Role.LEADER if j == 0 else Role.FOLLOWER,
            platoon_id=pl.platoon_id,
            signal_id=signal_id,
            tick=tick,
            issued_at=issued,
            valid_until=valid,
            status=SolverStatus.CASE_I if held[j] else SolverStatus.FREE,
            horizon_s=params.dt_s,
        )
        for j, v in enumerate(vs)
    ]


def _state(v: MatchedVehicle, cap: float | None = None) -> VehicleState:
    return VehicleState(
        vehicle_id=v.vehicle_id, distance=v.distance, speed=v.speed, length=v.length, max_speed=cap
    )


def _arrival_cap(pl: Platoon, j: int, params: AdvisoryParams) -> float | None:
    """Speed bringing vehicle j of a case II platoon to its planned arrival (None: no cap)."""
    if not params.follower_arrival_caps or pl.window == 0 or j >= len(pl.arrival_targets_s):
        return None
    target = pl.arrival_targets_s[j]
    if target <= params.green_release_s:
        return None
    v = pl.vehicles[j]
    return min(pl.speed_limit, case_ii_speed(v.distance, v.speed, pl.speed_limit, target,
                                             params, leader=False))  # fmt: skip

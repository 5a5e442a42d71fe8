"""Measures of effectiveness (DESIGN.md §7, paper §4.2).

Per measured vehicle: stopped delay (time at speed < 0.1 m/s), travel time (tripinfo duration),
time loss (tripinfo timeLoss: time lost against driving at the vehicle's own ideal speed, its
speed factor times the lane limit, so slow driving counts as well as stops; while an advisory
raises a driver's desired speed, against its own one all the same), the route length
driven (tripinfo routeLength) and which route it was given when it entered (a digest of its
edges: SUMO routes trips and from/to flows at insertion on the current travel times, so two
controllers can send the same vehicle different ways), TIT by eqs 35–36
against the same-lane leader (every simulation step, integrated over time, so TIT is in s² and
independent of the step length), fuel and CO2 from the emissions device (g), and how often SUMO
teleported the vehicle (a gridlock or collision: the trip's times are then not all driven).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

HALTING_SPEED_MPS = 0.1  # SUMO's SUMO_const_haltingSpeed (tripinfo waitingTime)
TTC_STAR_S = 2.0


def ttc_eq36(gap_m: float, speed: float, leader_speed: float) -> float:
    """Eq 36: gap / closing speed when the follower is faster than its leader, else infinity."""
    if speed > leader_speed:
        return max(0.0, gap_m) / (speed - leader_speed)
    return math.inf


def tit_term_eq35(ttc: float, ttc_star: float = TTC_STAR_S) -> float:
    """Eq 35 summand: TTC* - TTC when 0 <= TTC <= TTC*, else 0."""
    return ttc_star - ttc if 0.0 <= ttc <= ttc_star else 0.0


def route_key(edges: Sequence[str]) -> str:
    """A short digest of a route's edges: the same route gives the same key in every run."""
    return f"{zlib.crc32(' '.join(edges).encode()):08x}"


@dataclass
class VehicleMeasures:
    vehicle_id: str
    vtype: str
    min_gap: float
    route: str = ""  # route_key of the route it was given when it entered
    stopped_s: float = 0.0
    tit_s2: float = 0.0
    min_ttc_s: float = math.inf
    advised_ticks: int = 0
    teleports: int = 0
    # tripinfo's timeLoss counts against the driver's desired speed in force; while an
    # advisory raises it (vehicles.SpeedUp), this holds the difference to its own ideal speed
    time_loss_adjust_s: float = 0.0


@dataclass
class MeasureCollector:
    """Accumulates the per-step measures of the measured vehicles."""

    dt: float
    ttc_star: float = TTC_STAR_S
    vehicles: dict[str, VehicleMeasures] = field(default_factory=dict)
    trace: list[tuple[float, str, float]] | None = None  # (time, vehicle, ttc) when tracing

    def add(self, vehicle_id: str, vtype: str, min_gap: float, route: str = "") -> None:
        self.vehicles[vehicle_id] = VehicleMeasures(vehicle_id, vtype, min_gap, route)

    def teleported(self, vehicle_ids: Iterable[str]) -> None:
        """Vehicles SUMO starts teleporting: stuck past its time-to-teleport, or collided."""
        for vid in vehicle_ids:
            if (m := self.vehicles.get(vid)) is not None:
                m.teleports += 1

    def adjust_time_loss(self, seconds: Mapping[str, float]) -> None:
        """Add the per-vehicle differences to the time loss against the driver's own ideal
        speed (SpeedUp.account)."""
        for vid, dt in seconds.items():
            if (m := self.vehicles.get(vid)) is not None:
                m.time_loss_adjust_s += dt

    def step(
        self,
        time: float,
        speeds: Mapping[str, float],
        leaders: Mapping[str, tuple[str, float]],
    ) -> None:
        """One simulation step: speeds of all vehicles, getLeader results of measured ones.

        getLeader's distance excludes the follower's minGap; the TTC gap is bumper to bumper.
        """
        dt = self.dt
        for vid, leader in leaders.items():
            m = self.vehicles.get(vid)
            if m is None:
                continue
            v = speeds.get(vid, 0.0)
            if v < HALTING_SPEED_MPS:
                m.stopped_s += dt
            lid, dist = leader
            if not lid or lid not in speeds:
                continue
            ttc = ttc_eq36(dist + m.min_gap, v, speeds[lid])
            if ttc < m.min_ttc_s:
                m.min_ttc_s = ttc
            term = tit_term_eq35(ttc, self.ttc_star)
            if term > 0.0:
                m.tit_s2 += term * dt
            if self.trace is not None and math.isfinite(ttc):
                self.trace.append((time, vid, ttc))


@dataclass(frozen=True)
class TripInfo:
    vehicle_id: str
    vtype: str
    depart: float
    arrival: float
    duration: float
    waiting_time: float
    time_loss: float
    fuel_g: float
    co2_g: float
    depart_lane: str = ""
    route_length: float = math.nan

    @property
    def depart_edge(self) -> str:
        return self.depart_lane.rsplit("_", 1)[0]


def read_tripinfo(path: Path) -> dict[str, TripInfo]:
    """Tripinfo output (with the emissions device: fuel_abs / CO2_abs in mg)."""
    out: dict[str, TripInfo] = {}
    if not path.exists():
        return out
    for el in ET.parse(path).getroot().iter("tripinfo"):
        em = el.find("emissions")
        fuel = float(em.get("fuel_abs", "nan")) / 1000.0 if em is not None else math.nan
        co2 = float(em.get("CO2_abs", "nan")) / 1000.0 if em is not None else math.nan
        vid = el.get("id", "")
        out[vid] = TripInfo(
            vehicle_id=vid,
            vtype=el.get("vType", ""),
            depart=float(el.get("depart", "nan")),
            arrival=float(el.get("arrival", "nan")),
            duration=float(el.get("duration", "nan")),
            waiting_time=float(el.get("waitingTime", "nan")),
            time_loss=float(el.get("timeLoss", "nan")),
            fuel_g=fuel,
            co2_g=co2,
            depart_lane=el.get("departLane", ""),
            route_length=float(el.get("routeLength", "nan")),
        )
    return out


CV_FIELDS = (
    "vehicle_id",
    "vtype",
    "connected",
    "finished",
    "depart_s",
    "arrival_s",
    "travel_time_s",
    "stopped_delay_s",
    "waiting_time_s",
    "time_loss_s",
    "tit_s2",
    "min_ttc_s",
    "fuel_g",
    "co2_g",
    "advised_ticks",
    "teleports",
    "route_length_m",
    "route",
)


def cv_records(
    collector: MeasureCollector, trips: Mapping[str, TripInfo], connected: Iterable[str]
) -> list[dict[str, object]]:
    """One record per measured vehicle (finished = it has a tripinfo, i.e. it arrived)."""
    conn = set(connected)
    rows: list[dict[str, object]] = []
    for vid, m in collector.vehicles.items():
        t = trips.get(vid)
        rows.append(
            {
                "vehicle_id": vid,
                "vtype": m.vtype,
                "connected": int(vid in conn),
                "finished": int(t is not None),
                "depart_s": t.depart if t else math.nan,
                "arrival_s": t.arrival if t else math.nan,
                "travel_time_s": t.duration if t else math.nan,
                "stopped_delay_s": round(m.stopped_s, 6),
                "waiting_time_s": t.waiting_time if t else math.nan,
                "time_loss_s": round(t.time_loss + m.time_loss_adjust_s, 6) if t else math.nan,
                "tit_s2": round(m.tit_s2, 6),
                "min_ttc_s": m.min_ttc_s,
                "fuel_g": t.fuel_g if t else math.nan,
                "co2_g": t.co2_g if t else math.nan,
                "advised_ticks": m.advised_ticks,
                "teleports": m.teleports,
                "route_length_m": t.route_length if t else math.nan,
                "route": m.route,
            }
        )
    return rows

"""Map matching: BSM position + heading -> (approach, lane, distance to the stop line).

The BSM x/y is the front bumper. MAP lane polylines run in travel direction and end on the stop
line, so the distance to the stop line is the arc length from the projection of the bumper onto
the polyline to the polyline's last point.

A vehicle matches a lane segment when all of these hold:
- its projection falls on the segment; the projection is clipped at interior vertices (a point
  on the outside of a bend projects beyond both neighbouring segments), but not before the first
  vertex (outside the MAP) nor beyond the stop line;
- its distance to the segment is at most width / 2 + ``params.lateral_tolerance_m``;
- the angle between its heading and the segment direction is at most
  ``params.heading_tolerance_deg`` (default 45 deg: lane changes and bends stay matched, the
  opposite direction and crossing traffic never do).
Among matching segments the laterally nearest wins (ties: MAP order). Vehicles that match none
are reported with one reason, in this priority: ``past_stop_line`` (aligned with a lane but
beyond its stop line), ``heading_away`` (on a lane but pointing elsewhere), ``before_map``
(behind the first vertex of an aligned lane), ``off_lane`` (anything else).

All work is vectorised over (vehicles x segments); ``PreparedMap`` holds the per-MAP segment
arrays, computed once.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .intersection_map import IntersectionMap
from .messages import BSM, AdvisoryParams

# Projections within this distance of the stop line still count as before it (float noise).
_STOP_EPS_M = 1e-6

REASON_PAST_STOP_LINE = "past_stop_line"
REASON_HEADING_AWAY = "heading_away"
REASON_BEFORE_MAP = "before_map"
REASON_OFF_LANE = "off_lane"


@dataclass(frozen=True, slots=True)
class MatchedVehicle:
    """A CV assigned to an approach lane; distance in m from the front bumper to the stop line."""

    vehicle_id: str
    approach_id: str
    lane_id: str
    signal_group: str
    distance: float
    speed: float
    accel: float
    length: float
    timestamp: float


@dataclass(frozen=True, slots=True)
class LaneInfo:
    approach_id: str
    lane_id: str
    signal_group: str
    speed_limit: float
    width: float
    length: float
    # distances (m) from the stop line of the points where traffic enters the lane: its
    # upstream end and its merge nodes
    entries: tuple[float, ...]
    movement_groups: tuple[str, ...] = ()  # Lane.movement_groups
    # Lane.branches: (distance (m) of the branch node from the stop line, its groups)
    branches: tuple[tuple[float, tuple[str, ...]], ...] = ()


class PreparedMap:
    """Segment arrays of one MAP, built once and reused for every tick."""

    def __init__(self, imap: IntersectionMap) -> None:
        self.imap = imap
        lanes: list[LaneInfo] = []
        p0: list[tuple[float, float]] = []
        p1: list[tuple[float, float]] = []
        lane_idx: list[int] = []
        remain: list[float] = []  # arc length from the segment's end to the stop line
        first: list[bool] = []
        last: list[bool] = []
        for approach in imap.approaches:
            for lane in approach.lanes:
                pts = lane.polyline
                seg_len = [math.dist(a, b) for a, b in itertools.pairwise(pts)]
                keep = [i for i, length in enumerate(seg_len) if length > 0.0]
                total = sum(seg_len)
                from_start = [0.0, *itertools.accumulate(seg_len)]
                entries = (total, *(total - from_start[i] for i in lane.merge_nodes))
                li = len(lanes)
                lanes.append(
                    LaneInfo(
                        approach.approach_id,
                        lane.lane_id,
                        lane.signal_group,
                        lane.speed_limit if lane.speed_limit is not None else approach.speed_limit,
                        lane.width,
                        total,
                        entries,
                        lane.movement_groups,
                        tuple((total - from_start[b.node], b.groups) for b in lane.branches),
                    )
                )
                after = 0.0
                rem = [0.0] * len(seg_len)
                for i in range(len(seg_len) - 1, -1, -1):
                    rem[i] = after
                    after += seg_len[i]
                for j, i in enumerate(keep):
                    p0.append(pts[i])
                    p1.append(pts[i + 1])
                    lane_idx.append(li)
                    remain.append(rem[i])
                    first.append(j == 0)
                    last.append(j == len(keep) - 1)
        self.lanes: tuple[LaneInfo, ...] = tuple(lanes)
        a = np.asarray(p0, dtype=np.float64)
        b = np.asarray(p1, dtype=np.float64)
        self.start: NDArray[np.float64] = a
        seg = b - a
        self.seg_len: NDArray[np.float64] = np.hypot(seg[:, 0], seg[:, 1])
        self.unit: NDArray[np.float64] = seg / self.seg_len[:, None]
        self.lane_of_seg: NDArray[np.intp] = np.asarray(lane_idx, dtype=np.intp)
        self.remain: NDArray[np.float64] = np.asarray(remain, dtype=np.float64)
        self.is_first: NDArray[np.bool_] = np.asarray(first, dtype=np.bool_)
        self.is_last: NDArray[np.bool_] = np.asarray(last, dtype=np.bool_)
        self.half_width: NDArray[np.float64] = np.asarray(
            [lanes[i].width / 2.0 for i in lane_idx], dtype=np.float64
        )

    def match(
        self, bsms: Sequence[BSM], params: AdvisoryParams
    ) -> tuple[list[MatchedVehicle], list[tuple[str, str]]]:
        """Match BSMs to lanes; returns (matched, [(vehicle_id, reason), ...]) in input order."""
        if not bsms:
            return [], []
        pos = np.asarray([(m.x, m.y) for m in bsms], dtype=np.float64)
        hdg = np.radians(np.asarray([m.heading_deg for m in bsms], dtype=np.float64))
        # Heading is clockwise from north: x east, y north.
        hvec = np.stack([np.sin(hdg), np.cos(hdg)], axis=1)

        rel = pos[:, None, :] - self.start[None, :, :]  # (n, m, 2)
        along = np.einsum("nmk,mk->nm", rel, self.unit)  # unclipped projection
        perp = rel[:, :, 0] * self.unit[None, :, 1] - rel[:, :, 1] * self.unit[None, :, 0]
        clipped = np.clip(along, 0.0, self.seg_len[None, :])
        lat = np.hypot(perp, along - clipped)  # distance to the segment (clipped point)
        cos_head = hvec @ self.unit.T  # (n, m)

        tol = params.lateral_tolerance_m
        lat_ok = lat <= self.half_width[None, :] + tol
        perp_ok = np.abs(perp) <= self.half_width[None, :] + tol
        head_ok = cos_head >= math.cos(math.radians(params.heading_tolerance_deg))
        past = self.is_last[None, :] & (along > self.seg_len[None, :] + _STOP_EPS_M)
        before = self.is_first[None, :] & (along < 0.0)
        in_range = ~past & ~before
        ok = in_range & lat_ok & head_ok

        score = np.where(ok, lat, np.inf)
        best = np.argmin(score, axis=1)
        rows = np.arange(len(bsms))
        has = np.isfinite(score[rows, best])
        dist = self.remain[best] + self.seg_len[best] - clipped[rows, best]

        is_past = np.any(past & perp_ok & head_ok, axis=1)
        is_away = np.any(in_range & lat_ok & ~head_ok, axis=1)
        is_before = np.any(before & perp_ok & head_ok, axis=1)

        matched: list[MatchedVehicle] = []
        rejected: list[tuple[str, str]] = []
        for i, m in enumerate(bsms):
            if has[i]:
                lane = self.lanes[int(self.lane_of_seg[best[i]])]
                matched.append(
                    MatchedVehicle(
                        vehicle_id=m.vehicle_id,
                        approach_id=lane.approach_id,
                        lane_id=lane.lane_id,
                        signal_group=lane.signal_group,
                        distance=max(float(dist[i]), 0.0),
                        speed=m.speed,
                        accel=m.accel,
                        length=m.length,
                        timestamp=m.timestamp,
                    )
                )
            elif is_past[i]:
                rejected.append((m.vehicle_id, REASON_PAST_STOP_LINE))
            elif is_away[i]:
                rejected.append((m.vehicle_id, REASON_HEADING_AWAY))
            elif is_before[i]:
                rejected.append((m.vehicle_id, REASON_BEFORE_MAP))
            else:
                rejected.append((m.vehicle_id, REASON_OFF_LANE))
        return matched, rejected


def match_vehicles(
    imap: IntersectionMap | PreparedMap, bsms: Sequence[BSM], params: AdvisoryParams
) -> tuple[list[MatchedVehicle], list[tuple[str, str]]]:
    """Convenience wrapper: prepare the MAP if needed and match."""
    prepared = imap if isinstance(imap, PreparedMap) else PreparedMap(imap)
    return prepared.match(bsms, params)

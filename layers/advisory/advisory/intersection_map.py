"""J2735 MAP subset of one signalised intersection: its approaches, lanes and branches.

SI units (m, m/s) in the local metric frame of the messages; lanes run in travel order to their
stop line. Every model is strict like the messages': wrong types, NaN/inf, degenerate polylines
and repeated lane ids raise ``pydantic.ValidationError``, and every size is bounded by
``limits``. The MAP is per-intersection configuration, not per-tick traffic: hence its own module.
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Self

from pydantic import Field, Strict, model_validator

from ._model import _Strict
from .limits import MAX_LANE_LENGTH_M, MAX_LANES, MAX_POLYLINE_POINTS, MAX_SIGNAL_GROUPS
from .messages import Coord, Id, SPaT, SpeedLimit


class Branch(_Strict):
    """Where another lane branches off this one (the road widens into a turn bay).

    node: the polyline node where the branch begins; groups: the branch's signal groups. A
    vehicle upstream of the node may still change into the branch (a BSM does not tell its
    movement), so it may be planned on the union with these greens; past the node it has
    chosen.
    """

    node: Annotated[int, Strict()]
    groups: tuple[Id, ...] = Field(min_length=1, max_length=MAX_SIGNAL_GROUPS)


class Lane(_Strict):
    """Approach lane: centre line (x, y) in travel order, its last point on the stop line.

    speed_limit: this lane's own limit where it differs from its approach's (None: the
    approach's), as a J2735 MAP carries per-lane speed limits.
    merge_nodes: indices of interior polyline nodes where the lane leaves a junction that
    other traffic crosses or joins (J2735 NodeAttributeXY ``mergePoint``); the polyline's first
    node is always taken as an entry.
    movement_groups: the signal groups of the lane's other connections (J2735 connectsTo
    signalGroup) where they differ from ``signal_group``, such as a right turn that is never
    red beside a signalised through movement. The cloud does not know which movement a vehicle
    will take, so the lane is planned on the union of their greens.
    branches: the lanes that branch off this one before its stop line (``Branch``).
    """

    lane_id: Id
    signal_group: Id
    polyline: tuple[tuple[Coord, Coord], ...] = Field(min_length=2, max_length=MAX_POLYLINE_POINTS)
    width: Annotated[float, Strict(), Field(gt=0.0, le=10.0)] = 3.2
    speed_limit: SpeedLimit | None = None
    merge_nodes: tuple[Annotated[int, Strict()], ...] = Field(
        default=(), max_length=MAX_POLYLINE_POINTS
    )
    movement_groups: tuple[Id, ...] = Field(default=(), max_length=MAX_SIGNAL_GROUPS)
    branches: tuple[Branch, ...] = Field(default=(), max_length=MAX_POLYLINE_POINTS)

    @model_validator(mode="after")
    def _non_degenerate(self) -> Self:
        inner = len(self.polyline) - 1
        if any(not 0 < b.node < inner for b in self.branches):
            raise ValueError(f"branch nodes must be interior polyline nodes (1..{inner - 1})")
        if any(a.node >= b.node for a, b in itertools.pairwise(self.branches)):
            raise ValueError("branch nodes must be strictly increasing")
        if any(not 0 < i < inner for i in self.merge_nodes):
            raise ValueError(f"merge_nodes must be interior polyline nodes (1..{inner - 1})")
        if any(a >= b for a, b in itertools.pairwise(self.merge_nodes)):
            raise ValueError("merge_nodes must be strictly increasing")
        length = sum(
            math.dist(a, b) for a, b in zip(self.polyline, self.polyline[1:], strict=False)
        )
        if length <= 0.0:
            raise ValueError("polyline has zero length")
        if length > MAX_LANE_LENGTH_M:
            raise ValueError(f"polyline is {length:.6g} m long, more than {MAX_LANE_LENGTH_M} m")
        return self


class Approach(_Strict):
    approach_id: Id
    speed_limit: SpeedLimit
    lanes: tuple[Lane, ...] = Field(min_length=1, max_length=MAX_LANES)


class IntersectionMap(_Strict):
    """J2735 MAP subset for one signalised intersection."""

    signal_id: Id
    approaches: tuple[Approach, ...] = Field(min_length=1, max_length=MAX_LANES)

    @model_validator(mode="after")
    def _distinct_lanes(self) -> Self:
        ids = [lane.lane_id for a in self.approaches for lane in a.lanes]
        if len(ids) > MAX_LANES:
            raise ValueError(f"{len(ids)} lanes, more than {MAX_LANES}")
        if len(set(ids)) != len(ids):
            repeated = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"lane ids {repeated[:5]} repeat")
        return self

    @property
    def signal_groups(self) -> set[str]:
        return {
            g for a in self.approaches for lane in a.lanes
            for g in (lane.signal_group, *lane.movement_groups,
                      *(g for b in lane.branches for g in b.groups))
        }  # fmt: skip

    def check_spat(self, spat: SPaT) -> None:
        """Raise ValueError when the SPaT does not belong to this MAP or lacks a lane's group."""
        if spat.signal_id != self.signal_id:
            raise ValueError(f"signal_id {spat.signal_id!r} is not {self.signal_id!r}")
        missing = self.signal_groups - set(spat.movements)
        if missing:
            raise ValueError(f"movements lack signal groups {sorted(missing)} of the MAP")

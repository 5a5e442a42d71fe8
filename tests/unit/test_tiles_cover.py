"""tiles_for_map: every point a map matcher can match lies in a returned tile, work is bounded
by the tiles a lane crosses, and a MAP covering too many tiles is refused."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from advisory.intersection_map import Approach, IntersectionMap, Lane
from advisory.limits import MAX_LANE_LENGTH_M
from advisory.tiles import MAX_MAP_TILES, tile_key, tiles_for_map

coord = st.floats(-1000.0, 1000.0, allow_nan=False)


def one_lane(points: list[tuple[float, float]], width: float = 3.2) -> IntersectionMap:
    lane = Lane(lane_id="L", signal_group="g", polyline=tuple(points), width=width)
    return IntersectionMap(
        signal_id="S", approaches=(Approach(approach_id="A", speed_limit=15.0, lanes=(lane,)),)
    )


@settings(max_examples=200, deadline=None)
@given(
    pts=st.lists(st.tuples(coord, coord), min_size=2, max_size=5, unique=True),
    size=st.sampled_from([25.0, 37.5, 100.0, 500.0]),
    tol=st.sampled_from([0.0, 0.5, 20.0]),
    u=st.floats(0.0, 1.0),
    side=st.floats(-1.0, 1.0),
)
def test_every_matchable_point_is_in_a_tile(
    pts: list[tuple[float, float]], size: float, tol: float, u: float, side: float
) -> None:
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
    assume(1e-6 < length <= MAX_LANE_LENGTH_M)
    imap = one_lane(pts)
    tiles = set(tiles_for_map(imap, size, tol, max_tiles=10**6))
    reach = 1.6 + tol
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        seg = math.hypot(x1 - x0, y1 - y0)
        if seg == 0.0:
            continue
        nx, ny = -(y1 - y0) / seg, (x1 - x0) / seg  # unit normal
        px = x0 + u * (x1 - x0) + side * reach * nx
        py = y0 + u * (y1 - y0) + side * reach * ny
        assert tile_key(px, py, size) in tiles


def test_tiles_are_near_the_lane_only() -> None:
    tiles = tiles_for_map(one_lane([(0.0, -1.6), (1990.0, -1.6)]), 500.0, 0.5)
    # within 2.1 m of the y = 0 and x = 0 tile boundaries: both rows, x tiles -1..3
    assert tiles == tuple(sorted(f"{i}:{j}" for i in range(-1, 4) for j in (-1, 0)))
    far = tiles_for_map(one_lane([(10.0, -100.0), (1990.0, -100.0)]), 500.0, 0.5)
    assert far == tuple(sorted(f"{i}:-1" for i in range(4)))


def test_a_map_covering_too_many_tiles_is_refused() -> None:
    long = one_lane([(-4000.0, 0.0), (4000.0, 1.0)])
    with pytest.raises(ValueError, match="more than 1024 tiles"):
        tiles_for_map(long, 1.0, max_tiles=MAX_MAP_TILES)
    assert len(tiles_for_map(long, 500.0)) == 18 * 2  # x -4000..4000 (+ margin), two rows

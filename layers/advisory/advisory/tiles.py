"""Map tiles: the partition key of the CV trajectory table.

A CV files its BSM under the square tile that contains it; an intersection's assigner Queries
only the tiles near its MAP lanes, so it never reads the whole corridor (and never Scans).
"""

from __future__ import annotations

import itertools
import math

from .intersection_map import IntersectionMap

# More tiles than this for one MAP is a corrupt MAP or a tile size far too small for it: every
# tile costs the assigner a Query per tick.
MAX_MAP_TILES = 1024


def tile_key(x: float, y: float, tile_size_m: float) -> str:
    """Tile id of the point (x, y) in the local metric frame."""
    return f"{math.floor(x / tile_size_m)}:{math.floor(y / tile_size_m)}"


def tiles_for_map(
    imap: IntersectionMap,
    tile_size_m: float,
    lateral_tolerance_m: float = 0.0,
    max_tiles: int = MAX_MAP_TILES,
) -> tuple[str, ...]:
    """Every tile that holds a point within a lane's half width (+ the map matcher's lateral
    tolerance) of its centre line, in a stable order.

    The grid is walked cell by cell along each segment (Amanatides & Woo), so the work is
    proportional to the tiles a lane crosses, and no clipped corner of a tile is skipped.
    Raises ValueError when the MAP covers more than ``max_tiles`` tiles.
    """
    cells: set[tuple[int, int]] = set()
    for approach in imap.approaches:
        for lane in approach.lanes:
            margin = lane.width / 2.0 + lateral_tolerance_m
            for a, b in itertools.pairwise(lane.polyline):
                _add_segment(cells, a, b, tile_size_m, margin)
                if len(cells) > max_tiles:
                    raise ValueError(
                        f"MAP {imap.signal_id!r} covers more than {max_tiles} tiles of "
                        f"{tile_size_m:g} m"
                    )
    return tuple(sorted(f"{i}:{j}" for i, j in cells))


def _add_segment(
    cells: set[tuple[int, int]],
    a: tuple[float, float],
    b: tuple[float, float],
    size: float,
    margin: float,
) -> None:
    """Add the cells the segment a-b crosses and the neighbours within ``margin`` of it."""
    (x0, y0), (x1, y1) = a, b
    ix, iy = math.floor(x0 / size), math.floor(y0 / size)
    ex, ey = math.floor(x1 / size), math.floor(y1 / size)
    dx, dy = x1 - x0, y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    # Parameter t in [0, 1] along the segment at the next vertical / horizontal grid line.
    tx = ((ix + (sx > 0)) * size - x0) / dx if dx else math.inf
    ty = ((iy + (sy > 0)) * size - y0) / dy if dy else math.inf
    dtx = size / abs(dx) if dx else math.inf
    dty = size / abs(dy) if dy else math.inf
    rings = math.ceil(margin / size)
    cells.add((ex, ey))  # the walk's last cell, whatever float rounding did on the way
    for _ in range(abs(ex - ix) + abs(ey - iy) + 1):
        for ni in range(ix - rings, ix + rings + 1):
            for nj in range(iy - rings, iy + rings + 1):
                if (ni, nj) in cells:
                    continue
                if (ni, nj) == (ix, iy) or _segment_meets_box(
                    x0,
                    y0,
                    x1,
                    y1,
                    ni * size - margin,
                    nj * size - margin,
                    (ni + 1) * size + margin,
                    (nj + 1) * size + margin,
                ):
                    cells.add((ni, nj))
        if tx < ty:
            ix, tx = ix + sx, tx + dtx
        else:
            iy, ty = iy + sy, ty + dty


def _segment_meets_box(
    x0: float, y0: float, x1: float, y1: float, bx0: float, by0: float, bx1: float, by1: float
) -> bool:
    """Liang-Barsky: whether the segment intersects the closed box."""
    lo, hi = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - bx0), (dx, bx1 - x0), (-dy, y0 - by0), (dy, by1 - y0)):
        if p == 0.0:
            if q < 0.0:
                return False
            continue
        t = q / p
        if p < 0.0:
            lo = max(lo, t)
        else:
            hi = min(hi, t)
        if lo > hi:
            return False
    return True

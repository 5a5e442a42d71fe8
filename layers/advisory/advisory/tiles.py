"""Map tiles: the partition key of the CV trajectory table.

A CV files its BSM under the square tile that contains it; an intersection's assigner Queries
only the tiles its MAP lanes cross, so it never reads the whole corridor (and never Scans).
"""

from __future__ import annotations

import itertools
import math

from .messages import IntersectionMap


def tile_key(x: float, y: float, tile_size_m: float) -> str:
    """Tile id of the point (x, y) in the local metric frame."""
    return f"{math.floor(x / tile_size_m)}:{math.floor(y / tile_size_m)}"


def tiles_for_map(imap: IntersectionMap, tile_size_m: float) -> tuple[str, ...]:
    """Every tile crossed by a lane polyline of the MAP, in a stable order."""
    keys: set[str] = set()
    step = tile_size_m / 4.0
    for approach in imap.approaches:
        for lane in approach.lanes:
            pts = lane.polyline
            for (x0, y0), (x1, y1) in itertools.pairwise(pts):
                n = max(1, math.ceil(math.dist((x0, y0), (x1, y1)) / step))
                for i in range(n + 1):
                    t = i / n
                    keys.add(tile_key(x0 + t * (x1 - x0), y0 + t * (y1 - y0), tile_size_m))
    return tuple(sorted(keys))

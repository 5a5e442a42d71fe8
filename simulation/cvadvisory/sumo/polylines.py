"""Polyline geometry of MAP lanes (x, y in metres, upstream first)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

Point = tuple[float, float]
SAME_POINT_M = 1e-3
NODE_MATCH_M = 0.01


def tail(points: Sequence[Point], keep_m: float) -> list[Point]:
    """The last `keep_m` metres of a polyline."""
    out = [points[-1]]
    left = keep_m
    for a, b in zip(reversed(points[:-1]), reversed(points[1:]), strict=True):
        seg = math.dist(a, b)
        if seg >= left:
            t = left / seg if seg > 0 else 0.0
            out.append((b[0] + (a[0] - b[0]) * t, b[1] + (a[1] - b[1]) * t))
            break
        out.append(a)
        left -= seg
    return out[::-1]


def polyline_length(points: Sequence[Point]) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(points))


def node_at(polyline: Sequence[Point], distance: float) -> int | None:
    """The interior polyline node at `distance` from the stop line (None: no such node)."""
    to_stop = [0.0]
    for a, b in itertools.pairwise(reversed(polyline)):
        to_stop.append(to_stop[-1] + math.dist(a, b))
    to_stop.reverse()
    i = min(range(len(to_stop)), key=lambda k: abs(to_stop[k] - distance))
    if 0 < i < len(polyline) - 1 and abs(to_stop[i] - distance) < NODE_MATCH_M:
        return i
    return None


def extend(
    pieces: list[list[Point]], step: Sequence[Sequence[Point]], length: float, range_m: float
) -> float:
    """Append upstream pieces (downstream first) up to `range_m`; returns the new length."""
    for piece in step:
        piece_len = polyline_length(piece)
        if length + piece_len >= range_m:
            pieces.append(tail(piece, range_m - length))
            return range_m
        pieces.append(list(piece))
        length += piece_len
    return length


def stitch(pieces: Iterable[Sequence[Point]]) -> list[Point]:
    out: list[Point] = []
    for piece in pieces:
        for p in piece:
            if not out or math.dist(out[-1], p) > SAME_POINT_M:
                out.append(p)
    return out

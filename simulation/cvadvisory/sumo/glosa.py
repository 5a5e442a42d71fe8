"""The `sumo-glosa` baseline's configuration: SUMO's own GLOSA device, set up like our advisory.

`sumo-glosa`: SUMO's device.glosa on the CV types only, range = our advisory range (the longest
MAP approach), min-speed = S_max - 10 mph, max-speedfactor 1.0 (never above the limit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from advisory.intersection_map import IntersectionMap

from .maps import approach_length

MPH = 0.44704
GLOSA_MIN_OFFSET_MPS = 10.0 * MPH


def glosa_options(maps: Sequence[IntersectionMap]) -> list[str]:
    """SUMO options of the GLOSA baseline, from the MAPs (range and speed limit)."""
    rng = math.ceil(max(approach_length(m) for m in maps))
    s_max = max(a.speed_limit for m in maps for a in m.approaches)
    return [
        "--device.glosa.range",
        str(rng),
        "--device.glosa.min-speed",
        f"{max(0.0, s_max - GLOSA_MIN_OFFSET_MPS):.3f}",
        "--device.glosa.max-speedfactor",
        "1.0",
    ]

"""Demand of a run in veh/h/lane, for labelling results the way traffic engineers read them.

Nominal when the measured vehicles come from ``<flow>``s whose rate the route file states
(``period="exp(λ)"``, ``period``, ``vehsPerHour``, ``probability``, or ``number`` over
``begin``-``end``): each flow's rate divided by the lane count of its first edge, averaged over
the flows weighted by rate. Otherwise (trips, open-ended flows) measured from tripinfo: per
departure edge the departures per hour of the departure span, divided by its lane count, averaged
over edges weighted by departures.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Set
from pathlib import Path

from .xmlfiles import parse_xml

_EXP = re.compile(r"^\s*exp\(\s*([0-9.eE+-]+)\s*\)\s*$")


def flow_rate_veh_h(flow: ET.Element) -> float | None:
    """Vehicles per hour a <flow> inserts, when its attributes state a rate."""
    if (v := flow.get("vehsPerHour")) is not None:
        return float(v)
    if (p := flow.get("period")) is not None:
        m = _EXP.match(p)
        if m:
            return 3600.0 * float(m.group(1))
        return 3600.0 / float(p) if float(p) > 0.0 else None
    if (prob := flow.get("probability")) is not None:
        return 3600.0 * float(prob)
    number, begin, end = flow.get("number"), flow.get("begin", "0"), flow.get("end")
    if number is not None and end is not None and float(end) > float(begin):
        return 3600.0 * float(number) / (float(end) - float(begin))
    return None


def nominal_per_lane(
    routes: Iterable[Path], vtypes: Set[str] | None, lanes_of: Mapping[str, int]
) -> float | None:
    """Rate-weighted mean of the measured flows' veh/h per lane of their first edge."""
    named: dict[str, str] = {}
    flows: list[ET.Element] = []
    for path in routes:
        root = parse_xml(path).getroot()
        for el in root:
            if el.tag == "route" and el.get("id"):
                named[el.get("id", "")] = el.get("edges", "")
            elif el.tag == "flow" and (vtypes is None or el.get("type") in vtypes):
                flows.append(el)
            elif el.tag in ("vehicle", "trip") and (vtypes is None or el.get("type") in vtypes):
                return None  # individual vehicles: no stated rate
    total = weighted = 0.0
    for f in flows:
        rate = flow_rate_veh_h(f)
        inline = f.find("route")
        edges = (inline.get("edges", "") if inline is not None else None) or named.get(
            f.get("route", ""), ""
        )
        first = f.get("from") or (edges.split()[0] if edges.split() else "")
        lanes = lanes_of.get(first, 0)
        if rate is None or lanes <= 0:
            return None
        total += rate
        weighted += rate * rate / lanes
    return weighted / total if total > 0.0 else None


def measured_per_lane(
    departures: Iterable[tuple[str, float]], lanes_of: Mapping[str, int]
) -> float | None:
    """(departure edge, depart time) pairs -> departure-weighted mean veh/h per lane."""
    by_edge: dict[str, list[float]] = {}
    for edge, t in departures:
        if math.isfinite(t):
            by_edge.setdefault(edge, []).append(t)
    total = weighted = 0.0
    for edge, ts in by_edge.items():
        span = max(ts) - min(ts)
        lanes = lanes_of.get(edge, 0)
        if len(ts) < 2 or span <= 0.0 or lanes <= 0:
            continue
        rate = 3600.0 * (len(ts) - 1) / span / lanes
        total += len(ts)
        weighted += len(ts) * rate
    return weighted / total if total > 0.0 else None

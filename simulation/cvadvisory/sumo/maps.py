"""MAPs (J2735 subset) of a SUMO network's traffic lights: each lane is a path upstream.

Stop-line lanes are the incoming lanes of a traffic light's controlled links. Each one becomes a
MAP lane whose polyline starts upstream and ends on its stop line: from the stop-line lane the
path runs back through its predecessor lanes (SUMO connections, including the internal lanes
inside a junction, so a 0.2 m stub between two joined junctions gets the approach behind it)
across unsignalised junctions, until the next link upstream is signalised (the previous signal's
junction, whichever traffic light that is), the network ends, or the path is
``advisory_range_m`` long (its upstream end is then cut at exactly that length).

Every lane of the network belongs to at most one path, so no two MAP lanes overlap and a vehicle
on a lane always matches one place (``mapmatch``):
- diverge: a lane feeding several lanes (a lane that splits into a turn bay, or an unsignalised
  fork towards two signals) belongs to the path of its preferred successor: the straight
  connection first, then the successor laterally in line with it (smallest offset between the
  lane's end and the successor's start), then the id. The other successors' paths begin where
  they branch off: a vehicle bound for the bay is matched to the through lane until it enters
  the bay (a BSM does not tell intent). So where the road widens into a bay whose signal
  differs from the through lane's (its states differ in some phase of the running program,
  `link_states`; without it, where the links differ), the through lane carries the bay's groups
  upstream of the split (``Lane.branches``, docs/TUNING.md items 19-20);
- merge: of the lanes whose preferred successor is the same lane, the path continues through the
  straight one, then the one on the higher-priority edge, then the one in line, then the id;
  the others (a side street joining at an unsignalised junction) are not in any MAP, and their
  vehicles are advised once they are on a mapped lane.
Where a path crosses an unsignalised junction of three or more roads (not a node that only
joins two edges of one road, such as a lane-count change), the node where the path leaves the
junction is a ``Lane.merge_nodes`` entry (J2735 ``mergePoint``): vehicles just through it are
left free like those just through the junction at the path's upstream end (``entry_buffer_m``).
Each MAP lane's signal group is the link index of its straight controlled connection (else its
first one) among the links the running program ever shows green (``usable_groups``). Speed limits
come from the lanes: a path's limit is its slowest normal lane (junction-internal lanes are slow
on turns by geometry, not by regulation); an approach's (the stop-line edge's) limit is its
fastest path's, and a lane whose limit differs carries its own ``Lane.speed_limit``.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import sumolib

from advisory.intersection_map import Approach, Branch, IntersectionMap, Lane

from .intersections import link_class
from .netlinks import (
    Link,
    is_junction,
    is_vehicle_lane,
    links_into,
    merge_key,
    signal_groups,
    via_pieces,
)
from .polylines import Point, extend, node_at, polyline_length, stitch, tail
from .signal_ids import wire_id_problem
from .v2x import SignalProgram

DEFAULT_RANGE_M = 600.0


@dataclass(frozen=True)
class PathInfo:
    """How one MAP lane's path was built (for `cvadvisory map` and tests)."""

    signal_id: str
    approach_id: str
    lane_id: str
    signal_group: str
    length_m: float
    speed_limit: float
    lanes: tuple[str, ...]  # normal lanes, upstream first
    # why it starts where it does: "range" (cut at the advisory range), "signal" (a signalised
    # link upstream), "boundary" (no predecessor), "shared" (predecessors on other paths)
    start: str


@dataclass(frozen=True)
class _LaneDraft:
    lane_id: str
    signal_group: str
    polyline: tuple[Point, ...]
    width: float
    merge_nodes: tuple[int, ...]
    movement_groups: tuple[str, ...]
    branches: tuple[Branch, ...]


def _read(net: sumolib.net.Net | Path | str) -> sumolib.net.Net:
    if isinstance(net, sumolib.net.Net):
        return net
    return sumolib.net.readNet(str(net), withInternal=True)


def derive_maps(
    net: sumolib.net.Net | Path | str,
    usable_groups: Mapping[str, set[str]] | None = None,
    advisory_range_m: float = DEFAULT_RANGE_M,
    link_states: Mapping[str, Sequence[str]] | None = None,
) -> tuple[list[IntersectionMap], list[PathInfo]]:
    """MAPs of every traffic light with a mapped lane, and how each path was built.

    `net` should be read with internal edges (a path is stitched through junctions with them).
    usable_groups: signal id -> groups the running program ever shows green (lanes with none
    are left out: no SPaT could describe them); None: every controlled link.
    link_states: signal id -> the running program's phase states; links whose states agree in
    every phase count as one signal at a diverge (None: only equal link indices do).
    """
    if advisory_range_m <= 0:
        raise ValueError("advisory_range_m must be positive")
    net = _read(net)
    # Stop-line lanes (roots) and their signal/group.
    roots: dict[str, tuple[str, tuple[str, tuple[str, ...]]]] = {}
    stop_lanes: set[str] = set()
    for tls in sorted(net.getTrafficLights(), key=lambda t: t.getID()):
        tls_id = tls.getID()
        usable = None if usable_groups is None else usable_groups.get(tls_id, set())
        on_wire = wire_id_problem(tls_id) is None
        for in_lane, _out, _idx in tls.getConnections():
            lane_id = in_lane.getID()
            stop_lanes.add(lane_id)
            if lane_id in roots or not is_vehicle_lane(in_lane) or not on_wire:
                continue
            found = signal_groups(in_lane, tls_id, usable)
            if found is not None:
                roots[lane_id] = (tls_id, found)
    lanes = {lid: net.getLane(lid) for lid in roots}

    # Explore upstream (Dijkstra on the distance to a stop line) over unsignalised links.
    dist: dict[str, float] = {lid: ln.getLength() for lid, ln in lanes.items()}
    links_in: dict[str, list[Link]] = {}
    heap = [(d, lid) for lid, d in dist.items()]
    heapq.heapify(heap)
    done: set[str] = set()
    while heap:
        d, lid = heapq.heappop(heap)
        if lid in done:
            continue
        done.add(lid)
        links = [
            lk
            for lk in links_into(net, lanes[lid])
            if not lk.signalised and lk.pred.getID() not in stop_lanes
        ]
        links_in[lid] = links
        for lk in links:
            if d + lk.via_length >= advisory_range_m:
                continue
            pid = lk.pred.getID()
            nd = d + lk.via_length + lk.pred.getLength()
            if nd < dist.get(pid, math.inf):
                dist[pid] = nd
                lanes[pid] = lk.pred
                heapq.heappush(heap, (nd, pid))

    # Each explored lane's preferred successor (diverge rule), then each lane's path child
    # (merge rule): the parent links form a forest whose root-to-leaf chains are the paths.
    succ_links: dict[str, list[Link]] = {}
    for links in links_in.values():
        for lk in links:
            if lk.pred.getID() in done:
                succ_links.setdefault(lk.pred.getID(), []).append(lk)
    straight_root = {
        lid: any(
            c.getDirection() == "s" and str(c.getTLLinkIndex()) == group
            for c in lanes[lid].getOutgoing()
        )
        for lid, (_tls, (group, _others)) in roots.items()
    }
    preferred: dict[str, Link] = {}
    # Unsignalised links can form loops upstream of a stop line (a one-way block, a
    # roundabout): a lane whose choice is being made counts as leading nowhere.
    choosing: set[str] = set()

    def through(lid: str) -> bool:
        """Whether the lane's preferred chain ends in a straight movement at a stop line."""
        seen: set[str] = set()
        while lid not in straight_root:
            lk = prefer(lid) if lid not in seen else None
            if lk is None or lk.direction != "s":
                return False
            seen.add(lid)
            lid = lk.succ.getID()
        return straight_root[lid]

    def prefer(pid: str) -> Link | None:
        if pid not in preferred and pid in succ_links and pid not in choosing:
            choosing.add(pid)
            preferred[pid] = min(
                succ_links[pid],
                key=lambda lk: (
                    lk.direction != "s",
                    not through(lk.succ.getID()),
                    lk.index_jump,
                    round(lk.offset, 1),
                    lk.succ.getID(),
                ),
            )
            choosing.discard(pid)
        return preferred.get(pid)

    for pid in sorted(succ_links, key=lambda x: dist[x]):
        prefer(pid)
    children: dict[str, list[Link]] = {}
    for lk in preferred.values():
        children.setdefault(lk.succ.getID(), []).append(lk)

    def root_of(lid: str) -> str | None:
        """The stop-line lane that `lid`'s path leads to (None: a loop of preferred links)."""
        seen: set[str] = set()
        while lid not in roots:
            if lid in seen or lid not in preferred:
                return None
            seen.add(lid)
            lid = preferred[lid].succ.getID()
        return lid

    def signals(root: str) -> frozenset[tuple[str, ...]]:
        """The signals of a stop-line lane's movements (states in every phase, else link ids)."""
        tls_id, (group, others) = roots[root]
        states = None if link_states is None else link_states.get(tls_id)
        return frozenset(
            (tls_id, str(i)) if states is None else tuple(link_class(ph[int(i)]) for ph in states)
            for i in (group, *others)
        )

    def bays(lid: str) -> list[str]:
        """The stop-line lanes a lane feeds where its road widens (a node of one road, not a
        junction), when their signals differ (a turn bay with its own phase); else none."""
        links = succ_links.get(lid, [])
        if not links or is_junction(links[0]):
            return []
        ends = sorted({r for lk in links if (r := root_of(lk.succ.getID())) is not None})
        return ends if len({signals(r) for r in ends}) > 1 else []

    infos: list[PathInfo] = []
    by_signal: dict[str, dict[str, list[tuple[_LaneDraft, float]]]] = {}
    for root_id, (tls_id, (group, others)) in roots.items():
        root = lanes[root_id]
        shape = [(float(x), float(y)) for x, y in root.getShape()]
        if polyline_length(shape) > advisory_range_m:
            shape = tail(shape, advisory_range_m)
        pieces = [shape]
        normal = [root]
        length = polyline_length(shape)
        start = "boundary"
        current, seen = root_id, {root_id}
        merges: list[float] = []  # distances from the stop line of the junctions crossed
        splits: list[tuple[float, tuple[str, ...]]] = []  # (distance, groups) of the bays
        while True:
            if length >= advisory_range_m:
                start = "range"
                break
            cands = [lk for lk in children.get(current, []) if lk.pred.getID() not in seen]
            if not cands:
                incoming = links_into(net, lanes[current])
                signalised = [lk for lk in incoming if lk.signalised]
                if signalised:
                    # The previous signal's junction: its internal lanes are part of the
                    # approach (a vehicle past that stop line already heads for this one).
                    start = "signal"
                    via = via_pieces(min(signalised, key=merge_key))
                    length = extend(pieces, via, length, advisory_range_m)
                elif incoming:
                    start = "shared"
                break
            lk = min(cands, key=merge_key)
            # Upstream of a bay its movements are possible too (a vehicle's movement is unknown
            # until it picks a lane): planned there on the union of the greens.
            bay_groups = [
                g
                for r in bays(lk.pred.getID())
                if roots[r][0] == tls_id  # one SPaT cannot cover a fork to another signal
                for g in (roots[r][1][0], *roots[r][1][1])
            ]
            if bay_groups:
                splits.append((length, tuple(bay_groups)))
            if is_junction(lk):
                merges.append(length)
            step = [*via_pieces(lk), [(float(x), float(y)) for x, y in lk.pred.getShape()]]
            length = extend(pieces, step, length, advisory_range_m)
            normal.append(lk.pred)
            current = lk.pred.getID()
            seen.add(current)
        if length >= advisory_range_m:
            start = "range"
        polyline = stitch(reversed(pieces))
        limit = min(float(ln.getSpeed()) for ln in normal)
        movement = tuple(sorted(set(others) - {group}, key=int))
        branches = []
        for at, bay in splits:
            node = node_at(polyline, at)
            extra = tuple(sorted(set(bay) - {group, *movement}, key=int))
            if node is not None and extra:
                branches.append(Branch(node=node, groups=extra))
        lane = _LaneDraft(
            root_id,
            group,
            tuple(polyline),
            float(min(max(root.getWidth(), 0.1), 10.0)),
            tuple(sorted({n for m in merges if (n := node_at(polyline, m)) is not None})),
            movement,
            tuple(sorted(branches, key=lambda b: b.node)),
        )
        edge_id = root.getEdge().getID()
        by_signal.setdefault(tls_id, {}).setdefault(edge_id, []).append((lane, limit))
        infos.append(
            PathInfo(
                signal_id=tls_id,
                approach_id=edge_id,
                lane_id=root_id,
                signal_group=group,
                length_m=polyline_length(polyline),
                speed_limit=limit,
                lanes=tuple(ln.getID() for ln in reversed(normal)),
                start=start,
            )
        )
    maps = [
        IntersectionMap(signal_id=sid, approaches=_approaches(edges))
        for sid, edges in sorted(by_signal.items())
    ]
    return maps, sorted(infos, key=lambda p: (p.signal_id, p.approach_id, p.lane_id))


def _approaches(edges: Mapping[str, list[tuple[_LaneDraft, float]]]) -> tuple[Approach, ...]:
    out = []
    for edge_id, drafts in sorted(edges.items()):
        limit = max(lim for _d, lim in drafts)
        lanes = tuple(
            Lane(
                lane_id=d.lane_id,
                signal_group=d.signal_group,
                polyline=d.polyline,
                width=d.width,
                speed_limit=None if lim == limit else lim,
                merge_nodes=d.merge_nodes,
                movement_groups=d.movement_groups,
                branches=d.branches,
            )
            for d, lim in sorted(drafts, key=lambda x: x[0].lane_id)
        )
        out.append(Approach(approach_id=edge_id, speed_limit=limit, lanes=lanes))
    return tuple(out)


def maps_from_net(
    net: sumolib.net.Net | Path | str,
    usable_groups: Mapping[str, set[str]] | None = None,
    advisory_range_m: float = DEFAULT_RANGE_M,
) -> list[IntersectionMap]:
    """One MAP per traffic light of the net that has a mapped lane (see the module docstring)."""
    return derive_maps(net, usable_groups, advisory_range_m)[0]


def maps_for_programs(
    net: sumolib.net.Net | Path | str,
    programs: Mapping[str, SignalProgram],
    advisory_range_m: float = DEFAULT_RANGE_M,
) -> tuple[list[IntersectionMap], list[PathInfo]]:
    """derive_maps for the programs SUMO runs: the signals that have one, the links they show
    green, their states at diverges."""
    maps, infos = derive_maps(
        net,
        {sid: set(p.groups) for sid, p in programs.items()},
        advisory_range_m,
        {sid: [ph.state for ph in p.phases] for sid, p in programs.items()},
    )
    return (
        [m for m in maps if m.signal_id in programs],
        [p for p in infos if p.signal_id in programs],
    )


def lane_length(lane: Lane) -> float:
    return polyline_length(lane.polyline)


def branch_points(lane: Lane) -> list[tuple[float, tuple[str, ...]]]:
    """(distance from the stop line, groups) of each of the lane's branches."""
    return [(polyline_length(lane.polyline[b.node :]), b.groups) for b in lane.branches]


def approach_length(imap: IntersectionMap) -> float:
    """Longest lane path of the MAP (m): the range within which CVs are advised."""
    return max(lane_length(ln) for ap in imap.approaches for ln in ap.lanes)

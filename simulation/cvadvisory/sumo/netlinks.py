"""The connections of a SUMO net that MAP paths follow upstream: which links lead into a lane
(through the junction's internal lanes), the order in which a path prefers them, and a lane's
signal groups."""

from __future__ import annotations

import math
from dataclasses import dataclass

import sumolib

from .polylines import Point

# Vehicle classes a MAP lane must allow one of (sidewalks and bike lanes are not approaches).
VEHICLE_CLASSES = ("passenger", "bus", "truck", "delivery", "taxi", "coach", "motorcycle")


@dataclass(frozen=True)
class Link:
    pred: sumolib.net.lane.Lane
    succ: sumolib.net.lane.Lane
    via: tuple[sumolib.net.lane.Lane, ...]  # internal lanes, in travel order
    direction: str
    signalised: bool

    @property
    def via_length(self) -> float:
        return float(sum(v.getLength() for v in self.via))

    @property
    def offset(self) -> float:
        """Lateral jump (m) from the predecessor's end direction to the successor's start."""
        shape = self.pred.getShape()
        (x0, y0), (x1, y1) = shape[-2], shape[-1]
        sx, sy = self.succ.getShape()[0]
        seg = math.hypot(x1 - x0, y1 - y0)
        if seg == 0.0:
            return math.dist((x1, y1), (sx, sy))
        return float(abs((x1 - x0) * (sy - y1) - (y1 - y0) * (sx - x1)) / seg)

    @property
    def index_jump(self) -> int:
        return int(abs(self.pred.getIndex() - self.succ.getIndex()))


def is_vehicle_lane(lane: sumolib.net.lane.Lane) -> bool:
    return any(lane.allows(c) for c in VEHICLE_CLASSES)


def links_into(net: sumolib.net.Net, lane: sumolib.net.lane.Lane) -> list[Link]:
    """Connections from normal lanes into `lane` (turnarounds excluded)."""
    out: list[Link] = []
    for from_edge, conns in lane.getEdge().getIncoming().items():
        if from_edge.isSpecial():
            continue
        for c in conns:
            if c.getToLane() != lane or c.getDirection() == "t":
                continue
            via: list[sumolib.net.lane.Lane] = []
            vid = c.getViaLaneID()
            while vid:
                try:
                    v = net.getLane(vid)
                except KeyError:  # net read without internal edges: no junction shapes
                    break
                via.append(v)
                nxt = [x for x in v.getOutgoing() if x.getToLane() == lane]
                vid = nxt[0].getViaLaneID() if nxt else ""
            out.append(
                Link(c.getFromLane(), lane, tuple(via), c.getDirection(), bool(c.getTLSID()))
            )
    return out


def signal_groups(
    lane: sumolib.net.lane.Lane, tls_id: str, usable: set[str] | None
) -> tuple[str, tuple[str, ...]] | None:
    """The lane's signal group (its through connection's, else its first's) and those of its
    other connections (``Lane.movement_groups``)."""
    conns = [
        c
        for c in lane.getOutgoing()
        if c.getTLSID() == tls_id
        and c.getTLLinkIndex() >= 0
        and (usable is None or str(c.getTLLinkIndex()) in usable)
    ]
    if not conns:
        return None
    straight = [c for c in conns if c.getDirection() == "s"]
    group = str((straight or conns)[0].getTLLinkIndex())
    others = sorted({str(c.getTLLinkIndex()) for c in conns} - {group}, key=int)
    return group, tuple(others)


def merge_key(lk: Link) -> tuple[bool, int, int, float, str]:
    """Order of the links into one lane: which predecessor the path continues through."""
    return (
        lk.direction != "s",
        -lk.pred.getEdge().getPriority(),
        lk.index_jump,
        round(lk.offset, 1),
        lk.pred.getID(),
    )


def is_junction(lk: Link) -> bool:
    """Whether the link's node joins three or more roads (other traffic crosses or merges
    there), not just two edges of one road."""
    node = lk.pred.getEdge().getToNode()
    roads = {e.getFromNode().getID() for e in node.getIncoming() if not e.isSpecial()}
    roads |= {e.getToNode().getID() for e in node.getOutgoing() if not e.isSpecial()}
    return len(roads) >= 3


def via_pieces(lk: Link) -> list[list[Point]]:
    """The link's internal lanes, upstream first."""
    return [[(float(x), float(y)) for x, y in v.getShape()] for v in reversed(lk.via)]

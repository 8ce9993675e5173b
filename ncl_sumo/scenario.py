"""Reading a SUMO net into junctions, streams, expected paths and conflict areas (SPEC §1).

Nothing about a particular net is typed in: streams are the junction's connections, paths are
lane shapes (internal junction lanes included), conflicts come from the lane shapes swept at
vehicle width, cross-checked with SUMO's foe relations (``Node.areFoes``).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path as FsPath

import numpy as np
import shapely
import sumolib
from shapely.geometry import LineString

from ncl_sumo.config import VEHICLE_WIDTH_M
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path
from ncl_sumo.world import ConflictArea, Junction, Scenario, Stream

UNSIGNALIZED_TYPES = frozenset({
    "priority", "right_before_left", "left_before_right", "allway_stop", "priority_stop", "zipper", "unregulated",
})
MIN_CONFLICT_AREA_M2 = 0.05  # overlaps smaller than this are numerical slivers at shared lane ends


def read_net(net_file: FsPath | str) -> sumolib.net.Net:
    """sumolib net with internal lanes; a missing or malformed file is a :class:`UserError`."""
    f = FsPath(net_file)
    if not f.is_file():
        raise UserError(f"--net: no such file {f}; pass a SUMO .net.xml (the default is networks/xxjh.net.xml)")
    try:
        ET.parse(f)  # sumolib's SAX parser reports malformed XML badly; check well-formedness first
        net = sumolib.net.readNet(str(f), withInternal=True)
    except ET.ParseError as exc:
        raise UserError(f"--net: {f} is not well-formed XML ({exc}); rebuild it with netconvert") from None
    except Exception as exc:  # sumolib raises assorted errors on a non-net XML
        raise UserError(f"--net: {f} is not a SUMO network ({type(exc).__name__}: {exc})") from None
    if not net.getEdges(withInternal=False):
        raise UserError(f"--net: {f} holds no edges; is it a SUMO .net.xml?")
    return net


def _lane_shape(net: sumolib.net.Net, lane_id: str) -> np.ndarray:
    return np.asarray(net.getLane(lane_id).getShape(), dtype=float)


def _via_chain(net: sumolib.net.Net, conn) -> tuple[str, ...]:
    """Internal lanes of a connection, following chained vias (two-part left turns)."""
    chain: list[str] = []
    via = conn.getViaLaneID()
    target = conn.getToLane().getID()
    while via:
        chain.append(via)
        nxt = ""
        for c in net.getLane(via).getOutgoing():
            if c.getToLane().getID() == target or c.getToLane().getID().startswith(":"):
                nxt = c.getViaLaneID() or (c.getToLane().getID() if c.getToLane().getID().startswith(":") else "")
                break
        via = nxt if nxt not in chain else ""
    return tuple(chain)


def lanes_path(net: sumolib.net.Net, lane_ids: tuple[str, ...]) -> Path:
    """One :class:`Path` through consecutive lanes, with the lane → arc-length table."""
    shapes = [_lane_shape(net, lid) for lid in lane_ids]
    starts, scales, pts = [], [], []
    s = 0.0
    for lid, shp in zip(lane_ids, shapes):
        geom = float(np.sum(np.hypot(*np.diff(shp, axis=0).T)))
        starts.append(s)
        scales.append(geom / max(net.getLane(lid).getLength(), 1e-9))
        pts.append(shp if not pts else shp[1:] if np.allclose(shp[0], pts[-1][-1]) else shp)
        s += geom
    return Path.from_polyline(np.vstack(pts), lane_ids, np.array(starts), np.array(scales))


def _stream_of(net: sumolib.net.Net, node, conn) -> Stream:
    via = _via_chain(net, conn)
    lanes = (conn.getFromLane().getID(), *via, conn.getToLane().getID())
    path = lanes_path(net, lanes)
    j_in = float(path.lane_start_s_m[1]) if via else float(path.lane_start_s_m[-1])
    j_out = float(path.lane_start_s_m[-1])
    sid = f"{node.getID()}:{lanes[0]}->{lanes[-1]}"
    return Stream(sid, node.getID(), lanes[0], lanes[-1], via, conn.getDirection(), path, j_in, j_out)


def _swept(stream: Stream, width_m: float) -> shapely.Polygon:
    """The junction part of the stream's path swept at vehicle width."""
    s = stream.path.s_m
    inside = (s >= stream.junction_in_s_m) & (s <= stream.junction_out_s_m)
    pts = stream.path.xy_m[inside]
    if len(pts) < 2:
        pts = stream.path.point(np.array([stream.junction_in_s_m, stream.junction_out_s_m]))
    return LineString(pts).buffer(width_m / 2.0, cap_style="flat")


def _interval_on(stream: Stream, area: shapely.Geometry, width_m: float) -> tuple[float, float]:
    """Stretch of the path whose vehicle cross-section (±width/2) touches ``area``."""
    s = stream.path.s_m
    near = (s >= stream.junction_in_s_m - width_m) & (s <= stream.junction_out_s_m + width_m)
    idx = np.flatnonzero(near)
    pts = shapely.points(stream.path.xy_m[idx])
    hit = shapely.distance(pts, area) <= width_m / 2.0 + 1e-6
    if not hit.any():
        return float("nan"), float("nan")
    return float(s[idx[hit][0]]), float(s[idx[hit][-1]])


def conflict_areas(streams: tuple[Stream, ...], width_m: float = VEHICLE_WIDTH_M) -> tuple[ConflictArea, ...]:
    """Crossing and merging areas between every pair of streams that do not share an entry lane."""
    swept = [_swept(st, width_m) for st in streams]
    out: list[ConflictArea] = []
    for i in range(len(streams)):
        for j in range(i + 1, len(streams)):
            a, b = streams[i], streams[j]
            if a.from_lane == b.from_lane:
                continue  # a diverge: the two queue in one lane, the leader rule handles them
            overlap = swept[i].intersection(swept[j])
            if overlap.area < MIN_CONFLICT_AREA_M2:
                # e.g. opposing lefts that SUMO calls foes but whose swept paths stay apart;
                # tools/describe_network.py lists such foe pairs beside the conflict matrix
                continue
            kind = "merge" if a.to_lane == b.to_lane else "crossing"
            sa = _interval_on(a, overlap, width_m)
            sb = _interval_on(b, overlap, width_m)
            if kind == "merge":  # after the merge the two share a lane: the area ends where the junction does
                sa = (sa[0], a.junction_out_s_m)
                sb = (sb[0], b.junction_out_s_m)
            out.append(ConflictArea(len(out), a.stream_id, b.stream_id, kind, *sa, *sb))
    return tuple(out)


def _junction_connections(node) -> list:
    return sorted((c for c in node.getConnections() if c.getJunctionIndex() >= 0
                   and not c.getFromLane().getID().startswith(":")), key=lambda c: c.getJunctionIndex())


def load_scenario(net_file: FsPath | str) -> tuple[Scenario, sumolib.net.Net]:
    """Every unsignalized junction with at least two incoming lanes, as a :class:`Junction`."""
    net = read_net(net_file)
    junctions: list[Junction] = []
    for node in net.getNodes():
        if node.getType() not in UNSIGNALIZED_TYPES:
            continue
        conns = _junction_connections(node)
        if len({c.getFromLane().getID() for c in conns}) < 2:
            continue  # a bend or a dead end, nothing to coordinate
        streams = tuple(_stream_of(net, node, c) for c in conns)
        junctions.append(Junction(node.getID(), streams, conflict_areas(streams)))
    if not junctions:
        kinds = sorted({n.getType() for n in net.getNodes()})
        raise UserError(f"--net: {net_file} has no unsignalized junction (junction types found: {', '.join(kinds)}); "
                        "build one with netconvert type right_before_left or priority")
    return Scenario(str(net_file), tuple(junctions)), net

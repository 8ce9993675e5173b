"""Reading a SUMO net into junctions, streams, expected paths and conflict areas (SPEC §1).

Nothing about a particular net is typed in: streams are the junction's connections, paths are
lane shapes (internal junction lanes included), conflicts are where the grounds two vehicle
bodies sweep along those shapes overlap (``tools/describe_network.py`` sets them beside SUMO's
foe relations).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path as FsPath

import numpy as np
import shapely
import sumolib

from ncl_sumo.config import CONTACT_MARGIN_M, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import SMOOTHING_M, Path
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
    return Path.from_polyline(np.vstack(pts), lane_ids, np.array(starts), np.array(scales), smoothing_m=SMOOTHING_M)


def _stream_of(net: sumolib.net.Net, node, conn) -> Stream:
    via = _via_chain(net, conn)
    lanes = (conn.getFromLane().getID(), *via, conn.getToLane().getID())
    path = lanes_path(net, lanes)
    j_in = float(path.lane_start_s_m[1]) if via else float(path.lane_start_s_m[-1])
    j_out = float(path.lane_start_s_m[-1])
    sid = f"{node.getID()}:{lanes[0]}->{lanes[-1]}"
    return Stream(sid, node.getID(), lanes[0], lanes[-1], via, conn.getDirection(), path, j_in, j_out)


FOOTPRINT_STEP_M = 0.2


def _boxes(stream: Stream, front_s_m: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """Vehicle footprints (front bumper at each s, heading along the path) as shapely polygons."""
    front, heading = stream.path.to_cartesian(front_s_m, 0.0)
    t = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    n = np.stack([-t[:, 1], t[:, 0]], axis=-1)
    rear = front - length_m * t
    h = 0.5 * width_m * n
    corners = np.stack([front + h, front - h, rear - h, rear + h], axis=1)
    return shapely.polygons(corners)


def _swept(stream: Stream, length_m: float, width_m: float) -> shapely.Geometry:
    """Ground the vehicle body covers while its front bumper crosses the junction.

    Footprints rather than the centre line buffered at half the width: on a turn the body's
    corners sweep outside that band (off-tracking), which is where the two opposing left turns
    of the default net touch although their centre lines stay 3 m apart.
    """
    s = np.arange(stream.junction_in_s_m, stream.junction_out_s_m + FOOTPRINT_STEP_M, FOOTPRINT_STEP_M)
    return shapely.union_all(_boxes(stream, np.minimum(s, stream.junction_out_s_m), length_m, width_m))


def _interval_on(stream: Stream, area: shapely.Geometry, length_m: float, width_m: float) -> tuple[float, float]:
    """(s_in, s_out) such that the body touches ``area`` while s_in ≤ front and front − length < s_out."""
    s = np.arange(stream.junction_in_s_m - length_m, stream.junction_out_s_m + length_m, FOOTPRINT_STEP_M / 2)
    hit = shapely.intersects(_boxes(stream, s, length_m, width_m), area)
    if not hit.any():
        return float("nan"), float("nan")
    first, last = float(s[hit][0]), float(s[hit][-1])
    # a corner that only brushes the area gives last − length < first: keep a whole body length
    return first, max(first, last - length_m)


def conflict_areas(streams: tuple[Stream, ...], length_m: float = VEHICLE_LENGTH_M,
                   width_m: float = VEHICLE_WIDTH_M, margin_m: float = CONTACT_MARGIN_M) -> tuple[ConflictArea, ...]:
    """Crossing and merging areas between every pair of streams that do not share an entry lane.

    The area of a pair is where the grounds their vehicle bodies sweep through the junction
    overlap; on each stream it is the stretch of front-bumper positions over which the body
    touches that overlap (``s_in``) until the rear has left it (``s_out``).

    Every pair whose bodies come closer than ``margin_m`` (the HVs' no-contact clearance) has
    one, whether or not SUMO lists the two as foes or their centre lines come near. Pairs whose
    bodies only come that close without touching get the overlap of the bodies grown by the
    margin, measured with grown bodies (the others keep their exact overlap). Skipping such pairs
    (an earlier rule) left them to the HV game's no-contact rule, where two HVs in the junction
    each blocked the other's next move for good: a right turn's rear swinging across the start
    of the left turn into the same side road (T-junction, ROP 0.6, seeds 2, 3: gridlocks under
    every method), a right turn's rear within the margin of the through lane it leaves beside
    (corridor, all-way stop, seed 1).
    """
    swept = [_swept(st, length_m, width_m) for st in streams]
    grown: dict[int, shapely.Geometry] = {}

    def grown_of(k: int) -> shapely.Geometry:
        if k not in grown:
            grown[k] = _swept(streams[k], length_m + margin_m, width_m + margin_m)
        return grown[k]

    out: list[ConflictArea] = []
    for i in range(len(streams)):
        for j in range(i + 1, len(streams)):
            a, b = streams[i], streams[j]
            if a.from_lane == b.from_lane:
                continue  # a diverge: the two queue in one lane, the leader rule handles them
            overlap = swept[i].intersection(swept[j])
            near = overlap.area < MIN_CONFLICT_AREA_M2 and margin_m > 0  # only within the margin, if at all
            if near:
                overlap = grown_of(i).intersection(grown_of(j))
            size = (length_m + margin_m, width_m + margin_m) if near else (length_m, width_m)
            if overlap.area < MIN_CONFLICT_AREA_M2:
                continue  # bodies never meet (tools/describe_network.py lists SUMO foes like that)
            kind = "merge" if a.to_lane == b.to_lane else "crossing"
            sa = _interval_on(a, overlap, *size)
            sb = _interval_on(b, overlap, *size)
            if near:  # a near pair: no part of its area before the junction entry, where
                # cars wait side by side at their lines within the margin of each other (two-lane four-arm net)
                sa = (max(sa[0], a.junction_in_s_m), max(sa[1], a.junction_in_s_m))
                sb = (max(sb[0], b.junction_in_s_m), max(sb[1], b.junction_in_s_m))
            if kind == "merge":  # after the merge the two share a lane: the area ends where the junction does
                sa = (sa[0], a.junction_out_s_m)
                sb = (sb[0], b.junction_out_s_m)
            out.append(ConflictArea(len(out), a.stream_id, b.stream_id, kind, *sa, *sb, touching=not near))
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

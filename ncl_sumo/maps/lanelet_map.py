"""Lanelet2 maps read with the ``lanelet2`` package: lanelets as numpy arrays, successors, regulations.

- **Loading and projection.** ``lanelet2.io.loadRobust`` with ``UtmProjector(Origin(lat, lon))``:
  local metric coordinates are UTM minus the origin's UTM position. The INTERACTION dataset's
  maps and tracks use the origin (0, 0) (its devkit's ``lat_origin = lon_origin = 0``), the default
  here. Nodes tagged ``local_x``/``local_y`` (Autoware maps) keep those metric coordinates.
  Any parser error (a lanelet without exactly one left and one right bound, a missing way)
  is a :class:`UserError` naming the first one; a file that is not XML is one too.
- **Centre lines.** The mean of the two bounds resampled by normalised arc length (the right
  bound reversed if it is stored against the left one); the driving direction is the one with
  the left bound on the left (lanelet2 takes the stored order; a map drawn the other way round
  still drives the way its bounds say).
- **Successors.** B succeeds A when A's centre line ends within ``JOIN_TOL_M`` of B's start with
  a heading change under 45°: geometric, so maps whose consecutive lanelets do not share nodes
  chain too.
- **Regulations.** Per lanelet the regulatory elements that govern it, by kind and role:
  ``all_way_stop``, ``right_of_way`` / ``yield`` (its role in a right-of-way element),
  ``traffic_light``, ``stop_sign`` (a traffic sign whose type names a stop sign).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.errors import UserError
from ncl_sumo.geometry import wrap_angle

JOIN_TOL_M = 1.0
BOUND_POINTS = 50  # resampling of each bound for the centre line and the width
INTERACTION_ORIGIN = (0.0, 0.0)
_STOP_SIGNS = ("stop", "206", "r1-1")  # "stop", German de206, US MUTCD R1-1


@dataclass(frozen=True, eq=False)
class Lanelet:
    """One lanelet; arrays (n, 2) in local metres, in driving direction."""

    lanelet_id: int
    left_m: np.ndarray
    right_m: np.ndarray
    centre_m: np.ndarray
    regulations: tuple[str, ...]  # module docstring

    @property
    def width_m(self) -> float:
        """Mean distance between the resampled bounds."""
        return float(np.mean(np.hypot(*(self.left_m - self.right_m).T)))

    @property
    def length_m(self) -> float:
        return float(np.sum(np.hypot(*np.diff(self.centre_m, axis=0).T)))


@dataclass(frozen=True, eq=False)
class LaneletMapData:
    source: str
    lanelets: dict[int, Lanelet]
    successors: dict[int, tuple[int, ...]]

    def predecessors(self) -> dict[int, tuple[int, ...]]:
        pred: dict[int, list[int]] = {i: [] for i in self.lanelets}
        for a, bs in self.successors.items():
            for b in bs:
                pred[b].append(a)
        return {k: tuple(v) for k, v in pred.items()}


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])])


def oriented_bounds(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(left, right, centre), resampled to ``BOUND_POINTS`` and ordered in driving direction."""
    left, right = _resample(left, BOUND_POINTS), _resample(right, BOUND_POINTS)
    if np.hypot(*(left[0] - right[-1])) < np.hypot(*(left[0] - right[0])):
        right = right[::-1]
    centre = 0.5 * (left + right)
    tangent = centre[-1] - centre[0]
    to_left = (left - right).mean(axis=0)
    if tangent[0] * to_left[1] - tangent[1] * to_left[0] < 0.0:  # the left bound is on the right: drive the other way
        left, right, centre = right[::-1], left[::-1], centre[::-1]
    return left, right, centre


def _xy(points, local: bool) -> np.ndarray:
    if local:
        return np.array([[float(p.attributes["local_x"]), float(p.attributes["local_y"])] for p in points])
    return np.array([[p.x, p.y] for p in points])


def _regulations(ll) -> tuple[str, ...]:
    import lanelet2.core as lc
    kinds: list[str] = []
    for reg in ll.regulatoryElements:
        if isinstance(reg, lc.AllWayStop):
            kinds.append("all_way_stop")
        elif isinstance(reg, lc.RightOfWay):
            ids = {x.id for x in reg.rightOfWayLanelets()}
            kinds.append("right_of_way" if ll.id in ids else "yield")
        elif isinstance(reg, lc.TrafficLight):
            kinds.append("traffic_light")
        elif isinstance(reg, lc.TrafficSign):
            sign = str(reg.type()).lower()
            if any(s in sign for s in _STOP_SIGNS):
                kinds.append("stop_sign")
    return tuple(sorted(set(kinds)))


def _successors(lanes: dict[int, Lanelet]) -> dict[int, tuple[int, ...]]:
    def heading(c: np.ndarray, end: bool) -> float:
        d = c[-1] - c[-2] if end else c[1] - c[0]
        return math.atan2(d[1], d[0])
    ids = list(lanes)
    starts = np.array([lanes[i].centre_m[0] for i in ids])
    succ: dict[int, tuple[int, ...]] = {}
    for a in ids:
        end = lanes[a].centre_m[-1]
        near = np.flatnonzero(np.hypot(*(starts - end).T) < JOIN_TOL_M)
        succ[a] = tuple(ids[k] for k in near if ids[k] != a and abs(wrap_angle(
            heading(lanes[a].centre_m, True) - heading(lanes[ids[k]].centre_m, False))) < math.pi / 4)
    return succ


def read_lanelet_map(map_file: FsPath | str, origin_latlon: tuple[float, float] = INTERACTION_ORIGIN) -> LaneletMapData:
    """Every lanelet of ``map_file`` with its bounds, centre line, successors and regulations (module docstring)."""
    path = FsPath(map_file)
    if not path.is_file():
        raise UserError(f"map file {path} not found; give a Lanelet2 .osm file")
    try:
        ET.parse(path)  # a precise message for broken XML; lanelet2's parser only says "error parsing"
    except ET.ParseError as exc:
        raise UserError(f"map {path}: not OSM XML ({exc})") from None
    try:
        import lanelet2
    except ImportError:
        raise UserError("reading a Lanelet2 map needs the lanelet2 package: pip install 'ncl_sumo[maps]'") from None
    from lanelet2.io import Origin
    from lanelet2.projection import UtmProjector
    try:
        lmap, errors = lanelet2.io.loadRobust(str(path), UtmProjector(Origin(*origin_latlon)))
    except RuntimeError as exc:
        raise UserError(f"map {path}: not a Lanelet2 map ({' '.join(str(exc).split())})") from None
    problems = [e.strip(" \t-") for e in errors if e.strip() and not e.startswith("Errors ocurred")]
    if problems:
        raise UserError(f"map {path}: {problems[0]}" + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))
    local = all("local_x" in p.attributes and "local_y" in p.attributes for p in lmap.pointLayer) and len(lmap.pointLayer) > 0
    lanes: dict[int, Lanelet] = {}
    for ll in lmap.laneletLayer:
        left, right = _xy(ll.leftBound, local), _xy(ll.rightBound, local)
        if len(left) < 2 or len(right) < 2:
            raise UserError(f"map {path}: lanelet {ll.id} has a bound with fewer than two points")
        lo, ro, centre = oriented_bounds(left, right)
        lanes[ll.id] = Lanelet(ll.id, lo, ro, centre, _regulations(ll))
    if not lanes:
        raise UserError(f"map {path}: no lanelets (relations tagged type=lanelet with left and right ways)")
    return LaneletMapData(str(path), lanes, _successors(lanes))

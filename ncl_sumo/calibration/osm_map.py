"""Lane sequences of a Lanelet2 OSM map, read with the standard library (no ``lanelet2`` needed).

A minimal reader of the Lanelet2 OSM-XML format, enough to give recorded vehicles their
expected paths (SPEC §4 "from a map when given"):

- **Nodes.** Local metric coordinates from ``local_x``/``local_y`` tags (Autoware maps) or
  ``x``/``y`` tags when present; otherwise ``lat``/``lon`` projected as the INTERACTION
  dataset's tools do: UTM in the zone of the origin, minus the origin's UTM position
  (origin default lat = lon = 0, the INTERACTION maps' convention).
- **Lanelets.** Relations tagged ``type=lanelet`` with ``left`` and ``right`` member ways.
  The centre line is the mean of the two bounds resampled by normalised arc length (the
  right bound reversed if it runs against the left one); the driving direction is the one
  with the left bound on the left.
- **Sequences.** B succeeds A when A's centre line ends within ``JOIN_TOL_M`` of B's start
  with a heading change under 45°. Every maximal chain from a lanelet without predecessor to
  one without successor (at most ``MAX_CHAIN`` lanelets, ``MAX_SEQUENCES`` chains) becomes
  one candidate path; each track then takes the candidate it fits best (:mod:`.paths`).

Regulatory elements, lane changes between neighbouring lanelets and areas are ignored.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path, wrap_angle

JOIN_TOL_M = 1.0
MAX_CHAIN = 30
MAX_SEQUENCES = 5000
_BOUND_POINTS = 50

# WGS84 and UTM constants; Krüger's series to third order in n (sub-millimetre within a zone).
_A, _F, _K0 = 6378137.0, 1.0 / 298.257223563, 0.9996
_N = _F / (2.0 - _F)
_RECT = _A / (1.0 + _N) * (1.0 + _N ** 2 / 4.0 + _N ** 4 / 64.0)
_ALPHA = (_N / 2.0 - 2.0 * _N ** 2 / 3.0 + 5.0 * _N ** 3 / 16.0, 13.0 * _N ** 2 / 48.0 - 3.0 * _N ** 3 / 5.0,
          61.0 * _N ** 3 / 240.0)


def utm_xy(lat_deg: np.ndarray, lon_deg: np.ndarray, zone: int) -> tuple[np.ndarray, np.ndarray]:
    """WGS84 (lat, lon) [deg] → UTM (easting, northing) [m] in ``zone`` (northern convention, N0 = 0)."""
    phi, lam = np.radians(lat_deg), np.radians(np.asarray(lon_deg, float) - (6.0 * zone - 183.0))
    c = 2.0 * math.sqrt(_N) / (1.0 + _N)
    t = np.sinh(np.arctanh(np.sin(phi)) - c * np.arctanh(c * np.sin(phi)))
    xi, eta = np.arctan2(t, np.cos(lam)), np.arctanh(np.sin(lam) / np.sqrt(1.0 + t * t))
    east = eta + sum(a * np.cos(2 * j * xi) * np.sinh(2 * j * eta) for j, a in enumerate(_ALPHA, start=1))
    north = xi + sum(a * np.sin(2 * j * xi) * np.cosh(2 * j * eta) for j, a in enumerate(_ALPHA, start=1))
    return 500000.0 + _K0 * _RECT * east, _K0 * _RECT * north


def _node_xy(root: ET.Element, origin_latlon: tuple[float, float]) -> dict[str, np.ndarray]:
    nodes = root.findall("node")
    tags = [{t.get("k"): t.get("v") for t in n.findall("tag")} for n in nodes]
    for kx, ky in (("local_x", "local_y"), ("x", "y")):
        if nodes and all(kx in t and ky in t for t in tags):
            return {n.get("id"): np.array([float(t[kx]), float(t[ky])]) for n, t in zip(nodes, tags)}
    try:
        lat = np.array([float(n.get("lat")) for n in nodes])
        lon = np.array([float(n.get("lon")) for n in nodes])
    except (TypeError, ValueError):
        raise UserError("map: nodes need lat/lon attributes or local_x/local_y tags") from None
    zone = int(math.floor((origin_latlon[1] + 180.0) / 6.0)) + 1
    x0, y0 = utm_xy(np.array(origin_latlon[0]), np.array(origin_latlon[1]), zone)
    x, y = utm_xy(lat, lon, zone)
    return {n.get("id"): np.array([xi - x0, yi - y0]) for n, xi, yi in zip(nodes, x, y)}


def _resample(points: np.ndarray, n: int) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, points[:, 0]), np.interp(u, s, points[:, 1])])


def _centre_line(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    left, right = _resample(left, _BOUND_POINTS), _resample(right, _BOUND_POINTS)
    if np.hypot(*(left[0] - right[-1])) < np.hypot(*(left[0] - right[0])):
        right = right[::-1]
    centre = 0.5 * (left + right)
    tangent = centre[-1] - centre[0]
    to_left = (left - right).mean(axis=0)
    if tangent[0] * to_left[1] - tangent[1] * to_left[0] < 0.0:  # the left bound is on the right: drive the other way
        centre = centre[::-1]
    return centre


def lanelet_centre_lines(map_file: FsPath | str, origin_latlon: tuple[float, float] = (0.0, 0.0)) -> dict[str, np.ndarray]:
    """Centre line (n, 2) of every lanelet, by relation id, in driving direction."""
    path = FsPath(map_file)
    if not path.is_file():
        raise UserError(f"map file {path} not found; give a Lanelet2 .osm file or leave the map out")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise UserError(f"map {path}: not OSM XML ({exc})") from None
    xy = _node_xy(root, origin_latlon)
    ways = {w.get("id"): [nd.get("ref") for nd in w.findall("nd")] for w in root.findall("way")}
    lanes: dict[str, np.ndarray] = {}
    for rel in root.findall("relation"):
        tags = {t.get("k"): t.get("v") for t in rel.findall("tag")}
        if tags.get("type") != "lanelet":
            continue
        bounds = {m.get("role"): m.get("ref") for m in rel.findall("member") if m.get("type") == "way"}
        try:
            left, right = (np.array([xy[r] for r in ways[bounds[role]]]) for role in ("left", "right"))
        except KeyError as exc:
            raise UserError(f"map {path}: lanelet {rel.get('id')} refers to a missing way or node ({exc})") from None
        if len(left) < 2 or len(right) < 2:
            continue
        lanes[rel.get("id")] = _centre_line(left, right)
    if not lanes:
        raise UserError(f"map {path}: no lanelets (relations tagged type=lanelet with left and right ways)")
    return lanes


def _chains(lanes: dict[str, np.ndarray]) -> list[list[str]]:
    ids = list(lanes)
    heading = lambda c, end: math.atan2(*(c[-1] - c[-2])[::-1]) if end else math.atan2(*(c[1] - c[0])[::-1])  # noqa: E731
    succ: dict[str, list[str]] = {i: [] for i in ids}
    for a in ids:
        for b in ids:
            if a != b and np.hypot(*(lanes[a][-1] - lanes[b][0])) < JOIN_TOL_M and \
                    abs(wrap_angle(heading(lanes[a], True) - heading(lanes[b], False))) < math.pi / 4:
                succ[a].append(b)
    has_pred = {b for bs in succ.values() for b in bs}
    starts = [i for i in ids if i not in has_pred] or ids
    chains: list[list[str]] = []
    stack = [[s] for s in starts]
    while stack and len(chains) < MAX_SEQUENCES:
        chain = stack.pop()
        nxt = [b for b in succ[chain[-1]] if b not in chain]
        if not nxt or len(chain) >= MAX_CHAIN:
            chains.append(chain)
        else:
            stack.extend(chain + [b] for b in nxt)
    return chains


def lane_paths(map_file: FsPath | str, origin_latlon: tuple[float, float] = (0.0, 0.0)) -> list[Path]:
    """One :class:`Path` per maximal lanelet sequence of the map (module docstring)."""
    lanes = lanelet_centre_lines(map_file, origin_latlon)
    return [Path.from_polyline(np.vstack([lanes[chain[0]]] + [lanes[i][1:] for i in chain[1:]]))
            for chain in _chains(lanes)]

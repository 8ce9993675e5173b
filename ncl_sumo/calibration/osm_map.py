"""Lane sequences of a Lanelet2 OSM map, read with the ``lanelet2`` package (:mod:`ncl_sumo.maps.lanelet_map`).

Enough to give recorded vehicles their expected paths (SPEC §4 "from a map when given"):

- **Nodes.** lanelet2's loader with its ``UtmProjector`` at the origin (default lat = lon = 0,
  the INTERACTION maps' convention): UTM in the zone of the origin minus the origin's UTM
  position. Nodes tagged ``local_x``/``local_y`` (Autoware maps) keep those coordinates.
  :func:`utm_xy` is an independent implementation of the same projection (the tests check
  lanelet2's against it).
- **Lanelets.** The centre line is the mean of the two bounds resampled by normalised arc
  length (the right bound reversed if it runs against the left one); the driving direction is
  the one with the left bound on the left.
- **Sequences.** B succeeds A when A's centre line ends within ``JOIN_TOL_M`` of B's start with
  a heading change under 45°. Every maximal chain from a lanelet without predecessor to one
  without successor (at most ``MAX_CHAIN`` lanelets, ``MAX_SEQUENCES`` chains) becomes one
  candidate path; each track then takes the candidate it fits best (:mod:`.paths`).

Regulatory elements, lane changes between neighbouring lanelets and areas are ignored here
(``import-map`` reads the regulatory elements).
"""
from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.geometry import Path, wrap_angle
from ncl_sumo.maps.lanelet_map import JOIN_TOL_M, read_lanelet_map

MAX_CHAIN = 30
MAX_SEQUENCES = 5000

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


def lanelet_centre_lines(map_file: FsPath | str, origin_latlon: tuple[float, float] = (0.0, 0.0)) -> dict[str, np.ndarray]:
    """Centre line (n, 2) of every lanelet, by relation id, in driving direction."""
    data = read_lanelet_map(map_file, origin_latlon)
    return {str(k): ll.centre_m for k, ll in data.lanelets.items()}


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

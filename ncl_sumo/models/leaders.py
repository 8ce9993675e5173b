"""Same-lane leaders from SUMO's lane bookkeeping (pure; no SUMO calls).

Vehicle j leads vehicle i when j's current lane lies on i's expected path ahead of i. Its
position along i's path comes from the lane → arc-length table of i's path, so diverging and
merging lanes are handled by the net's own topology: a vehicle that turned off onto another
internal lane stops being a leader, one that merged in becomes one.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ncl_sumo.geometry import Path

PathMap = Callable[[np.ndarray], np.ndarray]


def find_leaders(paths: list[Path], s_m: np.ndarray, lane_ids: list[str], lane_pos_m: np.ndarray,
                 lengths_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leader index (-1 if none) and gap [m] (leader's rear to own front) for each vehicle.

    Args:
        paths: (n,) each vehicle's expected path.
        s_m: (n,) each vehicle's front-bumper arc length on its own path.
        lane_ids, lane_pos_m: (n,) SUMO lane and lane position of each vehicle's front bumper.
        lengths_m: (n,) vehicle lengths.
    """
    n = len(paths)
    leader = np.full(n, -1, dtype=int)
    gap = np.full(n, np.inf)
    by_lane: dict[str, list[int]] = {}
    for j, lane in enumerate(lane_ids):
        by_lane.setdefault(lane, []).append(j)
    for i, path in enumerate(paths):
        best = np.inf
        for k, lane in enumerate(path.lane_ids):
            for j in by_lane.get(lane, ()):
                if j == i:
                    continue
                s_j = path.lane_start_s_m[k] + lane_pos_m[j] * path.lane_scale[k]
                g = s_j - lengths_m[j] - s_m[i]
                if s_j > s_m[i] and g < best:
                    best, leader[i] = g, j
        gap[i] = best
    return leader, gap


def path_leaders(paths: list[Path], s_m: np.ndarray, lengths_m: np.ndarray,
                 path_map: Callable[[Path, Path], PathMap | None]) -> tuple[np.ndarray, np.ndarray]:
    """Leader index (-1 if none) and gap [m] (leader's rear to own front, along own path) for
    each vehicle, through ``path_map(own path, other path)`` (s on the other path → s on own
    path where the two run together, NaN elsewhere; None if nowhere): unlike SUMO's lane
    bookkeeping (:func:`find_leaders`), a vehicle that has just turned onto its own internal
    lane at a diverge still leads the one behind until their paths are apart.
    """
    n = len(paths)
    leader, gap = np.full(n, -1, dtype=int), np.full(n, np.inf)
    groups: dict[int, list[int]] = {}
    for j, p in enumerate(paths):
        groups.setdefault(id(p), []).append(j)
    rears = {key: np.array([s_m[j] - lengths_m[j] for j in js]) for key, js in groups.items()}
    mapped: dict[tuple[int, int], list[float] | None] = {}  # (own path, group) → its rears on own path
    for i in range(n):
        for key, js in groups.items():
            hit = (id(paths[i]), key)
            if hit not in mapped:
                f = path_map(paths[i], paths[js[0]])
                mapped[hit] = None if f is None else f(rears[key]).tolist()
            if mapped[hit] is None:
                continue
            for j, r in zip(js, mapped[hit]):
                g = r - s_m[i]
                if j != i and r > s_m[i] - lengths_m[i] and g < gap[i]:  # NaN compares False
                    gap[i], leader[i] = g, j
    return leader, gap

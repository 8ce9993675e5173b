"""Same-lane leaders from SUMO's lane bookkeeping (pure; no SUMO calls).

Vehicle j leads vehicle i when j's current lane lies on i's expected path ahead of i. Its
position along i's path comes from the lane → arc-length table of i's path, so diverging and
merging lanes are handled by the net's own topology: a vehicle that turned off onto another
internal lane stops being a leader, one that merged in becomes one.
"""
from __future__ import annotations

import numpy as np

from ncl_sumo.geometry import Path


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

"""Expected paths of recorded vehicles: movement median paths (SPEC [D7]) or map centre lines.

Without a map, a vehicle's expected path is the median path of its *movement* (entry arm →
exit arm):

1. **Arms.** The junction centre is the median of all recorded positions (or given). Each
   track's start and end point is an angle around it; all these angles are clustered on the
   circle by splitting at gaps wider than ``arm_gap_rad`` (default 20°): one cluster per arm.
   Entry and exit lanes of one road fall into one arm. A track whose start or end lies closer
   to the centre than ``min_end_radius_m`` (default half the 90th percentile of end radii)
   entered or left the recorded area inside the junction: its movement is unknown, and so is
   that of a track that never comes that close (cut off on its approach: both its ends lie
   on one arm, but it made no U-turn; its short median path made f_eff's scale, the path
   length, nine times too small).
2. **Median path.** Each complete track of a movement is resampled at ``n`` points equally
   spaced in normalised arc length; the path is the point-wise median over the tracks.
3. **Tracks of unknown movement** get the candidate path they fit best (:func:`best_path`),
   or none (they are then left out of IRL).

With a map, the candidates are the map's lane sequences (:mod:`.osm_map`) and every track
takes its best fit; its movement is then the arms of its lane sequence's start and end
(:func:`map_movements`: the start and end points of all sequences clustered on the circle
around the junction centre like the track ends above), so tracks that start or end inside
the junction still get a movement.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ncl_sumo.calibration.loader import Track
from ncl_sumo.geometry import Path, wrap_angle

ARM_GAP_RAD = np.radians(20.0)
MEDIAN_POINTS = 200
MAX_FIT_OFFSET_M = 3.0  # samples farther than this from a path are "off" it
MAX_FAR_SHARE = 0.2  # a path with more of a track's samples off it does not fit that track
MAX_FIT_HEADING_RAD = np.radians(45.0)

Movement = tuple[int, int]


@dataclass(frozen=True, eq=False)
class Movements:
    """Arms of the junction and each track's movement.

    Attributes:
        centre_xy_m: (2,) junction centre [m].
        arm_angle_rad: (n_arms,) circular mean angle of each arm around the centre [rad].
        movement_of: track id → (entry arm, exit arm), or None if the track is partial.
    """

    centre_xy_m: np.ndarray
    arm_angle_rad: np.ndarray
    movement_of: dict[str, Movement | None]

    def groups(self) -> dict[Movement, list[str]]:
        out: dict[Movement, list[str]] = {}
        for tid, mv in self.movement_of.items():
            if mv is not None:
                out.setdefault(mv, []).append(tid)
        return out


def _circular_clusters(angles_rad: np.ndarray, gap_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Cluster angles on the circle by gaps wider than ``gap_rad``.

    Returns (label per angle (n,), circular mean per cluster (m,)); clusters numbered by mean angle.
    """
    a = np.mod(angles_rad, 2.0 * np.pi)
    order = np.argsort(a)
    sorted_a = a[order]
    gaps = np.diff(np.concatenate([sorted_a, [sorted_a[0] + 2.0 * np.pi]]))
    cuts = np.flatnonzero(gaps > gap_rad)  # a cluster ends after each cut index
    labels_sorted = np.zeros(len(a), dtype=int)
    if len(cuts) > 0:
        is_cut = np.zeros(len(a), dtype=bool)
        is_cut[cuts] = True
        walk = (cuts[-1] + 1 + np.arange(len(a))) % len(a)  # start right after the wrap-around gap
        labels_sorted[walk] = np.concatenate([[0], np.cumsum(is_cut[walk][:-1])])
    labels = np.empty(len(a), dtype=int)
    labels[order] = labels_sorted
    means = np.array([np.arctan2(np.sin(a[labels == k]).mean(), np.cos(a[labels == k]).mean())
                      for k in range(labels.max() + 1)])
    rank = np.argsort(np.argsort(np.mod(means, 2.0 * np.pi)))
    return rank[labels], means[np.argsort(rank)]


def find_movements(tracks: Sequence[Track], centre_xy_m: np.ndarray | None = None,
                   arm_gap_rad: float = ARM_GAP_RAD, min_end_radius_m: float | None = None) -> Movements:
    """Entry and exit arm of every track (module docstring, step 1)."""
    centre = (np.median(np.vstack([t.xy_m for t in tracks]), axis=0) if centre_xy_m is None
              else np.asarray(centre_xy_m, float))
    ends = np.array([[t.xy_m[0], t.xy_m[-1]] for t in tracks]) - centre  # (n, 2, 2)
    radius = np.hypot(ends[..., 0], ends[..., 1])
    if min_end_radius_m is None:
        min_end_radius_m = 0.5 * float(np.percentile(radius, 90))
    complete = (radius >= min_end_radius_m).all(axis=1)
    # and it went through the junction: a track cut off on its approach (a recording that ends
    # while it queues) has both ends far out on one arm, which is no U-turn
    nearest = np.array([np.hypot(*(t.xy_m - centre).T).min() for t in tracks])
    complete &= nearest < min_end_radius_m
    movement_of: dict[str, Movement | None] = {t.track_id: None for t in tracks}
    if not complete.any():
        return Movements(centre, np.zeros(0), movement_of)
    angles = np.arctan2(ends[complete, :, 1], ends[complete, :, 0]).ravel()
    labels, means = _circular_clusters(angles, arm_gap_rad)
    labels = labels.reshape(-1, 2)
    for row, i in enumerate(np.flatnonzero(complete)):
        movement_of[tracks[i].track_id] = (int(labels[row, 0]), int(labels[row, 1]))
    return Movements(centre, means, movement_of)


def median_path(tracks: Sequence[Track], n_points: int = MEDIAN_POINTS) -> Path:
    """Point-wise median of the tracks resampled by normalised arc length (module docstring, step 2)."""
    u = np.linspace(0.0, 1.0, n_points)
    samples = []
    for t in tracks:
        s = t.arc_length_m
        if s[-1] <= 1e-6:
            continue  # a vehicle that never moved says nothing about the path's shape
        samples.append(np.column_stack([np.interp(u * s[-1], s, t.xy_m[:, 0]), np.interp(u * s[-1], s, t.xy_m[:, 1])]))
    if not samples:
        raise ValueError("no track of this movement moves")
    return Path.from_polyline(np.median(np.stack(samples), axis=0))


def fit_error(track: Track, path: Path, stride: int = 1) -> float:
    """Mean distance [m] of ``track`` (every ``stride``-th sample) from ``path``; inf if it does not fit.

    A sample's distance is its lateral offset, or its distance beyond the path's ends, capped
    at ``MAX_FIT_OFFSET_M`` (so a path that covers more of the track fits better). The path
    does not fit if more than ``MAX_FAR_SHARE`` of the samples are farther than that, or if
    the mean heading difference at the others exceeds ``MAX_FIT_HEADING_RAD``.
    """
    xy, yaw = track.xy_m[::stride], track.yaw_rad[::stride]
    s, d = path.to_frenet(xy)
    beyond = np.clip(-s, 0.0, None) + np.clip(s - path.length_m, 0.0, None)
    dist = np.hypot(d, beyond)
    near = dist <= MAX_FIT_OFFSET_M
    if near.mean() < 1.0 - MAX_FAR_SHARE:
        return float("inf")
    if np.abs(wrap_angle(yaw[near] - path.heading(s[near]))).mean() > MAX_FIT_HEADING_RAD:
        return float("inf")
    return float(np.minimum(dist, MAX_FIT_OFFSET_M).mean())


def best_path(track: Track, candidates: Sequence[Path]) -> int | None:
    """Index of the candidate path that fits ``track`` best (:func:`fit_error`), or None.

    A coarse pass on about 12 samples screens the candidates first (maps have many lane sequences).
    """
    if not candidates:
        return None
    stride = max(1, len(track.t_s) // 12)
    coarse = [fit_error(track, p, stride) for p in candidates]
    keep = [i for i, e in enumerate(coarse) if np.isfinite(e)]
    if not keep:
        return None
    errors = [fit_error(track, candidates[i]) for i in keep]
    j = int(np.argmin(errors))
    return keep[j] if np.isfinite(errors[j]) else None


def best_candidates(tracks: Sequence[Track], candidates: Sequence[Path]) -> dict[str, int]:
    """Index of the best-fitting candidate of every track that fits one (:func:`best_path`)."""
    out: dict[str, int] = {}
    for t in tracks:
        i = best_path(t, candidates)
        if i is not None:
            out[t.track_id] = i
    return out


def map_movements(tracks: Sequence[Track], candidates: Sequence[Path], fitted: dict[str, int],
                  centre_xy_m: np.ndarray | None = None, arm_gap_rad: float = ARM_GAP_RAD) -> Movements:
    """Movements from the map: the arms of each track's lane sequence (module docstring)."""
    centre = (np.median(np.vstack([t.xy_m for t in tracks]), axis=0) if centre_xy_m is None
              else np.asarray(centre_xy_m, float))
    movement_of: dict[str, Movement | None] = {t.track_id: None for t in tracks}
    used = sorted(set(fitted.values()))
    if not used:
        return Movements(centre, np.zeros(0), movement_of)
    ends = np.array([[candidates[i].xy_m[0], candidates[i].xy_m[-1]] for i in used]) - centre
    labels, means = _circular_clusters(np.arctan2(ends[..., 1], ends[..., 0]).ravel(), arm_gap_rad)
    arms = {i: (int(labels[2 * r]), int(labels[2 * r + 1])) for r, i in enumerate(used)}
    for tid, i in fitted.items():
        movement_of[tid] = arms[i]
    return Movements(centre, means, movement_of)


def movement_paths(tracks: Sequence[Track], movements: Movements,
                   n_points: int = MEDIAN_POINTS) -> dict[Movement, Path]:
    """Median path of every movement."""
    by_id = {t.track_id: t for t in tracks}
    return {mv: median_path([by_id[i] for i in ids], n_points) for mv, ids in sorted(movements.groups().items())}


def expected_paths(tracks: Sequence[Track], candidates: Sequence[Path] | None = None,
                   centre_xy_m: np.ndarray | None = None) -> dict[str, Path]:
    """Expected path of every track that has one.

    ``candidates`` (e.g. a map's lane sequences) given: each track takes its best fit.
    Otherwise movement median paths (module docstring).
    """
    if candidates is not None:
        return {tid: candidates[i] for tid, i in best_candidates(tracks, candidates).items()}
    movements = find_movements(tracks, centre_xy_m)
    paths = movement_paths(tracks, movements)
    keys = list(paths)
    out = {}
    for t in tracks:
        mv = movements.movement_of[t.track_id]
        if mv is not None:
            out[t.track_id] = paths[mv]
        else:
            i = best_path(t, [paths[k] for k in keys])
            if i is not None:
                out[t.track_id] = paths[keys[i]]
    return out

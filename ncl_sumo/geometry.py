"""Expected paths and the Frenet frame along them.

A vehicle's *expected path* is the centre line of its route's lanes, SUMO's internal junction
lanes included, as one polyline with arc length ``s`` [m] (SPEC §1). The path is resampled at a
uniform station spacing so that every look-up by ``s`` is an index computation, not a search.

Angles are math radians (0 = +x, counter-clockwise) everywhere in this package; SUMO's
navigational degrees are converted only in :mod:`ncl_sumo.sumo_io`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree

STATION_SPACING_M = 0.1
SMOOTHING_M = 1.0  # σ of the Gaussian that rounds SUMO lane-shape corners (Path.from_polyline)


def _resample(points_xy: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Stations every ``spacing_m`` along a polyline (last station at its end)."""
    seg = np.diff(points_xy, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    keep = np.concatenate([[True], seg_len > 1e-9])  # drop repeated vertices
    points_xy = points_xy[keep]
    seg_len = seg_len[seg_len > 1e-9]
    vertex_s = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = float(vertex_s[-1])
    n = max(2, int(np.ceil(total / spacing_m)) + 1)
    s = np.linspace(0.0, total, n)
    xy = np.column_stack([np.interp(s, vertex_s, points_xy[:, 0]), np.interp(s, vertex_s, points_xy[:, 1])])
    return s, xy


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline centre line with uniform stations, heading and curvature per station.

    Attributes (``n`` stations):
        s_m: (n,) arc length of each station [m], ``s_m[0] == 0``.
        xy_m: (n, 2) station positions [m].
        heading_rad: (n,) tangent direction [rad, math convention].
        curvature_1pm: (n,) signed curvature [1/m], positive to the left.
        lane_ids: SUMO lane ids the path runs through, in order.
        lane_start_s_m: (len(lane_ids),) arc length where each lane starts [m].
        lane_scale: (len(lane_ids),) geometric length / SUMO lane length, to turn SUMO's lane
            position into arc length.
    """

    s_m: np.ndarray
    xy_m: np.ndarray
    heading_rad: np.ndarray
    curvature_1pm: np.ndarray
    lane_ids: tuple[str, ...] = ()
    lane_start_s_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lane_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _tree: cKDTree = field(default=None, repr=False)  # type: ignore[assignment]

    @staticmethod
    def from_polyline(
        points_xy: np.ndarray,
        lane_ids: tuple[str, ...] = (),
        lane_start_s_m: np.ndarray | None = None,
        lane_scale: np.ndarray | None = None,
        spacing_m: float = STATION_SPACING_M,
        smoothing_m: float = 0.0,
    ) -> "Path":
        """The path through ``points_xy``, its corners rounded by a Gaussian of σ = ``smoothing_m``
        along the line (0: none; :func:`ncl_sumo.scenario.lanes_path` uses ``SMOOTHING_M``). SUMO's internal lanes are
        coarse polylines (a left turn is
        four chords meeting at 0.39 rad corners, netconvert's default internal-link detail):
        no vehicle with a bounded yaw rate follows such a corner, and a driver standing at
        one could not start without leaving its path. Straight ends are kept exactly (the
        padding is point-symmetric); the corners move by ~0.1 m. ``lane_start_s_m`` is given
        on the raw polyline and mapped onto the smoothed one; ``lane_scale`` follows it."""
        points_xy = np.asarray(points_xy, dtype=float)
        if points_xy.ndim != 2 or points_xy.shape[0] < 2 or points_xy.shape[1] != 2:
            raise ValueError("a path needs at least two (x, y) points")
        s, xy = _resample(points_xy, spacing_m)
        if smoothing_m > 0.0 and len(points_xy) > 2 and len(s) > 3:
            raw = Path.from_polyline(points_xy, spacing_m=spacing_m, smoothing_m=0.0)
            sigma = smoothing_m / (s[1] - s[0])
            n = min(int(np.ceil(4.0 * sigma)), len(s) - 1)
            pad = np.vstack([2.0 * xy[0] - xy[n:0:-1], xy, 2.0 * xy[-1] - xy[-2:-n - 2:-1]])
            xy_s = gaussian_filter1d(pad, sigma, axis=0, mode="nearest")[n:n + len(xy)]
            s, xy = _resample(xy_s, spacing_m)
            if lane_start_s_m is not None and len(lane_start_s_m):
                starts_raw = np.asarray(lane_start_s_m, float)
                tmp = Path.from_polyline(xy, spacing_m=spacing_m, smoothing_m=0.0)
                starts = tmp.to_frenet(raw.point(starts_raw))[0]
                starts[0] = starts_raw[0]  # the start stays where it was
                if lane_scale is not None:
                    ends_raw = np.append(starts_raw[1:], raw.length_m)
                    ends = np.append(starts[1:], tmp.length_m)
                    with np.errstate(invalid="ignore", divide="ignore"):
                        ratio = np.where(ends_raw - starts_raw > 1e-9, (ends - starts) / (ends_raw - starts_raw), 1.0)
                    lane_scale = np.asarray(lane_scale, float) * ratio
                lane_start_s_m = starts
        ds = s[1] - s[0]
        # Heading from a light smoothing of the resampled line: SUMO lane shapes have kinks at
        # lane joints, and a piecewise-constant heading would make the tracking yaw jump.
        k = max(1, int(round(0.5 / ds)))
        pad = np.pad(xy, ((k, k), (0, 0)), mode="edge")
        fwd = pad[2 * k:] - pad[: -2 * k]
        heading = np.unwrap(np.arctan2(fwd[:, 1], fwd[:, 0]))
        curvature = np.gradient(heading, s)
        return Path(
            s_m=s,
            xy_m=xy,
            heading_rad=heading,
            curvature_1pm=curvature,
            lane_ids=tuple(lane_ids),
            lane_start_s_m=np.zeros(len(lane_ids)) if lane_start_s_m is None else np.asarray(lane_start_s_m, float),
            lane_scale=np.ones(len(lane_ids)) if lane_scale is None else np.asarray(lane_scale, float),
            _tree=cKDTree(xy),
        )

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def sumo_length_m(self) -> float:
        """The sum of the path's lanes' SUMO lengths (its own length without lane data)."""
        if not len(self.lane_ids):
            return self.length_m
        geom = np.diff(np.append(self.lane_start_s_m, self.length_m))
        return float(np.sum(geom / self.lane_scale))

    def _interp(self, s_m: np.ndarray, values: np.ndarray) -> np.ndarray:
        return np.interp(np.clip(s_m, 0.0, self.length_m), self.s_m, values)

    def point(self, s_m: np.ndarray | float) -> np.ndarray:
        """Centre-line position at ``s`` (clamped to the path) [m], shape (..., 2)."""
        s = np.asarray(s_m, dtype=float)
        return np.stack([self._interp(s, self.xy_m[:, 0]), self._interp(s, self.xy_m[:, 1])], axis=-1)

    def heading(self, s_m: np.ndarray | float) -> np.ndarray:
        """Tangent direction at ``s`` [rad]."""
        return self._interp(np.asarray(s_m, dtype=float), self.heading_rad)

    def curvature(self, s_m: np.ndarray | float) -> np.ndarray:
        """Signed curvature at ``s`` [1/m]."""
        return self._interp(np.asarray(s_m, dtype=float), self.curvature_1pm)

    def to_cartesian(self, s_m: np.ndarray | float, d_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Frenet (s, d) → Cartesian: ``xy = c(s) + d · n(s)``, ``n`` the left normal.

        Beyond the ends the path is extended along its end tangents, so that a vehicle's rear
        or a prediction past the destination still has a position.
        Returns (xy (..., 2) [m], heading (...) [rad]).
        """
        if np.ndim(s_m) == 0 and np.ndim(d_m) == 0:
            return self._to_cartesian_point(float(s_m), float(d_m))
        s = np.asarray(s_m, dtype=float)
        d = np.asarray(d_m, dtype=float)
        theta = self.heading(s)
        c = self.point(s)
        over = np.clip(s - self.length_m, 0.0, None) - np.clip(-s, 0.0, None)
        tx, ty = np.cos(theta), np.sin(theta)
        x = c[..., 0] + over * tx - d * ty
        y = c[..., 1] + over * ty + d * tx
        return np.stack([x, y], axis=-1), theta

    def _to_cartesian_point(self, s: float, d: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`to_cartesian` of one point, the same arithmetic without the array calls (a
        controller converts every vehicle's next step each frame: half the cost was overhead)."""
        inside = min(max(s, 0.0), self.length_m)
        theta = np.interp(inside, self.s_m, self.heading_rad)
        cx = np.interp(inside, self.s_m, self.xy_m[:, 0])
        cy = np.interp(inside, self.s_m, self.xy_m[:, 1])
        over = max(s - self.length_m, 0.0) - max(-s, 0.0)
        tx, ty = np.cos(theta), np.sin(theta)
        return np.array([cx + over * tx - d * ty, cy + over * ty + d * tx]), theta

    def to_frenet(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cartesian → Frenet (s, d) by projection onto the nearest station's tangent.

        Exact to well under a millimetre for points within the path's radius of curvature.
        """
        xy = np.asarray(xy_m, dtype=float)
        flat = xy.reshape(-1, 2)
        _, idx = self._tree.query(flat)
        rel = flat - self.xy_m[idx]
        theta = self.heading_rad[idx]
        tx, ty = np.cos(theta), np.sin(theta)
        along = rel[:, 0] * tx + rel[:, 1] * ty
        d = -rel[:, 0] * ty + rel[:, 1] * tx
        s = self.s_m[idx] + along
        # One refinement step at the projected station removes the station-spacing error.
        theta2 = self.heading(s)
        c2 = self.point(s)
        rel2 = flat - c2
        t2x, t2y = np.cos(theta2), np.sin(theta2)
        inside = (s > 0.0) & (s < self.length_m)
        s = np.where(inside, s + rel2[:, 0] * t2x + rel2[:, 1] * t2y, s)
        d = np.where(inside, -rel2[:, 0] * t2y + rel2[:, 1] * t2x, d)
        shape = xy.shape[:-1]
        return s.reshape(shape), d.reshape(shape)

    def s_from_lane(self, lane_id: str, lane_pos_m: float) -> float:
        """Arc length of SUMO's (lane, lane position); NaN if the lane is not on the path."""
        try:
            i = self.lane_ids.index(lane_id)
        except ValueError:
            return float("nan")
        return float(self.lane_start_s_m[i] + lane_pos_m * self.lane_scale[i])


def wrap_angle(angle_rad: np.ndarray | float) -> np.ndarray:
    """Wrap to (-π, π]."""
    return np.arctan2(np.sin(angle_rad), np.cos(angle_rad))


def sumo_angle_deg(heading_rad: np.ndarray | float) -> np.ndarray:
    """Math yaw [rad] → SUMO navigational angle [deg, 0 = north, clockwise]."""
    return np.mod(90.0 - np.degrees(heading_rad), 360.0)


def heading_from_sumo_deg(angle_deg: np.ndarray | float) -> np.ndarray:
    """SUMO navigational angle [deg] → math yaw [rad]."""
    return wrap_angle(np.radians(90.0 - np.asarray(angle_deg, dtype=float)))

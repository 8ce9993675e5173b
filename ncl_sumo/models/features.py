"""Reward features of candidate trajectories: f = [f_eff, f_comf, f_safe], R = θ·f (SPEC §2).

Paper Eq. 3 writes ``R = [−d − o + 1/TTC]·θ``; with the sign fix [D5] and the normalisations
of SPEC §2::

    f_eff  = −d_H / D                          d_H remaining path length at the horizon end,
                                               D the path's full length
    f_comf = −mean_t |o_t| / w                 o lateral offset from the expected path,
                                               w = 1.6 m the lane half-width
    f_safe = −min(1/TTC, 1/τ_min) · τ_min      TTC the smallest time to collision over the
                                               horizon samples, τ_min = 0.5 s

so f_safe lies in [−1, 0], f_eff too (and f_comf while the vehicle stays within w of its
path); 0 is best. TTC at one sample: both vehicles' footprints are extrapolated at constant
velocity (straight, along their yaw) from that sample, for at most 10 s. A footprint is the
vehicle's oriented box (default; SPEC §2 allows boxes or two discs) or, optionally, two discs
(centres at ¼ and ¾ of the length behind the front bumper, radius reaching the box corners).
No contact within 10 s → 1/TTC = 0; footprints already touching → 1/TTC = ∞ (f_safe = −1).

The normalisation scales are those of SPEC §2 untouched: the behaviour tests of SPEC §3 hold
with Table 3's θ and these values. (``efficiency_scale_m`` can replace D by a fixed distance;
tried at 10–25 m, it made closed-loop SUMO runs worse, so D stays the default.)

Two entry points:

- :func:`trajectory_features` — K candidate trajectories of one ego vehicle against N other
  vehicles' trajectories over the same T time samples. Plain arrays in, (K, 3) out: this is
  what IRL calibration calls on recorded and on generated trajectories.
- :func:`max_risk` — the pairwise, broadcasting kernel under it (``min(τ_min/TTC, 1)``
  maximised over samples), used by the HV controller to get a (6 × 6) risk table per pair
  of interacting vehicles once per frame; :func:`box_contact_depth` is the matching overlap
  test for the controller's no-contact rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncl_sumo.config import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M

N_FEATURES = 3
EFFICIENCY, COMFORT, SAFETY = range(N_FEATURES)
FOOTPRINTS = ("boxes", "discs")


@dataclass(frozen=True)
class FeatureParams:
    """Normalisation scales of the reward features (SPEC §2, [D5]).

    Attributes:
        lane_half_width_m: w, the offset scale of f_comf [m].
        efficiency_scale_m: the distance scale of f_eff [m]; None = the path's own length D.
        tau_min_s: τ_min, the TTC below which f_safe saturates at −1 [s].
        ttc_horizon_s: how far footprints are extrapolated to look for a collision [s].
        footprint: "boxes" (oriented length × width rectangles, exact) or "discs" (two discs
            covering the box: cheaper to reason about, but 0.54 m too wide on each side, so
            vehicles in adjacent lanes 3.2 m apart are on a "collision course" as soon as one
            is 0.3 m off its lane centre).
        length_m, width_m: default footprint size when a caller gives none [m].
    """

    lane_half_width_m: float = 1.6
    efficiency_scale_m: float | None = None
    tau_min_s: float = 0.5
    ttc_horizon_s: float = 10.0
    footprint: str = "boxes"
    length_m: float = VEHICLE_LENGTH_M
    width_m: float = VEHICLE_WIDTH_M

    def __post_init__(self) -> None:
        if self.footprint not in FOOTPRINTS:
            raise ValueError(f"FeatureParams.footprint must be one of {FOOTPRINTS}, got {self.footprint!r}")
        if self.efficiency_scale_m is not None and not self.efficiency_scale_m > 0.0:
            raise ValueError(f"FeatureParams.efficiency_scale_m must be > 0 or None, got {self.efficiency_scale_m}")
        for name in ("lane_half_width_m", "tau_min_s", "ttc_horizon_s", "length_m", "width_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"FeatureParams.{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class Footprints:
    """Vehicle footprints at time samples; all fields broadcast together, time on the last axis.

    ``x_m, y_m`` front-bumper centre [m], ``yaw_rad`` math radians, ``speed_mps`` along the yaw;
    ``length_m, width_m`` the box size [m] (scalars or broadcastable arrays).
    NaN positions mean "absent at that sample" and never collide.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    speed_mps: np.ndarray
    length_m: np.ndarray | float = VEHICLE_LENGTH_M
    width_m: np.ndarray | float = VEHICLE_WIDTH_M


def disc_radius_m(length_m: np.ndarray | float, width_m: np.ndarray | float) -> np.ndarray:
    """Radius of each of the two discs covering a length × width box [m]."""
    return np.hypot(np.asarray(length_m) / 4.0, np.asarray(width_m) / 2.0)


def _kernel_inputs(fp: Footprints, shape: tuple[int, ...]) -> list[np.ndarray]:
    """Flat contiguous [x_front_disc, x_rear_disc, y_front_disc, y_rear_disc, vx, vy] of ``shape``.

    Disc centres sit ¼ and ¾ of the length behind the front bumper. Everything is broadcast
    to the full shape and flattened *before* the pairwise arithmetic: numpy is several times
    slower on broadcast operands with short inner axes than on flat contiguous arrays.
    """
    c, s = np.cos(fp.yaw_rad), np.sin(fp.yaw_rad)
    q = np.asarray(fp.length_m, dtype=float) / 4.0
    parts = [fp.x_m - q * c, fp.x_m - 3.0 * q * c, fp.y_m - q * s, fp.y_m - 3.0 * q * s,
             fp.speed_mps * c, fp.speed_mps * s]
    return [np.broadcast_to(np.asarray(p_, dtype=float), shape).ravel() for p_ in parts]


def _disc_kernel(a: Footprints, b: Footprints, ttc_horizon_s: float) -> np.ndarray:
    """1/TTC [1/s] of the two-disc footprints moving at constant velocity, per sample."""
    shape = np.broadcast_shapes(np.shape(a.x_m), np.shape(b.x_m), np.shape(a.yaw_rad), np.shape(b.yaw_rad),
                                np.shape(a.speed_mps), np.shape(b.speed_mps), np.shape(a.length_m),
                                np.shape(b.length_m))
    ka, kb = _kernel_inputs(a, shape), _kernel_inputs(b, shape)
    radius = disc_radius_m(a.length_m, a.width_m) + disc_radius_m(b.length_m, b.width_m)
    R2 = np.broadcast_to(np.asarray(radius, dtype=float) ** 2, shape).ravel()
    wx, wy = kb[4] - ka[4], kb[5] - ka[5]
    w2 = wx * wx + wy * wy
    inv = np.zeros(wx.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p in (0, 1):          # disc of a
            for q in (0, 1):      # disc of b
                rx = kb[q] - ka[p]
                ry = kb[2 + q] - ka[2 + p]
                rw = rx * wx + ry * wy
                c = rx * rx + ry * ry - R2
                disc = rw * rw - w2 * c
                this = (np.sqrt(np.maximum(disc, 0.0)) - rw) / c
                this = np.where(c <= 0.0, np.inf, np.where((rw < 0.0) & (disc >= 0.0), this, 0.0))
                np.fmax(inv, this, out=inv)
    inv[inv * ttc_horizon_s < 1.0] = 0.0  # contact only beyond the extrapolation horizon
    return inv.reshape(shape)


def _box_kernel(a: Footprints, b: Footprints, ttc_horizon_s: float) -> np.ndarray:
    """Per sample: 1/TTC [1/s] of two oriented boxes moving at constant velocity.

    Swept separating-axis test: on each of the four box axes the projections overlap during
    one time interval; contact is the latest entry, if it comes before the earliest exit.
    Exact for boxes that translate without turning, which is what extrapolation at constant
    velocity does. (A zero closing speed on an axis divides by zero on purpose: ±∞ entry and
    exit times are exactly "always" or "never" overlapping there.)
    """
    shape = np.broadcast_shapes(*(np.shape(v) for v in (a.x_m, b.x_m, a.yaw_rad, b.yaw_rad, a.speed_mps,
                                                        b.speed_mps, a.length_m, b.length_m, a.width_m, b.width_m)))
    flat = lambda v: np.broadcast_to(v, shape).ravel()  # noqa: E731

    def side(fp: Footprints) -> list[np.ndarray]:
        # Computed at each side's own (small) shape, broadcast only once done.
        c, s = np.cos(fp.yaw_rad), np.sin(fp.yaw_rad)
        half_l = np.asarray(fp.length_m, dtype=float) / 2.0
        v = np.asarray(fp.speed_mps, dtype=float)
        parts = (c, s, half_l, np.asarray(fp.width_m, dtype=float) / 2.0,
                 fp.x_m - half_l * c, fp.y_m - half_l * s, v * c, v * s)  # ..., centre, velocity
        return [flat(np.asarray(p_, dtype=float)) for p_ in parts]

    ca, sa, la, wa, xa, ya, vxa, vya = side(a)
    cb, sb, lb, wb, xb, yb, vxb, vyb = side(b)
    dx, dy = xb - xa, yb - ya
    wx, wy = vxb - vxa, vyb - vya                          # velocity of b relative to a
    C = np.abs(ca * cb + sa * sb)
    S = np.abs(sb * ca - cb * sa)
    t_in = np.full(dx.shape, -np.inf)
    t_out = np.full(dx.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for ux, uy, r in ((ca, sa, la + lb * C + wb * S), (-sa, ca, wa + lb * S + wb * C),
                          (cb, sb, lb + la * C + wa * S), (-sb, cb, wb + la * S + wa * C)):
            p0 = dx * ux + dy * uy
            q = wx * ux + wy * uy
            t1 = (-r - p0) / q
            t2 = (r - p0) / q
            np.fmax(t_in, np.fmin(t1, t2), out=t_in)
            np.fmin(t_out, np.fmax(t1, t2), out=t_out)
        hit = (t_in < t_out) & (t_out > 0.0)
        inv = np.where(hit, np.where(t_in <= 0.0, np.inf, 1.0 / t_in), 0.0)
    inv[(inv * ttc_horizon_s < 1.0) | np.isnan(dx + dy + wx + wy)] = 0.0  # beyond the horizon; absent
    return inv.reshape(shape)


def inverse_ttc(a: Footprints, b: Footprints, ttc_horizon_s: float = 10.0, footprint: str = "boxes") -> np.ndarray:
    """1/TTC [1/s] of each pair of samples, both footprints extrapolated at constant velocity.

    ``footprint="boxes"``: oriented rectangles (:func:`_box_kernel`). ``"discs"``: for disc
    centres with relative position r and relative velocity w, contact happens at the smallest
    τ ≥ 0 with |r + w·τ| = R (R the sum of the radii):
    ``τ = c / (−r·w + sqrt((r·w)² − |w|²·c))`` with ``c = |r|² − R²``, the stable form of the
    quadratic's smaller root. Returns 0 where there is no contact within ``ttc_horizon_s`` and
    ∞ where the footprints already touch; shape = broadcast of a and b.
    """
    if footprint == "boxes":
        return _box_kernel(a, b, ttc_horizon_s)
    return _disc_kernel(a, b, ttc_horizon_s)


def max_risk(a: Footprints, b: Footprints, params: FeatureParams = FeatureParams()) -> np.ndarray:
    """``max_t min(τ_min / TTC_t, 1)`` over the last (time) axis: −f_safe against one vehicle.

    ``a`` and ``b`` broadcast together; the result has their broadcast shape minus the last
    axis. Example (controller): a (E, A, 1, T), b (E, 1, B, T) → (E, A, B).
    """
    inv = inverse_ttc(a, b, params.ttc_horizon_s, params.footprint)
    return np.minimum(inv * params.tau_min_s, 1.0).max(axis=-1)


def box_contact_depth(a: Footprints, b: Footprints, margin_m: float = 0.0) -> np.ndarray:
    """Penetration depth [m] of the two oriented boxes, each grown by ``margin_m / 2`` on
    every side (so 0 means at least ``margin_m`` of clearance), per sample (no reduction).

    Separating-axis test on the four box axes: the depth is the smallest overlap of the
    projections, 0 when some axis separates them.
    """
    shape = np.broadcast_shapes(np.shape(a.x_m), np.shape(b.x_m), np.shape(a.yaw_rad), np.shape(b.yaw_rad),
                                np.shape(a.length_m), np.shape(b.length_m))
    flat = lambda v: np.broadcast_to(np.asarray(v, dtype=float), shape).ravel()  # noqa: E731
    ca, sa, cb, sb = (flat(f(y)) for f, y in ((np.cos, a.yaw_rad), (np.sin, a.yaw_rad),
                                              (np.cos, b.yaw_rad), (np.sin, b.yaw_rad)))
    la, wa, lb, wb = (flat(v) / 2.0 + margin_m / 2.0 for v in (a.length_m, a.width_m, b.length_m, b.width_m))
    # Box centres sit half a (true) length behind the front bumpers.
    dx = (flat(b.x_m) - (lb - margin_m / 2.0) * cb) - (flat(a.x_m) - (la - margin_m / 2.0) * ca)
    dy = (flat(b.y_m) - (lb - margin_m / 2.0) * sb) - (flat(a.y_m) - (la - margin_m / 2.0) * sa)
    C = np.abs(ca * cb + sa * sb)   # |cos(γb − γa)|
    S = np.abs(sb * ca - cb * sa)   # |sin(γb − γa)|
    overlap = np.minimum.reduce([
        la + lb * C + wb * S - np.abs(dx * ca + dy * sa),     # a's long axis
        wa + lb * S + wb * C - np.abs(-dx * sa + dy * ca),    # a's short axis
        lb + la * C + wa * S - np.abs(dx * cb + dy * sb),     # b's long axis
        wb + la * S + wa * C - np.abs(-dx * sb + dy * cb),    # b's short axis
    ])
    return np.nan_to_num(np.maximum(overlap, 0.0)).reshape(shape)


def efficiency_feature(s_end_m: np.ndarray, path_length_m: np.ndarray | float,
                       scale_m: float | None = None) -> np.ndarray:
    """f_eff = −(remaining path length at the horizon end) / scale, scale = the path length
    unless ``scale_m`` is given."""
    D = np.asarray(path_length_m, dtype=float)
    return -np.maximum(D - np.asarray(s_end_m, dtype=float), 0.0) / (D if scale_m is None else scale_m)


def comfort_feature(d_m: np.ndarray, params: FeatureParams = FeatureParams()) -> np.ndarray:
    """f_comf = −mean over the last (time) axis of |offset| / w."""
    return -np.abs(np.asarray(d_m, dtype=float)).mean(axis=-1) / params.lane_half_width_m


def trajectory_features(
    ego_xy: np.ndarray,
    ego_yaw: np.ndarray,
    ego_speed: np.ndarray,
    ego_s: np.ndarray,
    ego_d: np.ndarray,
    path_length_m: float,
    others_xy: np.ndarray,
    others_yaw: np.ndarray,
    others_speed: np.ndarray,
    params: FeatureParams = FeatureParams(),
    ego_size_m: tuple[float, float] | None = None,
    others_size_m: np.ndarray | None = None,
) -> np.ndarray:
    """Reward features of K candidate trajectories of one ego vehicle (SPEC §2).

    All trajectories share the same T time samples (e.g. t = Δt..H of the evaluation horizon).

    Args:
        ego_xy: (K, T, 2) ego front-bumper positions [m], one row per candidate.
        ego_yaw: (K, T) ego yaw [rad, math convention]; ego_speed: (K, T) [m/s].
        ego_s, ego_d: (K, T) the ego's Frenet coordinates along its own expected path [m]
            (``Path.to_frenet`` gives them for recorded positions).
        path_length_m: D, the length of the ego's expected path [m].
        others_xy: (N, T, 2) the other vehicles' positions at the same samples [m] (N may be 0;
            NaN = absent at that sample); others_yaw, others_speed: (N, T).
        params: normalisation scales.
        ego_size_m: (length, width) of the ego [m]; default params' size.
        others_size_m: (N, 2) (length, width) of each other vehicle [m]; default params' size.
    Returns:
        (K, 3) [f_eff, f_comf, f_safe]; the reward of candidate k is ``f[k] @ θ``.
    """
    ego_xy = np.asarray(ego_xy, dtype=float)
    others_xy = np.asarray(others_xy, dtype=float)
    K, T = ego_xy.shape[:2]
    ego_s = np.asarray(ego_s, dtype=float)
    f = np.empty((K, N_FEATURES))
    f[:, EFFICIENCY] = efficiency_feature(ego_s[:, -1], path_length_m, params.efficiency_scale_m)
    f[:, COMFORT] = comfort_feature(ego_d, params)
    if others_xy.shape[0] == 0:
        f[:, SAFETY] = 0.0
        return f
    e_len, e_wid = ego_size_m if ego_size_m is not None else (params.length_m, params.width_m)
    if others_size_m is None:
        o_len, o_wid = params.length_m, params.width_m
    else:
        size = np.asarray(others_size_m, dtype=float)
        o_len, o_wid = size[None, :, 0, None], size[None, :, 1, None]
    ego = Footprints(ego_xy[:, None, :, 0], ego_xy[:, None, :, 1], np.asarray(ego_yaw, float)[:, None],
                     np.asarray(ego_speed, float)[:, None], e_len, e_wid)
    oth = Footprints(others_xy[None, :, :, 0], others_xy[None, :, :, 1], np.asarray(others_yaw, float)[None],
                     np.asarray(others_speed, float)[None], o_len, o_wid)
    f[:, SAFETY] = -max_risk(ego, oth, params).max(axis=1)  # (K, N) → worst other vehicle
    return f


def reward(theta: np.ndarray | tuple[float, float, float], features: np.ndarray) -> np.ndarray:
    """R = θ·f over the last axis (paper Eq. 3 with [D5])."""
    return np.asarray(features, dtype=float) @ np.asarray(theta, dtype=float)

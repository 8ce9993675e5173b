"""Unicycle kinematics (paper Eq. 1), the action set U (Table 2) and path tracking [D3].

Eq. 1, one frame of Δt::

    x' = x + v·cos(γ)·Δt        v' = clip(v + a·Δt, 0, v*)      [D2]
    y' = y + v·sin(γ)·Δt        γ' = γ + ω·Δt

with ``ω = ω_track + ω_u`` [D3], capped at ``±v/R_min`` (no turning on the spot): ``ω_u`` is
the action's own yaw rate and ``ω_track`` the yaw rate that keeps the vehicle on its expected
path::

    ω_track = v·κ(s)·cos ψ / (1 − κ(s)·d)  −  v·(2ψ/L + d/L²)

``ψ = γ − heading(s)`` is the heading error and ``d`` the lateral offset. The first term is the
exact curvature feed-forward (it keeps ψ constant on a curve), the second a feedback that,
written over distance travelled, makes ``d'' + (2/L)·d' + d/L² = 0``: a critically damped return
to the path within about ``L`` metres, at any speed. ``L`` (``TrackingParams.settle_length_m``)
is long enough that a turn action held for the 1 s horizon still moves the vehicle ~1 m off
its path, so turning stays a real "detour" choice.

The Frenet coordinates (s, d) are carried along with the state: after each Cartesian step the
new position is projected onto the path near the predicted station (one Newton step, exact to
well under a millimetre for Δt = 0.1 s), so (x, y) and (s, d) never drift apart.

At the end, two neighbourhood look-ups used to decide who plays whose game: pairs whose
footprints come near within a prediction (:func:`interacting_pairs`) and each vehicle's
same-lane leader (:func:`find_leaders`).

Everything here is vectorised over vehicles × actions. Vehicles have different paths, so the
path look-ups go through a :class:`PathTable`, which concatenates several paths' uniform station
arrays and interpolates for any mix of (path index, s) in one numpy expression.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ncl_sumo.config import STEP_S
from ncl_sumo.geometry import Path, wrap_angle
from ncl_sumo.models.features import disc_radius_m

# Table 2: (a [m/s²], ω [rad/s]), in the paper's order u1..u6.
MAINTAIN, ACCELERATE, DECELERATE, BRAKE, TURN_LEFT, TURN_RIGHT = range(6)
ACTION_NAMES: tuple[str, ...] = ("maintain", "accelerate", "decelerate", "brake", "turn_left", "turn_right")
ACTIONS = np.array([
    [0.0, 0.0],
    [2.0, 0.0],
    [-2.0, 0.0],
    [-4.0, 0.0],
    [0.0, np.pi / 4],
    [0.0, -np.pi / 4],
])
ACTIONS.setflags(write=False)
N_ACTIONS = len(ACTIONS)
# Tie-breaking order of SPEC §3: brake < decelerate < maintain < turn < accelerate (lower = more
# cautious). Between the two turns, right (towards the kerb in right-hand traffic) comes first.
CAUTION_RANK = np.array([2, 5, 1, 0, 4, 3])
CAUTION_RANK.setflags(write=False)


@dataclass(frozen=True)
class TrackingParams:
    """Path tracking [D3] and integration step.

    Attributes:
        settle_length_m: distance ``L`` over which the feedback brings the vehicle back to its
            path (critically damped). Shorter = stiffer, and a turn action moves less.
        max_curvature_1pm: the applied yaw rate is capped at ``v · max_curvature`` (a car's
            turning circle, here R = 4 m): Eq. 1 alone would let a stopped car spin on the spot
            with a turn action.
        dt_s: integration step Δt [s] (paper: 0.1 s).
    """

    settle_length_m: float = 4.0
    max_curvature_1pm: float = 0.25
    dt_s: float = STEP_S

    def __post_init__(self) -> None:
        if not self.settle_length_m > 0.0:
            raise ValueError(f"settle_length_m must be > 0, got {self.settle_length_m}")
        if not self.max_curvature_1pm > 0.0:
            raise ValueError(f"max_curvature_1pm must be > 0, got {self.max_curvature_1pm}")
        if not self.dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {self.dt_s}")


class PathTable:
    """Several :class:`Path` objects' stations concatenated, for look-ups vectorised over vehicles.

    ``path_idx`` arguments index ``paths`` (the order given to the constructor); every look-up
    broadcasts ``path_idx`` against ``s_m``. Beyond either end a path continues along its end
    tangent with the end curvature, as :meth:`Path.to_cartesian` does.
    """

    def __init__(self, paths: Sequence[Path]) -> None:
        if not paths:
            raise ValueError("a PathTable needs at least one path")
        self.paths: tuple[Path, ...] = tuple(paths)
        counts = np.array([len(p.s_m) for p in self.paths])
        self.start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.n_stations = counts
        self.length_m = np.array([p.length_m for p in self.paths])
        # Path stations are uniform (linspace), so the spacing is length / (n - 1) exactly.
        self.ds_m = self.length_m / (counts - 1)
        # One (stations, 4) table [x, y, heading, curvature] plus its forward differences: a
        # look-up is two gathers and one multiply-add, whatever the number of fields.
        tab = np.concatenate([np.column_stack([p.xy_m, p.heading_rad, p.curvature_1pm]) for p in self.paths])
        self._tab = tab
        self._dtab = np.vstack([np.diff(tab, axis=0), np.zeros((1, 4))])
        self._index = {id(p): i for i, p in enumerate(self.paths)}

    def index_of(self, path: Path) -> int:
        return self._index[id(path)]

    def frame(self, path_idx: np.ndarray, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Centre-line x [m], y [m], heading [rad] and curvature [1/m] at ``s``."""
        path_idx = np.asarray(path_idx)
        s_m = np.asarray(s_m, dtype=float)
        length = self.length_m[path_idx]
        sc = np.clip(s_m, 0.0, length)
        u = sc / self.ds_m[path_idx]
        i0 = np.minimum(u.astype(np.int64), self.n_stations[path_idx] - 2)
        k = self.start[path_idx] + i0
        out = self._tab[k] + (u - i0)[..., None] * self._dtab[k]
        x, y, h, kappa = out[..., 0], out[..., 1], out[..., 2], out[..., 3]
        over = s_m - sc
        if over.any():
            x = x + over * np.cos(h)
            y = y + over * np.sin(h)
        return x, y, h, kappa

    def to_cartesian(self, path_idx: np.ndarray, s_m: np.ndarray, d_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frenet → Cartesian, like :meth:`Path.to_cartesian`: (x, y, heading)."""
        x, y, h, _ = self.frame(path_idx, s_m)
        return x - d_m * np.sin(h), y + d_m * np.cos(h), h

    def project(self, path_idx: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, s_guess_m: np.ndarray,
                iterations: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(s, d) of points near station ``s_guess`` by Newton steps on the tangent projection."""
        s = np.asarray(s_guess_m, dtype=float)
        for _ in range(iterations):
            cx, cy, h, _ = self.frame(path_idx, s)
            c, sn = np.cos(h), np.sin(h)
            rx, ry = x_m - cx, y_m - cy
            s = s + rx * c + ry * sn
        cx, cy, h, _ = self.frame(path_idx, s)
        c, sn = np.cos(h), np.sin(h)
        rx, ry = x_m - cx, y_m - cy
        return s + rx * c + ry * sn, -rx * sn + ry * c


def unicycle_step(state: np.ndarray, action: np.ndarray, dt_s: float = STEP_S,
                  vstar_mps: np.ndarray | float = np.inf) -> np.ndarray:
    """Paper Eq. 1 literally, without path tracking.

    Args:
        state: (..., 4) [x, y, v, γ]; action: (..., 2) [a, ω]; broadcast against each other.
        vstar_mps: speed cap [m/s] [D2].
    Returns: (..., 4) the state Δt later.
    """
    state = np.asarray(state, dtype=float)
    action = np.asarray(action, dtype=float)
    x, y, v, g = state[..., 0], state[..., 1], state[..., 2], state[..., 3]
    return np.stack(np.broadcast_arrays(
        x + v * np.cos(g) * dt_s,
        y + v * np.sin(g) * dt_s,
        np.clip(v + action[..., 0] * dt_s, 0.0, vstar_mps),
        g + action[..., 1] * dt_s,
    ), axis=-1)


def tracking_yaw_rate(speed_mps: np.ndarray, heading_error_rad: np.ndarray, d_m: np.ndarray,
                      curvature_1pm: np.ndarray, params: TrackingParams) -> np.ndarray:
    """ω_track of [D3]: curvature feed-forward plus heading/offset feedback [rad/s]."""
    denom = np.maximum(1.0 - curvature_1pm * d_m, 0.2)  # guard against d beyond the curvature centre
    ff = speed_mps * curvature_1pm * np.cos(heading_error_rad) / denom
    L = params.settle_length_m
    fb = -speed_mps * (2.0 * heading_error_rad / L + d_m / (L * L))
    return ff + fb


def tracked_step(table: PathTable, path_idx: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, v_mps: np.ndarray,
                 yaw_rad: np.ndarray, s_m: np.ndarray, d_m: np.ndarray, accel_mps2: np.ndarray,
                 omega_u_rps: np.ndarray, vstar_mps: np.ndarray, params: TrackingParams) -> tuple[np.ndarray, ...]:
    """One Eq. 1 step with ω = ω_track + ω_u [D3]; all arrays broadcast together.

    Returns (x, y, v, yaw, s, d, applied accel) Δt later; the applied acceleration is the
    speed change after clamping to [0, v*] [D2], divided by Δt.
    """
    dt = params.dt_s
    # Eq. 1 moves along the old yaw for a whole step, so the path is read half a step ahead:
    # the heading there is the direction of the path's chord over the step. Reading it at s
    # instead leaves a steady outward offset of ~L·κ·v·Δt on curves (15 cm at R = 12 m).
    _, _, h, kappa = table.frame(path_idx, s_m + v_mps * dt / 2.0)
    psi = np.remainder(yaw_rad - h + np.pi, 2.0 * np.pi) - np.pi  # wrapped, without trig
    omega = tracking_yaw_rate(v_mps, psi, d_m, kappa, params) + omega_u_rps
    cap = v_mps * params.max_curvature_1pm
    omega = np.clip(omega, -cap, cap)
    cos_g, sin_g = np.cos(yaw_rad), np.sin(yaw_rad)
    x1 = x_m + v_mps * cos_g * dt
    y1 = y_m + v_mps * sin_g * dt
    v1 = np.clip(v_mps + accel_mps2 * dt, 0.0, vstar_mps)
    yaw1 = yaw_rad + omega * dt
    s_guess = s_m + v_mps * np.cos(psi) * dt / np.maximum(1.0 - kappa * d_m, 0.2)
    s1, d1 = table.project(path_idx, x1, y1, s_guess, iterations=0)
    return x1, y1, v1, yaw1, s1, d1, (v1 - v_mps) / dt


@dataclass(frozen=True)
class Rollout:
    """Trajectories with one action held over the horizon; arrays (N, A, T).

    Sample ``k`` (0-based) is the state at ``t = (k + 1)·Δt``; the initial state is not
    included, so sample 0 is the next frame's state.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    speed_mps: np.ndarray
    yaw_rad: np.ndarray
    s_m: np.ndarray
    d_m: np.ndarray
    accel_mps2: np.ndarray
    dt_s: float

    @property
    def xy_m(self) -> np.ndarray:
        """(N, A, T, 2) front-bumper positions."""
        return np.stack([self.x_m, self.y_m], axis=-1)

    @property
    def states(self) -> np.ndarray:
        """(N, A, T, 4) [x, y, v, γ] (paper Eq. 1 state)."""
        return np.stack([self.x_m, self.y_m, self.speed_mps, self.yaw_rad], axis=-1)

    @property
    def n_steps(self) -> int:
        return self.x_m.shape[-1]


def horizon_steps(horizon_s: float, dt_s: float) -> int:
    steps = int(round(horizon_s / dt_s))
    if steps < 1 or abs(steps * dt_s - horizon_s) > 1e-6:
        raise ValueError(f"horizon {horizon_s} s must be a positive multiple of dt {dt_s} s")
    return steps


def rollout(table: PathTable, path_idx: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, v_mps: np.ndarray,
            yaw_rad: np.ndarray, s_m: np.ndarray, d_m: np.ndarray, vstar_mps: np.ndarray,
            actions: np.ndarray = ACTIONS, horizon_s: float = 1.0,
            params: TrackingParams = TrackingParams()) -> Rollout:
    """Hold each action of ``actions`` (A, 2) for ``horizon_s`` [D4] from each vehicle's state.

    Vehicle arrays have shape (N,). Returns a :class:`Rollout` of (N, A, T) arrays,
    ``T = horizon_s / Δt``.
    """
    steps = horizon_steps(horizon_s, params.dt_s)
    col = lambda a: np.asarray(a, dtype=float)[:, None] * np.ones((1, len(actions)))  # noqa: E731
    pidx = np.asarray(path_idx)[:, None]
    state = [col(x_m), col(y_m), col(v_mps), col(yaw_rad), col(s_m), col(d_m)]
    vstar = np.asarray(vstar_mps, dtype=float)[:, None]
    acc, omg = actions[None, :, 0], actions[None, :, 1]
    out = np.empty((7, len(state[0]), len(actions), steps))
    for k in range(steps):
        *state, applied = tracked_step(table, pidx, *state, acc, omg, vstar, params)
        for i, arr in enumerate(state):
            out[i, :, :, k] = arr
        out[6, :, :, k] = applied
    return Rollout(*out, dt_s=params.dt_s)


# --- who is near whom, along the paths ---------------------------------------------------
def interacting_pairs(x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, length_m: np.ndarray,
                      width_m: np.ndarray, distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i < j) whose disc footprints come within ``distance_m`` at some common sample.

    Args: (n, S) predicted front-bumper positions / yaw at S common times (sample 0 = now);
        (n,) sizes.
    Returns: two (E,) index arrays.
    """
    n = x_m.shape[0]
    i, j = np.triu_indices(n, k=1)
    # Cheap exact pre-filter: pairs farther apart now than both can move, plus their lengths.
    disp = np.hypot(x_m - x_m[:, :1], y_m - y_m[:, :1]).max(axis=1)
    reach = disp[i] + disp[j] + length_m[i] + length_m[j] + distance_m
    cand = (x_m[i, 0] - x_m[j, 0]) ** 2 + (y_m[i, 0] - y_m[j, 0]) ** 2 < reach ** 2
    i, j = i[cand], j[cand]
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    d2 = np.full(len(i), np.inf)
    for p in (0.25, 0.75):
        for q in (0.25, 0.75):
            dx = (x_m[j] - q * length_m[j, None] * c[j]) - (x_m[i] - p * length_m[i, None] * c[i])
            dy = (y_m[j] - q * length_m[j, None] * s[j]) - (y_m[i] - p * length_m[i, None] * s[i])
            d2 = np.minimum(d2, (dx * dx + dy * dy).min(axis=1))
    radius = disc_radius_m(length_m, width_m)
    near = np.sqrt(d2) - radius[i] - radius[j] < distance_m
    return i[near], j[near]


def find_leaders(table: PathTable, path_idx: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray,
                 s_m: np.ndarray, lookahead_m: float, lateral_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Each vehicle's nearest vehicle ahead in its own lane, by projection onto its path.

    Returns (leader index (n,), −1 where none; the leader's front s on the follower's path (n,)).
    """
    n = len(x_m)
    leader = np.full(n, -1)
    s_on = np.full(n, np.nan)
    if n < 2:
        return leader, s_on
    f, ld = np.nonzero(~np.eye(n, dtype=bool))
    dx, dy = x_m[ld] - x_m[f], y_m[ld] - y_m[f]
    # Pre-filter: near, roughly ahead and roughly the same way (the projection decides).
    close = ((dx * dx + dy * dy < lookahead_m ** 2) & (dx * np.cos(yaw_rad[f]) + dy * np.sin(yaw_rad[f]) > -5.0)
             & (np.cos(yaw_rad[ld] - yaw_rad[f]) > 0.0))
    f, ld, dx, dy = f[close], ld[close], dx[close], dy[close]
    guess = s_m[f] + dx * np.cos(yaw_rad[f]) + dy * np.sin(yaw_rad[f])
    s_l, d_l = table.project(path_idx[f], x_m[ld], y_m[ld], guess, iterations=3)
    _, _, h, _ = table.frame(path_idx[f], s_l)
    ok = (s_l > s_m[f]) & (np.abs(d_l) < lateral_m) & (np.abs(wrap_angle(yaw_rad[ld] - h)) < np.pi / 4)
    f, ld, s_l = f[ok], ld[ok], s_l[ok]
    order = np.lexsort((s_l, f))
    first = order[np.unique(f[order], return_index=True)[1]]
    leader[f[first]] = ld[first]
    s_on[f[first]] = s_l[first]
    return leader, s_on


def offtracking_m(path: Path, s_from_m: float, s_to_m: float, params: TrackingParams = TrackingParams(),
                  speeds_mps: tuple[float, ...] = (1.0, 2.0, 4.0)) -> float:
    """The largest lateral offset [m] of a vehicle tracking ``path`` [D3] from ``s_from_m`` (on
    the path, aligned with it) to ``s_to_m`` at each constant speed of ``speeds_mps``, no turn
    action: where the path is tighter than ``params.max_curvature_1pm`` the yaw-rate cap makes
    the car run wide (on the bundled skewed net's 70° corners, κ up to 0.36 1/m: 0.6–0.7 m)."""
    table = PathTable([path])
    worst = 0.0
    for v in speeds_mps:
        xy, h = path.to_cartesian(np.array([s_from_m]), np.array([0.0]))
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        x, y, yaw = xy[:, 0].copy(), xy[:, 1].copy(), np.atleast_1d(np.asarray(h, dtype=float)).copy()
        s, d, vv = np.array([s_from_m]), np.array([0.0]), np.array([v])
        idx, zero = np.zeros(1, dtype=int), np.zeros(1)
        for _ in range(int(np.ceil((s_to_m - s_from_m) / (v * params.dt_s))) + 1):
            x, y, vv, yaw, s, d, _ = tracked_step(table, idx, x, y, vv, yaw, s, d, zero, zero, vv, params)
            worst = max(worst, float(abs(d[0])))
    return worst

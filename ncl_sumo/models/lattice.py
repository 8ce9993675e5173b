"""Frenet lattice planner along a vehicle's expected path (paper §IV-C, SPEC §5; Werling et al. 2010).

Pipeline, as in the paper: sample end conditions → fit polynomials → reject infeasible ones →
pick the lowest cost, widening the sampling when nothing survives, and braking at −4 m/s²
(flagged ``fallback``) when the widened lattice is empty too.

- Longitudinal: quartics to target speeds 0..v* (and the leader's speed) over 1–5 s (velocity
  keeping), braking to rest at 1, 2 and 4 m/s², and quintics to stop points (before each
  conflict area ahead, behind the leader) over 1–10 s (a stop from cruising speed 20 m ahead
  takes longer than 5 s); all continue at their end speed on one 10 s grid (Δt = 0.1 s for the
  first 5 s); the cost looks at the first 5 s. Lateral: quintics from the offset back to zero.
- Feasible: a ∈ [−4, 2] m/s², v ∈ [0, v*], the curvature limit, no stop inside the junction
  after the first conflict area ([D12]), a safe distance to the same-lane leader's track
  (``min_gap + (v² − v_lead²)⁺ / 8``: it can stop behind a leader braking at −4 m/s²), and
  every conflict-area window separated from the others' windows by their gap (1.5 s between
  CAVs).
- Cost = −R with the vehicle's θ and SPEC §2's features: efficiency −d/D (d the remaining path
  at the horizon end, D the path length), comfort −ō/w, safety −min(1/TTC, 1/τ)·τ against the
  leader over SPEC's 1 s evaluation horizon, plus a tiny acceleration term that breaks ties.
  Crossing traffic is a hard constraint (the window gap), not a cost, so an unconstrained
  optimum that respects the windows is also the constrained optimum: it is reused.

"What others occupy" is an :class:`Occupancy`: :class:`Reservations` (per zone of the ego path,
windows ``(t_enter, t_exit)`` with a required gap) and an optional :class:`LeaderTrack`. A
:class:`Plan` exposes its own windows at its zones, so higher levels can avoid it.
Everything is vectorised over candidates × time samples.
"""
from __future__ import annotations

from collections.abc import Hashable
import functools
from dataclasses import dataclass, field

import numpy as np

from ncl_sumo.config import CAV, STEP_S, VEHICLE_LENGTH_M
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path
from ncl_sumo.models.polynomials import evaluate, quartic, quintic

_TOL = 1e-3


@dataclass(frozen=True)
class LatticeConfig:
    """Sampling, limits and margins of the lattice."""

    step_s: float = STEP_S
    horizon_s: float = 5.0  # cost (and the game's d̄) horizon
    lookahead_s: float = 10.0  # grid on which plans are checked and kept (stops may take longer)
    tail_step_s: float = 0.5  # grid spacing between horizon_s and lookahead_s
    horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0)
    stop_horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0)
    n_speeds: int = 7
    wide_horizons_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    wide_stop_horizons_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
    wide_n_speeds: int = 13
    wide_stop_step_m: float = 2.0  # widened lattice: extra stop points every 2 m ahead ...
    wide_stop_range_m: float = 24.0  # ... up to this far
    lateral_horizons_s: tuple[float, ...] = (1.5, 3.0)
    # A standing vehicle also samples "wait, then go to v*" (not in the paper): without it a
    # waiting vehicle's only plans are to stay put or go now, so it can never claim a later
    # slot in a conflicting stream's flow and the game could starve it.
    start_delays_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
    start_horizons_s: tuple[float, ...] = (2.0, 3.0, 4.0)
    accel_min_mps2: float = -4.0  # Table 2's "brake"
    brake_decels_mps2: tuple[float, ...] = (1.0, 2.0, 4.0)  # constant-deceleration stops sampled too
    accel_max_mps2: float = 2.0  # Table 2's "accelerate"
    curvature_max_1pm: float = 0.3
    # A zone counts as entered this far before s_in and as left this far after s_out (station
    # spacing and oblique footprints); stop points sit a little further back still.
    zone_margin_m: float = 0.25
    stop_margin_m: float = 0.35
    stop_speed_mps: float = 0.1  # slower than this (and not accelerating) counts as stopped
    # Gap to the leader's rear >= min_gap + (v² − v_lead²)⁺ / (2 |accel_min|) + headway · v: it
    # can always stop behind a leader that brakes as hard as it can (Gipps-like safe distance).
    min_gap_m: float = 2.0
    headway_s: float = 0.0
    cav_gap_s: float = 1.5  # SPEC §5: CAV–CAV time gap at every shared conflict area
    hv_gap_s: float = 1.5
    hv_margin_m: float = 1.0  # predicted HV occupancy is widened by this at both ends
    lane_half_width_m: float = 1.6
    tau_min_s: float = 0.5  # SPEC §2
    safety_horizon_s: float = 1.0  # SPEC §2's evaluation horizon H [D4]: TTC is taken over it
    accel_weight: float = 1e-3  # tie-break only: mean a² over the horizon

    def __post_init__(self) -> None:
        for h in (self.horizon_s, self.lookahead_s):
            n = h / self.step_s
            if not (self.step_s > 0 and h > 0 and abs(n - round(n)) < 1e-9):
                raise UserError(f"lattice: horizon {h} s must be a positive multiple of the step {self.step_s} s")
        if self.lookahead_s < self.horizon_s:
            raise UserError("lattice: lookahead_s must be >= horizon_s")
        n_tail = (self.lookahead_s - self.horizon_s) / self.tail_step_s if self.tail_step_s > 0 else -1.0
        if n_tail < 0 or abs(n_tail - round(n_tail)) > 1e-9:
            raise UserError("lattice: lookahead_s - horizon_s must be a multiple of tail_step_s > 0")
        for hs in (self.horizons_s, self.wide_horizons_s, self.lateral_horizons_s, self.stop_horizons_s,
                   self.wide_stop_horizons_s):
            if not hs or min(hs) <= 0 or max(hs) > self.lookahead_s + 1e-9:
                raise UserError(f"lattice: sampled durations {hs} must lie in (0, lookahead={self.lookahead_s}] s")
        if any(not 0 < d < self.lookahead_s for d in self.start_delays_s) or min(self.start_horizons_s, default=1) <= 0:
            raise UserError("lattice: start delays must lie in (0, lookahead_s) and start horizons be > 0")
        if self.n_speeds < 2 or self.wide_n_speeds < 2:
            raise UserError("lattice: need at least two sampled target speeds")
        if not self.accel_min_mps2 < 0 < self.accel_max_mps2:
            raise UserError("lattice: need accel_min < 0 < accel_max")
        if min(self.min_gap_m, self.headway_s, self.cav_gap_s, self.hv_gap_s, self.hv_margin_m, self.zone_margin_m) < 0:
            raise UserError("lattice: gaps and margins must be >= 0")
        if self.stop_margin_m <= self.zone_margin_m:
            raise UserError("lattice: stop_margin_m must exceed zone_margin_m (stop points must lie outside the zones)")
        if not self.brake_decels_mps2 or not all(0 < b <= -self.accel_min_mps2 for b in self.brake_decels_mps2):
            raise UserError(f"lattice: brake_decels_mps2 must lie in (0, {-self.accel_min_mps2}] m/s²")
        if not 0 < self.safety_horizon_s <= self.horizon_s:
            raise UserError("lattice: safety_horizon_s must lie in (0, horizon_s]")

    @property
    def n_horizon(self) -> int:
        """Grid index of the cost horizon's end."""
        return int(round(self.horizon_s / self.step_s))

    @functools.cached_property
    def t_s(self) -> np.ndarray:
        """(N,) the planning grid [s]: every step up to horizon_s, then every tail_step_s."""
        head = np.arange(self.n_horizon + 1) * self.step_s
        n_tail = int(round((self.lookahead_s - self.horizon_s) / self.tail_step_s))
        t = np.concatenate([head, self.horizon_s + np.arange(1, n_tail + 1) * self.tail_step_s])
        t.setflags(write=False)
        return t


@dataclass(frozen=True)
class Zone:
    """A stretch of the ego path that others may occupy (a conflict area): front enters at
    ``s_in_m``, rear leaves at ``s_out_m`` [m, ego path]."""

    key: Hashable
    s_in_m: float
    s_out_m: float


@dataclass(frozen=True)
class Reservations:
    """Windows others occupy at the ego's zones; arrays of shape (k,).

    ``zone`` indexes ``Ego.zones``; times are relative to now [s] (−inf: in the past, +inf:
    never); ``gap_s`` is the separation the ego must keep from that window.
    """

    zone: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    t_enter_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_exit_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gap_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def size(self) -> int:
        return int(self.zone.size)

    @staticmethod
    def of(zone, t_enter_s, t_exit_s, gap_s) -> "Reservations":
        """From row lists/arrays; windows that impose nothing (never entered, or entered and
        left in the past without a gap) are dropped."""
        z = np.asarray(zone, dtype=int).ravel()
        te, tx = np.asarray(t_enter_s, dtype=float).ravel(), np.asarray(t_exit_s, dtype=float).ravel()
        g = np.full(z.shape, float(gap_s)) if np.ndim(gap_s) == 0 else np.asarray(gap_s, dtype=float).ravel()
        keep = (te < np.inf) & (tx > -np.inf)
        if keep.all():
            return Reservations(z, te, tx, g)
        return Reservations(z[keep], te[keep], tx[keep], g[keep])

    @staticmethod
    def concat(parts: list["Reservations"]) -> "Reservations":
        parts = [p for p in parts if p.size]
        if not parts:
            return Reservations()
        if len(parts) == 1:
            return parts[0]
        names = ("zone", "t_enter_s", "t_exit_s", "gap_s")
        return Reservations(*(np.concatenate([getattr(p, n) for p in parts]) for n in names))

    def key(self) -> bytes:
        """Content key (row order does not matter), for caching plans per constraint set."""
        if not self.size:
            return b""
        rows = np.column_stack([self.zone, self.t_enter_s, self.t_exit_s, self.gap_s]).round(3)
        return rows[np.lexsort(rows.T[::-1])].tobytes()


@dataclass(frozen=True, eq=False)
class LeaderTrack:
    """The same-lane leader on the ego's time grid: rear bumper on the ego path [m] (NaN where it
    is not on the ego path) and speed [m/s], shapes (N,)."""

    rear_s_m: np.ndarray
    speed_mps: np.ndarray


@dataclass(frozen=True)
class Occupancy:
    """What others occupy, in the ego's terms."""

    windows: Reservations = field(default_factory=Reservations)
    leader: LeaderTrack | None = None


@dataclass(frozen=True, eq=False)
class Ego:
    """The planning vehicle: Frenet state on its own path, preferences, and its zones.

    ``junction_out_s_m``: where the junction ends on the ego path; with the first zone's
    ``s_in`` it bounds where stopping is forbidden ([D12]). ``stop_points_m`` and
    ``follow_speeds_mps``: extra stop targets and target speeds (behind / at the leader's).
    """

    path: Path
    s_m: float
    v_mps: float
    a_mps2: float = 0.0
    d_m: float = 0.0
    dd_mps: float = 0.0
    ddd_mps2: float = 0.0
    vstar_mps: float = CAV.vstar_mps
    theta: tuple[float, float, float] = CAV.theta
    length_m: float = VEHICLE_LENGTH_M
    zones: tuple[Zone, ...] = ()
    junction_out_s_m: float = -np.inf
    stop_points_m: tuple[float, ...] = ()
    follow_speeds_mps: tuple[float, ...] = ()

    @property
    def commit_s_m(self) -> float:
        """Front position past which the vehicle is committed ([D12]): the first zone's entry."""
        return min((z.s_in_m for z in self.zones), default=np.inf)


@dataclass(frozen=True, eq=False)
class Plan:
    """One trajectory on the grid ``t_s`` (N,) from now; ``windows_s`` (Z, 2) its
    ``(t_enter, t_exit)`` at each of ``zone_keys`` (front reaches ``s_in − zone_margin`` / rear
    passes ``s_out + zone_margin``; −inf in the past, +inf never; beyond the grid at the end
    speed)."""

    t_s: np.ndarray
    s_m: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    d_m: np.ndarray
    dd_mps: np.ndarray
    ddd_mps2: np.ndarray
    zone_keys: tuple[Hashable, ...]
    windows_s: np.ndarray
    cost: float
    fallback: bool = False

    def window(self, key: Hashable) -> tuple[float, float] | None:
        return self.window_of.get(key)

    @functools.cached_property
    def window_of(self) -> dict[Hashable, tuple[float, float]]:
        """zone key → (t_enter, t_exit) (the game looks windows up many times per plan)."""
        return {k: (float(w[0]), float(w[1])) for k, w in zip(self.zone_keys, self.windows_s)}


def crossing_times(s_m: np.ndarray, v_end_mps: np.ndarray, t_s: np.ndarray, thresholds_m: np.ndarray) -> np.ndarray:
    """First time each (non-decreasing) trajectory reaches each threshold.

    Args: s_m (C, N); v_end_mps (C,) speed after the grid; t_s (N,); thresholds_m (Z,) or (C, Z).
    Returns (C, Z): −inf if already reached at t = 0, interpolated on the grid, extrapolated at
    the end speed after it, +inf if never.
    """
    C, N = s_m.shape
    thr = np.broadcast_to(np.asarray(thresholds_m, dtype=float), (C, np.shape(thresholds_m)[-1]))
    # One searchsorted over all rows: each row is shifted by row · span, so that the rows are
    # sorted one after another (a running maximum absorbs tolerance-sized dips in s).
    s_m = np.maximum.accumulate(s_m, axis=1)
    finite = thr[np.isfinite(thr)]
    lo = min(float(s_m.min()), float(finite.min(initial=np.inf)))
    span = max(float(s_m.max()), float(finite.max(initial=-np.inf))) - lo + 1.0
    base = (np.arange(C) * N)[:, None]
    shift = (np.arange(C) * span)[:, None]
    j = np.searchsorted((s_m - lo + shift).ravel(), (thr - lo + shift).ravel(), side="left").reshape(thr.shape)
    n_below = np.minimum(j - base, N)  # samples of the row below the threshold; (C, Z)
    i1 = np.clip(n_below, 1, N - 1)
    flat = s_m.ravel()
    s0, s1 = flat[base + i1 - 1], flat[base + i1]
    ds = s1 - s0
    safe = ds > 1e-12
    frac = np.clip((thr - s0) / np.where(safe, ds, 1.0), 0.0, 1.0)
    t_in = t_s[i1 - 1] + np.where(safe, frac, 1.0) * (t_s[i1] - t_s[i1 - 1])
    moving = v_end_mps[:, None] > 1e-6
    t_ext = t_s[-1] + (thr - s_m[:, -1:]) / np.where(moving, v_end_mps[:, None], 1.0)
    t_ext = np.where(moving, t_ext, np.inf)
    return np.where(n_below == 0, -np.inf, np.where(n_below == N, t_ext, t_in))


def separated(windows_s: np.ndarray, res: Reservations) -> np.ndarray:
    """(C,) True where a candidate's windows (C, Z, 2) keep every reservation's gap: it enters
    after the other left plus the gap, or leaves the gap before the other enters. A zone the
    ego is already in (entry −inf) is not judged against windows that ended before now: that
    gap was kept, or not, when it entered."""
    if not res.size:
        return np.ones(windows_s.shape[0], dtype=bool)
    e = windows_s[:, res.zone, 0]
    x = windows_s[:, res.zone, 1]
    ok = (e >= res.t_exit_s + res.gap_s) | (x + res.gap_s <= res.t_enter_s) | ((e == -np.inf) & (res.t_exit_s <= 0.0))
    return ok.all(axis=1)


@dataclass(frozen=True, eq=False)
class _Candidates:
    s: np.ndarray  # (C, N) longitudinal
    v: np.ndarray
    a: np.ndarray
    d: np.ndarray  # (C, N) lateral offset, rate, acceleration
    dd: np.ndarray
    ddd: np.ndarray
    windows: np.ndarray  # (C, Z, 2)
    ok: np.ndarray  # (C,) feasible before the per-query constraints
    cost: np.ndarray  # (C,) cost without the leader term


def braking_distance_m(v_mps: float, cfg: LatticeConfig) -> float:
    """Distance of the lattice's hardest constant-deceleration stop from ``v_mps`` (its duration
    rounded up to the grid, as the candidates have it): a vehicle whose stop point lies before a
    conflict area can always still stop there."""
    v = max(v_mps, 0.0)
    t_stop = max(np.ceil(v / max(cfg.brake_decels_mps2) / cfg.step_s - 1e-9), 1.0) * cfg.step_s
    return 0.5 * v * t_stop


def _stop_points(ego: Ego, cfg: LatticeConfig, wide: bool) -> np.ndarray:
    stops = [z.s_in_m - cfg.stop_margin_m for z in ego.zones] + list(ego.stop_points_m)
    if wide:
        n = int(cfg.wide_stop_range_m / cfg.wide_stop_step_m + 1e-9)
        stops += [ego.s_m + k * cfg.wide_stop_step_m for k in range(1, n + 1)]
    return np.array(sorted({round(x, 3) for x in stops if x > ego.s_m + _TOL}), dtype=float)


def _delayed_starts(ego: Ego, cfg: LatticeConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(K, N) s, v, a of a standing ego's wait-then-go candidates: at rest until each start
    delay, then a quartic from rest to v* (None unless the ego stands)."""
    if ego.v_mps >= cfg.stop_speed_mps or not cfg.start_delays_s or not cfg.start_horizons_s:
        return None
    s, v, a = _start_profiles(cfg, float(ego.vstar_mps))
    return ego.s_m + s, v, a


@functools.lru_cache(maxsize=64)
def _start_profiles(cfg: LatticeConfig, vstar_mps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wait-then-go rows from s = 0 (they do not depend on where the vehicle stands)."""
    T = np.asarray(cfg.start_horizons_s, dtype=float)
    c = quartic(0.0, 0.0, 0.0, vstar_mps, T)
    rows = [evaluate(c, np.maximum(cfg.t_s - delay, 0.0), T) for delay in cfg.start_delays_s]
    out = tuple(np.vstack([r[k] for r in rows]) for k in range(3))
    for x in out:
        x.setflags(write=False)
    return out  # type: ignore[return-value]


def _build_batch(egos: list[Ego], statics: list[Reservations], cfg: LatticeConfig, wide: bool) -> list[_Candidates]:
    """Candidates of several egos in one set of array operations (rows ego-major)."""
    t, h, E = cfg.t_s, cfg.n_horizon, len(egos)
    Ts = np.asarray(cfg.wide_horizons_s if wide else cfg.horizons_s)
    Tstop = np.asarray(cfg.wide_stop_horizons_s if wide else cfg.stop_horizons_s)
    unit = np.linspace(0.0, 1.0, cfg.wide_n_speeds if wide else cfg.n_speeds)
    s0, v0, vstar = (np.array([getattr(e, f) for e in egos], dtype=float) for f in ("s_m", "v_mps", "vstar_mps"))
    speeds = [np.concatenate([unit * e.vstar_mps, [min(max(x, 0.0), e.vstar_mps) for x in e.follow_speeds_mps]])
              for e in egos]
    # A nearly stopped vehicle's braking is not carried into the plan (it would drive every
    # polynomial below zero speed): the initial deceleration may stop it in no less than 0.5 s.
    a0 = np.clip([max(e.a_mps2, -2.0 * max(e.v_mps, 0.0)) for e in egos], cfg.accel_min_mps2, cfg.accel_max_mps2)
    stops = [_stop_points(e, cfg, wide) for e in egos]
    # Per ego: quartics (duration-major, then target speed), quintics (stop-major, then
    # duration), and constant-deceleration stops (a quadratic ending at rest, its duration on
    # the grid so that the evaluation basis is cached across frames).
    brakes = np.asarray(cfg.brake_decels_mps2)
    T_brake = np.maximum(np.ceil(np.maximum(v0, 0.0)[:, None] / brakes[None, :] / cfg.step_s - 1e-9), 1.0) * cfg.step_s
    n_q = Ts.size * np.array([v.size for v in speeds], dtype=int)
    n_p = Tstop.size * np.array([x.size for x in stops], dtype=int)
    n_rows = n_q + n_p + brakes.size
    owner = np.repeat(np.arange(E), n_rows)
    kind = np.concatenate([np.repeat([0, 1, 2], [q, p_, brakes.size]) for q, p_ in zip(n_q, n_p)])
    T_all = np.concatenate([np.concatenate([np.repeat(Ts, v.size), np.tile(Tstop, x.size), tb])
                            for v, x, tb in zip(speeds, stops, T_brake)])
    target = np.concatenate([np.concatenate([np.tile(v, Ts.size), np.repeat(x, Tstop.size), np.zeros(brakes.size)])
                             for v, x in zip(speeds, stops)])
    x0, vv0, aa0 = s0[owner], v0[owner], a0[owner]
    coeffs = np.where((kind == 0)[:, None], quartic(x0, vv0, aa0, np.where(kind == 0, target, 0.0), T_all),
                      quintic(x0, vv0, aa0, np.where(kind == 1, target, x0 + 1.0), 0.0, 0.0, T_all))
    brake = kind == 2
    coeffs[brake] = 0.0
    coeffs[brake, 0], coeffs[brake, 1] = x0[brake], np.maximum(vv0[brake], 0.0)
    coeffs[brake, 2] = -0.5 * np.maximum(vv0[brake], 0.0) / T_all[brake]
    s, v, a = evaluate(coeffs, t, T_all)
    extra = [_delayed_starts(e, cfg) for e in egos]
    if any(x is not None for x in extra):  # insert each ego's wait-then-go rows into its block
        cut = np.concatenate([[0], np.cumsum(n_rows)])
        n_rows = n_rows.copy()
        blocks: tuple[list, list, list] = ([], [], [])
        for i, x in enumerate(extra):
            for out, arr in zip(blocks, (s, v, a)):
                out.append(arr[cut[i]:cut[i + 1]])
            if x is not None:
                for out, arr in zip(blocks, x):
                    out.append(arr)
                n_rows[i] += x[0].shape[0]
        s, v, a = (np.concatenate(b) for b in blocks)
        owner = np.repeat(np.arange(E), n_rows)
    vmax = np.maximum(vstar, v0)[owner]
    ok = ((a >= cfg.accel_min_mps2 - _TOL) & (a <= cfg.accel_max_mps2 + _TOL) & (v >= -_TOL)
          & (v <= vmax[:, None] + _TOL)).all(1)
    # [D12]: past the first conflict area's entry, no stop until the junction is cleared.
    # (counted from where the planner deems the first zone entered, margin included)
    commit = np.array([e.commit_s_m - cfg.zone_margin_m if np.isfinite(e.junction_out_s_m) else np.inf
                       for e in egos])[owner]
    j_out = np.array([e.junction_out_s_m for e in egos])[owner]
    length = np.array([e.length_m for e in egos])[owner]
    rows = np.flatnonzero(ok & (s[:, -1] > commit + _TOL))  # only candidates that get past the entry
    if rows.size:
        sr, vr, ar = s[rows, 1:], v[rows, 1:], a[rows, 1:]
        stopped = (vr < cfg.stop_speed_mps) & (ar <= 1e-9)
        inside = (sr > commit[rows, None] + _TOL) & (sr - length[rows, None] < j_out[rows, None])
        ok[rows] = ~(stopped & inside).any(1)
    Zmax = max((len(e.zones) for e in egos), default=0)
    thr = np.full((E, 2 * Zmax), np.inf)  # padded zones are never reached
    for i, e in enumerate(egos):
        Z = len(e.zones)
        thr[i, :Z] = [z.s_in_m - cfg.zone_margin_m for z in e.zones]
        thr[i, Zmax:Zmax + Z] = [z.s_out_m + e.length_m + cfg.zone_margin_m for z in e.zones]
    if Zmax:
        tc = crossing_times(s, v[:, -1], t, thr[owner])
        enter, leave = tc[:, :Zmax], tc[:, Zmax:]
        windows = np.stack([np.where(leave == -np.inf, -np.inf, enter), leave], axis=-1)
    else:
        windows = np.zeros((s.shape[0], 0, 2))
    D = np.array([max(e.path.length_m, 1.0) for e in egos])[owner]
    th_eff = np.array([e.theta[0] for e in egos])[owner]
    cost = th_eff * (D - s[:, h]) / D + cfg.accel_weight * np.mean(a[:, : h + 1] ** 2, axis=1)
    bounds = np.concatenate([[0], np.cumsum(n_rows)])
    out = []
    for i, e in enumerate(egos):
        lo, hi = bounds[i], bounds[i + 1]
        w = windows[lo:hi, : len(e.zones)]
        ok_i = ok[lo:hi] & separated(w, statics[i]) if statics[i].size else ok[lo:hi]
        out.append(_with_lateral(e, cfg, s[lo:hi], v[lo:hi], a[lo:hi], w, ok_i, cost[lo:hi]))
    return out


def _lateral(ego: Ego, cfg: LatticeConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, N) lateral offset, rate and acceleration: zero, or quintics back to the centre line."""
    t = cfg.t_s
    if max(abs(ego.d_m), abs(ego.dd_mps), abs(ego.ddd_mps2)) < _TOL:
        z = np.zeros((1, t.size))
        z.setflags(write=False)
        return z, z, z
    T = np.asarray(cfg.lateral_horizons_s)
    d, dd, ddd = evaluate(quintic(ego.d_m, ego.dd_mps, ego.ddd_mps2, 0.0, 0.0, 0.0, T), t, T)
    return d, dd, ddd


def _with_lateral(ego: Ego, cfg: LatticeConfig, s, v, a, windows, ok, cost) -> _Candidates:
    """Combine longitudinal candidates (C, N) with the lateral ones: C × L candidates."""
    d, dd, ddd = _lateral(ego, cfg)
    if d.shape[0] == 1:
        z = np.broadcast_to(d, s.shape)
        return _Candidates(s, v, a, z, z, z, windows, ok, cost)
    C, L, h = s.shape[0], d.shape[0], cfg.n_horizon
    # Curvature ≈ path curvature + d''/v² (v floored at 1 m/s); only what the offset adds is limited.
    kappa_path = ego.path.curvature(s)[:, None, :]
    kappa = kappa_path + ddd[None, :, :] / np.maximum(v[:, None, :], 1.0) ** 2
    bad = (np.abs(kappa) > cfg.curvature_max_1pm) & (np.abs(kappa) > np.abs(kappa_path) + _TOL)
    ok = (ok[:, None] & ~bad.any(-1)).ravel()
    comf = ego.theta[1] * np.mean(np.abs(d[:, : h + 1]), axis=1) / cfg.lane_half_width_m
    cost = (cost[:, None] + comf[None, :]).ravel()

    def rep(x: np.ndarray) -> np.ndarray:
        return np.repeat(x, L, axis=0)

    return _Candidates(rep(s), rep(v), rep(a), np.tile(d, (C, 1)), np.tile(dd, (C, 1)), np.tile(ddd, (C, 1)),
                       rep(windows), ok, cost)


class EgoPlanner:
    """The lattice of one vehicle in one frame: candidates are built once (with the static
    reservations, e.g. predicted HVs, applied) and then queried for any occupancy; the widened
    lattice is built only when needed. Build many at once with :func:`make_planners`."""

    def __init__(self, ego: Ego, static: Reservations | None = None, cfg: LatticeConfig = LatticeConfig(),
                 _base: _Candidates | None = None):
        self.ego, self.cfg = ego, cfg
        self.static = static if static is not None else Reservations()
        self._sets: dict[bool, _Candidates] = {} if _base is None else {False: _base}
        self._free: dict[int, tuple[LeaderTrack | None, Plan]] = {}
        self._fallback: Plan | None = None
        self._lead: dict[tuple[int, int], tuple[LeaderTrack, np.ndarray, np.ndarray]] = {}

    def _candidates(self, wide: bool) -> _Candidates:
        if wide not in self._sets:
            self._sets[wide] = _build_batch([self.ego], [self.static], self.cfg, wide)[0]
        return self._sets[wide]

    def plan(self, occupancy: Occupancy = Occupancy()) -> Plan:
        """The lowest-cost feasible candidate; widened lattice next; else emergency braking.

        The plan without window constraints is kept per leader track: when it already keeps
        every window's gap it is also the constrained optimum (windows do not enter the cost).
        """
        lead = occupancy.leader
        hit = self._free.get(id(lead))
        if hit is None or hit[0] is not lead:
            hit = (lead, self._search(Occupancy(Reservations(), lead)))
            self._free[id(lead)] = hit
        free = hit[1]
        if not occupancy.windows.size or (not free.fallback and separated(free.windows_s[None], occupancy.windows)[0]):
            return free
        return self._search(occupancy)

    def _search(self, occupancy: Occupancy) -> Plan:
        for wide in (False, True):
            p = self._select(self._candidates(wide), occupancy)
            if p is not None:
                return p
        return self.fallback()

    def _with_leader(self, c: _Candidates, lead: LeaderTrack | None) -> tuple[np.ndarray, np.ndarray]:
        """(C,) feasibility and cost of the candidates behind ``lead`` (cached per track: the
        game asks the same vehicle behind the same leader under many window sets)."""
        if lead is None:
            return c.ok, c.cost
        key = (id(c), id(lead))
        hit = self._lead.get(key)
        if hit is not None and hit[0] is lead:
            return hit[1], hit[2]
        cfg, ego = self.cfg, self.ego
        gap = lead.rear_s_m[None, :] - c.s
        v_lead = lead.speed_mps[None, :]
        stop_gap = np.maximum(c.v**2 - v_lead**2, 0.0) / (-2.0 * cfg.accel_min_mps2)
        req = cfg.min_gap_m + cfg.headway_s * c.v + stop_gap
        ok = c.ok & ~(gap < req - 1e-6).any(1)  # NaN (leader off the ego path) compares False
        n_safe = int(round(cfg.safety_horizon_s / cfg.step_s)) + 1
        closing = c.v[:, :n_safe] - v_lead[:, :n_safe]
        g = gap[:, :n_safe]
        inv_ttc = np.where(closing > 0, closing, 0.0) / np.where(g > 0.01, g, np.inf)
        f_safe = np.minimum(inv_ttc.max(1), 1.0 / cfg.tau_min_s) * cfg.tau_min_s
        cost = c.cost + ego.theta[2] * f_safe
        self._lead[key] = (lead, ok, cost)
        return ok, cost

    def _select(self, c: _Candidates, occ: Occupancy) -> Plan | None:
        ok, cost = self._with_leader(c, occ.leader)
        if occ.windows.size and ok.any():
            ok = ok & separated(c.windows, occ.windows)
        if not ok.any():
            return None
        k = int(np.argmin(np.where(ok, cost, np.inf)))
        # Speeds within the feasibility tolerance are clamped to [0, v*] [D2], so that it cannot
        # accumulate over receding-horizon steps.
        v = np.minimum(np.maximum(c.v[k], 0.0), max(self.ego.vstar_mps, self.ego.v_mps))
        return Plan(self.cfg.t_s, c.s[k], v, c.a[k], c.d[k], c.dd[k], c.ddd[k], tuple(z.key for z in self.ego.zones),
                    c.windows[k], float(cost[k]))

    def fallback(self) -> Plan:
        """Emergency braking at the lattice's minimum acceleration until standstill."""
        if self._fallback is None:
            ego, cfg, t = self.ego, self.cfg, self.cfg.t_s
            b = -cfg.accel_min_mps2
            v0 = max(ego.v_mps, 0.0)
            tt = np.minimum(t, v0 / b)
            s = ego.s_m + v0 * tt - 0.5 * b * tt**2
            v = np.maximum(v0 - b * t, 0.0)
            a = np.where(t < v0 / b, -b, 0.0)
            d, dd, ddd = _lateral(ego, cfg)
            m = cfg.zone_margin_m
            thr = np.array([[z.s_in_m - m for z in ego.zones] + [z.s_out_m + ego.length_m + m for z in ego.zones]])
            tc = crossing_times(s[None, :], v[-1:], t, thr)[0] if ego.zones else np.zeros(0)
            Z = len(ego.zones)
            win = np.stack([np.where(tc[Z:] == -np.inf, -np.inf, tc[:Z]), tc[Z:]], axis=-1)
            self._fallback = Plan(t, s, v, a, d[-1], dd[-1], ddd[-1], tuple(z.key for z in ego.zones), win, np.inf,
                                  fallback=True)
        return self._fallback


def make_planners(egos: list[Ego], statics: list[Reservations] | None = None,
                  cfg: LatticeConfig = LatticeConfig()) -> list[EgoPlanner]:
    """One :class:`EgoPlanner` per ego, their base lattices built in one batch."""
    statics = statics if statics is not None else [Reservations()] * len(egos)
    if not egos:
        return []
    bases = _build_batch(list(egos), list(statics), cfg, wide=False)
    return [EgoPlanner(e, st, cfg, _base=b) for e, st, b in zip(egos, statics, bases)]


def plan_trajectory(ego: Ego, occupancy: Occupancy = Occupancy(), cfg: LatticeConfig = LatticeConfig()) -> Plan:
    """One-shot lattice plan for ``ego`` around ``occupancy``."""
    return EgoPlanner(ego, None, cfg).plan(occupancy)


def plan_to_arrive(path: Path, s0_m: float, v0_mps: float, a0_mps2: float, s_target_m: float, t_earliest_s: float,
                   vstar_mps: float, occupancy: Occupancy = Occupancy(), *, zones: tuple[Zone, ...] = (),
                   length_m: float = VEHICLE_LENGTH_M, theta: tuple[float, float, float] = CAV.theta,
                   junction_out_s_m: float = -np.inf, cfg: LatticeConfig = LatticeConfig()) -> Plan:
    """Longitudinal plan that reaches ``s_target_m`` no earlier than ``t_earliest_s`` (relative
    to now), as far along as possible otherwise — the speed planning of reservation methods
    (FCFS, Batch: the granted window's start is ``t_earliest_s``).

    ``occupancy`` refers to ``zones`` (indices into it); the arrival constraint is added as one
    more zone, so the lattice's ``zone_margin_m`` applies: the front is not past
    ``s_target_m − zone_margin_m`` before ``t_earliest_s``. Returns a :class:`Plan`
    (``fallback`` if even braking cannot satisfy it).
    """
    zones = tuple(zones)
    windows = occupancy.windows
    if s_target_m > s0_m:
        arrive = Zone(("arrive", s_target_m), s_target_m, s_target_m)
        windows = Reservations.concat([windows, Reservations.of([len(zones)], [-np.inf], [t_earliest_s], [0.0])])
        zones = zones + (arrive,)
    ego = Ego(path, s0_m, v0_mps, a0_mps2, vstar_mps=vstar_mps, theta=theta, length_m=length_m, zones=zones,
              junction_out_s_m=junction_out_s_m)
    return EgoPlanner(ego, None, cfg).plan(Occupancy(windows, occupancy.leader))

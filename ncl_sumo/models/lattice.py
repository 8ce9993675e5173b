"""Frenet lattice planner along a vehicle's expected path (paper §IV-C, SPEC §5; Werling et al. 2010).

Pipeline, as in the paper: sample end conditions → fit polynomials → reject infeasible ones →
pick the lowest cost, widening the sampling when nothing survives, and braking at −4 m/s²
(flagged ``fallback``) when the widened lattice is empty too.

- Longitudinal: quartics to target speeds 0..v* (and the leader's speed) over 1–5 s (velocity
  keeping), braking to rest at 1, 2 and 4 m/s², quintics to stop points (before the first
  conflict area, behind the leader) over 1–15 s (a stop from cruising speed 20 m ahead takes
  longer than 5 s), following quintics that end at the leader's speed at the required gap (over
  1–5 s and ``follow_extra_s``), and
  [D14] slot profiles (:mod:`ncl_sumo.models.arrival`) that reach the first conflict area at a
  chosen time with the speed to cross it; a standing vehicle also samples wait-then-go. All
  continue at their end speed on one 15 s grid (``lookahead_s``; Δt = 0.1 s for the first 5 s, then 0.5 s). Lateral:
  quintics from the offset back to zero.
- Feasible: a ∈ [−4, 2] m/s², v ∈ [0, v*], the curvature limit, no stop inside the junction
  after the first conflict area ([D12]), a safe distance to the same-lane leader's track
  (``min_gap + (v² − v_lead²)⁺ / 8``: it can stop behind a leader braking at −4 m/s²), and
  every conflict-area window separated from the others' windows by their gap (``separation_s``
  between CAVs, [D13]).
- Cost = −R with the vehicle's θ and SPEC §2's features, the efficiency valued at the end of a
  15 s horizon (``cost_horizon_s``): −(d + (v_ref − v)⁺² / (2 a_max)) / D, d the remaining path, v_ref = v* (a
  follower's leader's end speed if lower), plus 0.1 × the time-mean remaining distance as a
  tie-break; comfort −ō/w over 5 s; safety −min(1/TTC, 1/τ)·τ against the leader over SPEC's
  1 s evaluation horizon (no contact within 10 s: 0, as in the HVs' feature); a tiny
  acceleration term breaks ties. Crossing traffic is a hard constraint (the window gap), not a
  cost, so an unconstrained optimum that respects the windows is also the constrained optimum:
  it is reused.

The feasibility checks are named (``CHECKS``, in the order they are applied): ``speed``,
``accel``, ``hold_line`` ([D12]), ``static_windows`` (predicted HVs, recent exits), ``curvature``
(lateral), ``leader_gap`` and ``plan_windows`` (the query's windows: other CAVs' plans).
:meth:`EgoPlanner.rejections` counts, per check, the candidates it rejected, each candidate for
the first check it fails (so the counts add up to the candidates tried). Decision: they are
counted only for a vehicle whose plan this frame is the fallback (NCL writes them to
events.csv as ``lattice_reject_<check>``, summed over such vehicles, every frame one is on its
fallback): a diagnostic of why a car fell back that costs nothing in the frames where every
vehicle has a plan, and that does not change any plan.

"What others occupy" is an :class:`Occupancy`: :class:`Reservations` (per zone of the ego path,
windows ``(t_enter, t_exit)`` with a required gap) and an optional :class:`LeaderTrack`. A
:class:`Plan` exposes its own windows at its zones, so higher levels can avoid it.
Everything is vectorised over candidates × time samples.
"""

import functools
from dataclasses import dataclass

import numpy as np

from ncl_sumo.config import CAV, VEHICLE_LENGTH_M
from ncl_sumo.geometry import Path
from ncl_sumo.models.arrival import Profiles, SpeedLimits, arrival_profiles, earliest_arrival_s
from ncl_sumo.models.lattice_types import (
    _TOL,
    Ego,
    LatticeConfig,
    LeaderTrack,
    Occupancy,
    Plan,
    Reservations,
    Zone,
    braking_distance_m,
    crossing_times,
    separated,
    separated_one,
    time_mean,
)
from ncl_sumo.models.polynomials import evaluate, quartic, quintic

__all__ = ["CHECKS", "Ego", "EgoPlanner", "LatticeConfig", "LeaderTrack", "Occupancy", "Plan", "Reservations", "Zone",
           "braking_distance_m", "crossing_times", "make_planners", "plan_to_arrive", "plan_trajectory", "separated"]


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
    # The static checks' (name, pass mask) in CHECKS order, per longitudinal candidate (C / n_lateral,)
    # except the curvature's (C,): kept for :meth:`EgoPlanner.rejections`, expanded only there.
    checks: tuple[tuple[str, np.ndarray | None], ...] = ()
    n_lateral: int = 1


# The named feasibility checks, in the order the planner applies them (static ones at build
# time, the leader and the query's windows per query).
CHECKS = ("speed", "accel", "hold_line", "static_windows", "curvature", "leader_gap", "plan_windows")


def _line_stop_m(ego: Ego, cfg: LatticeConfig) -> float:
    """Where the ego stops to wait before the junction: ``stop_margin_m`` short of its hold line
    as the planner deems a zone entered."""
    return ego.hold_s_m(cfg.zone_margin_m) - (cfg.stop_margin_m - cfg.zone_margin_m)


def _stop_points(ego: Ego, cfg: LatticeConfig, wide: bool) -> np.ndarray:
    # Only before the first conflict area: a stop before a later one lies past the first one's
    # entry, inside the junction, where [D12] rejects every stop anyway.
    stops = [_line_stop_m(ego, cfg)] if ego.zones else []
    stops += list(ego.stop_points_m)
    if wide:
        n = int(cfg.wide_stop_range_m / cfg.wide_stop_step_m + 1e-9)
        stops += [ego.s_m + k * cfg.wide_stop_step_m for k in range(1, n + 1)]
    return np.array(sorted({round(x, 3) for x in stops if x > ego.s_m + _TOL}), dtype=float)


@dataclass(frozen=True, eq=False)
class _Part:
    """Non-polynomial candidates of a batch: per row (K,) its ego and its place among that
    ego's rows of this kind; (K, N) s, v, a."""

    owner: np.ndarray
    place: np.ndarray
    s: np.ndarray
    v: np.ndarray
    a: np.ndarray


def _slot_arrivals(egos: list[Ego], cfg: LatticeConfig) -> tuple[list[_Part], np.ndarray]:
    """Candidates that reach the first conflict area's entry at chosen times with the speed to
    cross it [D14] (none once an ego is at or past that entry): a car that must wait for a slot
    slows down early and arrives as the slot opens, instead of stopping at the line and
    starting again from rest. One vectorised call per v*: its rows, ego-major, are one part;
    also the rows per ego (E,)."""
    parts: list[_Part] = []
    count = np.zeros(len(egos), dtype=int)
    n_t = int(cfg.slot_span_s / cfg.slot_step_s + 1e-9) + 1
    todo: dict[float, list[tuple[int, float]]] = {}
    for i, e in enumerate(egos):
        d = e.commit_s_m - cfg.zone_margin_m - e.s_m
        if e.zones and np.isfinite(e.junction_out_s_m) and d > _TOL:
            todo.setdefault(float(e.vstar_mps), []).append((i, d))
    for vstar, rows in todo.items():
        lim = SpeedLimits(vstar, cfg.accel_max_mps2, cfg.slot_decel_mps2)
        idx = [i for i, _ in rows]
        d1 = np.array([x for _, x in rows])
        v1 = np.array([max(egos[i].v_mps, 0.0) for i in idx])
        first = earliest_arrival_s(d1, v1, lim)
        times = _slot_times(first, np.array([egos[i].clock_s for i in idx]), n_t, cfg.slot_step_s)
        d, v0, earliest = np.repeat(d1, n_t), np.repeat(v1, n_t), np.repeat(first, n_t)
        prof = arrival_profiles(d, v0, times.ravel(), lim, earliest)
        valid = prof.valid
        if np.isfinite(cfg.slot_rest_m):
            stop_d = np.array([_line_stop_m(egos[i], cfg) - egos[i].s_m for i in idx])
            valid = valid & ~_rests_short(prof, np.repeat(stop_d, n_t), cfg)
        if not valid.any():
            continue
        # Only the valid profiles are evaluated (rows are independent).
        s, v, a = Profiles(prof.dur_s[valid], prof.v_mps[valid], prof.acc_mps2[valid], valid[valid]).state_at(cfg.t_s)
        s = np.repeat([egos[i].s_m for i in idx], n_t)[valid][:, None] + s
        per = valid.reshape(len(idx), n_t)
        owner = np.repeat(np.array(idx), n_t)[valid]
        count[idx] = per.sum(1)
        parts.append(_Part(owner, (per.cumsum(1) - 1)[per], s, v, a))
    return parts, count


def _rests_short(prof: Profiles, stop_d_m: np.ndarray, cfg: LatticeConfig) -> np.ndarray:
    """(K,) slot profiles that wait — stand or crawl, slower than ``cfg.slot_crawl_mps`` — from a
    point more than ``cfg.slot_rest_m`` short of the stop point ``stop_d_m`` ahead. A car that
    must wait does so at its line: the HV norm (:mod:`ncl_sumo.models.hv_rules`) counts a car as
    waiting, hence as a claimant the HVs yield to, only within its ``waiting_zone_m`` (3 m) of
    the junction entry. Waiting where the brake ended (5 m short, for a run-up to cross at
    speed) hid the CAV from the norm, and it waited 30 s for HV after HV (nets sweep, 15 s
    plans, CL ROP 0.6: skewed seed 3, four-arm two-lane seed 1)."""
    v0, vm, acc = prof.v_mps[:, 0], prof.v_mps[:, 1], np.abs(prof.acc_mps2[:, 0])
    wait = (prof.dur_s[:, 1] > 0.0) & (vm < cfg.slot_crawl_mps)
    start_d = np.where(wait & (acc > 0.0), np.abs(v0**2 - vm**2) / (2.0 * np.maximum(acc, _TOL)), 0.0)
    return wait & (stop_d_m - start_d > cfg.slot_rest_m)


def _slot_times(earliest_s: np.ndarray, clock_s: np.ndarray, n_t: int, step_s: float) -> np.ndarray:
    """(E, n_t) slot arrival times [s from now]: the earliest, then the next n_t − 1 multiples of
    ``step_s`` on the simulation clock. On a clock-fixed grid the slot a plan chose is still a
    candidate in the next frame; a grid counted from the earliest arrival slid later with it
    whenever the car slowed, so a car that had to wait took a slightly later slot every frame
    and crept up to its line (0.09 s later per 0.1 s frame, 8-vehicle case, seed 1)."""
    absolute = clock_s + earliest_s
    first = np.ceil(absolute / step_s - 1e-9) * step_s
    first = np.where(first - absolute < 1e-3, first + step_s, first)  # not a near-copy of the earliest
    grid = first[:, None] + np.arange(n_t - 1)[None, :] * step_s - clock_s[:, None]
    return np.hstack([earliest_s[:, None], grid])


def _extra_rows(egos: list[Ego], cfg: LatticeConfig) -> tuple[list[_Part], np.ndarray]:
    """The candidates that are not polynomials, each ego's wait-then-go rows before its slot
    arrivals: the parts (``place`` counted over both kinds) and the rows per ego (E,)."""
    parts, count = [], np.zeros(len(egos), dtype=int)
    for i, e in enumerate(egos):
        x = _delayed_starts(e, cfg)
        if x is not None:
            k = x[0].shape[0]
            parts.append(_Part(np.full(k, i), np.arange(k), *x))
            count[i] = k
    slots, n_slots = _slot_arrivals(egos, cfg)
    parts += [_Part(q.owner, q.place + count[q.owner], q.s, q.v, q.a) for q in slots]
    count = count + n_slots
    kept = [i for i, e in enumerate(egos) if e.continuation is not None]  # one row each: the last plan continued
    if kept:
        s, v, a = (np.stack([egos[i].continuation[k] for i in kept]) for k in range(3))  # type: ignore[index]
        parts.append(_Part(np.array(kept), count[kept], s, v, a))
        count[kept] += 1
    return parts, count


def _delayed_starts(ego: Ego, cfg: LatticeConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(K, N) s, v, a of a standing ego's wait-then-go candidates: at rest until each start
    delay, then a quartic from rest to v* (None unless the ego stands where it may wait: see
    :func:`_may_wait_here`)."""
    if ego.v_mps >= cfg.stop_speed_mps or not cfg.start_delays_s or not cfg.start_horizons_s \
            or not _may_wait_here(ego, cfg):
        return None
    s, v, a = _start_profiles(cfg, float(ego.vstar_mps))
    return ego.s_m + s, v, a


def _may_wait_here(ego: Ego, cfg: LatticeConfig) -> bool:
    """Whether a standing ego may plan to wait where it stands (wait-then-go): within
    ``cfg.slot_rest_m`` of its stop point before the junction or of a stop behind its leader, or
    anywhere without a junction ahead. Elsewhere waiting with a run-up beats creeping up to the
    line (no single candidate creeps, waits and goes), so the car stayed short of the line,
    out of the HV norm's sight (:func:`_rests_short`)."""
    if not np.isfinite(cfg.slot_rest_m) or not ego.zones or not np.isfinite(ego.junction_out_s_m):
        return True
    stops = [_line_stop_m(ego, cfg), *ego.stop_points_m]
    return any(x - ego.s_m <= cfg.slot_rest_m for x in stops)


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


@dataclass(frozen=True, eq=False)
class _Rows:
    """The sampled end conditions of a batch, rows ego-major: per ego (E,) its start state and
    row count; per row (R,) its ego, kind (0 quartic to a speed, 1 quintic to a position and
    end speed, 2 constant-deceleration stop), duration, target speed or position, end speed."""

    s0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    vstar: np.ndarray
    n_rows: np.ndarray
    owner: np.ndarray
    kind: np.ndarray
    T: np.ndarray
    target: np.ndarray
    v_end: np.ndarray


@functools.lru_cache(maxsize=16)
def _grid_lists(cfg: LatticeConfig, wide: bool) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """The sampled durations, stop durations [s] and target speeds (fractions of v*) as plain floats."""
    unit = np.linspace(0.0, 1.0, cfg.wide_n_speeds if wide else cfg.n_speeds)
    Ts = cfg.wide_horizons_s if wide else cfg.horizons_s
    Tstop = cfg.wide_stop_horizons_s if wide else cfg.stop_horizons_s
    return tuple(float(x) for x in Ts), tuple(float(x) for x in Tstop), tuple(unit.tolist())


def _follow_durations(Ts: tuple[float, ...], cfg: LatticeConfig) -> tuple[float, ...]:
    """Durations of the following quintics: the quartics' ``Ts`` and ``cfg.follow_extra_s``."""
    return Ts + tuple(float(x) for x in cfg.follow_extra_s)


def _targets(egos: list[Ego], cfg: LatticeConfig, wide: bool) -> tuple[list, list, list]:
    """Per ego: target speeds, stop points and following end conditions (position, speed), as
    lists of floats."""
    Ts, _, unit = _grid_lists(cfg, wide)
    speeds = [[u * e.vstar_mps for u in unit] + [min(max(x, 0.0), e.vstar_mps) for x in e.follow_speeds_mps]
              for e in egos]
    stops = [_stop_points(e, cfg, wide).tolist() for e in egos]
    # Following quintics (Werling et al.'s following mode): end at the leader's speed at the
    # required gap behind where its rear will be (constant-speed leader), over the quartics' durations.
    Tf = _follow_durations(Ts, cfg)
    follow = [[(r + vl * T - cfg.min_gap_m - cfg.headway_s * vl - cfg.follow_margin_m, vl) for r, vl in
               zip(e.follow_rear_m, e.follow_speeds_mps) for T in Tf] for e in egos]
    return speeds, stops, follow


@functools.lru_cache(maxsize=256)
def _durations(Ts: tuple[float, ...], Tstop: tuple[float, ...], n_speeds: int, n_stops: int) -> list[float]:
    """The duration column of an ego's quartics (duration-major) and stop quintics (stop-major):
    it depends on the counts only, so it is made once per count (callers must not modify it)."""
    return [T for T in Ts for _ in range(n_speeds)] + list(Tstop) * n_stops


def _sample_rows(egos: list[Ego], cfg: LatticeConfig, wide: bool) -> _Rows:
    """Sample end conditions. Per ego: quartics (duration-major, then target speed), quintics
    (stop-major, then duration), constant-deceleration stops (a quadratic ending at rest, its
    duration on the grid so that the evaluation basis is cached across frames), following quintics.
    The columns are built as lists of floats (a few hundred rows: cheaper than many small arrays)."""
    E = len(egos)
    Ts, Tstop, _ = _grid_lists(cfg, wide)
    s0, v0, vstar = (np.array([getattr(e, f) for e in egos], dtype=float) for f in ("s_m", "v_mps", "vstar_mps"))
    # A nearly stopped vehicle's braking is not carried into the plan (it would drive every
    # polynomial below zero speed): the initial deceleration may stop it in no less than 0.5 s.
    a0 = np.clip([max(e.a_mps2, -2.0 * max(e.v_mps, 0.0)) for e in egos], cfg.accel_min_mps2, cfg.accel_max_mps2)
    speeds, stops, follow = _targets(egos, cfg, wide)
    Tf = _follow_durations(Ts, cfg)
    brakes = np.asarray(cfg.brake_decels_mps2)
    T_brake = np.maximum(np.ceil(np.maximum(v0, 0.0)[:, None] / brakes[None, :] / cfg.step_s - 1e-9), 1.0) * cfg.step_s
    nb = brakes.size
    # Rows per block, ego-major: quartics, stop quintics, brakes, following quintics.
    counts = [n for v, x, fo in zip(speeds, stops, follow) for n in (len(Ts) * len(v), len(Tstop) * len(x), nb, len(fo))]
    n_rows = np.add.reduceat(np.array(counts, dtype=int), np.arange(0, 4 * E, 4))
    kind = np.repeat(np.array([0, 1, 2, 1] * E), counts)
    v_end = np.zeros(kind.size)  # the end speed: 0 but for the following quintics
    speeds_f = [p[1] for fo in follow for p in fo]
    if speeds_f:
        v_end[np.repeat(np.array([False, False, False, True] * E), counts)] = speeds_f
    T_col: list[float] = []
    target: list[float] = []
    zeros = [0.0] * nb
    for v, x, tb, fo in zip(speeds, stops, T_brake.tolist(), follow):
        T_col += _durations(Ts, Tstop, len(v), len(x)) + tb + _durations((), Tf, 0, len(fo) // len(Tf))
        target += v * len(Ts) + [p for p in x for _ in Tstop] + zeros + [p[0] for p in fo]
    return _Rows(s0, v0, a0, vstar, n_rows, np.repeat(np.arange(E), n_rows), kind, np.array(T_col), np.array(target),
                 v_end)


def _fit(rows: _Rows, cfg: LatticeConfig) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Fit the polynomials of ``rows`` and evaluate them on the grid: the rows in the order of
    their duration (stable), and their (R, N) s, v, a in that order. (:func:`evaluate` sorts
    so anyway, one product per duration; here the products are the same and the rows are put
    in place once, with the non-polynomial ones, by :func:`_assemble`.)"""
    order = rows.T.argsort(kind="stable")
    kind, T_all, target, owner = rows.kind[order], rows.T[order], rows.target[order], rows.owner[order]
    x0, vv0, aa0 = rows.s0[owner], rows.v0[owner], rows.a0[owner]
    coeffs = np.zeros((kind.size, 6))
    quart, quint, brake = kind == 0, kind == 1, kind == 2
    coeffs[quart] = quartic(x0[quart], vv0[quart], aa0[quart], target[quart], T_all[quart])
    coeffs[quint] = quintic(x0[quint], vv0[quint], aa0[quint], target[quint], rows.v_end[order][quint], 0.0,
                            T_all[quint])
    coeffs[brake, 0], coeffs[brake, 1] = x0[brake], np.maximum(vv0[brake], 0.0)
    coeffs[brake, 2] = -0.5 * np.maximum(vv0[brake], 0.0) / T_all[brake]
    return order, evaluate(coeffs, cfg.t_s, T_all)


def _assemble(egos: list[Ego], cfg: LatticeConfig, rows: _Rows, order: np.ndarray,
              sva: tuple[np.ndarray, np.ndarray, np.ndarray]
              ) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The candidates ego-major: each ego's polynomial rows in sampling order (``sva`` holds
    them in ``order``), then its non-polynomial rows (:func:`_extra_rows`); the (R, N) s, v, a
    and the rows per ego."""
    parts, n_extra = _extra_rows(egos, cfg)
    n_poly = rows.n_rows
    n_rows = n_poly + n_extra
    start = np.cumsum(n_rows) - n_rows
    dest = [(np.arange(order.size) + np.repeat(start - (np.cumsum(n_poly) - n_poly), n_poly))[order]]
    dest += [start[q.owner] + n_poly[q.owner] + q.place for q in parts]
    out = []
    for k, arr in enumerate(sva):
        full = np.empty((int(n_rows.sum()), arr.shape[1]))
        full[dest[0]] = arr
        for where, q in zip(dest[1:], parts):
            full[where] = (q.s, q.v, q.a)[k]
        out.append(full)
    return tuple(out), n_rows  # type: ignore[return-value]


# --- the named feasibility checks: (R,) True where a candidate passes -------------------------
def _mean_rows(x: np.ndarray) -> np.ndarray:
    """``np.mean(x, axis=1)`` of a float array: the same sum and division, without the wrapper."""
    return np.add.reduce(x, axis=1) / x.shape[1]


def _speed_ok(v: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """v ∈ [0, max(v*, v0)] on the whole grid [D2]."""
    return ((v >= -_TOL) & (v <= vmax[:, None] + _TOL)).all(1)


def _accel_ok(a: np.ndarray, cfg: LatticeConfig) -> np.ndarray:
    """a ∈ [accel_min, accel_max] (Table 2) on the whole grid."""
    return ((a >= cfg.accel_min_mps2 - _TOL) & (a <= cfg.accel_max_mps2 + _TOL)).all(1)


def _hold_line_ok(egos: list[Ego], cfg: LatticeConfig, sva: tuple[np.ndarray, np.ndarray, np.ndarray],
                  owner: np.ndarray, judged: np.ndarray) -> np.ndarray:
    """[D12]: past the hold line (Ego.hold_s_m), no stop until the junction is cleared; judged
    only where ``judged`` (the candidates that passed the earlier checks) and the candidate
    gets past the line, True elsewhere."""
    s, v, a = sva
    commit = np.array([e.hold_s_m(cfg.zone_margin_m) if np.isfinite(e.junction_out_s_m) else np.inf
                       for e in egos])[owner]
    j_out = np.array([e.junction_out_s_m for e in egos])[owner]
    length = np.array([e.length_m for e in egos])[owner]
    ok = np.ones(s.shape[0], dtype=bool)
    rows = np.flatnonzero(judged & (s[:, -1] > commit + _TOL))  # only candidates that get past the entry
    if rows.size:
        sr, vr, ar = s[rows, 1:], v[rows, 1:], a[rows, 1:]
        stopped = (vr < cfg.junction_min_speed_mps) & (ar <= 1e-9)
        inside = (sr > commit[rows, None] + _TOL) & (sr - length[rows, None] < j_out[rows, None])
        ok[rows] = ~(stopped & inside).any(1)
    return ok


def _zone_windows(egos: list[Ego], cfg: LatticeConfig, s: np.ndarray, v: np.ndarray, owner: np.ndarray,
                  live: np.ndarray) -> np.ndarray:
    """(R, Zmax, 2) each candidate's (t_enter, t_exit) at its ego's zones (padded: never
    reached), computed for the rows ``live`` only (NaN elsewhere): the others already failed a
    static check, so no query judges their windows."""
    Zmax = max((len(e.zones) for e in egos), default=0)
    if not Zmax:
        return np.zeros((s.shape[0], 0, 2))
    thr = np.full((len(egos), 2 * Zmax), np.inf)
    for i, e in enumerate(egos):
        Z = len(e.zones)
        thr[i, :Z] = [z.s_in_m - cfg.zone_margin_m for z in e.zones]
        thr[i, Zmax:Zmax + Z] = [z.s_out_m + e.length_m + cfg.zone_margin_m for z in e.zones]
    out = np.full((s.shape[0], Zmax, 2), np.nan)
    if live.size:
        tc = crossing_times(s, v[:, -1], cfg.t_s, thr[owner], rows=live)
        enter, leave = tc[:, :Zmax], tc[:, Zmax:]
        out[live, :, 0], out[live, :, 1] = np.where(leave == -np.inf, -np.inf, enter), leave
    return out


def _base_cost(egos: list[Ego], cfg: LatticeConfig, sva: tuple[np.ndarray, np.ndarray, np.ndarray],
               owner: np.ndarray, vstar: np.ndarray) -> np.ndarray:
    """(R,) cost without the leader and lateral terms (module docstring)."""
    s, v, a = sva
    t, k_end = cfg.t_s, cfg.cost_index
    D = np.array([max(e.path.length_m, 1.0) for e in egos])[owner]
    th_eff = np.array([e.theta[0] for e in egos])[owner]
    lag = np.maximum(vstar[owner] - v[:, k_end], 0.0) ** 2 / (2.0 * cfg.accel_max_mps2)  # distance lost regaining v*
    # Among plans that end alike, the one that makes its progress earlier (else a car could
    # put its stop off forever, always choosing the longest polynomial that ends there).
    mean_s = time_mean(s[:, : k_end + 1], t[: k_end + 1])
    return (th_eff * ((D - s[:, k_end] + lag) + cfg.progress_weight * (D - mean_s)) / D
            + cfg.accel_weight * _mean_rows(a[:, : cfg.n_horizon + 1] ** 2))


def _build_batch(egos: list[Ego], statics: list[Reservations], cfg: LatticeConfig, wide: bool) -> list[_Candidates]:
    """Candidates of several egos in one set of array operations (rows ego-major): sample end
    conditions, fit and evaluate, add the non-polynomial rows, check feasibility, compute the
    windows and the cost, then per ego the static reservations and the lateral candidates."""
    rows = _sample_rows(egos, cfg, wide)
    sva, n_rows = _assemble(egos, cfg, rows, *_fit(rows, cfg))
    s, v, a = sva
    owner = np.repeat(np.arange(len(egos)), n_rows)
    speed_ok = _speed_ok(v, np.maximum(rows.vstar, rows.v0)[owner])
    accel_ok = _accel_ok(a, cfg)
    ok = accel_ok & speed_ok
    hold_ok = _hold_line_ok(egos, cfg, sva, owner, ok)
    ok &= hold_ok
    windows = _zone_windows(egos, cfg, s, v, owner, ok.nonzero()[0])
    cost = _base_cost(egos, cfg, sva, owner, rows.vstar)
    bounds = np.concatenate([[0], np.cumsum(n_rows)])
    out = []
    for i, e in enumerate(egos):
        lo, hi = bounds[i], bounds[i + 1]
        w = windows[lo:hi, : len(e.zones)]
        static_ok = separated(w, statics[i]) if statics[i].size else None
        ok_i = ok[lo:hi] & static_ok if static_ok is not None else ok[lo:hi]
        checks = (("speed", speed_ok[lo:hi]), ("accel", accel_ok[lo:hi]), ("hold_line", hold_ok[lo:hi]),
                  ("static_windows", static_ok))
        out.append(_with_lateral(e, cfg, s[lo:hi], v[lo:hi], a[lo:hi], w, ok_i, cost[lo:hi], checks))
    return out


_ZEROS: dict[int, np.ndarray] = {}  # grid size → a read-only block of zero rows


def _zero_rows(n_rows: int, n: int) -> np.ndarray:
    """Read-only (n_rows, n) zeros, a view of one shared block (the lateral offset of every
    candidate of a vehicle on its centre line; ``np.broadcast_to`` costs more than the rest of
    that vehicle's lateral step)."""
    z = _ZEROS.get(n)
    if z is None or z.shape[0] < n_rows:
        z = np.zeros((max(n_rows, 1024), n))
        z.setflags(write=False)
        _ZEROS[n] = z
    return z[:n_rows]


def _lateral(ego: Ego, cfg: LatticeConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, N) lateral offset, rate and acceleration: zero, or quintics back to the centre line."""
    t = cfg.t_s
    if max(abs(ego.d_m), abs(ego.dd_mps), abs(ego.ddd_mps2)) < _TOL:
        z = _zero_rows(1, t.size)
        return z, z, z
    T = np.asarray(cfg.lateral_horizons_s)
    d, dd, ddd = evaluate(quintic(ego.d_m, ego.dd_mps, ego.ddd_mps2, 0.0, 0.0, 0.0, T), t, T)
    return d, dd, ddd


def _with_lateral(ego: Ego, cfg: LatticeConfig, s, v, a, windows, ok, cost, checks=()) -> _Candidates:
    """Combine longitudinal candidates (C, N) with the lateral ones: C × L candidates."""
    d, dd, ddd = _lateral(ego, cfg)
    if d.shape[0] == 1:
        z = _zero_rows(*s.shape)
        return _Candidates(s, v, a, z, z, z, windows, ok, cost, checks + (("curvature", None),))
    C, L, h = s.shape[0], d.shape[0], cfg.n_horizon
    # Curvature ≈ path curvature + d''/v² (v floored at 1 m/s); only what the offset adds is limited.
    kappa_path = ego.path.curvature(s)[:, None, :]
    kappa = kappa_path + ddd[None, :, :] / np.maximum(v[:, None, :], 1.0) ** 2
    bad = (np.abs(kappa) > cfg.curvature_max_1pm) & (np.abs(kappa) > np.abs(kappa_path) + _TOL)
    curvature_ok = ~bad.any(-1)
    ok = (ok[:, None] & curvature_ok).ravel()
    comf = ego.theta[1] * _mean_rows(np.abs(d[:, : h + 1])) / cfg.lane_half_width_m
    cost = (cost[:, None] + comf[None, :]).ravel()

    def rep(x: np.ndarray) -> np.ndarray:
        return np.repeat(x, L, axis=0)

    return _Candidates(rep(s), rep(v), rep(a), np.tile(d, (C, 1)), np.tile(dd, (C, 1)), np.tile(ddd, (C, 1)),
                       rep(windows), ok, cost, checks + (("curvature", curvature_ok.ravel()),), L)


def _leader_gap_ok(gap_m: np.ndarray, v_mps: np.ndarray, v_lead_mps: np.ndarray, cfg: LatticeConfig,
                   finite: bool = False, v2_mps2: np.ndarray | None = None) -> np.ndarray:
    """(C,) a safe distance to the leader's rear on the whole grid: min_gap + headway · v +
    (v² − v_lead²)⁺ / (2 |accel_min|) (it can stop behind a leader braking as hard as it can).
    ``finite``: every speed is finite (checked candidates), so a zero headway adds exactly zero
    and is skipped (the comparison below cannot tell the sum from min_gap). ``v2_mps2``:
    ``v_mps**2`` if the caller keeps it (the same lattice is judged behind many leader tracks)."""
    v2 = v_mps**2 if v2_mps2 is None else v2_mps2
    # in place, one (C, N) buffer: the same operations in the same order as
    # min_gap + headway·v + (v² − v_lead²)⁺ / (2|accel_min|) − 1e-6
    req = v2 - v_lead_mps**2
    np.maximum(req, 0.0, out=req)
    req /= -2.0 * cfg.accel_min_mps2
    if not (finite and cfg.headway_s == 0.0):
        req += cfg.min_gap_m + cfg.headway_s * v_mps
    else:
        req += cfg.min_gap_m
    req -= 1e-6
    return ~(gap_m < req).any(1)  # NaN (leader off the ego path) compares False


def leader_risk(gap_m: np.ndarray, closing_mps: np.ndarray, cfg: LatticeConfig) -> np.ndarray:
    """−f_safe (SPEC §2) against the same-lane leader, per row: max over the samples of
    min(1/TTC, 1/τ_min) · τ_min, TTC = gap / closing speed at constant velocity; a contact
    further than ``ttc_horizon_s`` ahead, or none (opening gap), counts 0 — as in the HVs'
    feature (:func:`ncl_sumo.models.features.inverse_ttc`). For rows that keep the leader gap
    (every gap ≥ ``min_gap_m`` > 0, or NaN where the leader is off the ego path: 0); a gap under
    1 cm counts as no contact too, which no such row has."""
    inv_ttc = np.where(closing_mps > 0, closing_mps, 0.0) / np.where(gap_m > 0.01, gap_m, np.inf)
    inv_ttc[inv_ttc * cfg.ttc_horizon_s < 1.0] = 0.0
    return np.minimum(inv_ttc.max(1), 1.0 / cfg.tau_min_s) * cfg.tau_min_s


class _Ranked:
    """The candidates of one lattice feasible behind one leader track, in the order of their
    cost (with the leader's terms), and those costs; ``plans``: the plan made of each position,
    so that the same choice behind the same leader is the same object (the game's caches,
    keyed by plan, then hit: a follower behind it gets the same track, and so on); ``win``:
    their windows in that order (gathered at the first query with windows)."""

    __slots__ = ("lead", "rows", "cost", "plans", "win")

    def __init__(self, lead: LeaderTrack | None, rows: np.ndarray, cost: np.ndarray):
        self.lead, self.rows, self.cost = lead, rows, cost
        self.plans: dict[int, Plan] = {}
        self.win: np.ndarray | None = None


def _first_separated(r: _Ranked, windows: np.ndarray, res: Reservations) -> int | None:
    """Position in ``r.rows`` (ranked by cost) of the first candidate whose windows (``windows``,
    all the lattice's) keep ``res`` (None if none does). All ranked rows are judged in one
    call: a call costs more than the rows (the first fit lies beyond the 16 cheapest in about
    half of the queries)."""
    if not r.rows.size:
        return None
    if r.win is None:
        r.win = windows[r.rows]
    passed = separated(r.win, res)
    return int(passed.argmax()) if passed.any() else None


_NO_WINDOWS = Reservations()  # immutable: one instance serves every unconstrained query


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
        self._lead: dict[tuple[int, int], _Ranked] = {}
        self._ok_rows: dict[int, tuple] = {}  # id(candidates) → (candidates, rows, cost, (s, v, v²) or None)
        self._zone_keys = tuple(z.key for z in ego.zones)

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
            hit = (lead, self._search(Occupancy(_NO_WINDOWS, lead)))
            self._free[id(lead)] = hit
        free = hit[1]
        if not occupancy.windows.size or (not free.fallback and separated_one(free.windows_list, occupancy.windows)):
            return free
        return self._search(occupancy)

    def _search(self, occupancy: Occupancy) -> Plan:
        for wide in (False, True):
            p = self._select(self._candidates(wide), occupancy)
            if p is not None:
                return p
        return self.fallback()

    def _ranked(self, c: _Candidates, lead: LeaderTrack | None) -> _Ranked:
        """The rows of the candidates feasible behind ``lead`` in the order of their cost, and
        those costs (cached per track: the game asks the same vehicle behind the same leader
        under many window sets). The sort is stable, so the first row that also keeps the
        windows is the one an argmin over all feasible candidates would pick; the leader terms
        are computed for the statically feasible rows only."""
        key = (id(c), id(lead))
        hit = self._lead.get(key)
        if hit is not None and hit.lead is lead:
            return hit
        rows, cost = self._feasible(c)
        if lead is not None and rows.size:
            rows, cost = self._behind(c, lead, rows, cost)
        order = cost.argsort(kind="stable")
        hit = _Ranked(lead, rows[order], cost[order])
        self._lead[key] = hit
        return hit

    def _feasible(self, c: _Candidates) -> tuple[np.ndarray, np.ndarray]:
        """The statically feasible rows of ``c`` and their cost (once per lattice: read-only)."""
        hit = self._ok_rows.get(id(c))
        if hit is None or hit[0] is not c:
            rows = c.ok.nonzero()[0]
            hit = (c, rows, c.cost[rows], None)
            self._ok_rows[id(c)] = hit
        return hit[1], hit[2]

    def _feasible_sv(self, c: _Candidates) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, speed and squared speed (R_ok, N) of the statically feasible rows of ``c``,
        made once per lattice (every leader track asks about the same rows)."""
        hit = self._ok_rows[id(c)]
        if hit[3] is None:
            v = c.v[hit[1]]
            hit = (c, hit[1], hit[2], (c.s[hit[1]], v, v**2))
            self._ok_rows[id(c)] = hit
        return hit[3]

    def _behind(self, c: _Candidates, lead: LeaderTrack, rows: np.ndarray, cost: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Of ``rows`` (the statically feasible ones, with their ``cost``), those that keep the
        gap to ``lead``, with the leader's safety and speed-credit terms added to their cost."""
        cfg, ego = self.cfg, self.ego
        s, v, v2 = self._feasible_sv(c)
        gap = lead.rear_s_m[None, :] - s
        v_lead = lead.speed_mps[None, :]
        keep = _leader_gap_ok(gap, v, v_lead, cfg, finite=True, v2_mps2=v2)
        # The leader's terms only for the rows that keep the gap (their gaps are >= min_gap or NaN),
        # taken from the columns they use (a copy of the rows' whole grid cost as much again).
        rows, cost = rows[keep], cost[keep]
        n_safe = cfg.n_safety
        cost = cost + ego.theta[2] * leader_risk(gap[keep, :n_safe], v[keep, :n_safe] - v_lead[:, :n_safe], cfg)
        # The speed a follower can still use at the cost horizon is capped by its leader's: the
        # distance lost regaining speed counts up to that speed, not up to v* (else a car behind
        # a standing leader would be paid to creep towards it instead of stopping).
        k, v_lead_end = cfg.cost_index, float(lead.speed_mps[cfg.cost_index])
        if np.isfinite(lead.rear_s_m[k]) and v_lead_end < ego.vstar_mps:
            v_end = v[keep, k]
            lag = lambda ref: np.maximum(ref - v_end, 0.0) ** 2 / (2.0 * cfg.accel_max_mps2)  # noqa: E731
            cost = cost + ego.theta[0] * (lag(v_lead_end) - lag(ego.vstar_mps)) / max(ego.path.length_m, 1.0)
        return rows, cost

    def _select(self, c: _Candidates, occ: Occupancy) -> Plan | None:
        r = self._ranked(c, occ.leader)
        j = _first_separated(r, c.windows, occ.windows) if occ.windows.size else (0 if r.rows.size else None)
        if j is None:
            return None
        p = r.plans.get(j)
        if p is None:
            k = int(r.rows[j])
            # Speeds within the feasibility tolerance are clamped to [0, v*] [D2], so that it
            # cannot accumulate over receding-horizon steps.
            v = np.minimum(np.maximum(c.v[k], 0.0), max(self.ego.vstar_mps, self.ego.v_mps))
            p = Plan(self.cfg.t_s, c.s[k], v, c.a[k], c.d[k], c.dd[k], c.ddd[k], self._zone_keys,
                     c.windows[k], float(r.cost[j]))
            r.plans[j] = p
        return p

    def rejections(self, occupancy: Occupancy = Occupancy()) -> dict[str, int]:
        """Why nothing was feasible: per named check (``CHECKS``), how many candidates of the
        base and the widened lattice it rejected under ``occupancy``. A candidate counts for the
        first check it fails in the planner's order (so the counts add up to the candidates
        tried, and a check after the first failure is not judged: the hold line is judged only on
        candidates within the speed and acceleration limits). A diagnostic, computed only when a
        vehicle fell back (it builds the widened lattice if the search did not)."""
        out = dict.fromkeys(CHECKS, 0)
        for wide in (False, True):
            c = self._candidates(wide)
            checks = [(name, m if m is None or name == "curvature" else np.repeat(m, c.n_lateral))
                      for name, m in c.checks]
            if occupancy.leader is not None:
                lead = occupancy.leader
                checks.append(("leader_gap", _leader_gap_ok(lead.rear_s_m[None, :] - c.s, c.v, lead.speed_mps[None, :],
                                                            self.cfg)))
            if occupancy.windows.size:
                checks.append(("plan_windows", separated(c.windows, occupancy.windows)))
            alive = np.ones(c.ok.size, dtype=bool)
            for name, passed in checks:
                if passed is not None:
                    out[name] += int(np.count_nonzero(alive & ~passed))
                    alive &= passed
        return out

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

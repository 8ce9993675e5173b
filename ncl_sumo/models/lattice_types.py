"""The lattice planner's vocabulary (:mod:`ncl_sumo.models.lattice`): its settings, the ego
state, what others occupy (zones, reservations, a leader's track), plans and their
conflict-area windows, and the window arithmetic shared by every caller."""
from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, BRAKE_MPS2, CAV, DECEL_MPS2, SEPARATION_S, STEP_S, VEHICLE_LENGTH_M
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path

_TOL = 1e-3


class _cached:
    """``functools.cached_property`` without its lock: Python 3.11 takes an RLock on the first
    access of each instance, and the game makes tens of thousands of plans and reservations per
    run, each read once or twice (about 2 % of NCL's decision time). Not thread-safe; nothing here
    shares a plan between threads."""

    def __init__(self, func: Callable[[Any], Any]) -> None:
        self.func, self.attr, self.__doc__ = func, func.__name__, func.__doc__

    def __set_name__(self, owner: type, name: str) -> None:
        self.attr = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        value = self.func(obj)
        obj.__dict__[self.attr] = value  # an instance attribute from now on: the descriptor is not asked again
        return value

# np.clip of a float array with both bounds is this ufunc (numpy/_core/_methods.py:_clip); called
# directly it skips the Python wrapper.
_clip = getattr(getattr(np, "_core", None), "umath", np).clip


@dataclass(frozen=True)
class LatticeConfig:
    """Sampling, limits and margins of the lattice."""

    step_s: float = STEP_S
    horizon_s: float = 5.0  # fine grid (every step_s) up to here; comfort and tie-break horizon
    # Efficiency is valued at cost_horizon_s, counting the distance a vehicle still loses
    # regaining v* from its end speed ((v* − v)² / (2 a_max)): valued at 5 s by position alone,
    # a car that must wait hurries to the stop line and stands there, then needs 5–6 s of free
    # time to cross from rest (measured on the bundled net); the game's d̄ uses the same horizon.
    # 15 s plans (lookahead, cost horizon and slot span; 10 s before) stop fewer cars: at 300 veh/h
    # 9.5 % of NCL's CAVs against 11.5 % (docs/results/README.md, "15 s plans"); with follow_extra_s.
    cost_horizon_s: float = 15.0
    progress_weight: float = 0.1  # weight of the time-mean remaining distance beside the end state's
    lookahead_s: float = 15.0  # grid on which plans are checked and kept (stops may take longer)
    tail_step_s: float = 0.5  # grid spacing between horizon_s and lookahead_s
    horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0)
    stop_horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 12.5, 15.0)
    n_speeds: int = 7
    wide_horizons_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0)
    wide_stop_horizons_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
    wide_n_speeds: int = 13
    wide_stop_step_m: float = 2.0  # widened lattice: extra stop points every 2 m ahead ...
    wide_stop_range_m: float = 24.0  # ... up to this far
    lateral_horizons_s: tuple[float, ...] = (1.5, 3.0)
    # Following quintics also over these durations (beyond horizons_s). With 15 s plans a follower
    # otherwise stayed 4.6 m behind a slower leader (docs/results/README.md, "15 s plans").
    follow_extra_s: tuple[float, ...] = (6.5, 8.0, 10.0)
    # [D14] Slot-reaching candidates: reach the first conflict area's entry at chosen times
    # (the earliest reachable one, then every slot_step_s on the simulation clock, over slot_span_s)
    # with the speed to cross it — models/arrival.py's closed-form profiles, the ones FCFS and Batch drive.
    slot_step_s: float = 0.5
    slot_span_s: float = 15.0
    slot_decel_mps2: float = DECEL_MPS2  # Table 2's "decelerate": how hard a slot profile may slow down
    # A car may plan to wait (stand, or crawl slower than slot_crawl_mps, the HV norm's waiting
    # speed) only this close to its stop point (lattice._rests_short, _may_wait_here; inf: anywhere,
    # the default before). With 15 s plans 1 m removed the nets' CL deadlocks (docs/results/README.md):
    # a car waiting 3.5-5.3 m short of its entry is invisible to the HVs' norm, which then never yields to it.
    slot_rest_m: float = 1.0
    slot_crawl_mps: float = 0.5
    # A standing vehicle also samples "wait, then go to v*" (not in the paper): without it a
    # waiting vehicle's only plans are to stay put or go now, so it can never claim a later
    # slot in a conflicting stream's flow and the game could starve it.
    start_delays_s: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
    start_horizons_s: tuple[float, ...] = (2.0, 3.0, 4.0)
    accel_min_mps2: float = -BRAKE_MPS2  # Table 2's "brake"
    brake_decels_mps2: tuple[float, ...] = (1.0, 2.0, 4.0)  # constant-deceleration stops sampled too
    accel_max_mps2: float = ACCEL_MPS2  # Table 2's "accelerate"
    curvature_max_1pm: float = 0.3
    # A zone counts as entered this far before s_in and as left this far after s_out (station
    # spacing and oblique footprints); stop points sit a little further back still.
    zone_margin_m: float = 0.05
    # Where a waiting CAV stands: clear of the HVs' contact margin (HVParams.contact_margin_m,
    # 0.25 m); at 0.15 m an HV passing in front saw a collision course with the waiting CAV and
    # stopped inside the junction, and the CAV waited for it (ROP 0.6, 300 s, seed 0: gridlock).
    stop_margin_m: float = 0.35
    stop_speed_mps: float = 0.1  # slower than this (and not accelerating) counts as stopped
    # Past the hold line a plan may not be slower than this unless it accelerates [D12]: a plan
    # that crawled into the junction to wait for a merge gap deep inside it blocked the streams
    # it crossed on the way (bundled net, 300 veh/h, seed 4: 0.7 m/s for 6 s); it now waits at the line.
    junction_min_speed_mps: float = 1.0
    # Gap to the leader's rear >= min_gap + (v² − v_lead²)⁺ / (2 |accel_min|) + headway · v: it
    # can always stop behind a leader that brakes as hard as it can (Gipps-like safe distance).
    min_gap_m: float = 2.0
    headway_s: float = 0.0
    follow_margin_m: float = 0.05  # following quintics end this much behind the required gap
    cav_gap_s: float = SEPARATION_S  # SPEC [D13]: CAV–CAV separation at every shared conflict area
    hv_gap_s: float = 1.5
    hv_margin_m: float = 1.0  # predicted HV occupancy is widened by this at both ends
    lane_half_width_m: float = 1.6
    tau_min_s: float = 0.5  # SPEC §2
    safety_horizon_s: float = 1.0  # SPEC §2's evaluation horizon H [D4]: TTC is taken over it
    ttc_horizon_s: float = 10.0  # SPEC §2: no contact within this at constant velocity → 1/TTC = 0
    accel_weight: float = 1e-3  # tie-break only: mean a² over the horizon

    def __post_init__(self) -> None:
        # In this order: the grid, the sampled durations and speeds, the limits and margins,
        # the horizons that index into the grid (the first failed check is the one reported).
        self._check_grid()
        self._check_sampling()
        self._check_limits()
        self._check_horizons()

    def _check_grid(self) -> None:
        for h in (self.horizon_s, self.lookahead_s):
            n = h / self.step_s
            if not (self.step_s > 0 and h > 0 and abs(n - round(n)) < 1e-9):
                raise UserError(f"lattice: horizon {h} s must be a positive multiple of the step {self.step_s} s")
        if self.lookahead_s < self.horizon_s:
            raise UserError("lattice: lookahead_s must be >= horizon_s")
        n_tail = (self.lookahead_s - self.horizon_s) / self.tail_step_s if self.tail_step_s > 0 else -1.0
        if n_tail < 0 or abs(n_tail - round(n_tail)) > 1e-9:
            raise UserError("lattice: lookahead_s - horizon_s must be a multiple of tail_step_s > 0")

    def _check_sampling(self) -> None:
        for hs in (self.horizons_s, self.wide_horizons_s, self.lateral_horizons_s, self.stop_horizons_s,
                   self.wide_stop_horizons_s):
            if not hs or min(hs) <= 0 or max(hs) > self.lookahead_s + 1e-9:
                raise UserError(f"lattice: sampled durations {hs} must lie in (0, lookahead={self.lookahead_s}] s")
        if self.follow_extra_s and (min(self.follow_extra_s) <= 0 or max(self.follow_extra_s) > self.lookahead_s + 1e-9):
            raise UserError(f"lattice: follow_extra_s {self.follow_extra_s} must lie in (0, lookahead={self.lookahead_s}] s")
        if any(not 0 < d < self.lookahead_s for d in self.start_delays_s) or min(self.start_horizons_s, default=1) <= 0:
            raise UserError("lattice: start delays must lie in (0, lookahead_s) and start horizons be > 0")
        if self.n_speeds < 2 or self.wide_n_speeds < 2:
            raise UserError("lattice: need at least two sampled target speeds")

    def _check_limits(self) -> None:
        if not self.junction_min_speed_mps >= 0:
            raise UserError("lattice: junction_min_speed_mps must be >= 0")
        if not self.accel_min_mps2 < 0 < self.accel_max_mps2:
            raise UserError("lattice: need accel_min < 0 < accel_max")
        if min(self.min_gap_m, self.headway_s, self.cav_gap_s, self.hv_gap_s, self.hv_margin_m, self.zone_margin_m) < 0:
            raise UserError("lattice: gaps and margins must be >= 0")
        if self.stop_margin_m <= self.zone_margin_m:
            raise UserError("lattice: stop_margin_m must exceed zone_margin_m (stop points must lie outside the zones)")
        if not self.brake_decels_mps2 or not all(0 < b <= -self.accel_min_mps2 for b in self.brake_decels_mps2):
            raise UserError(f"lattice: brake_decels_mps2 must lie in (0, {-self.accel_min_mps2}] m/s²")

    def _check_horizons(self) -> None:
        if not self.horizon_s <= self.cost_horizon_s <= self.lookahead_s + 1e-9 or self.cost_index is None:
            raise UserError("lattice: cost_horizon_s must be a grid time in [horizon_s, lookahead_s]")
        if self.slot_step_s <= 0 or self.slot_span_s < 0 or not 0 < self.slot_decel_mps2 <= -self.accel_min_mps2 \
                or not self.slot_rest_m >= 0 or not self.slot_crawl_mps >= 0:
            raise UserError("lattice: need slot_step_s > 0, slot_span_s >= 0, 0 < slot_decel_mps2 <= |accel_min|, "
                            "slot_rest_m, slot_crawl_mps >= 0")
        if not 0 < self.safety_horizon_s <= self.horizon_s:
            raise UserError("lattice: safety_horizon_s must lie in (0, horizon_s]")
        if not self.ttc_horizon_s > 0:
            raise UserError("lattice: ttc_horizon_s must be > 0")

    @_cached
    def n_safety(self) -> int:
        """Grid samples within the safety horizon (from t = 0)."""
        return int(round(self.safety_horizon_s / self.step_s)) + 1

    @property
    def n_horizon(self) -> int:
        """Grid index of the cost horizon's end."""
        return int(round(self.horizon_s / self.step_s))

    @_cached
    def cost_index(self) -> int | None:
        """Grid index of ``cost_horizon_s`` (None if it is not a grid time); cached, the planner
        asks for it per candidate batch and per leader."""
        k = int(np.argmin(np.abs(self.t_s - self.cost_horizon_s)))
        return k if abs(float(self.t_s[k]) - self.cost_horizon_s) < 1e-9 else None

    @_cached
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

    # Derived once per set (the game asks many candidates and plans about the same set).
    @_cached
    def exit_plus_gap(self) -> np.ndarray:
        """(k,) when the ego may enter after each window: its exit plus the gap."""
        return self.t_exit_s + self.gap_s

    @_cached
    def ended(self) -> np.ndarray:
        """(k,) windows that ended before now."""
        return self.t_exit_s <= 0.0

    @_cached
    def rows(self) -> list[tuple[int, float, float, float, bool]]:
        """Per window (zone, exit + gap, gap, t_enter, ended) in plain Python values."""
        return list(zip(self.zone.tolist(), self.exit_plus_gap.tolist(), self.gap_s.tolist(), self.t_enter_s.tolist(),
                        self.ended.tolist()))

    @staticmethod
    def of(zone, t_enter_s, t_exit_s, gap_s) -> "Reservations":
        """From row lists/arrays; windows that impose nothing (never entered, or entered and
        left in the past without a gap) are dropped."""
        # The callers' usual rows: lists and one gap (a Python float) or a list of gaps (np.ndim
        # and np.full cost more than the arrays of a few rows).
        if type(zone) is list and type(t_enter_s) is list and type(t_exit_s) is list \
                and (type(gap_s) is list or isinstance(gap_s, float) or np.ndim(gap_s) == 0) \
                and all(a < np.inf and b > -np.inf for a, b in zip(t_enter_s, t_exit_s)):
            gaps = gap_s if type(gap_s) is list else [float(gap_s)] * len(zone)
            return Reservations(np.array(zone, dtype=int), np.array(t_enter_s, dtype=float),
                                np.array(t_exit_s, dtype=float), np.array(gaps, dtype=float))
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
    ``follow_speeds_mps``: extra stop targets and target speeds (behind / at the leader's); with
    ``follow_rear_m`` (the leader's rear now) also following quintics to the gap behind it.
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
    follow_rear_m: tuple[float, ...] = ()  # leaders' rear now, paired with follow_speeds_mps
    junction_in_s_m: float = np.inf  # where the junction begins on the ego path (inf: not given)
    clock_s: float = 0.0  # simulation time of this state: the slot grid [D14] is fixed on this clock
    # The last frame's plan continued from now on the grid (s, v, a, each (N,)), one more candidate: without it
    # a receding horizon never keeps a plan's promise (a quartic from the current acceleration starts
    # softly, so every frame's plan puts the acceleration off by one more step). None: no such plan.
    continuation: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def commit_s_m(self) -> float:
        """The first zone's entry (where the slot profiles arrive)."""
        return min((z.s_in_m for z in self.zones), default=np.inf)

    def hold_s_m(self, zone_margin_m: float) -> float:
        """Front position past which no plan may stop until the junction is cleared [D12]: the
        first zone's entry (as the planner deems it entered) or the junction entry, whichever
        comes first. Waiting past the junction entry, short of the first area, looks committed
        to the HVs' norm (:mod:`ncl_sumo.models.hv_rules`), which then waits for the CAV while
        the CAV waits for them (a gridlock at ROP 0.6, 300 s, seed 4)."""
        return min(self.commit_s_m - zone_margin_m, self.junction_in_s_m)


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

    @_cached
    def windows_list(self) -> list[list[float]]:
        """``windows_s`` as plain lists (for :func:`separated_one`)."""
        return self.windows_s.tolist()

    @_cached
    def window_of(self) -> dict[Hashable, tuple[float, float]]:
        """zone key → (t_enter, t_exit) (the game looks windows up many times per plan)."""
        return {k: (float(w[0]), float(w[1])) for k, w in zip(self.zone_keys, self.windows_s)}


def time_mean(s_m: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Time-weighted (trapezoid) mean of ``s_m`` (..., N) over the grid ``t_s`` (N,) from 0: the
    grid is finer at first, so a plain mean of the samples would weight the first seconds more."""
    return (0.5 * (s_m[..., 1:] + s_m[..., :-1]) * (t_s[1:] - t_s[:-1])).sum(axis=-1) / t_s[-1]


def _running_max(s_m: np.ndarray) -> np.ndarray:
    """``np.maximum.accumulate(s_m, axis=1)`` of a NaN-free (C, N) array, in place: only the
    rows that dip are accumulated (few: a row-wise accumulate costs as much as ten whole-array
    operations; a non-decreasing row is its own running maximum)."""
    dips = (s_m[:, 1:] < s_m[:, :-1]).any(1)
    if dips.any():
        s_m[dips] = np.maximum.accumulate(s_m[dips], axis=1)
    return s_m


def crossing_times(s_m: np.ndarray, v_end_mps: np.ndarray, t_s: np.ndarray, thresholds_m: np.ndarray,
                   rows: np.ndarray | None = None) -> np.ndarray:
    """First time each (non-decreasing) trajectory reaches each threshold.

    Args: s_m (C, N); v_end_mps (C,) speed after the grid; t_s (N,); thresholds_m (Z,) or (C, Z);
    rows: if given, only these rows are judged (the result has one row per entry), each exactly
    as the call over all C rows judges it.
    Returns (C, Z): −inf if already reached at t = 0, interpolated on the grid, extrapolated at
    the end speed after it, +inf if never.
    """
    C, N = s_m.shape
    thr = np.asarray(thresholds_m, dtype=float)
    if thr.shape != (C, thr.shape[-1]):
        thr = np.broadcast_to(thr, (C, thr.shape[-1]))
    finite = thr[np.isfinite(thr)]
    if rows is None:
        # a running maximum absorbs tolerance-sized dips in s
        s_m = np.maximum.accumulate(s_m, axis=1)
        s_lo, s_hi = float(s_m.min()), float(s_m.max())
        rows = np.arange(C)
    else:
        # The running maximum of all rows has the same extremes (the least first sample, the
        # greatest sample); with a NaN (both NaN then) the shifts below are not separating:
        # judge all rows as the full call does.
        s_hi = float(s_m.max())
        if s_hi != s_hi:
            return crossing_times(s_m, v_end_mps, t_s, thr)[rows]
        s_lo = float(s_m[:, 0].min())
        s_m, thr, v_end_mps = _running_max(s_m[rows]), thr[rows], v_end_mps[rows]
    # One searchsorted over all rows: each row is shifted by row · span, so that the rows are
    # sorted one after another. The shift is the row's index among all C rows, so that a row's
    # shifted values (and so its comparisons) do not depend on which rows are judged.
    lo = min(s_lo, float(finite.min(initial=np.inf)))
    span = max(s_hi, float(finite.max(initial=-np.inf))) - lo + 1.0
    base = (np.arange(rows.size) * N)[:, None]
    shift = (rows * span)[:, None]
    j = np.searchsorted((s_m - lo + shift).ravel(), (thr - lo + shift).ravel(), side="left").reshape(thr.shape)
    n_below = np.minimum(j - base, N)  # samples of the row below the threshold; (C, Z)
    i1 = np.minimum(np.maximum(n_below, 1), N - 1)  # integers: np.clip without its wrapper
    flat = s_m.ravel()
    s0, s1 = flat[base + i1 - 1], flat[base + i1]
    ds = s1 - s0
    safe = ds > 1e-12
    frac = _clip((thr - s0) / np.where(safe, ds, 1.0), 0.0, 1.0)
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
    if windows_s.shape[0] == 1:  # one plan (the game's usual question): the same arithmetic on floats
        return np.array([separated_one(windows_s[0].tolist(), res)])
    w = windows_s[:, res.zone]
    e = w[..., 0]
    ok = (e >= res.exit_plus_gap) | (w[..., 1] + res.gap_s <= res.t_enter_s) | ((e == -np.inf) & res.ended)
    return ok.all(axis=1)


def separated_one(windows: list[list[float]], res: Reservations) -> bool:
    """:func:`separated` of one candidate's windows given as (Z,) [t_enter, t_exit] lists."""
    for z, after, g, te, ended in res.rows:
        e, x = windows[z]
        if not (e >= after or x + g <= te or (ended and e == -np.inf)):
            return False
    return True


def braking_distance_m(v_mps: float, cfg: LatticeConfig) -> float:
    """Distance of the lattice's hardest constant-deceleration stop from ``v_mps`` (its duration
    rounded up to the grid, as the candidates have it): a vehicle whose stop point lies before a
    conflict area can always still stop there."""
    v = max(v_mps, 0.0)
    t_stop = max(np.ceil(v / max(cfg.brake_decels_mps2) / cfg.step_s - 1e-9), 1.0) * cfg.step_s
    return 0.5 * v * t_stop

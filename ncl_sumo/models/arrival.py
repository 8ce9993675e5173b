"""Longitudinal "arrive at the gate at time T, not earlier" profiles for reservation methods.

A reservation controller (FCFS, Batch; SPEC §6) grants a vehicle a time at which its front
bumper may reach its *gate* (the entry of its first conflict area), and the vehicle must meet
it exactly: early would invade the windows granted before it, late would overrun its own.
This module gives, in closed form and vectorised over candidate arrival times ``T`` (K,), the
profile that reaches the gate, ``d`` metres ahead, exactly at ``T`` and crosses it as fast as
the limits allow (a short occupancy of the conflict areas), then accelerates to v* and cruises.

Every profile is four constant-acceleration segments followed by a cruise at the final speed,
with ``a ∈ [−b, a_max]`` and ``v ∈ [0, v*]`` [D2]:

1. ``v0 → v_m`` (rate ``+a`` up or ``−b`` down), 2. cruise at ``v_m`` for ``c`` s,
3. ``v_m → v_T`` at ``+a``, ending at the gate at ``T``, 4. ``v_T → v*`` at ``+a`` past it.

The free segment values come from the first regime that fits (``a`` = accel, ``b`` = decel):

- **R1 accelerate-cruise-accelerate** (``v0 ≤ v_m ≤ v*``, ``v_T = v*``):
  ``c = T − (v* − v0)/a``, ``v_m = (d − (v*² − v0²)/(2a)) / c``.
- **R2 slow down-creep-accelerate** (``0 ≤ v_m ≤ v0``, ``v_T = v*``): eliminating ``c`` from
  the distance and time equations gives ``α v_m² + β v_m + γ = 0`` with
  ``α = (1/a + 1/b)/2``, ``β = T − v0/b − v*/a``, ``γ = v0²/(2b) + v*²/(2a) − d``; the distance
  grows with ``v_m`` at rate ``c``, so the admissible root is the larger one (``c = √disc``).
- **R3 slow down-accelerate** (``c = 0``, ``v_T < v*``: too close to the gate to regain v*):
  with ``q = a(T − v0/b)``, ``v_T = v_m (1 + a/b) + q`` and
  ``a(a+b)/b · v_m² + 2(a+b)q · v_m + b q² + a v0² − 2abd = 0``.
- **R4 stop-wait-accelerate** (``v_m = 0``, wait ``c``, ``v_T = √(2a(d − v0²/(2b)))``).

``T`` below the earliest arrival (full acceleration to v*, then cruise) is not reachable.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, BRAKE_MPS2, DECEL_MPS2

_EPS = 1e-9
# np.clip of float arrays with both bounds is this ufunc (numpy/_core/_methods.py:_clip);
# called directly, it skips the Python wrapper (the profiles have a few dozen rows).
_clip = getattr(getattr(np, "_core", None), "umath", np).clip
_TOL_MPS = 1e-6
# R3/R4 must still be moving at the gate: one standing on it would be "there" before T
_V_GATE_MIN_MPS = 0.05
N_SEGMENTS = 4


@dataclass(frozen=True)
class SpeedLimits:
    """Speed and acceleration limits of the planned profiles.

    Attributes:
        vstar_mps: target (and maximum) speed v* [m/s].
        accel_mps2: acceleration used by plans (Table 2's "accelerate").
        decel_mps2: deceleration used by plans (Table 2's "decelerate"); harder braking
            (up to Table 2's "brake", 4 m/s²) is left to emergencies.
    """

    vstar_mps: float
    accel_mps2: float = ACCEL_MPS2
    decel_mps2: float = DECEL_MPS2

    def __post_init__(self) -> None:
        if not (self.vstar_mps > 0 and self.accel_mps2 > 0 and self.decel_mps2 > 0):
            raise ValueError(f"speed limits must be positive, got {self}")


@dataclass(frozen=True, eq=False)
class Profiles:
    """K piecewise-constant-acceleration profiles starting now at distance 0.

    Attributes:
        dur_s: (K, 4) segment durations [s] (≥ 0; the cruise at ``v_final`` follows).
        v_mps: (K, 4) speed at the start of each segment [m/s].
        acc_mps2: (K, 4) acceleration in each segment [m/s²].
        valid: (K,) whether the profile exists (e.g. T reachable).
    """

    dur_s: np.ndarray
    v_mps: np.ndarray
    acc_mps2: np.ndarray
    valid: np.ndarray

    @property
    def k(self) -> int:
        return int(self.dur_s.shape[0])

    @property
    def t_start_s(self) -> np.ndarray:
        """(K, 5) start time of each segment, the final cruise included."""
        return np.concatenate([np.zeros((self.k, 1)), np.cumsum(self.dur_s, axis=1)], axis=1)

    @property
    def s_start_m(self) -> np.ndarray:
        """(K, 5) distance travelled at the start of each segment."""
        d = self.v_mps * self.dur_s + 0.5 * self.acc_mps2 * self.dur_s ** 2
        return np.concatenate([np.zeros((self.k, 1)), np.cumsum(d, axis=1)], axis=1)

    @property
    def v_final_mps(self) -> np.ndarray:
        """(K,) speed of the final cruise."""
        return np.maximum(self.v_mps[:, -1] + self.acc_mps2[:, -1] * self.dur_s[:, -1], 0.0)

    def _all_segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        v = np.concatenate([self.v_mps, self.v_final_mps[:, None]], axis=1)
        a = np.concatenate([self.acc_mps2, np.zeros((self.k, 1))], axis=1)
        return self.t_start_s, self.s_start_m, v, a

    def state_at(self, t_s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance, speed and acceleration at times ``t_s`` (N,) from now: three (K, N) arrays."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        t0, s0, v0, a0 = self._all_segments()
        # (K, N) the segment at each time: how many later segments have started (one
        # comparison per segment boundary; the boundaries are few, the rows and times many)
        seg = (t0[:, 1, None] <= t).astype(np.intp)
        for b in range(2, t0.shape[1]):
            seg += t0[:, b, None] <= t
        flat = seg + (np.arange(self.k) * t0.shape[1])[:, None]  # index into the (K, 5) tables, raveled
        tau = np.maximum(t[None, :] - t0.ravel()[flat], 0.0)
        v_seg, a_seg = v0.ravel()[flat], a0.ravel()[flat]
        return s0.ravel()[flat] + v_seg * tau + 0.5 * a_seg * tau ** 2, np.maximum(v_seg + a_seg * tau, 0.0), a_seg

    @functools.cached_property
    def _first(self) -> list[tuple[float, float, float, float]]:
        t0, s0, v0, a0 = self._all_segments()
        return [(float(t0[0, k]), float(s0[0, k]), float(v0[0, k]), float(a0[0, k])) for k in range(t0.shape[1])]

    def state_of_first(self, t_s: float) -> tuple[float, float, float]:
        """:meth:`state_at` of the first profile at one time, in plain floats (the per-frame step)."""
        segs = self._first
        k = 0
        while k + 1 < len(segs) and segs[k + 1][0] <= t_s:
            k += 1
        t0, s0, v0, a0 = segs[k]
        tau = max(t_s - t0, 0.0)
        return s0 + v0 * tau + 0.5 * a0 * tau * tau, max(v0 + a0 * tau, 0.0), a0

    def time_at(self, d_m: np.ndarray) -> np.ndarray:
        """First time each profile has travelled ``d_m`` ((Z,) or (K, Z)) metres: (K, Z) [s].

        0 for targets at or behind the start, +inf for targets never reached.
        """
        t0, s0, v0, a0 = self._all_segments()
        d = np.broadcast_to(np.asarray(d_m, dtype=float), (self.k, np.shape(d_m)[-1]))
        # the segment in which the target is passed: the last one starting strictly before it
        seg = np.count_nonzero(s0[:, None, 1:] < d[:, :, None] - _EPS, axis=-1)  # (K, Z)
        rows = np.arange(self.k)[:, None]
        v, a = v0[rows, seg], a0[rows, seg]
        rem = np.maximum(d - s0[rows, seg], 0.0)
        root = np.sqrt(np.maximum(v * v + 2.0 * a * rem, 0.0))
        denom = v + root
        # tau = 2·rem / (v + √(v² + 2a·rem)) solves s0 + v·tau + a·tau²/2 = d for any sign of a
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(rem <= _EPS, 0.0, np.where(denom > _EPS, 2.0 * rem / denom, np.inf))
        return np.where(d <= _EPS, 0.0, t0[rows, seg] + tau)


def _empty(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros((k, N_SEGMENTS)), np.zeros((k, N_SEGMENTS)), np.zeros((k, N_SEGMENTS))


def earliest_arrival_s(d_m, v0_mps, lim: SpeedLimits):
    """Time to cover ``d_m`` accelerating at ``a`` to v* and cruising [s] (0 if ``d_m ≤ 0``);
    scalars give a float, arrays an array."""
    a, vs = lim.accel_mps2, lim.vstar_mps
    d = np.asarray(d_m, dtype=float)
    v0 = np.clip(np.asarray(v0_mps, dtype=float), 0.0, vs)
    d_acc = (vs * vs - v0 * v0) / (2.0 * a)
    t = np.where(d >= d_acc, (vs - v0) / a + (d - d_acc) / vs,
                 (np.sqrt(v0 * v0 + 2.0 * a * np.maximum(d, 0.0)) - v0) / a)
    t = np.where(d <= 0.0, 0.0, t)
    return float(t) if t.ndim == 0 else t


def free_profile(v0_mps: float, lim: SpeedLimits) -> Profiles:
    """Accelerate to v* at once, then cruise (one profile)."""
    dur, v, acc = _empty(1)
    v0 = min(max(v0_mps, 0.0), lim.vstar_mps)
    v[0, :] = v0
    dur[0, 3], acc[0, 3] = (lim.vstar_mps - v0) / lim.accel_mps2, lim.accel_mps2
    return Profiles(dur, v, acc, np.ones(1, dtype=bool))


def stop_profile(d_stop_m: float, v0_mps: float, lim: SpeedLimits, brake_max_mps2: float = BRAKE_MPS2) -> tuple[Profiles, float]:
    """Keep the current speed, then brake at ``b`` to stand still ``d_stop_m`` ahead.

    If that needs more than ``b``, brake at once at the rate that stops there (at most
    ``brake_max_mps2``). Returns (profile, deceleration used [m/s², positive]).
    """
    dur, v, acc = _empty(1)
    v0 = min(max(v0_mps, 0.0), lim.vstar_mps)
    d = max(d_stop_m, 0.0)
    v[0, :2] = v0
    if v0 <= _TOL_MPS:
        return Profiles(dur, np.zeros_like(v), acc, np.ones(1, dtype=bool)), 0.0
    need = v0 * v0 / (2.0 * max(d, _EPS))
    rate = lim.decel_mps2 if need <= lim.decel_mps2 else min(need, brake_max_mps2)
    dur[0, 0] = max(d - v0 * v0 / (2.0 * rate), 0.0) / v0
    dur[0, 1], acc[0, 1] = v0 / rate, -rate
    return Profiles(dur, v, acc, np.ones(1, dtype=bool)), rate


def arrival_profiles(d_m, v0_mps, t_arrive_s: np.ndarray, lim: SpeedLimits,
                     earliest_s: np.ndarray | None = None) -> Profiles:
    """Profiles reaching ``d_m`` ahead exactly at each ``t_arrive_s`` (K,) [s from now].

    ``d_m`` and ``v0_mps`` are scalars or (K,) arrays (one start per profile: the lattice asks
    for many vehicles' slots in one call). ``valid`` is False where ``T`` is earlier than
    :func:`earliest_arrival_s` or cannot be met with the planning deceleration (the vehicle is
    too close to slow down that much). ``earliest_s``: that earliest arrival of each profile,
    if the caller has it already (the same values; it saves computing them twice).
    """
    T = np.atleast_1d(np.asarray(t_arrive_s, dtype=float))
    k = T.size
    a, b, vs = lim.accel_mps2, lim.decel_mps2, lim.vstar_mps
    v0 = np.broadcast_to(np.clip(np.asarray(v0_mps, dtype=float), 0.0, vs), (k,))
    D = np.broadcast_to(np.asarray(d_m, dtype=float), (k,))
    past = D <= 0.0  # at or past the gate: only "go now" exists, valid at T = 0
    if earliest_s is None:
        earliest_s = earliest_arrival_s(D, v0, lim)
    free = ~past & (T >= earliest_s - 1e-6)  # rows a regime may fill: reachable, before the gate
    with np.errstate(divide="ignore", invalid="ignore"):
        conds, vm, c, vt = _regimes(D, v0, T, lim, free)
        # The first regime that fits, per row.
        sel = conds[0] | conds[1] | conds[2] | conds[3] | conds[4]
        vm, c, vt = _first(conds, vm), _first(conds, c), _first(conds, vt)
        rate1 = np.where(conds[0], a, b)
        dur = np.column_stack([np.where(sel, np.abs(vm - v0) / rate1, 0.0), np.where(sel, c, 0.0),
                               np.where(sel, (vt - vm) / a, 0.0),
                               np.where(sel, (vs - vt) / a, np.where(past, (vs - v0) / a, 0.0))])
    v_past = np.where(past, v0, 0.0)
    v_mid = np.where(sel, vm, v_past)
    v = np.column_stack([np.where(sel, v0, v_past), v_mid, v_mid, np.where(sel, vt, v_past)])
    acc = np.column_stack([np.where(sel, np.where(vm >= v0, rate1, -rate1), 0.0), np.zeros(k),
                           np.where(sel, a, 0.0), np.where(sel | past, a, 0.0)])
    return Profiles(dur, v, acc, sel | (past & (T <= 1e-6)))


def _first(conds: list[np.ndarray], values: list) -> np.ndarray:
    """Per row, the value of the first condition that holds (0 where none does): ``np.select``
    without its overhead."""
    out = np.where(conds[-1], values[-1], 0.0)
    for cond, value in zip(conds[-2::-1], values[-2::-1]):
        out = np.where(cond, value, out)
    return out


def _regimes(D: np.ndarray, v0: np.ndarray, T: np.ndarray, lim: SpeedLimits, free: np.ndarray
             ) -> tuple[list[np.ndarray], list, list, list]:
    """Per regime R1, R2, R3 (both roots), R4 (module docstring), in this order: the rows it
    fits (within ``free``), and its cruise speed v_m, cruise duration c and gate speed v_T."""
    a, b, vs = lim.accel_mps2, lim.decel_mps2, lim.vstar_mps
    d_acc = (vs * vs - v0 * v0) / (2.0 * a)
    # R1: accelerate to v_m ≥ v0, cruise, accelerate to v* at the gate
    c1 = T - (vs - v0) / a
    vm1 = np.where(c1 > _EPS, (D - d_acc) / np.where(c1 > _EPS, c1, 1.0), np.inf)
    ok1 = (D >= d_acc) & (vm1 >= v0 - _TOL_MPS) & (vm1 <= vs + _TOL_MPS)
    conds, vms, cs, vts = [free & ok1], [_clip(vm1, v0, vs)], [np.maximum(c1, 0.0)], [vs]
    # R2: slow down to v_m ≤ v0, creep, accelerate to v* at the gate
    alpha = 0.5 * (1.0 / a + 1.0 / b)
    beta = T - v0 / b - vs / a
    gamma = v0 * v0 / (2.0 * b) + vs * vs / (2.0 * a) - D
    disc = beta * beta - 4.0 * alpha * gamma
    vm2 = (-beta + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * alpha)
    ok2 = (disc >= 0.0) & (vm2 >= -_TOL_MPS) & (vm2 <= v0 + _TOL_MPS)
    vm2 = _clip(vm2, 0.0, v0)
    c2 = T - (v0 - vm2) / b - (vs - vm2) / a
    conds.append(free & ok2 & (c2 >= -1e-6))
    vms.append(vm2)
    cs.append(np.maximum(c2, 0.0))
    vts.append(vs)
    # R3: slow down to v_m, accelerate to v_T < v* at the gate (no cruise)
    q = a * (T - v0 / b)
    A = a * (a + b) / b
    B = 2.0 * (a + b) * q
    C = b * q * q + a * v0 * v0 - 2.0 * a * b * D
    disc3 = B * B - 4.0 * A * C
    root3 = np.sqrt(np.maximum(disc3, 0.0))
    for sign in (1.0, -1.0):
        vm3 = (-B + sign * root3) / (2.0 * A)
        vt3 = vm3 * (1.0 + a / b) + q
        ok3 = ((disc3 >= 0.0) & (vm3 >= -_TOL_MPS) & (vm3 <= v0 + _TOL_MPS) & (vt3 >= vm3 - _TOL_MPS)
               & (vt3 <= vs + _TOL_MPS) & (vt3 >= _V_GATE_MIN_MPS))
        vm3c = _clip(vm3, 0.0, v0)
        conds.append(free & ok3)
        vms.append(vm3c)
        cs.append(0.0)
        vts.append(_clip(vt3, vm3c, vs))
    # R4: stop, wait, accelerate from standstill through the gate (farther out R2 covers every T)
    d_stop = v0 * v0 / (2.0 * b)
    vt4 = np.sqrt(2.0 * a * np.maximum(D - d_stop, 0.0))
    w = T - v0 / b - vt4 / a
    conds.append(free & (vt4 >= _V_GATE_MIN_MPS) & (vt4 < vs) & (w >= -1e-6))
    vms.append(0.0)
    cs.append(np.maximum(w, 0.0))
    vts.append(vt4)
    return conds, vms, cs, vts

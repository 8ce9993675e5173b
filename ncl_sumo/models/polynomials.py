"""Quartic and quintic polynomials in time for the Frenet lattice (Werling et al. 2010).

Every trajectory here is ``x(t) = Σ_k c_k t^k`` (k = 0..5) on ``[0, T]``, continued after ``T``
at its end rate with zero acceleration, so that candidates of different durations share one
time grid. Everything is vectorised over candidates: coefficients have shape (C, 6).
"""
from __future__ import annotations

import functools

import numpy as np

Scalar = float | np.ndarray


def _same_shape(x: Scalar, T: Scalar) -> tuple[np.ndarray, np.ndarray]:
    """``np.broadcast_arrays`` of two float arrays, skipped when they already agree (the lattice's
    (C,) columns: the wrapper costs more than the polynomials of a few hundred rows)."""
    x, T = np.asarray(x, dtype=float), np.asarray(T, dtype=float)
    if x.shape == T.shape:
        return x, T
    x, T = np.broadcast_arrays(x, T)
    return x, T


def quartic(x0: Scalar, v0: Scalar, a0: Scalar, v1: Scalar, T: Scalar) -> np.ndarray:
    """Velocity keeping: start (x0, v0, a0), end rate v1 with zero acceleration at T.

    The free end position makes it a quartic: with c0..c2 fixed by the start,
    ``[3T², 4T³; 6T, 12T²] [c3; c4] = [v1 − v0 − a0 T; −a0]``.
    Start values are scalars or (C,); ``v1`` and ``T`` broadcast to (C,); returns (C, 6), c5 = 0.
    """
    v1, T = _same_shape(v1, T)
    out = np.zeros(T.shape + (6,))
    dv = v1 - v0 - a0 * T
    out[..., 0], out[..., 1], out[..., 2] = x0, v0, 0.5 * a0
    out[..., 3] = (3.0 * dv + a0 * T) / (3.0 * T**2)
    out[..., 4] = -(2.0 * dv + a0 * T) / (4.0 * T**3)
    return out


def quintic(x0: Scalar, v0: Scalar, a0: Scalar, x1: Scalar, v1: Scalar, a1: Scalar, T: Scalar) -> np.ndarray:
    """Position target: start (x0, v0, a0), end (x1, v1, a1) at T (stopping, lateral return).

    Closed form of the 3×3 end-condition system for c3..c5. Start and end values are scalars
    or (C,), broadcast against ``x1`` and ``T``; returns (C, 6).
    """
    x1, T = _same_shape(x1, T)
    out = np.empty(T.shape + (6,))
    h = x1 - x0
    out[..., 0], out[..., 1], out[..., 2] = x0, v0, 0.5 * a0
    out[..., 3] = (20.0 * h - (8.0 * v1 + 12.0 * v0) * T - (3.0 * a0 - a1) * T**2) / (2.0 * T**3)
    out[..., 4] = (-30.0 * h + (14.0 * v1 + 16.0 * v0) * T + (3.0 * a0 - 2.0 * a1) * T**2) / (2.0 * T**4)
    out[..., 5] = (12.0 * h - 6.0 * (v1 + v0) * T + (a1 - a0) * T**2) / (2.0 * T**5)
    return out


@functools.lru_cache(maxsize=512)
def _basis(T_s: float, t_bytes: bytes) -> np.ndarray:
    """(6, 3N) matrix B with ``coeffs @ B = [x, rate, acceleration]`` on the grid, end time T.

    With τ = min(t, T): x = Σ c_k (τ^k + k τ^(k−1) (t − τ)) (the linear continuation is linear
    in the coefficients too), rate = Σ k c_k τ^(k−1), and the acceleration vanishes after T.
    """
    t = np.frombuffer(t_bytes, dtype=float)
    tau = np.minimum(t, T_s)
    k = np.arange(6)[:, None]

    def p(e: np.ndarray) -> np.ndarray:  # τ^e, 0 where e < 0
        return np.where(e >= 0, tau[None, :] ** np.maximum(e, 0), 0.0)

    during = (t <= T_s)[None, :]
    x = p(k) + k * p(k - 1) * (t - tau)[None, :]
    v = k * p(k - 1)
    a = np.where(during, k * (k - 1) * p(k - 2), 0.0)
    out = np.hstack([x, v, a])
    out.setflags(write=False)
    return out


def evaluate(coeffs: np.ndarray, t_s: np.ndarray, T_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, rate and acceleration of each polynomial on the grid ``t_s``.

    Args:
        coeffs: (C, 6) polynomial coefficients.
        t_s: (N,) time grid [s], from 0 (need not be uniform).
        T_s: (C,) end time of each polynomial; after it the trajectory continues at its end rate.
            One matrix product per distinct end time (rows are sorted by it internally).

    Returns:
        x, rate, acceleration, each (C, N).
    """
    t_s = np.ascontiguousarray(t_s, dtype=float)
    T_s = np.asarray(T_s, dtype=float)
    N, C = t_s.size, coeffs.shape[0]
    key = t_s.tobytes()
    grouped = C < 2 or bool((T_s[1:] >= T_s[:-1]).all())
    order = None if grouped else T_s.argsort(kind="stable")
    T_sorted, c_sorted = (T_s, coeffs) if grouped else (T_s[order], coeffs[order])
    out = np.empty((C, 3 * N))
    cuts = [0] + ((T_sorted[1:] != T_sorted[:-1]).nonzero()[0] + 1).tolist() + [C]
    starts = T_sorted[cuts[:-1]].tolist()
    for lo, hi, T_lo in zip(cuts[:-1], cuts[1:], starts):
        out[lo:hi] = c_sorted[lo:hi] @ _basis(T_lo, key)
    if not grouped:
        unsorted = np.empty_like(out)
        unsorted[order] = out
        out = unsorted
    return out[:, :N], out[:, N:2 * N], out[:, 2 * N:]

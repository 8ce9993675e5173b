"""Maximum-entropy IRL over finite candidate sets (paper Eqs. 5–10, Algorithm 1, SPEC [D8]).

At decision point p the driver chose among M candidate trajectories with features
``f[p, m] ∈ R³`` (efficiency, comfort, safety); the expert's own is ``m = e_p``. With R = θ·f,

    P(ζ_m | θ) = exp(θ·f_m) / Σ_j exp(θ·f_j)                                  Eqs. 5, 6
    L(θ)  = Σ_p log P(ζ_{e_p} | θ) − λ‖θ‖²                                     Eqs. 7, 9
    ∇L(θ) = Σ_p (f[p, e_p] − E_{P(·|θ)}[f[p, ·]]) − 2λθ                         Eqs. 8, 10

[D8]: the paper's Eq. 8 adds the log-partition instead of subtracting it and its Eqs. 9–10
drop the feature factor from the expectation; the forms above are the standard ones.
L is concave, so the default solver is scipy's L-BFGS-B on −L with bounds θ ≥ 0 (the reward
weights are non-negative, SPEC §2). ``method="gradient"`` runs Algorithm 1 instead: projected
gradient ascent ``θ ← max(θ + α ∇L / P, 0)`` from ``|N(0, 0.05)|``; the default step α = 1/C,
C an upper bound on the curvature of the mean log-likelihood (a candidate set's feature
variance is at most a quarter of its squared diameter), so every step ascends.

Everything here works on a precomputed feature tensor (:class:`Demonstrations`); building one
from recorded tracks is :mod:`.demonstrations`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp

N_FEATURES = 3
DEFAULT_L2 = 0.01


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Candidate features at P decision points.

    Attributes:
        features: (P, M, 3) features of each candidate.
        expert: (P,) index of the expert's trajectory among the candidates.
        valid: (P, M) candidates that exist (a duplicate of the expert's own, say, does not).
    """

    features: np.ndarray
    expert: np.ndarray
    valid: np.ndarray

    def __post_init__(self) -> None:
        f, e, v = self.features, self.expert, self.valid
        if f.ndim != 3 or f.shape[2] != N_FEATURES:
            raise ValueError(f"features must be (P, M, {N_FEATURES}), got {f.shape}")
        if e.shape != (f.shape[0],) or v.shape != f.shape[:2]:
            raise ValueError("expert must be (P,) and valid (P, M)")
        if len(e) and not (((0 <= e) & (e < f.shape[1])).all() and v[np.arange(len(e)), e].all()):
            raise ValueError("every expert index must point at a valid candidate")
        if not np.isfinite(f[v]).all():
            raise ValueError("valid candidates must have finite features")

    @staticmethod
    def make(features: np.ndarray, expert: np.ndarray, valid: np.ndarray | None = None) -> "Demonstrations":
        features = np.asarray(features, float)
        valid = np.ones(features.shape[:2], bool) if valid is None else np.asarray(valid, bool)
        return Demonstrations(features, np.asarray(expert, int), valid)

    @property
    def n_points(self) -> int:
        return len(self.expert)

    def subset(self, rows: np.ndarray) -> "Demonstrations":
        return Demonstrations(self.features[rows], self.expert[rows], self.valid[rows])

    @staticmethod
    def concat(parts: Sequence["Demonstrations"]) -> "Demonstrations":
        """Stack decision points; candidate sets are padded (invalid) to the largest M."""
        m = max((p.features.shape[1] for p in parts), default=1)
        pad = lambda a, fill: np.concatenate(  # noqa: E731
            [a, np.full((a.shape[0], m - a.shape[1]) + a.shape[2:], fill, a.dtype)], axis=1)
        return Demonstrations(
            np.concatenate([pad(p.features, 0.0) for p in parts]) if parts else np.zeros((0, m, N_FEATURES)),
            np.concatenate([p.expert for p in parts]) if parts else np.zeros(0, int),
            np.concatenate([pad(p.valid, False) for p in parts]) if parts else np.zeros((0, m), bool))


def choice_probabilities(theta: np.ndarray, demos: Demonstrations) -> np.ndarray:
    """(P, M) P(ζ_m | θ) of Eq. 6 (zero for invalid candidates)."""
    logits = np.where(demos.valid, demos.features @ np.asarray(theta, float), -np.inf)
    return np.exp(logits - logsumexp(logits, axis=1, keepdims=True))


def objective(theta: np.ndarray, demos: Demonstrations, l2: float = DEFAULT_L2) -> tuple[float, np.ndarray]:
    """(L(θ), ∇L(θ)) of Eqs. 9–10 with [D8]."""
    theta = np.asarray(theta, float)
    logits = np.where(demos.valid, demos.features @ theta, -np.inf)
    log_z = logsumexp(logits, axis=1)
    rows = np.arange(demos.n_points)
    value = float(np.sum(logits[rows, demos.expert] - log_z) - l2 * theta @ theta)
    prob = np.exp(logits - log_z[:, None])
    expected = np.einsum("pm,pmk->pk", prob, np.where(demos.valid[..., None], demos.features, 0.0))
    grad = (demos.features[rows, demos.expert] - expected).sum(axis=0) - 2.0 * l2 * theta
    return value, grad


@dataclass(frozen=True)
class IrlResult:
    """Fitted weights θ = (efficiency, comfort, safety) and how the fit went."""

    theta: np.ndarray
    log_likelihood: float  # L(θ) including the penalty
    n_points: int
    iterations: int
    converged: bool
    method: str

    @property
    def mean_log_likelihood(self) -> float:
        return self.log_likelihood / max(self.n_points, 1)


def _curvature_bound(demos: Demonstrations) -> float:
    """Upper bound on the largest eigenvalue of −∇²(L/P): mean of (diameter²/4) over decision points."""
    f = np.where(demos.valid[..., None], demos.features, np.nan)
    spread = np.nanmax(f, axis=1) - np.nanmin(f, axis=1)  # (P, 3) per-feature range
    return float(np.mean(np.sum(spread ** 2, axis=1)) / 4.0) + 1e-12


def fit_theta(demos: Demonstrations, l2: float = DEFAULT_L2, method: str = "lbfgs",
              theta0: np.ndarray | None = None, rng: np.random.Generator | None = None,
              learning_rate: float | None = None, epochs: int = 20000, tol: float = 1e-6) -> IrlResult:
    """Maximise L(θ) subject to θ ≥ 0 (module docstring).

    Args:
        l2: λ of Eq. 9 (> 0 keeps θ finite when the experts always pick the best candidate).
        method: ``"lbfgs"`` (scipy L-BFGS-B) or ``"gradient"`` (Algorithm 1).
        theta0: start; default zeros (lbfgs) or |N(0, 0.05)| from ``rng`` (gradient).
        learning_rate, epochs: Algorithm 1's α (default 1/curvature bound) and E.
        tol: stop when the projected gradient of L/P is below this (both methods).
    """
    if demos.n_points == 0:
        raise ValueError("no decision points to fit")
    if not l2 >= 0.0:
        raise ValueError(f"l2 must be >= 0, got {l2}")
    n = demos.n_points
    if method == "lbfgs":
        x0 = np.zeros(N_FEATURES) if theta0 is None else np.asarray(theta0, float)
        neg = lambda th: tuple(-x / n for x in objective(th, demos, l2))  # noqa: E731  (scaled by 1/P)
        res = minimize(neg, x0, jac=True, method="L-BFGS-B", bounds=[(0.0, None)] * N_FEATURES,
                       options={"maxiter": 1000, "gtol": tol, "ftol": 1e-14})
        theta = np.asarray(res.x, float)
        return IrlResult(theta, objective(theta, demos, l2)[0], n, int(res.nit), bool(res.success), method)
    if method == "gradient":
        rng = rng if rng is not None else np.random.default_rng(0)
        theta = np.abs(rng.normal(0.0, 0.05, N_FEATURES)) if theta0 is None else np.asarray(theta0, float).copy()
        alpha = learning_rate if learning_rate is not None else 1.0 / (_curvature_bound(demos) + 2.0 * l2 / n)
        converged = False
        epoch = 0
        for epoch in range(1, epochs + 1):
            grad = objective(theta, demos, l2)[1] / n
            new = np.maximum(theta + alpha * grad, 0.0)
            step = new - theta
            theta = new
            if np.linalg.norm(step) / alpha < tol:
                converged = True
                break
        return IrlResult(theta, objective(theta, demos, l2)[0], n, epoch, converged, method)
    raise ValueError(f"unknown IRL method {method!r}; use 'lbfgs' or 'gradient'")


def sample_experts(features: np.ndarray, theta: np.ndarray, rng: np.random.Generator,
                   valid: np.ndarray | None = None) -> np.ndarray:
    """(P,) candidate indices drawn from the softmax policy P(·|θ) (synthetic demonstrations)."""
    features = np.asarray(features, float)
    valid = np.ones(features.shape[:2], bool) if valid is None else np.asarray(valid, bool)
    logits = np.where(valid, features @ np.asarray(theta, float), -np.inf)
    prob = np.exp(logits - logsumexp(logits, axis=1, keepdims=True))
    u = rng.random((len(prob), 1))
    return np.minimum((np.cumsum(prob, axis=1) < u).sum(axis=1), prob.shape[1] - 1)

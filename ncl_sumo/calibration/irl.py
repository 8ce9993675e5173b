"""Maximum-entropy IRL over finite candidate sets (paper Eqs. 5–10, Algorithm 1, SPEC [D8]).

At decision point p the driver chose among M candidate trajectories with features
``f[p, m] ∈ R³`` (efficiency, comfort, safety); the expert's own is ``m = e_p``. With R = θ·f,

    P(ζ_m | θ) = exp(θ·f_m) / Σ_j exp(θ·f_j)                                  Eqs. 5, 6
    L(θ)  = (1/P) Σ_p log P(ζ_{e_p} | θ) − λ Σ_k (s_k θ_k)²                    Eqs. 7, 9
    ∇L(θ) = (1/P) Σ_p (f[p, e_p] − E_{P(·|θ)}[f[p, ·]]) − 2λ s² θ               Eqs. 8, 10

with s_k the spread of feature k within the candidate sets (:func:`feature_scale`).

Candidates may carry a count c_m (several of the driver's actions lead to the same one, as
"maintain", "decelerate" and "brake" at a standstill): P ∝ c_m exp(θ·f_m), the likelihood of
a driver who chooses among its *actions*.

**Scale.** This model says the driver chooses with noise of unit temperature: a driver who
chooses by exp(θ·f / T) is measured as θ / T, and one who always takes the best action (the
HV model's default, a pure Nash best response) has no finite θ (the likelihood keeps rising
with the scale; the λ refit flags such weights "set by λ"). We keep θ in these units rather
than normalising it: with ``hv.choice_temperature = 1`` the HV model then reproduces the
recorded choice noise, and ratios (between weights, between types) are scale-free anyway.

[D8]: the paper's Eq. 8 adds the log-partition instead of subtracting it and its Eqs. 9–10
drop the feature factor from the expectation; the forms above are the standard ones.
The penalty is on the *mean* log-likelihood (per decision point): with it on the sum, as
before, the estimate's scale grew with the amount of data (a fit on four recordings gave
θ_efficiency ≈ 85 where one gave ≈ 50). And it is on θ_k in units of its feature's spread
s_k (the root mean within-set standard deviation): the information a decision point carries
about θ_k is about s_k², and the spreads differ by orders of magnitude (simulated
traffic, 180 s: 0.005 for f_eff, 0.0006 for f_comf, 0.03 for f_safe), so a plain λ‖θ‖² with λ =
1e-5 was as strong as the data on θ_efficiency and halved it (θ / T = 82 came out 42 on the HV
game's own features and choice sets, 85 with λ = 0). λ = 1e-5 on s·θ: at the optimum a
point's information is far below s_k² (the choice is peaked), and on the game's own features
the conservative θ_safety (θ / T = 84.4) came out 65.0 with λ = 1e-3, 78.9 with 1e-4, 81.7 with
1e-5 and 82.1 with λ = 0. L is concave, so the default solver is scipy's
L-BFGS-B on −L with bounds θ ≥ 0 (the reward weights are non-negative, SPEC §2).
``method="gradient"`` runs Algorithm 1 instead: projected gradient ascent
``θ ← max(θ + α ∇L, 0)`` from ``|N(0, 0.05)|``; the default step α = 1/C, C an upper bound on
the curvature of L (a candidate set's feature variance is at most a quarter of its squared
diameter), so every step ascends.

:func:`assess` says what a fit knows (:class:`IrlQuality`): the mean log-likelihood against a
uniform choice, how often the recorded trajectory ranks first against chance, the standard
error of each weight from the observed information and from the sandwich clustered by vehicle
(:func:`cluster_robust_se`), a bootstrap interval over vehicles (widened for few vehicles, and at
least the observed information's and the sandwich's, :func:`bootstrap_interval`), the held-out
log-likelihood (k-fold by vehicle), and which weights the data identify. The interval is for the
recording's drivers and situations; in the closed-loop recovery the estimates of repeated runs
spread 1.3–2 times more than any of these standard errors, a run-level share that no resampling
within one recording sees (docs/calibration_recovery.md, "Why the intervals under-cover").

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
DEFAULT_L2 = 1e-5  # λ per decision point on s·θ (s: feature spreads), as weak as keeps θ finite (module docstring)
BOOTSTRAP_SAMPLES = 40
CV_FOLDS = 5
PENALTY_SHIFT = 0.1  # a refit with λ/10 moving a weight by more than this share: the penalty, not the data, sets it
MAX_REL_HALF_WIDTH = 1.0  # identified: the 95 % interval above 0, half-width at most the estimate


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Candidate features at P decision points.

    Attributes:
        features: (P, M, 3) features of each candidate.
        expert: (P,) index of the expert's trajectory among the candidates.
        valid: (P, M) candidates that exist (a duplicate of the expert's own, say, does not).
        count: (P, M) how many of the driver's actions lead to each candidate (≥ 1; None = 1
            each). Actions with the same outcome (at a standstill "maintain", "decelerate",
            "brake" and both turns) are one candidate but several options: a driver choosing
            actions by exp(θ·f) lands on it with count × exp(θ·f), so its logit gets + log count.
    """

    features: np.ndarray
    expert: np.ndarray
    valid: np.ndarray
    count: np.ndarray | None = None

    def __post_init__(self) -> None:
        f, e, v = self.features, self.expert, self.valid
        if self.count is not None and (self.count.shape != v.shape or (self.count[v] < 1).any()):
            raise ValueError("count must be (P, M) and >= 1 on valid candidates")
        if f.ndim != 3 or f.shape[2] != N_FEATURES:
            raise ValueError(f"features must be (P, M, {N_FEATURES}), got {f.shape}")
        if e.shape != (f.shape[0],) or v.shape != f.shape[:2]:
            raise ValueError("expert must be (P,) and valid (P, M)")
        if len(e) and not (((0 <= e) & (e < f.shape[1])).all() and v[np.arange(len(e)), e].all()):
            raise ValueError("every expert index must point at a valid candidate")
        if not np.isfinite(f[v]).all():
            raise ValueError("valid candidates must have finite features")

    @staticmethod
    def make(features: np.ndarray, expert: np.ndarray, valid: np.ndarray | None = None,
             count: np.ndarray | None = None) -> "Demonstrations":
        features = np.asarray(features, float)
        valid = np.ones(features.shape[:2], bool) if valid is None else np.asarray(valid, bool)
        return Demonstrations(features, np.asarray(expert, int), valid, None if count is None else np.asarray(count, float))

    @property
    def log_count(self) -> np.ndarray | float:
        """(P, M) log of :attr:`count` (0 where there is none)."""
        return 0.0 if self.count is None else np.log(np.where(self.valid, np.maximum(self.count, 1.0), 1.0))

    def logits(self, theta: np.ndarray) -> np.ndarray:
        """(P, M) θ·f + log count, −inf for invalid candidates."""
        return np.where(self.valid, self.features @ np.asarray(theta, float) + self.log_count, -np.inf)

    @property
    def n_points(self) -> int:
        return len(self.expert)

    def subset(self, rows: np.ndarray) -> "Demonstrations":
        return Demonstrations(self.features[rows], self.expert[rows], self.valid[rows],
                              None if self.count is None else self.count[rows])

    @staticmethod
    def concat(parts: Sequence["Demonstrations"]) -> "Demonstrations":
        """Stack decision points; candidate sets are padded (invalid) to the largest M."""
        m = max((p.features.shape[1] for p in parts), default=1)
        pad = lambda a, fill: np.concatenate(  # noqa: E731
            [a, np.full((a.shape[0], m - a.shape[1]) + a.shape[2:], fill, a.dtype)], axis=1)
        counted = any(p.count is not None for p in parts)
        ones = lambda p: p.count if p.count is not None else np.ones(p.valid.shape)  # noqa: E731
        return Demonstrations(
            np.concatenate([pad(p.features, 0.0) for p in parts]) if parts else np.zeros((0, m, N_FEATURES)),
            np.concatenate([p.expert for p in parts]) if parts else np.zeros(0, int),
            np.concatenate([pad(p.valid, False) for p in parts]) if parts else np.zeros((0, m), bool),
            np.concatenate([pad(ones(p), 1.0) for p in parts]) if counted else None)


def feature_scale(demos: Demonstrations) -> np.ndarray:
    """(3,) s_k: root mean over decision points of the standard deviation of feature k among the
    point's valid candidates (unweighted); 1 for a feature that never varies (its θ then has no
    information and no penalty would hold it either way)."""
    if demos.n_points == 0:
        return np.ones(N_FEATURES)
    v = demos.valid[..., None]
    n = np.maximum(demos.valid.sum(axis=1), 1)[:, None]
    f = np.where(v, demos.features, 0.0)
    mean = f.sum(axis=1) / n
    var = np.where(v, (demos.features - mean[:, None]) ** 2, 0.0).sum(axis=1) / n
    s = np.sqrt(var.mean(axis=0))
    return np.where(s > 1e-12, s, 1.0)


def choice_probabilities(theta: np.ndarray, demos: Demonstrations) -> np.ndarray:
    """(P, M) P(ζ_m | θ) of Eq. 6 (zero for invalid candidates)."""
    logits = demos.logits(theta)
    return np.exp(logits - logsumexp(logits, axis=1, keepdims=True))


def objective(theta: np.ndarray, demos: Demonstrations, l2: float = DEFAULT_L2,
              scale: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """(L(θ), ∇L(θ)) of Eqs. 9–10 with [D8]: mean log-likelihood per decision point − λ‖s·θ‖²
    (``scale`` s, default :func:`feature_scale` of ``demos``)."""
    theta = np.asarray(theta, float)
    s2 = (feature_scale(demos) if scale is None else np.asarray(scale, float)) ** 2
    n = max(demos.n_points, 1)
    logits = demos.logits(theta)
    log_z = logsumexp(logits, axis=1)
    rows = np.arange(demos.n_points)
    value = float(np.sum(logits[rows, demos.expert] - log_z) / n - l2 * theta @ (s2 * theta))
    prob = np.exp(logits - log_z[:, None])
    expected = np.einsum("pm,pmk->pk", prob, np.where(demos.valid[..., None], demos.features, 0.0))
    grad = (demos.features[rows, demos.expert] - expected).sum(axis=0) / n - 2.0 * l2 * s2 * theta
    return value, grad


def point_log_likelihood(theta: np.ndarray, demos: Demonstrations) -> np.ndarray:
    """(P,) log P(ζ_{e_p} | θ) at every decision point (no penalty)."""
    logits = demos.logits(theta)
    return logits[np.arange(demos.n_points), demos.expert] - logsumexp(logits, axis=1)


def mean_log_likelihood_hessian(theta: np.ndarray, demos: Demonstrations) -> np.ndarray:
    """(3, 3) ∇² of the mean log-likelihood: −(1/P) Σ_p Cov_{P(·|θ)}[f[p, ·]]."""
    prob = choice_probabilities(theta, demos)
    f = np.where(demos.valid[..., None], demos.features, 0.0)
    mean = np.einsum("pm,pmk->pk", prob, f)
    centred = f - mean[:, None, :]
    cov = np.einsum("pm,pmk,pml->kl", prob, centred, centred)
    return -cov / max(demos.n_points, 1)


@dataclass(frozen=True)
class IrlResult:
    """Fitted weights θ = (efficiency, comfort, safety) and how the fit went."""

    theta: np.ndarray
    objective: float  # L(θ): mean log-likelihood − λ‖s·θ‖²
    mean_log_likelihood: float  # without the penalty
    n_points: int
    iterations: int
    converged: bool
    method: str


def _curvature_bound(demos: Demonstrations) -> float:
    """Upper bound on the largest eigenvalue of −∇²(L/P): mean of (diameter²/4) over decision points."""
    f = np.where(demos.valid[..., None], demos.features, np.nan)
    spread = np.nanmax(f, axis=1) - np.nanmin(f, axis=1)  # (P, 3) per-feature range
    return float(np.mean(np.sum(spread ** 2, axis=1)) / 4.0) + 1e-12


def fit_theta(demos: Demonstrations, l2: float = DEFAULT_L2, method: str = "lbfgs",
              theta0: np.ndarray | None = None, rng: np.random.Generator | None = None,
              learning_rate: float | None = None, epochs: int = 20000, tol: float = 1e-6,
              scale: np.ndarray | None = None) -> IrlResult:
    """Maximise L(θ) subject to θ ≥ 0 (module docstring).

    Args:
        l2: λ of Eq. 9, per decision point, on s·θ (> 0 keeps θ finite when the experts always
            pick the best candidate); ``scale`` s (default :func:`feature_scale` of ``demos``).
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
    scale = feature_scale(demos) if scale is None else np.asarray(scale, float)

    def done(theta: np.ndarray, iterations: int, converged: bool) -> IrlResult:
        return IrlResult(theta, objective(theta, demos, l2, scale)[0], float(point_log_likelihood(theta, demos).mean()),
                         n, iterations, converged, method)

    if method == "lbfgs":
        x0 = np.zeros(N_FEATURES) if theta0 is None else np.asarray(theta0, float)
        neg = lambda th: tuple(-x for x in objective(th, demos, l2, scale))  # noqa: E731
        res = minimize(neg, x0, jac=True, method="L-BFGS-B", bounds=[(0.0, None)] * N_FEATURES,
                       options={"maxiter": 1000, "gtol": tol, "ftol": 1e-14})
        return done(np.asarray(res.x, float), int(res.nit), bool(res.success))
    if method == "gradient":
        rng = rng if rng is not None else np.random.default_rng(0)
        theta = np.abs(rng.normal(0.0, 0.05, N_FEATURES)) if theta0 is None else np.asarray(theta0, float).copy()
        alpha = learning_rate if learning_rate is not None else 1.0 / (_curvature_bound(demos) + 2.0 * l2 * scale.max() ** 2)
        converged = False
        epoch = 0
        for _epoch in range(1, epochs + 1):
            grad = objective(theta, demos, l2, scale)[1]
            new = np.maximum(theta + alpha * grad, 0.0)
            step = new - theta
            theta = new
            if np.linalg.norm(step) / alpha < tol:
                converged = True
                break
        return done(theta, epoch, converged)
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


@dataclass(frozen=True)
class IrlQuality:
    """What a fit knows (:func:`assess`); per-weight arrays are (3,) in (efficiency, comfort, safety) order.

    Attributes:
        n_points, n_vehicles: decision points and the vehicles they come from.
        mean_log_likelihood / uniform_log_likelihood: mean log P(recorded | θ) and mean log(1/M_p)
            of a uniform choice among each point's candidates.
        top1_rate / chance_rate: share of points where the recorded trajectory has the highest
            reward (ties shared) and the mean 1/M_p a random ranking would give.
        se_observed: standard error from the observed information P·(−∇²L) (decision points
            taken as independent; inf where it is singular).
        se_cluster: standard error from the sandwich clustered by vehicle (:func:`cluster_robust_se`).
        interval_lo / interval_hi: 95 % interval of a bootstrap over vehicles (``n_bootstrap``
            resamples, each vehicle's decision points kept together), at least θ ± 1.96·se_observed
            and θ ± t(G − 1)·se_cluster (:func:`bootstrap_interval`).
        heldout_log_likelihood / heldout_uniform_log_likelihood: mean log-likelihood of held-out
            vehicles' points, k-fold by vehicle (``cv_folds`` folds; NaN with fewer than 2 vehicles),
            and the uniform choice on the same points.
        identified: the data identify the weight (see :func:`assess`); why: one word per weight.
    """

    n_points: int
    n_vehicles: int
    mean_log_likelihood: float
    uniform_log_likelihood: float
    top1_rate: float
    chance_rate: float
    se_observed: np.ndarray
    se_cluster: np.ndarray
    interval_lo: np.ndarray
    interval_hi: np.ndarray
    n_bootstrap: int
    heldout_log_likelihood: float
    heldout_uniform_log_likelihood: float
    cv_folds: int
    identified: np.ndarray
    why: tuple[str, ...]

    @property
    def predicts_better_than_uniform(self) -> bool:
        ref = self.heldout_log_likelihood if np.isfinite(self.heldout_log_likelihood) else self.mean_log_likelihood
        uni = self.heldout_uniform_log_likelihood if np.isfinite(self.heldout_log_likelihood) else self.uniform_log_likelihood
        return bool(ref > uni)


def top1_rate(theta: np.ndarray, demos: Demonstrations) -> float:
    """Share of decision points where the expert's candidate has the highest reward (a tie of k shares 1/k)."""
    r = np.where(demos.valid, demos.features @ np.asarray(theta, float), -np.inf)
    rows = np.arange(demos.n_points)
    best = r.max(axis=1, keepdims=True)
    tied = np.isclose(r, best, rtol=0.0, atol=1e-12) & demos.valid
    return float(np.mean(np.where(tied[rows, demos.expert], 1.0 / tied.sum(axis=1), 0.0)))


def bootstrap_interval(theta: np.ndarray, boots: np.ndarray, n_vehicles: int,
                       se: np.ndarray | None = None, se_cluster: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) 95 % interval per weight from bootstrap refits ``boots`` (B, 3) over ``n_vehicles`` G:
    the percentile interval, widened where θ ± t₀.₉₇₅(G − 1)·sd(boots), θ ± z₀.₉₇₅·``se`` (the
    observed information's standard error) or θ ± t₀.₉₇₅(G − 1)·``se_cluster`` (the sandwich by
    vehicle, :func:`cluster_robust_se`) reaches farther (lower ends at 0).

    Each is a noisy or partial estimate with the 2–14 vehicles a type has: a percentile interval of
    two vehicles has three distinct values; the spread of G refits is a downward-biased estimate
    of the variance; the observed information takes every decision point (one every 0.1 s) as
    independent; the sandwich drops that assumption but its variance estimate, from G vehicles'
    scores, is as noisy as the bootstrap's (hence t(G − 1)). So none alone is the interval; the
    widest is. On 20 recovery seeds the sandwich's median se equalled the observed information's
    (the simulated drivers draw independently every frame), so there it changes little (seeds
    1–20: 111 of 121 identified weights covered against 110; 21–40: 106 of 118 against 107 of
    119); on recordings of people, whose decisions 0.1 s apart are not independent draws, the
    observed information alone would be far too narrow (docs/calibration_recovery.md)."""
    from scipy.stats import norm
    from scipy.stats import t as student_t
    lo, hi = np.percentile(boots, 2.5, axis=0), np.percentile(boots, 97.5, axis=0)
    if n_vehicles < 2:
        return lo, hi
    t_crit = student_t.ppf(0.975, n_vehicles - 1)
    half = t_crit * boots.std(axis=0, ddof=1)
    if se is not None:
        half = np.maximum(half, norm.ppf(0.975) * np.asarray(se, float))
    if se_cluster is not None:
        half = np.maximum(half, t_crit * np.asarray(se_cluster, float))
    return np.minimum(lo, np.maximum(theta - half, 0.0)), np.maximum(hi, theta + half)


def point_scores(theta: np.ndarray, demos: Demonstrations) -> np.ndarray:
    """(P, 3) ∇ log P(ζ_{e_p} | θ) at every decision point: f[p, e_p] − E_{P(·|θ)}[f[p, ·]]."""
    prob = choice_probabilities(theta, demos)
    f = np.where(demos.valid[..., None], demos.features, 0.0)
    return demos.features[np.arange(demos.n_points), demos.expert] - np.einsum("pm,pmk->pk", prob, f)


def information(theta: np.ndarray, demos: Demonstrations, l2: float, scale: np.ndarray) -> np.ndarray:
    """(3, 3) −∇² of the summed penalised log-likelihood P·L(θ): Σ_p Cov_p[f] + 2Pλ diag(s²)."""
    n = demos.n_points
    return -mean_log_likelihood_hessian(theta, demos) * n + 2.0 * l2 * n * np.diag(np.asarray(scale, float) ** 2)


def cluster_robust_se(theta: np.ndarray, demos: Demonstrations, vehicle_of: np.ndarray, l2: float = DEFAULT_L2,
                      scale: np.ndarray | None = None, info: np.ndarray | None = None) -> np.ndarray:
    """(3,) standard error of θ from the sandwich H⁻¹ (G/(G − 1) Σ_g u_g u_gᵀ) H⁻¹ clustered by vehicle.

    u_g is vehicle g's share of the gradient of P·L: its points' scores (:func:`point_scores`) minus
    its share of the penalty's, 2 P_g λ s² θ; H is :func:`information`. The observed information's
    H⁻¹ alone is right only if every decision point (one every 0.1 s) is a separate draw, as the
    simulated HVs make them; a person's decisions 0.1 s apart are not, and then it understates the
    variance. The sandwich asks only that vehicles be independent. inf where H is singular or
    there are fewer than 2 vehicles. ``info``: H, if the caller has it already."""
    theta = np.asarray(theta, float)
    scale = feature_scale(demos) if scale is None else np.asarray(scale, float)
    vehicles, inverse = np.unique(np.asarray(vehicle_of), return_inverse=True)
    g = len(vehicles)
    h = information(theta, demos, l2, scale) if info is None else info
    if g < 2 or np.linalg.cond(h) > 1e12:
        return np.full(N_FEATURES, np.inf)
    per_point = point_scores(theta, demos) - 2.0 * l2 * scale ** 2 * theta
    u = np.zeros((g, N_FEATURES))
    np.add.at(u, inverse, per_point)
    h_inv = np.linalg.inv(h)
    v = h_inv @ (u.T @ u) @ h_inv * g / (g - 1)
    return np.sqrt(np.clip(np.diag(v), 0.0, None))


def _uniform(demos: Demonstrations) -> np.ndarray:
    """(P,) log-likelihood of a uniform choice among the driver's actions (θ = 0)."""
    return point_log_likelihood(np.zeros(N_FEATURES), demos)


def assess(demos: Demonstrations, vehicle_of: np.ndarray, fit: IrlResult, l2: float = DEFAULT_L2,
           n_bootstrap: int = BOOTSTRAP_SAMPLES, folds: int = CV_FOLDS,
           rng: np.random.Generator | None = None) -> IrlQuality:
    """Fit quality, uncertainty and identification of ``fit`` (θ fitted to ``demos`` with ``l2``).

    ``vehicle_of`` (P,) names the vehicle of every decision point: the bootstrap resamples
    vehicles and the cross-validation holds out whole vehicles, because the points of one
    vehicle are not independent. Refits use L-BFGS-B from ``fit.theta``.

    A weight is *identified* when (1) the fit predicts held-out vehicles better than a uniform
    choice (``"uninformative"`` otherwise), (2) the data bound it: a refit with λ/10 moves it
    by less than ``PENALTY_SHIFT`` of its value (``"set by λ"`` otherwise: the likelihood keeps
    rising along it, as when the recorded trajectory always beats some candidates, and only the
    penalty stops it), (3) its bootstrap interval lies above 0 (``"may be 0"``), and (4) the
    interval's half-width is at most ``MAX_REL_HALF_WIDTH`` × the estimate (``"too wide"``);
    else ``"ok"``.
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    vehicle_of = np.asarray(vehicle_of)
    if len(vehicle_of) != demos.n_points:
        raise ValueError("vehicle_of must name the vehicle of every decision point")
    theta = np.asarray(fit.theta, float)
    vehicles, inverse = np.unique(vehicle_of, return_inverse=True)
    rows_of = [np.flatnonzero(inverse == k) for k in range(len(vehicles))]
    scale = feature_scale(demos)  # every refit keeps the full data's penalty
    refit = lambda d: fit_theta(d, l2, "lbfgs", theta0=theta, scale=scale).theta  # noqa: E731

    info = information(theta, demos, l2, scale)
    try:
        se = np.sqrt(np.clip(np.diag(np.linalg.inv(info)), 0.0, None))
        if np.linalg.cond(info) > 1e12:
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError:
        se = np.full(N_FEATURES, np.inf)

    se_cluster = cluster_robust_se(theta, demos, vehicle_of, l2, scale, info=info)
    boots = []
    if len(vehicles) >= 2:
        for _ in range(n_bootstrap):
            pick = rng.integers(len(vehicles), size=len(vehicles))
            boots.append(refit(demos.subset(np.concatenate([rows_of[k] for k in pick]))))
    boots_arr = np.array(boots).reshape(-1, N_FEATURES)
    if len(boots_arr):
        lo, hi = bootstrap_interval(theta, boots_arr, len(vehicles), se, se_cluster)
    else:
        lo, hi = np.zeros(N_FEATURES), np.full(N_FEATURES, np.inf)

    k = min(folds, len(vehicles))
    held = uni = float("nan")
    if k >= 2:
        fold_of = rng.permutation(len(vehicles)) % k
        ll, un = [], []
        for f in range(k):
            test = np.isin(inverse, np.flatnonzero(fold_of == f))
            th = refit(demos.subset(~test))
            ll.append(point_log_likelihood(th, demos.subset(test)))
            un.append(_uniform(demos.subset(test)))
        held, uni = float(np.concatenate(ll).mean()), float(np.concatenate(un).mean())

    loose = fit_theta(demos, l2 / 10.0, "lbfgs", theta0=theta, scale=scale).theta if l2 > 0.0 else theta
    quality = IrlQuality(
        demos.n_points, len(vehicles), fit.mean_log_likelihood, float(_uniform(demos).mean()), top1_rate(theta, demos),
        float(np.mean(1.0 / demos.valid.sum(axis=1))), se, se_cluster, lo, hi, len(boots_arr), held, uni, k,
        np.zeros(N_FEATURES, bool), ("",) * N_FEATURES)
    why = []
    for i in range(N_FEATURES):
        if not quality.predicts_better_than_uniform:
            why.append("uninformative")
        elif abs(loose[i] - theta[i]) > PENALTY_SHIFT * max(theta[i], 1e-9) and abs(loose[i] - theta[i]) > 1e-6:
            why.append("set by λ")
        elif not lo[i] > 0.0:
            why.append("may be 0")
        elif 0.5 * (hi[i] - lo[i]) > MAX_REL_HALF_WIDTH * theta[i]:
            why.append("too wide")
        else:
            why.append("ok")
    return IrlQuality(**{**quality.__dict__, "identified": np.array([w == "ok" for w in why]), "why": tuple(why)})

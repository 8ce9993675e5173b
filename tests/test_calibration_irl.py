"""Max-entropy IRL on feature tensors: gradient, synthetic recovery of θ, the three Table-3 types."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.calibration.irl import (
    Demonstrations,
    bootstrap_interval,
    choice_probabilities,
    cluster_robust_se,
    feature_scale,
    fit_theta,
    information,
    objective,
    sample_experts,
)
from ncl_sumo.config import AGGRESSIVE, CONSERVATIVE, NORMAL

SCALES = np.array([0.15, 0.5, 0.35])  # feature spreads like those of real candidates, in [-1, 0]


def _features(rng: np.random.Generator, n_points: int, n_cand: int = 7) -> np.ndarray:
    return -np.abs(rng.normal(0.0, 1.0, (n_points, n_cand, 3))) * SCALES


def _sampled(theta: np.ndarray, n_points: int, seed: int) -> Demonstrations:
    rng = np.random.default_rng(seed)
    f = _features(rng, n_points)
    return Demonstrations.make(f, sample_experts(f, theta, rng))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), l2=st.floats(0.0, 1.0))
def test_gradient_matches_finite_differences(seed: int, l2: float) -> None:
    rng = np.random.default_rng(seed)
    f = _features(rng, 20, 5)
    valid = rng.random((20, 5)) > 0.2
    expert = np.array([rng.choice(np.flatnonzero(v)) if v.any() else 0 for v in valid])
    valid[np.arange(20), expert] = True
    demos = Demonstrations.make(f, expert, valid)
    theta = rng.uniform(0.0, 10.0, 3)
    _, grad = objective(theta, demos, l2)
    eps = 1e-6
    numeric = np.array([(objective(theta + eps * e, demos, l2)[0] - objective(theta - eps * e, demos, l2)[0]) / (2 * eps)
                        for e in np.eye(3)])
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-6)


def test_probabilities_ignore_invalid_candidates() -> None:
    f = np.array([[[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [-5.0, 0.0, 0.0]]])
    demos = Demonstrations.make(f, [0], [[True, True, False]])
    p = choice_probabilities([1.0, 0.0, 0.0], demos)
    np.testing.assert_allclose(p, [[1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1)), 0.0]])


@pytest.mark.parametrize("theta", [AGGRESSIVE.theta, NORMAL.theta, CONSERVATIVE.theta])
def test_lbfgs_recovers_theta_from_sampled_demonstrations(theta: tuple[float, float, float]) -> None:
    truth = np.array(theta)
    demos = _sampled(truth, 20_000, seed=1)
    fit = fit_theta(demos)
    assert fit.converged
    np.testing.assert_allclose(fit.theta, truth, rtol=0.10)


def test_gradient_method_agrees_with_lbfgs() -> None:
    demos = _sampled(np.array(NORMAL.theta), 1_500, seed=2)
    quasi_newton = fit_theta(demos)
    algorithm1 = fit_theta(demos, method="gradient", rng=np.random.default_rng(0))
    assert algorithm1.converged
    np.testing.assert_allclose(algorithm1.theta, quasi_newton.theta, rtol=0.01)
    assert algorithm1.objective <= quasi_newton.objective + 1e-9


def test_three_known_types_come_back_in_the_right_order() -> None:
    """Table 3: efficiency falls, comfort and safety rise from aggressive to conservative."""
    fits = [fit_theta(_sampled(np.array(t.theta), 60_000, seed=10 + i)).theta
            for i, t in enumerate((AGGRESSIVE, NORMAL, CONSERVATIVE))]
    eff, comf, safe = np.array(fits).T
    assert eff[0] > eff[1] > eff[2]
    assert comf[0] < comf[1] < comf[2]
    assert safe[0] < safe[1] < safe[2]


def test_argmax_demonstrations_stay_finite_with_l2() -> None:
    rng = np.random.default_rng(3)
    f = _features(rng, 500)
    expert = np.argmax(f @ np.array(NORMAL.theta), axis=1)  # always the best: the MLE diverges in scale
    demos = Demonstrations.make(f, expert)
    small, large = fit_theta(demos, l2=1e-5).theta, fit_theta(demos, l2=0.02).theta
    assert np.isfinite(small).all() and np.linalg.norm(small) > np.linalg.norm(large) > 0.0
    truth = np.array(NORMAL.theta)
    assert np.linalg.norm(small) > 3 * np.linalg.norm(truth)  # scale runs away as λ → 0 ...
    assert small @ truth / (np.linalg.norm(small) * np.linalg.norm(truth)) > 0.99  # ... the direction does not


def test_theta_is_kept_non_negative() -> None:
    rng = np.random.default_rng(4)
    f = _features(rng, 3_000)
    demos = Demonstrations.make(f, sample_experts(f, np.array([5.0, 0.0, -4.0]), rng))  # prefers danger
    for method in ("lbfgs", "gradient"):
        theta = fit_theta(demos, method=method).theta
        assert theta[2] == 0.0 and theta[0] > 3.0


def test_bad_inputs() -> None:
    with pytest.raises(ValueError):
        Demonstrations.make(np.zeros((2, 3, 2)), [0, 0])
    with pytest.raises(ValueError):
        Demonstrations.make(np.zeros((2, 3, 3)), [0, 3])
    with pytest.raises(ValueError):
        Demonstrations.make(np.zeros((1, 2, 3)), [1], [[True, False]])
    with pytest.raises(ValueError):
        fit_theta(Demonstrations.make(np.zeros((0, 2, 3)), np.zeros(0, int)))
    with pytest.raises(ValueError):
        fit_theta(_sampled(np.ones(3), 10, 0), method="newton")


def test_concat_pads_candidate_sets() -> None:
    a = Demonstrations.make(np.ones((2, 3, 3)), [0, 1])
    b = Demonstrations.make(np.ones((1, 5, 3)), [4])
    c = Demonstrations.concat([a, b])
    assert c.features.shape == (3, 5, 3) and c.valid.sum() == 2 * 3 + 5
    np.testing.assert_array_equal(c.expert, [0, 1, 4])


def test_the_interval_is_at_least_the_observed_informations() -> None:
    """Two vehicles whose refits agree by chance: the bootstrap alone would claim ± 0.3; the observed
    information's ± 1.96 se is the floor (tools/calibration_check.py coverage, docs/calibration_recovery.md)."""
    theta = np.array([80.0, 10.0, 50.0])
    boots = theta + np.array([[0.1, 0.0, 0.2], [-0.1, 0.0, -0.2], [0.0, 0.0, 0.1]])
    se = np.array([5.0, 20.0, 0.01])
    lo, hi = bootstrap_interval(theta, boots, 2, se)
    np.testing.assert_allclose(hi[:2] - theta[:2], 1.959964 * se[:2], rtol=1e-5)
    assert lo[1] == 0.0  # never below 0
    assert hi[2] - theta[2] > 1.959964 * se[2]  # where the refits spread more, theirs (t(1)·sd) holds
    lo0, hi0 = bootstrap_interval(theta, boots, 2)
    assert (hi0 <= hi).all() and (lo0 >= lo).all()


def _copied(demos: Demonstrations, vehicle_of: np.ndarray, copies: int) -> tuple[Demonstrations, np.ndarray]:
    """Every decision point repeated ``copies`` times, the copies the same vehicle's."""
    rows = np.repeat(np.arange(demos.n_points), copies)
    return demos.subset(rows), vehicle_of[rows]


def test_the_cluster_robust_se_sees_that_copies_carry_no_information() -> None:
    """A vehicle whose points are copies of each other (the extreme of one decision every 0.1 s):
    the observed information counts every copy and its se shrinks as 1/√copies; the sandwich over
    vehicles does not move, and with one point per vehicle it agrees with the observed information."""
    theta = np.array([3.0, 1.0, 2.0])
    demos = _sampled(theta, 3000, 7)
    vehicle_of = np.arange(demos.n_points) // 100  # 30 vehicles
    scale = feature_scale(demos)
    fit = fit_theta(demos, 1e-5, scale=scale)
    naive = lambda d: np.sqrt(np.diag(np.linalg.inv(information(fit.theta, d, 1e-5, scale))))  # noqa: E731
    one = cluster_robust_se(fit.theta, demos, np.arange(demos.n_points), 1e-5, scale)
    np.testing.assert_allclose(one, naive(demos), rtol=0.15)  # independent points: the same, up to noise
    base = cluster_robust_se(fit.theta, demos, vehicle_of, 1e-5, scale)
    for copies in (2, 5, 10):
        d, v = _copied(demos, vehicle_of, copies)
        np.testing.assert_allclose(cluster_robust_se(fit.theta, d, v, 1e-5, scale), base, rtol=1e-9)
        np.testing.assert_allclose(naive(d), naive(demos) / np.sqrt(copies), rtol=1e-9)


def test_the_interval_is_at_least_the_sandwichs_with_t_of_g_minus_1() -> None:
    """Five vehicles: where the sandwich's se is the largest, the half-width is t₀.₉₇₅(4)·se_cluster
    (2.776, not 1.96: its variance comes from five vehicles' scores); elsewhere it changes nothing."""
    theta = np.array([80.0, 10.0, 50.0])
    boots = theta + np.array([[1.0, 0.5, 2.0], [-1.0, -0.5, -2.0], [0.0, 0.0, 0.0]])
    se = np.array([5.0, 1.0, 1.0])
    lo0, hi0 = bootstrap_interval(theta, boots, 5, se)
    lo, hi = bootstrap_interval(theta, boots, 5, se, se_cluster=np.array([1.0, 4.0, 0.0]))
    np.testing.assert_allclose(hi[1] - theta[1], 2.776445 * 4.0, rtol=1e-5)
    assert lo[1] == 0.0
    np.testing.assert_allclose([lo[0], hi[0], lo[2], hi[2]], [lo0[0], hi0[0], lo0[2], hi0[2]])

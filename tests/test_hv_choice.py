"""hv.choice_temperature: the logit (quantal) response of the HV model, and the IRL model it matches."""
from __future__ import annotations

import numpy as np
import pytest

from ncl_sumo.calibration.irl import Demonstrations, fit_theta, point_log_likelihood
from ncl_sumo.controllers.hv import HVController, HVParams
from ncl_sumo.models.nash import PairwiseGame


def _game() -> PairwiseGame:
    base = np.array([[0.0, 0.3, -0.2, -0.6, -1.0, -1.2], [0.1, 0.0, 0.0, -0.1, -0.5, -0.5]])
    risk = np.zeros((2, 6, 6))
    risk[0, 1, :] = 0.5  # player 0 accelerating is risky against player 1
    risk[1] = risk[0].T
    return PairwiseGame(base, np.array([1.0, 1.0]), np.array([[0, 1], [1, 0]]), risk)


def test_logit_choice_draws_actions_with_softmax_probabilities() -> None:
    game, temperature = _game(), 0.2
    hv = HVController(None, HVParams(choice_temperature=temperature))
    profile = np.array([0, 0])
    payoff = np.array(game.payoffs(0, profile))
    want = np.exp((payoff - payoff.max()) / temperature)
    want /= want.sum()
    u = np.random.default_rng(0).random(20000)
    got = np.bincount([hv._logit_choice(game, 0, profile, None, float(x)) for x in u], minlength=6) / len(u)
    assert got == pytest.approx(want, abs=0.012)
    # its own θ (a [D6] variant) replaces its payoffs
    variant = (np.array([0.0, -5.0, 0.0, 0.0, 0.0, 0.0]), 0.0)
    assert hv._logit_choice(game, 0, profile, variant, 0.999) != 1


def test_hard_rules_stay_hard_under_a_temperature() -> None:
    game = PairwiseGame(np.array([[0.0, 0.2, -1e3, -1e3, -1e3, -1e3]]), np.array([1.0]), np.zeros((0, 2)),
                        np.zeros((0, 6, 6)))
    hv = HVController(None, HVParams(choice_temperature=1.0))
    picks = {hv._logit_choice(game, 0, np.array([0]), None, float(u)) for u in np.linspace(0.0, 0.9999, 200)}
    assert picks == {0, 1}


@pytest.mark.parametrize("bad", [{"choice_temperature": -0.1}, {"choice_temperature": float("inf")},
                                 {"choice_seed": -1}])
def test_bad_choice_settings_are_rejected(bad: dict) -> None:
    with pytest.raises(ValueError):
        HVParams(**bad)


def test_irl_counts_actions_with_the_same_outcome() -> None:
    """A driver choosing among 6 actions by exp(θ·f / T), 3 of which coincide, is recovered as θ / T only
    when the merged candidate carries its count (max-entropy IRL measures θ / T)."""
    rng = np.random.default_rng(1)
    theta, temperature = np.array([8.0, 2.0, 5.0]), 0.1
    n = 4000
    f = rng.normal(0.0, 0.05, (n, 4, 3))  # candidate 0 stands for three actions (e.g. at a standstill)
    count = np.tile([3.0, 1.0, 1.0, 1.0], (n, 1))
    logits = f @ (theta / temperature) + np.log(count)
    prob = np.exp(logits - logits.max(axis=1, keepdims=True))
    prob /= prob.sum(axis=1, keepdims=True)
    expert = (np.cumsum(prob, axis=1) < rng.random((n, 1))).sum(axis=1)
    counted = Demonstrations.make(f, expert, count=count)
    fit = fit_theta(counted, l2=1e-9).theta
    assert fit == pytest.approx(theta / temperature, rel=0.15)
    plain = fit_theta(Demonstrations.make(f, expert), l2=1e-9).theta
    assert np.abs(plain - theta / temperature).max() > np.abs(fit - theta / temperature).max()
    # log P includes the count: a uniform choice lands on candidate 0 with 3/6
    assert point_log_likelihood(np.zeros(3), counted)[expert == 0] == pytest.approx(np.log(0.5))
    assert counted.subset(np.arange(10)).count.shape == (10, 4)
    assert Demonstrations.concat([counted.subset(np.arange(2)), Demonstrations.make(f[:1], expert[:1])]).count[2, 0] == 1.0

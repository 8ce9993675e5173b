"""Pure-Nash solver (SPEC §3, Eq. 2) on hand-made payoff tensors and pairwise games."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.models.kinematics import ACCELERATE, BRAKE, CAUTION_RANK, DECELERATE, MAINTAIN, TURN_LEFT, TURN_RIGHT
from ncl_sumo.models.nash import PairwiseGame, best_response, solve_pure_nash, solve_tensor_game

A = 6


def _is_pure_ne(R: np.ndarray, profile: np.ndarray) -> bool:
    for i in range(R.shape[0]):
        idx = list(profile)
        current = R[i][tuple(idx)]
        for a in range(A):
            idx[i] = a
            if R[i][tuple(idx)] > current + 1e-12:
                return False
        idx[i] = profile[i]
    return True


def _two_player(R0: np.ndarray, R1: np.ndarray) -> np.ndarray:
    return np.stack([R0, R1])


def test_best_response_breaks_ties_towards_caution() -> None:
    assert best_response([1.0, 1.0, 1.0, 1.0, 1.0, 1.0], CAUTION_RANK) == BRAKE
    assert best_response([1.0, 2.0, 2.0, 0.0, 2.0, 2.0], CAUTION_RANK) == DECELERATE
    assert best_response([1.0, 2.0, 0.0, 0.0, 2.0, 2.0 - 1e-12], CAUTION_RANK) == TURN_RIGHT
    assert best_response([-np.inf] * 6, CAUTION_RANK) == BRAKE


def test_unique_equilibrium_of_a_dominant_strategy_game() -> None:
    # Prisoner's-dilemma-like: "accelerate" is each player's dominant action.
    own = np.array([0.0, 1.0, -0.5, -1.0, -0.2, -0.2])
    R0 = own[:, None] - 0.4 * (np.arange(A)[None, :] == ACCELERATE)
    R1 = R0.T
    res = solve_tensor_game(_two_player(R0, R1), CAUTION_RANK)
    assert res.converged
    assert res.actions.tolist() == [ACCELERATE, ACCELERATE]
    assert _is_pure_ne(_two_player(R0, R1), res.actions)


def _crossing_game() -> np.ndarray:
    """Both want to go first; both going is a crash. Pure NE: one goes, the other brakes."""
    go = {ACCELERATE: 2.0, MAINTAIN: 1.0, DECELERATE: 0.2, BRAKE: 0.0, TURN_LEFT: -1.0, TURN_RIGHT: -1.0}
    own = np.array([go[a] for a in range(A)])
    moving = np.array([a in (ACCELERATE, MAINTAIN, TURN_LEFT, TURN_RIGHT) for a in range(A)])
    crash = 10.0 * (moving[:, None] & moving[None, :])
    R0 = own[:, None] - crash
    return _two_player(R0, R0.T)


def test_several_equilibria_the_order_selects_one() -> None:
    # The first player answers the other's "maintain" (a crash course) by yielding; the
    # second then goes. Reversing the order gives the other equilibrium.
    R = _crossing_game()
    first = solve_tensor_game(R, CAUTION_RANK, order=[0, 1])
    assert first.converged and first.actions.tolist() == [DECELERATE, ACCELERATE]
    second = solve_tensor_game(R, CAUTION_RANK, order=[1, 0])
    assert second.converged and second.actions.tolist() == [ACCELERATE, DECELERATE]
    assert _is_pure_ne(R, first.actions) and _is_pure_ne(R, second.actions)


def test_indifferent_players_pick_the_cautious_equilibrium() -> None:
    res = solve_tensor_game(np.zeros((3, A, A, A)), CAUTION_RANK)   # every profile is an equilibrium
    assert res.converged and res.actions.tolist() == [BRAKE] * 3
    # Indifferent between decelerate and accelerate, both better than the rest.
    own = np.array([0.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    res = solve_tensor_game(_two_player(own[:, None] * np.ones(A), own[None, :] * np.ones((A, 1))), CAUTION_RANK)
    assert res.converged and res.actions.tolist() == [DECELERATE, DECELERATE]


def test_matching_pennies_has_no_pure_equilibrium_and_falls_back_to_maximin() -> None:
    # Player 0 wants to match, player 1 to differ; small own bonuses make the maximin unique.
    bonus0 = np.array([0.0, 0.1, 0.0, 0.0, 0.3, 0.2])
    bonus1 = np.array([0.2, 0.0, 0.1, 0.0, 0.0, 0.3])
    same = np.eye(A, dtype=bool)
    R0 = np.where(same, 1.0, -1.0) + bonus0[:, None]
    R1 = np.where(same, -1.0, 1.0) + bonus1[None, :]
    R = _two_player(R0, R1)
    assert not any(_is_pure_ne(R, np.array(p)) for p in itertools.product(range(A), repeat=2))
    res = solve_tensor_game(R, CAUTION_RANK, max_sweeps=10)
    assert not res.converged
    assert res.actions.tolist() == [TURN_LEFT, TURN_RIGHT]   # argmax of −1 + bonus
    assert res.sweeps == 10


def test_fixed_players_keep_the_start_action() -> None:
    R = _crossing_game()
    res = solve_tensor_game(R, CAUTION_RANK, fixed=np.array([True, False]))
    assert res.actions.tolist() == [MAINTAIN, DECELERATE]


def _random_pairwise(rng: np.random.Generator, n: int, p_edge: float, with_penalty: bool):
    base = rng.normal(size=(n, A))
    weight = rng.uniform(0.5, 3.0, size=n)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < p_edge]
    edges = np.array([e for i, j in pairs for e in ((i, j), (j, i))], dtype=int).reshape(-1, 2)
    risk = rng.uniform(0.0, 1.0, size=(len(edges), A, A)).round(1)   # coarse: ties happen
    penalty = None
    if with_penalty:
        penalty = np.where(rng.random(size=risk.shape) < 0.2, rng.uniform(5, 10, size=risk.shape), 0.0)
    return PairwiseGame(base, weight, edges, risk, penalty), (base, weight, edges, risk, penalty)


def _dense(n: int, base, weight, edges, risk, penalty) -> np.ndarray:
    R = np.zeros((n,) + (A,) * n)
    for prof in itertools.product(range(A), repeat=n):
        for i in range(n):
            worst, cost = 0.0, 0.0
            for e, (a, b) in enumerate(edges):
                if a == i:
                    worst = max(worst, risk[e][prof[i], prof[b]])
                    cost += 0.0 if penalty is None else penalty[e][prof[i], prof[b]]
            R[(i,) + prof] = base[i, prof[i]] - weight[i] * worst - cost
    return R


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 3), pen=st.booleans())
def test_pairwise_game_solves_like_its_dense_tensor(seed: int, n: int, pen: bool) -> None:
    rng = np.random.default_rng(seed)
    game, parts = _random_pairwise(rng, n, 0.8, pen)
    R = _dense(n, *parts)
    profile = rng.integers(0, A, size=n)
    for i in range(n):
        idx = tuple(slice(None) if j == i else profile[j] for j in range(n))
        assert game.payoffs(i, profile) == pytest.approx(R[i][idx])
        if not pen:  # exact without penalties, a lower bound with them
            assert game.security(i) == pytest.approx(R[i].min(axis=tuple(j for j in range(n) if j != i)))
    order = rng.permutation(n)
    fast = game.solve(CAUTION_RANK, order=order)
    dense = solve_tensor_game(R, CAUTION_RANK, order=order)
    assert fast.converged == dense.converged
    if dense.converged:   # the dirty-flag shortcut must not change the answer
        assert fast.actions.tolist() == dense.actions.tolist()
        assert _is_pure_ne(R, fast.actions)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 7))
def test_variant_games_equal_solving_each_from_scratch(seed: int, n: int) -> None:
    """[D6]: the replayed variant runs give what a fresh solve of the changed game gives."""
    rng = np.random.default_rng(seed)
    game, (base, weight, edges, risk, penalty) = _random_pairwise(rng, n, 0.5, True)
    variants = {int(v): (rng.normal(size=A), float(rng.uniform(0.5, 3.0)))
                for v in rng.choice(n, size=min(n, 3), replace=False)}
    order = rng.permutation(n)
    res, own = game.solve(CAUTION_RANK, order=order, max_sweeps=10, variants=variants)
    plain = game.solve(CAUTION_RANK, order=order, max_sweeps=10)
    assert (res.actions.tolist(), res.converged) == (plain.actions.tolist(), plain.converged)
    for v, (b, w) in variants.items():
        base_v, weight_v = base.copy(), weight.copy()
        base_v[v], weight_v[v] = b, w
        fresh = PairwiseGame(base_v, weight_v, edges, risk, penalty).solve(CAUTION_RANK, order=order, max_sweeps=10)
        assert own[v].converged == fresh.converged
        assert own[v].actions[v] == fresh.actions[v]


def test_generic_callbacks_with_dependents_give_the_plain_answer() -> None:
    R = _crossing_game()
    payoffs = lambda i, p: R[i][(slice(None), p[1])] if i == 0 else R[i][(p[0], slice(None))]  # noqa: E731
    security = lambda i: R[i].min(axis=1 - i)  # noqa: E731
    plain = solve_pure_nash(payoffs, security, 2, CAUTION_RANK)
    sparse = solve_pure_nash(payoffs, security, 2, CAUTION_RANK, dependents=[[1], [0]])
    assert plain.actions.tolist() == sparse.actions.tolist() == [DECELERATE, ACCELERATE]
    assert plain.converged and sparse.converged

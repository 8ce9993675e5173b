"""Pure-strategy Nash equilibrium of an n-player game by iterated best response (SPEC §3, Eq. 2).

A profile ``a*`` is a pure Nash equilibrium when no player gains by deviating alone (Eq. 2)::

    R_i(a_i*, a_−i*) ≥ R_i(a_i, a_−i*)   for every player i and action a_i.

The solver (:func:`solve_pure_nash`):

1. starts every player at the start action ("maintain");
2. sweeps over the players in the caller's order (distance to the first conflict), each
   replacing its action by its best response to the current profile (Gauss–Seidel);
   ties go to the most cautious action (lowest ``caution_rank``);
3. stops when a whole sweep changes nothing — that profile is a pure NE — or after
   ``max_sweeps`` (10) sweeps; then every player takes its maximin action
   (``max_a min_{a_−i} R_i``) and the result says ``converged=False``.

The game is given by callbacks, so any payoff structure fits: ``payoffs(i, profile) → (A,)``
is player i's payoff for each of its actions with the others fixed at ``profile``, and
``security(i) → (A,)`` is the worst case over the others' actions. :func:`solve_tensor_game`
wraps a dense payoff tensor (small games, tests); :class:`PairwiseGame` is the structure of the
HV game, where players interact only with neighbours and a sweep costs O(edges), not O(6^n).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

PayoffFn = Callable[[int, np.ndarray], np.ndarray]
SecurityFn = Callable[[int], np.ndarray]
TIE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class NashResult:
    """``actions`` (n,) the chosen profile; ``converged`` True when it is a pure NE."""

    actions: np.ndarray
    converged: bool
    sweeps: int


def best_response(payoffs: np.ndarray, caution_rank: np.ndarray, tol: float = TIE_TOLERANCE) -> int:
    """Index of the largest payoff; among (near-)ties the one with the lowest caution rank."""
    payoffs = np.asarray(payoffs, dtype=float)
    top = payoffs.max()
    if np.isfinite(top):
        ties = payoffs >= top - tol * (1.0 + abs(top))
    else:
        ties = payoffs == top  # all −∞ (or +∞ winners): every tied action is a candidate
    return int(np.flatnonzero(ties)[np.argmin(caution_rank[ties])])


def solve_pure_nash(payoffs: PayoffFn, security: SecurityFn, n_players: int, caution_rank: np.ndarray,
                    order: Sequence[int] | None = None, start_action: int = 0, max_sweeps: int = 10,
                    fixed: np.ndarray | None = None) -> NashResult:
    """Iterated best response; maximin fallback when it does not settle (module docstring).

    Args:
        payoffs, security: the game (see module docstring).
        n_players: players are 0..n−1.
        caution_rank: (A,) tie-breaking rank per action, lower = more cautious.
        order: the sweep order (default 0..n−1); players not listed never move.
        start_action: every player's initial action.
        max_sweeps: sweep budget.
        fixed: (n,) bool, players that keep ``start_action`` throughout (not deciding).
    """
    caution_rank = np.asarray(caution_rank)
    order = list(range(n_players)) if order is None else list(order)
    if fixed is not None:
        order = [i for i in order if not fixed[i]]
    profile = np.full(n_players, start_action, dtype=np.int64)
    for sweep in range(1, max_sweeps + 1):
        changed = False
        for i in order:
            a = best_response(payoffs(i, profile), caution_rank)
            if a != profile[i]:
                profile[i] = a
                changed = True
        if not changed:
            return NashResult(profile, True, sweep)
    fallback = np.full(n_players, start_action, dtype=np.int64)
    for i in order:
        fallback[i] = best_response(security(i), caution_rank)
    return NashResult(fallback, False, max_sweeps)


def solve_tensor_game(payoff_tensor: np.ndarray, caution_rank: np.ndarray, **kwargs) -> NashResult:
    """:func:`solve_pure_nash` on a dense game: ``payoff_tensor[i][a_0, …, a_{n−1}]`` is
    player i's payoff, shape (n, A, …, A). For small games only (A^n entries)."""
    R = np.asarray(payoff_tensor, dtype=float)
    n = R.shape[0]

    def payoffs(i: int, profile: np.ndarray) -> np.ndarray:
        index = tuple(slice(None) if j == i else int(profile[j]) for j in range(n))
        return R[i][index]

    def security(i: int) -> np.ndarray:
        others = tuple(j for j in range(n) if j != i)
        return R[i].min(axis=others) if others else R[i]

    return solve_pure_nash(payoffs, security, n, caution_rank, **kwargs)


class PairwiseGame:
    """A game where players interact only pairwise, in the form of the HV reward::

        R_i(a) = base[i, a_i] − weight[i] · max_{j ∈ N(i)} risk_ij[a_i, a_j]
                 − Σ_{j ∈ N(i)} penalty_ij[a_i, a_j]

    ``base`` holds the terms that depend on the own action only (θ_eff·f_eff + θ_comf·f_comf),
    ``risk`` the pairwise −f_safe in [0, 1] (so ``weight`` = θ_safe), ``penalty`` hard
    constraints such as "never into the leader" (0 where allowed).

    Args:
        base: (n, A); weight: (n,).
        edges: (E, 2) int, directed pairs (i, j) meaning "j matters to i".
        risk: (E, A, A) ``risk[e][a_i, a_j]``; penalty: (E, A, A) or None.
    """

    def __init__(self, base: np.ndarray, weight: np.ndarray, edges: np.ndarray, risk: np.ndarray,
                 penalty: np.ndarray | None = None) -> None:
        self.base = np.asarray(base, dtype=float)
        self.weight = np.asarray(weight, dtype=float)
        n, A = self.base.shape
        edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        risk = np.asarray(risk, dtype=float).reshape(-1, A, A)
        penalty = np.zeros_like(risk) if penalty is None else np.asarray(penalty, dtype=float).reshape(-1, A, A)
        by_player = np.argsort(edges[:, 0], kind="stable")
        bounds = np.searchsorted(edges[by_player, 0], np.arange(n + 1))
        self._nbrs: list[np.ndarray] = []
        self._risk: list[np.ndarray] = []
        self._pen: list[np.ndarray | None] = []
        for i in range(n):
            sel = by_player[bounds[i]:bounds[i + 1]]
            self._nbrs.append(edges[sel, 1])
            self._risk.append(risk[sel].transpose(0, 2, 1).copy())  # (deg, a_j, a_i): row per a_j
            pen = penalty[sel].transpose(0, 2, 1)
            self._pen.append(pen.copy() if np.any(pen) else None)

    def with_player(self, i: int, base_i: np.ndarray, weight_i: float) -> "PairwiseGame":
        """The same game with player i's own-action payoffs and risk weight replaced (cheap:
        the neighbour tables are shared). Used for [D6]: each HV's own θ, the others' normal."""
        game = copy.copy(self)
        game.base = self.base.copy()
        game.base[i] = base_i
        game.weight = self.weight.copy()
        game.weight[i] = weight_i
        return game

    @property
    def n_players(self) -> int:
        return self.base.shape[0]

    def payoffs(self, i: int, profile: np.ndarray) -> np.ndarray:
        """(A,) R_i for each own action, the neighbours fixed at ``profile``."""
        nbrs = self._nbrs[i]
        if len(nbrs) == 0:
            return self.base[i]
        rows = np.arange(len(nbrs))
        aj = profile[nbrs]
        out = self.base[i] - self.weight[i] * self._risk[i][rows, aj].max(axis=0)
        pen = self._pen[i]
        if pen is not None:
            out = out - pen[rows, aj].sum(axis=0)
        return out

    def security(self, i: int) -> np.ndarray:
        """(A,) a lower bound of min over the others' actions of R_i (exact without penalties).

        The risk term is maximised over each neighbour's actions exactly; the penalties are
        maximised separately, which can only lower the bound.
        """
        if len(self._nbrs[i]) == 0:
            return self.base[i]
        out = self.base[i] - self.weight[i] * self._risk[i].max(axis=(0, 1))
        pen = self._pen[i]
        if pen is not None:
            out = out - pen.max(axis=1).sum(axis=0)
        return out

    def solve(self, caution_rank: np.ndarray, order: Sequence[int] | None = None, start_action: int = 0,
              max_sweeps: int = 10, fixed: np.ndarray | None = None) -> NashResult:
        return solve_pure_nash(self.payoffs, self.security, self.n_players, caution_rank, order=order,
                               start_action=start_action, max_sweeps=max_sweeps, fixed=fixed)

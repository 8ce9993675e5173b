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
``security(i) → (A,)`` is the worst case over the others' actions. Two exact shortcuts keep
big games cheap:

- ``dependents[j]`` (who j's action matters to): a player none of whose neighbours moved since
  its last best response would answer the same, so it is not asked again;
- *variants* — the same game with one player's payoffs replaced (SPEC [D6]: each HV solves
  the game with its own θ, everyone else normal). Until that player answers differently
  from the base run, its run is the base run, so the base run's trace is replayed and only
  that player's turns are recomputed; the run continues on its own only from the first
  different answer.

:func:`solve_tensor_game` wraps a dense payoff tensor (small games, tests); :class:`PairwiseGame`
is the structure of the HV game, where players interact only with neighbours, so a sweep costs
O(edges) rather than O(6^n).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

PayoffFn = Callable[[int, np.ndarray], Sequence[float]]
SecurityFn = Callable[[int], Sequence[float]]
TIE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class NashResult:
    """``actions`` (n,) the chosen profile; ``converged`` True when it is a pure NE."""

    actions: np.ndarray
    converged: bool
    sweeps: int


def best_response(payoffs: Sequence[float], caution_rank: Sequence[int], tol: float = TIE_TOLERANCE) -> int:
    """Index of the largest payoff; among (near-)ties the one with the lowest caution rank."""
    return _best(list(map(float, payoffs)), _caution_order(caution_rank), tol)


def _caution_order(caution_rank: Sequence[int]) -> list[int]:
    return [int(a) for a in np.argsort(np.asarray(caution_rank), kind="stable")]


def _best(p: list[float], cautious_first: list[int], tol: float = TIE_TOLERANCE) -> int:
    top = max(p)
    threshold = top - tol * (1.0 + abs(top)) if math.isfinite(top) else top
    for a in cautious_first:
        if p[a] >= threshold:
            return a
    return cautious_first[0]  # all NaN: the most cautious action


@dataclass
class _Run:
    """State of one iterated-best-response run; ``trace`` lists every turn as
    (player, whether asked, action after the turn, whether the sweep had a change before it)."""

    profile: np.ndarray
    dirty: np.ndarray
    sweep: int = 1
    pos: int = 0
    changed: bool = False
    trace: list[tuple[int, bool, int, bool]] | None = None


def _iterate(run: _Run, order: list[int], br: Callable[[int, np.ndarray], int],
             dependents: Sequence[Sequence[int]] | None, max_sweeps: int) -> bool:
    """Continue ``run`` until a sweep changes nothing (→ True) or the budget is spent."""
    profile, dirty, trace = run.profile, run.dirty, run.trace
    while run.sweep <= max_sweeps:
        for p in range(run.pos, len(order)):
            i = order[p]
            computed = bool(dirty[i])
            changed_before = run.changed
            if computed:
                dirty[i] = False
                a = br(i, profile)
                if a != profile[i]:
                    profile[i] = a
                    run.changed = True
                    if dependents is None:
                        dirty[:] = True
                        dirty[i] = False
                    else:
                        dirty[list(dependents[i])] = True
            if trace is not None:
                trace.append((i, computed, int(profile[i]), changed_before))
        if not run.changed:
            return True
        run.sweep, run.pos, run.changed = run.sweep + 1, 0, False
    run.sweep = max_sweeps
    return False


def solve_pure_nash(payoffs: PayoffFn, security: SecurityFn, n_players: int, caution_rank: Sequence[int],
                    order: Sequence[int] | None = None, start_action: int = 0, max_sweeps: int = 10,
                    fixed: np.ndarray | None = None, dependents: Sequence[Sequence[int]] | None = None,
                    variants: Mapping[int, tuple[PayoffFn, SecurityFn]] | None = None,
                    ) -> NashResult | tuple[NashResult, dict[int, NashResult]]:
    """Iterated best response; maximin fallback when it does not settle (module docstring).

    Args:
        payoffs, security: the game (see module docstring).
        n_players: players are 0..n−1.
        caution_rank: (A,) tie-breaking rank per action, lower = more cautious.
        order: the sweep order (default 0..n−1); players not listed never move.
        start_action: every player's initial action.
        max_sweeps: sweep budget.
        fixed: (n,) bool, players that keep ``start_action`` throughout (not deciding).
        dependents: ``dependents[j]`` = players whose payoff depends on j's action (default:
            everybody) — only an optimisation, the result is the same.
        variants: {player v: (payoffs_v, security_v)} — also solve, for each v, the game in
            which v's own payoffs are replaced by these (everyone else's unchanged).
    Returns:
        the :class:`NashResult`; with ``variants``, (result, {v: result of v's game}).
    """
    cautious_first = _caution_order(caution_rank)
    order = list(range(n_players)) if order is None else [int(i) for i in order]
    if fixed is not None:
        order = [i for i in order if not fixed[i]]

    def run_from_start(trace: bool) -> _Run:
        return _Run(np.full(n_players, start_action, dtype=np.int64), np.ones(n_players, dtype=bool),
                    trace=[] if trace else None)

    def br_with(own: int, own_payoffs: PayoffFn) -> Callable[[int, np.ndarray], int]:
        return lambda i, prof: _best(list(own_payoffs(i, prof) if i == own else payoffs(i, prof)), cautious_first)

    def finish(run: _Run, converged: bool, sec: Callable[[int], Sequence[float]]) -> NashResult:
        if converged:
            return NashResult(run.profile.copy(), True, run.sweep)
        fallback = np.full(n_players, start_action, dtype=np.int64)
        for i in order:
            fallback[i] = _best(list(sec(i)), cautious_first)
        return NashResult(fallback, False, max_sweeps)

    base = run_from_start(trace=variants is not None)
    plain_br = lambda i, prof: _best(list(payoffs(i, prof)), cautious_first)  # noqa: E731
    base_converged = _iterate(base, order, plain_br, dependents, max_sweeps)
    result = finish(base, base_converged, security)
    if variants is None:
        return result

    per_sweep = max(len(order), 1)
    out: dict[int, NashResult] = {}
    for v, (payoffs_v, security_v) in variants.items():
        sec_v = lambda i, _v=v, _s=security_v: _s(i) if i == _v else security(i)  # noqa: E731
        run = run_from_start(trace=False)
        diverged = False
        for turn, (i, computed, action, changed_before) in enumerate(base.trace or []):
            if i == v and computed:
                a = _best(list(payoffs_v(v, run.profile)), cautious_first)
                if a != action:
                    # v's own game leaves the base run here: continue it on its own, asking
                    # everyone again (their dirty flags are not replayed; asking is exact).
                    run.changed = changed_before or a != run.profile[v]
                    run.profile[v] = a
                    run.dirty[:] = True
                    run.sweep, run.pos = turn // per_sweep + 1, turn % per_sweep + 1
                    converged = _iterate(run, order, br_with(v, payoffs_v), dependents, max_sweeps)
                    out[v] = finish(run, converged, sec_v)
                    diverged = True
                    break
            run.profile[i] = action
        if not diverged:
            run.sweep = base.sweep
            out[v] = finish(run, base_converged, sec_v)
    return result, out


def solve_tensor_game(payoff_tensor: np.ndarray, caution_rank: Sequence[int], **kwargs) -> NashResult:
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

    return solve_pure_nash(payoffs, security, n, caution_rank, **kwargs)  # type: ignore[return-value]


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
        penalty = None if penalty is None else np.asarray(penalty, dtype=float).reshape(-1, A, A)
        by_player = np.argsort(edges[:, 0], kind="stable")
        bounds = np.searchsorted(edges[by_player, 0], np.arange(n + 1))
        # Per player, plain Python lists: a best response touches a few dozen numbers, and at
        # that size list arithmetic beats numpy's per-call overhead several times over.
        self._nbrs: list[list[int]] = []
        self._risk: list[np.ndarray] = []                 # (deg, a_j, a_i)
        self._risk_rows: list[list[list[list[float]]]] = []
        self._pen_rows: list[list[list[list[float]] | None]] = []
        self._pen: list[np.ndarray | None] = []
        self.dependents: list[list[int]] = [[] for _ in range(n)]
        for i in range(n):
            sel = by_player[bounds[i]:bounds[i + 1]]
            nbrs = [int(j) for j in edges[sel, 1]]
            self._nbrs.append(nbrs)
            for j in nbrs:
                self.dependents[j].append(i)
            r = risk[sel].transpose(0, 2, 1)
            self._risk.append(r)
            self._risk_rows.append(r.tolist())
            pen = None if penalty is None else penalty[sel].transpose(0, 2, 1)
            has = [False] * len(sel) if pen is None else pen.any(axis=(1, 2)).tolist()
            self._pen.append(pen if any(has) else None)
            self._pen_rows.append([pen[k].tolist() if has[k] else None for k in range(len(sel))])
        self._base_rows = self.base.tolist()

    @property
    def n_players(self) -> int:
        return self.base.shape[0]

    def payoffs(self, i: int, profile: np.ndarray, base_i: Sequence[float] | None = None,
                weight_i: float | None = None) -> list[float]:
        """(A,) R_i for each own action, the neighbours fixed at ``profile``; ``base_i`` and
        ``weight_i`` replace player i's own terms when given."""
        base = self._base_rows[i] if base_i is None else list(base_i)
        w = float(self.weight[i]) if weight_i is None else float(weight_i)
        nbrs = self._nbrs[i]
        if not nbrs:
            return base
        rows, pens = self._risk_rows[i], self._pen_rows[i]
        worst = rows[0][profile[nbrs[0]]]
        cost = [0.0] * len(base)
        for k, j in enumerate(nbrs):
            aj = profile[j]
            if k:
                worst = [x if x >= y else y for x, y in zip(worst, rows[k][aj])]
            if pens[k] is not None:
                cost = [c + q for c, q in zip(cost, pens[k][aj])]
        return [b - w * r - c for b, r, c in zip(base, worst, cost)]

    def terms(self, i: int, profile: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A,) the pieces of :meth:`payoffs` besides ``base``: the worst risk over the neighbours
        and the summed penalties, the neighbours at ``profile`` (for recording decisions; the
        solver never calls it)."""
        A = self.base.shape[1]
        worst, cost = np.zeros(A), np.zeros(A)
        for k, j in enumerate(self._nbrs[i]):
            worst = np.maximum(worst, np.asarray(self._risk_rows[i][k][profile[j]]))
            pen = self._pen_rows[i][k]
            if pen is not None:
                cost = cost + np.asarray(pen[profile[j]])
        return worst, cost

    def security(self, i: int, base_i: Sequence[float] | None = None, weight_i: float | None = None) -> np.ndarray:
        """(A,) a lower bound of min over the others' actions of R_i (exact without penalties).

        The risk term is maximised over each neighbour's actions exactly; the penalties are
        maximised separately, which can only lower the bound.
        """
        base = self.base[i] if base_i is None else np.asarray(base_i, dtype=float)
        w = self.weight[i] if weight_i is None else weight_i
        if not self._nbrs[i]:
            return base
        out = base - w * self._risk[i].max(axis=(0, 1))
        pen = self._pen[i]
        if pen is not None:
            out = out - pen.max(axis=1).sum(axis=0)
        return out

    def solve(self, caution_rank: Sequence[int], order: Sequence[int] | None = None, start_action: int = 0,
              max_sweeps: int = 10, fixed: np.ndarray | None = None,
              variants: Mapping[int, tuple[Sequence[float], float]] | None = None,
              ) -> NashResult | tuple[NashResult, dict[int, NashResult]]:
        """:func:`solve_pure_nash` on this game; ``variants`` {v: (base row, weight)} also solves,
        for each v, the game with v's own terms replaced (others unchanged)."""
        fns = None
        if variants is not None:
            fns = {v: ((lambda i, prof, _b=b, _w=w: self.payoffs(i, prof, _b, _w)),
                       (lambda i, _b=b, _w=w: self.security(i, _b, _w)))
                   for v, (b, w) in variants.items()}
        return solve_pure_nash(self.payoffs, self.security, self.n_players, caution_rank, order=order,
                               start_action=start_action, max_sweeps=max_sweeps, fixed=fixed,
                               dependents=self.dependents, variants=fns)

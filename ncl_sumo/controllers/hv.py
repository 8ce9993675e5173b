"""Human-driven vehicles: the non-cooperative game of paper §III-C (SPEC §3).

Every frame (:meth:`HVController.decide`):

1. **Players.** Each vehicle is predicted along its path at constant speed for 3 s; two
   vehicles interact when their footprints come within 5 m of each other, or when one is the
   other's leader in the same lane. The players are the HVs to command plus every vehicle
   interacting with one of them; CAVs and other vehicles play with the normal θ, but their
   actual motion comes from elsewhere (the caller commands them).
2. **Rollouts.** Every player's six actions (Table 2) held over the horizon H = 1 s [D4] with
   path tracking [D3] (:mod:`ncl_sumo.models.kinematics`).
3. **Payoffs** R = θ·f (:mod:`ncl_sumo.models.features`): f_eff and f_comf depend on the own
   action only; f_safe comes from a (6 × 6) risk table per interacting pair, computed once, so
   a best-response sweep is O(edges) (:class:`ncl_sumo.models.nash.PairwiseGame`).
   Hard rules sit on top of θ·f as penalties far above any reward (when no action is clean,
   the least violating one still wins). They are not in the paper; each answers a failure
   the plain game shows in closed-loop runs:

   - *leader*: a follower is never planned into its leader — an action pair after which it
     could not stop behind the leader's rear (``s_leader − length``) with the brake action,
     even if the leader braked too, is penalised;
   - *no contact*: no action pair may bring two players' boxes (grown by 0.25 m) into more
     contact than they have now within the horizon. f_safe saturates at TTC < τ_min: once
     every action has risk 1, θ·f alone picks "accelerate", even into the other vehicle;
   - *detour bound*: a turn action may not take a vehicle more than 0.7 m off its path
     (it stays in its lane); without it, crowded junctions push HVs metres sideways;
   - *junction norm* (:mod:`ncl_sumo.models.hv_rules`): stop positions (wait at the entry
     for committed vehicles and claimants, committed vehicles in commitment order) that an
     HV must be able to keep with the brake action, also after the horizon. The 1 s game
     alone lets vehicles creep into the junction until they block each other for good. A
     CAV standing in the junction counts as standing aside; an HV queued right behind its
     leader does not claim the junction.
4. **Equilibrium** (Eq. 2) per connected group of players: iterated best response, players
   ordered by distance to their first conflict area, everyone starting at "maintain", at most
   10 sweeps, maximin otherwise (counted as ``nash_not_converged``, one per HV concerned).
   [D6]: an HV assumes everyone else has the normal θ and uses its own θ for itself, so an HV
   whose θ is not the normal one gets a game of its own (the same risk tables, one row of
   payoffs changed); all normal-θ HVs of a group share one game.
5. **Commands**: each HV's first frame of its equilibrium action. An HV whose path is used up
   (s ≥ path length) keeps going straight at its current speed (the loop releases it).

Others' v* stays the physical one (it only caps the "accelerate" rollout); only preferences
are assumed normal. Not tuned: the feature scales (SPEC §2) and H = 1 s are as specified; the
values of the rules above are geometric (lane and vehicle sizes), not fitted.

Known limit: all-conservative traffic (v* = 1.6 m/s) at 300 veh/h per lane exceeds what the
junction serves when conflicting streams take turns (about 10 s per crossing); queue heads
then wait 30 s and more at their stop lines, which the SPEC §7 metric counts as deadlocks.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterator

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ncl_sumo.config import BRAKE_MPS2, CONTACT_MARGIN_M, NORMAL
from ncl_sumo.geometry import Path
from ncl_sumo.models.features import (
    COMFORT,
    EFFICIENCY,
    SAFETY,
    FeatureParams,
    Footprints,
    box_contact_depth,
    comfort_feature,
    efficiency_feature,
    max_risk,
)
from ncl_sumo.models.hv_rules import (
    ENTRY,
    S_OUT,
    STREAM,
    RightOfWayParams,
    committed_rows,
    move_on_penalty,
    right_of_way,
    waiting_rows,
)
from ncl_sumo.models.kinematics import (
    ACTIONS,
    CAUTION_RANK,
    MAINTAIN,
    PathTable,
    Rollout,
    TrackingParams,
    find_leaders,
    interacting_pairs,
    rollout,
)
from ncl_sumo.models.nash import PairwiseGame
from ncl_sumo.world import Commands, Scenario, World

LEADER_PENALTY = 1e3  # per violation and per metre of it; far above |R| ≤ Σθ


@dataclass(frozen=True, eq=False)
class DecisionRecord:
    """One HV's decision in one frame as its game saw it (:func:`recording`; diagnosis and tests only).

    Per-action arrays are (A,) over Table 2's actions; ``payoff`` = θ·[f_eff, f_comf, f_safe] −
    ``rules`` − ``pair_penalty`` is what the HV chose from; ``rules`` are its own hard rules
    (``detour``: the detour and skew bounds, the rest the junction norm), ``pair_penalty`` the
    no-contact and leader rules (its own θ, the others at their
    equilibrium actions ``others_actions``). ``state`` is (x, y, yaw, speed, s, d) of the world the
    game decided on (speed clamped at v*); ``xy``/``yaw``/``speed`` (A, T[, 2]) the own rollouts,
    ``others_xy``/``others_yaw``/``others_speed`` (N, T[, 2]) the neighbours' rollouts of their
    equilibrium actions, ``others_size`` (N, 2) their (length, width).
    """

    time_s: float
    veh_id: str
    action: int
    equilibrium: int
    converged: bool
    theta: tuple[float, float, float]
    f_eff: np.ndarray
    f_comf: np.ndarray
    f_safe: np.ndarray
    rules: np.ndarray
    detour: np.ndarray
    pair_penalty: np.ndarray
    payoff: np.ndarray
    state: np.ndarray
    path_length_m: float
    vstar_mps: float
    xy: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    others: tuple[str, ...]
    others_actions: tuple[int, ...]
    others_xy: np.ndarray
    others_yaw: np.ndarray
    others_speed: np.ndarray
    others_size: np.ndarray


_recorders: list[Callable[[DecisionRecord], None]] = []


@contextmanager
def recording(sink: Callable[[DecisionRecord], None]) -> Iterator[None]:
    """Within the block every HVController hands each HV decision to ``sink`` as a
    :class:`DecisionRecord`. Recording only reads what the game computed anyway: runs are the
    same with and without it (tests/test_calibration_recovery.py checks trajectories.csv)."""
    _recorders.append(sink)
    try:
        yield
    finally:
        _recorders.remove(sink)


@dataclass(frozen=True)
class HVParams:
    """Settings of the HV game (SPEC §3).

    Attributes:
        horizon_s: evaluation horizon H with the action held [D4].
        interaction_distance_m / interaction_time_s / interaction_step_s: two vehicles
            interact when their predicted footprints come within this distance within this
            time, checked every ``interaction_step_s``.
        leader_lookahead_m: how far ahead a same-lane leader is looked for.
        leader_lateral_m: a vehicle counts as in the own lane within this offset (lane half-width).
        min_gap_m: standstill gap the follower keeps to its leader's rear.
        brake_mps2: deceleration both are assumed able to stop with (Table 2's brake).
        max_sweeps: iterated-best-response budget.
        nearest_first: sweep order of the best responses — nearest to its first conflict area
            first (SPEC §3). The first player answers the others' "maintain", so of two
            near-simultaneous arrivals the nearer one tends to yield; ``False`` reverses the
            order (then the nearer one tends to go first, like first-come-first-served).
        ttc_stride: f_safe looks at every ``ttc_stride``-th horizon sample (first and last
            always; the no-contact rule at all of them): the risk tables are the frame's
            biggest cost, and TTC changes little over 0.3 s.
        contact_margin_m: clearance the no-contact rule keeps between boxes: without it two
            vehicles pass corner to corner at a few centimetres. Below 3.2 − 1.8 m, so that
            vehicles side by side in adjacent lanes never count as touching.
        max_offset_m: a detour (turn action) may take a vehicle at most this far from its
            path (default 1.6 − 0.9 m: the car stays within its lane). Without it, in a
            crowded junction the contact rule sends HVs metres away sideways.
        max_skew_rad: nor may it leave the vehicle heading away from its path by more than
            this (a skewed standing car cannot start again without first widening its offset).
        keep_clear: HVs follow the junction norm of :mod:`ncl_sumo.models.hv_rules` (wait
            before the junction while a committed vehicle needs a shared area; the first
            committed goes first). The 1 s game alone lets vehicles creep into the junction
            until they block each other for good (gridlock in dense traffic).
        right_of_way: the norm's margins and commitment deceleration.
        assumed_theta: the θ an HV assumes for everybody else [D6].
        choice_temperature: how an HV picks its own action. 0 (default, the paper): its best
            response in the equilibrium (pure Nash). T > 0: a logit (quantal) response, action a
            with probability ∝ exp(R(a) / T) over the same six actions and payoffs R = θ·f − rules,
            the others at their equilibrium actions. That is the max-entropy choice model IRL
            assumes, with θ/T in place of θ: IRL on such drivers measures θ/T. The hard rules stay
            hard (their penalties are far above T). The paper's θ ≈ 2–8 against per-action
            differences of f_eff ≈ 0.01 make T = 1 almost a uniform choice; T ≈ 0.05–0.2 is noisy
            but still purposeful driving.
        choice_seed: seed of the logit draws (with the frame number: reproducible runs).
    """

    horizon_s: float = 1.0
    interaction_distance_m: float = 5.0
    interaction_time_s: float = 3.0
    interaction_step_s: float = 0.5
    leader_lookahead_m: float = 60.0
    leader_lateral_m: float = 1.6
    min_gap_m: float = 1.0
    brake_mps2: float = BRAKE_MPS2
    max_sweeps: int = 10
    nearest_first: bool = True
    ttc_stride: int = 3
    contact_margin_m: float = CONTACT_MARGIN_M
    max_offset_m: float = 0.7
    max_skew_rad: float = 0.15
    keep_clear: bool = True
    right_of_way: RightOfWayParams = field(default_factory=RightOfWayParams)
    assumed_theta: tuple[float, float, float] = NORMAL.theta
    choice_temperature: float = 0.0
    choice_seed: int = 0
    features: FeatureParams = field(default_factory=FeatureParams)
    tracking: TrackingParams = field(default_factory=TrackingParams)

    def __post_init__(self) -> None:
        for name in ("horizon_s", "interaction_time_s", "interaction_step_s", "leader_lookahead_m",
                     "leader_lateral_m", "brake_mps2"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"HVParams.{name} must be > 0, got {getattr(self, name)}")
        if min(self.interaction_distance_m, self.min_gap_m, self.contact_margin_m, self.max_offset_m) < 0.0:
            raise ValueError("HVParams: interaction_distance_m, min_gap_m, contact_margin_m and max_offset_m "
                             "must be >= 0")
        if self.ttc_stride < 1:
            raise ValueError(f"HVParams.ttc_stride must be >= 1, got {self.ttc_stride}")
        if self.max_sweeps < 1:
            raise ValueError(f"HVParams.max_sweeps must be >= 1, got {self.max_sweeps}")
        if not (self.choice_temperature >= 0.0 and np.isfinite(self.choice_temperature)):
            raise ValueError(f"HVParams.choice_temperature must be >= 0 and finite, got {self.choice_temperature}")
        if self.choice_seed < 0:
            raise ValueError(f"HVParams.choice_seed must be >= 0, got {self.choice_seed}")


def leader_penalty(follower: Rollout, leader: Rollout, leader_s0_m: np.ndarray, leader_front_on_follower_m: np.ndarray,
                   leader_length_m: np.ndarray, params: HVParams) -> np.ndarray:
    """(F, A, A) penalty[e][a_follower, a_leader]: 0 when the follower can still stop behind.

    Rollouts are (F, A, T) for F follower/leader pairs. At every sample the gap to the leader's
    rear must allow the follower to stop with ``brake_mps2`` even if the leader brakes too::

        gap ≥ min_gap + max(0, v_f·Δt + (v_f² − v_l²) / (2b))
    """
    gap = (leader_front_on_follower_m[:, None, None, None] + (leader.s_m[:, None] - leader_s0_m[:, None, None, None])
           - leader_length_m[:, None, None, None] - follower.s_m[:, :, None])       # (F, A_f, A_l, T)
    vf, vl = follower.speed_mps[:, :, None], leader.speed_mps[:, None]
    need = params.min_gap_m + np.maximum(vf * follower.dt_s + (vf * vf - vl * vl) / (2.0 * params.brake_mps2), 0.0)
    violation = (need - gap).max(axis=-1)
    return np.where(violation > 0.0, LEADER_PENALTY * (1.0 + violation), 0.0)


def off_path_penalty(d_m: np.ndarray, d_now_m: np.ndarray, max_offset_m: float) -> np.ndarray:
    """(P, A) penalty for turn actions (deliberate detours) that take a vehicle farther than
    ``max_offset_m`` from its path than it already is; rollout offsets ``d_m`` (P, A, T),
    current offsets (P,). Actions without a yaw rate of their own only track the path and
    are never penalised (a vehicle pushed off its path must stay free to move on)."""
    limit = np.maximum(max_offset_m, np.abs(d_now_m))[:, None]
    excess = np.abs(d_m).max(axis=-1) - limit
    turning = ACTIONS[:, 1] != 0.0
    return np.where((excess > 1e-9) & turning[None], LEADER_PENALTY * (1.0 + excess), 0.0)


def skew_penalty(table: PathTable, pidx: np.ndarray, ro: Rollout, max_skew_rad: float) -> np.ndarray:
    """(P, A) penalty for turn actions that end heading away from the path (same side as
    the offset) by more than ``max_skew_rad``. A car left skewed away from its path, once
    stopped, cannot turn back on the spot, and every start first widens the offset: the
    comfort term then outweighs the efficiency gain and it never moves again."""
    _, _, h, _ = table.frame(pidx[:, None], ro.s_m[:, :, -1])
    psi = np.remainder(ro.yaw_rad[:, :, -1] - h + np.pi, 2.0 * np.pi) - np.pi
    away = np.where(psi * ro.d_m[:, :, -1] > 0.0, np.abs(psi), 0.0) - max_skew_rad
    turning = ACTIONS[:, 1] != 0.0
    return np.where((away > 0.0) & turning[None], LEADER_PENALTY * (1.0 + away), 0.0)


def _take(r: Rollout, idx: np.ndarray) -> Rollout:
    return Rollout(r.x_m[idx], r.y_m[idx], r.speed_mps[idx], r.yaw_rad[idx], r.s_m[idx], r.d_m[idx],
                   r.accel_mps2[idx], r.dt_s)


class HVController:
    """The Controller of SPEC §3 for HVs: ``decide(world, mask) → Commands`` (module docstring)."""

    def __init__(self, scenario: Scenario | None, params: HVParams = HVParams()) -> None:
        self.scenario = scenario
        self.params = params
        self._table: PathTable | None = None
        self._conflicts: dict[str, np.ndarray] = {}
        self._codes: dict[object, int] = {}
        self._commit_s: dict[tuple[str, int], float] = {}  # (vehicle, stream code) → when it committed
        self._claim_at_commit: dict[tuple[str, int], float] = {}  # (vehicle, stream code) → overdue when it committed [s]
        self._waited_s: dict[tuple[str, int], float] = {}  # (vehicle, stream code) → time waited at the entry
        # The norm's claims of the last frame (vehicle ids, overdue per conflict row); read through
        # claims_s() by the NCL game's HV-claim rule (hv_claim_s), so kept as computed, not as a dict.
        self._claims: tuple[list[str], np.ndarray, np.ndarray] = ([], np.zeros(0, dtype=int), np.zeros(0))
        # The norm's entry waits of the last frame: (waiter, other) index pairs (see waits_for()).
        self._waits: np.ndarray = np.zeros((0, 2), dtype=int)

    # --- per-vehicle data -------------------------------------------------------------
    def _path_table(self, paths: list[Path]) -> tuple[PathTable, np.ndarray]:
        table = self._table
        if table is None or any(id(p) not in table._index for p in paths):
            unique = list({id(p): p for p in paths}.values())
            table = self._table = PathTable(unique)
        return table, np.array([table.index_of(p) for p in paths], dtype=np.int64)

    def _conflict_intervals(self, world: World, i: int) -> np.ndarray:
        """(k, 4) [s_in, s_out, area code, stream code] of the conflict areas on vehicle i's
        path, s in the vehicle's own path; codes identify (junction, area) and the stream."""
        info = world.info[i]
        cached = self._conflicts.get(info.veh_id)
        if cached is None:
            rows = []
            if self.scenario is not None:
                for stream_id, offset in info.streams:
                    junction_id = stream_id.split(":", 1)[0]
                    try:
                        junction = self.scenario.junction(junction_id)
                    except KeyError:
                        continue
                    st = self._codes.setdefault(stream_id, len(self._codes))
                    entry = junction.stream(stream_id).junction_in_s_m + offset
                    for c in junction.conflicts_of(stream_id):
                        a, b = c.interval(stream_id)
                        area = self._codes.setdefault((junction_id, c.area_id), len(self._codes))
                        rows.append((a + offset, b + offset, area, st, entry))
            cached = np.array(rows, dtype=float).reshape(-1, 5)
            if len(self._conflicts) > 4096:  # vehicles come and go over a run
                self._conflicts.clear()
            self._conflicts[info.veh_id] = cached
        return cached

    def claims_s(self) -> dict[str, float]:
        """The norm's claims of the last frame, per vehicle id: how long past its patience it has
        waited at its entry [s] (< 0: no claim; the largest over its conflict rows)."""
        ids, owner, overdue = self._claims
        out: dict[str, float] = {}
        for o, c in zip(owner.tolist(), overdue.tolist()):
            out[ids[o]] = max(out.get(ids[o], -np.inf), c)
        return out

    def waits_for(self) -> dict[str, frozenset[str]]:
        """The norm's entry waits of the last frame: vehicle id → the ids of the vehicles it
        holds that vehicle at its junction entry for (committed ones, longer claimants)."""
        ids = self._claims[0]
        out: dict[str, set[str]] = {}
        for a, b in self._waits.tolist():
            out.setdefault(ids[a], set()).add(ids[b])
        return {k: frozenset(v) for k, v in out.items()}

    def _rows(self, world: World) -> tuple[np.ndarray, np.ndarray]:
        """Every vehicle's conflict rows stacked: (owner (R,), rows (R, 5)), R = 0 when none."""
        iv = [self._conflict_intervals(world, i) for i in range(world.n)]
        owner = np.repeat(np.arange(world.n), [len(x) for x in iv])
        return owner, (np.concatenate(iv) if iv else np.zeros((0, 5)))

    def conflict_distance(self, world: World, i: int) -> float:
        """Distance from vehicle i's front to its first conflict area not yet cleared [m] (∞: none)."""
        iv = self._conflict_intervals(world, i)
        s = world.s_m[i]
        ahead = iv[iv[:, 1] > s - world.info[i].length_m]
        return float(max(ahead[:, 0].min() - s, 0.0)) if len(ahead) else float("inf")

    def _commitments(self, time_s: float, keys: list[tuple[str, int]], committed: np.ndarray,
                     patience: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """When each (vehicle, stream) row committed, and how overdue its claim was then (NaN: not committed).
        A commitment lasts (a vehicle pushed back before the entry stays committed)."""
        since = self._commit_s
        for key, c, pat in zip(keys, committed, patience):
            if c and key not in since:
                since[key] = time_s
                # the claim it committed with (its wait is reset below, once committed)
                self._claim_at_commit[key] = self._waited_s.get(key, 0.0) - pat
        commit_time = np.array([since.get(key, np.nan) for key in keys])
        claim_at_commit = np.array([self._claim_at_commit.get(key, np.nan) for key in keys])
        if len(since) > 4096:
            live = set(keys)
            for key in [k for k in since if k not in live]:
                del since[key]
                self._claim_at_commit.pop(key, None)
        return commit_time, claim_at_commit

    def _overdue(self, world: World, keys: list[tuple[str, int]], rows: np.ndarray, owner: np.ndarray,
                 committed: np.ndarray, patience: np.ndarray, speed: np.ndarray, length: np.ndarray,
                 leader: np.ndarray, lead_s: np.ndarray) -> np.ndarray:
        """How long past its patience each row has waited at its entry [s] (< 0: not yet)."""
        rw = self.params.right_of_way
        # Waiting time at each entry; kept while the vehicle creeps, reset once it has committed.
        waiting = waiting_rows(world.s_m, speed, rows, owner, rw) & ~committed
        near = (rows[:, ENTRY] - world.s_m[owner] <= rw.waiting_zone_m) & ~committed
        waited = self._waited_s
        dt = self.params.tracking.dt_s
        for key, w, keep in set(zip(keys, waiting, near)):
            waited[key] = waited.get(key, 0.0) + dt if w else (waited.get(key, 0.0) if keep else 0.0)
        overdue = np.array([waited[key] for key in keys]) - patience
        # A vehicle queued right behind its leader waits for the leader, not for the junction:
        # its claim would hold the others while it cannot go itself (e.g. behind a vehicle of
        # the same lane turning the other way, waiting for them).
        gap = np.where(leader >= 0, lead_s - length[np.maximum(leader, 0)] - world.s_m, np.inf)
        queued = gap < self.params.min_gap_m + rw.waiting_zone_m
        overdue[queued[owner]] = np.minimum(overdue[queued[owner]], -1.0)
        if len(waited) > 4096:
            live = set(keys)
            for key in [k for k in waited if k not in live]:
                del waited[key]
        return overdue

    def _right_of_way(self, world: World, local: np.ndarray, ro: Rollout, length: np.ndarray,
                      speed: np.ndarray, leader: np.ndarray, lead_s: np.ndarray) -> np.ndarray:
        """(P, A) penalty for passing, within the horizon or while braking (``brake_mps2``) after
        it, the stop position the junction norm gives each player (:mod:`ncl_sumo.models.hv_rules`)."""
        penalty = np.zeros(ro.s_m.shape[:2])
        owner, rows = self._rows(world)
        if not len(rows):
            self._commit_s.clear()
            self._claim_at_commit.clear()
            self._claims = ([], np.zeros(0, dtype=int), np.zeros(0))
            self._waits = np.zeros((0, 2), dtype=int)
            return penalty
        committed = committed_rows(world.s_m, speed, rows, owner, self.params.right_of_way)
        keys = [(world.ids[o], int(st)) for o, st in zip(owner, rows[:, STREAM])]
        rw = self.params.right_of_way
        safety_normal = self.params.assumed_theta[SAFETY]
        patience = np.array([rw.patience_s * world.info[o].driver.theta[SAFETY] / safety_normal for o in owner])
        commit_time, claim_at_commit = self._commitments(world.time_s, keys, committed, patience)
        overdue = self._overdue(world, keys, rows, owner, committed, patience, speed, length, leader, lead_s)
        self._claims = (list(world.ids), owner, overdue)
        vstar = np.array([inf.driver.vstar_mps for inf in world.info])
        is_cav = np.array([inf.is_cav for inf in world.info])
        aside = is_cav & (speed < rw.waiting_speed_mps)
        stop, self._waits = right_of_way(world.s_m, speed, length, rows, owner, commit_time, overdue, rw, vstar, aside,
                                         world.time_s, claim_at_commit, ~is_cav)
        k = np.flatnonzero((local >= 0) & np.isfinite(stop))
        if len(k):
            # The stop must stay reachable with the brake after the horizon too: judged on the
            # horizon end alone, a fast car accelerates to where it can no longer stop in time
            # and overshoots its stop line into the junction (and into others' way).
            reach = ro.s_m[local[k]] + ro.speed_mps[local[k]] ** 2 / (2.0 * self.params.brake_mps2)
            over = reach.max(axis=-1) - stop[k, None]
            penalty[local[k]] += np.where(over > 0.0, LEADER_PENALTY * (1.0 + over), 0.0)
        k = np.flatnonzero((local >= 0) & ~is_cav)  # CAVs follow their own planner
        end_speed = np.zeros((world.n, ro.speed_mps.shape[1]))
        end_speed[k] = ro.speed_mps[local[k], :, -1]
        penalty[local[k]] += move_on_penalty(world.s_m, length, rows, owner, stop, end_speed, rw)[k]
        return penalty

    # --- the frame ----------------------------------------------------------------------
    def decide(self, world: World, mask: np.ndarray) -> Commands:
        mask = np.asarray(mask, dtype=bool)
        if world.n == 0 or not mask.any():
            return Commands.empty()
        p = self.params
        table, pidx = self._path_table([inf.path for inf in world.info])
        length = np.array([inf.length_m for inf in world.info])
        width = np.array([inf.width_m for inf in world.info])
        vstar = np.array([inf.driver.vstar_mps for inf in world.info])
        speed = np.minimum(world.speed_mps, vstar)
        done = world.s_m >= table.length_m[pidx]
        deciders = mask & ~done

        # 1. Who plays.
        pl, und, followers, leader, lead_s = self._players(world, table, pidx, speed, length, width, deciders)
        local = np.full(world.n, -1)
        local[pl] = np.arange(len(pl))
        choice = np.full(len(pl), MAINTAIN)
        not_converged = 0
        if len(pl):
            # 2. Rollouts of every player's six actions.
            ro = rollout(table, pidx[pl], world.x_m[pl], world.y_m[pl], speed[pl], world.yaw_rad[pl],
                         world.s_m[pl], world.d_m[pl], vstar[pl], ACTIONS, p.horizon_s, p.tracking)
            # 3. Payoff pieces: own-action features, pairwise risk tables, hard rules.
            # f_eff without its clamp at the destination (a per-player constant shift, so the same
            # best responses): clamped, every action that reaches the path end within the
            # horizon ties, the tie goes to "brake" and the HV stalls just before its end.
            path_len = table.length_m[pidx[pl], None]
            scale = p.features.efficiency_scale_m or path_len
            f_eff = efficiency_feature(ro.s_m[:, :, -1], path_len + vstar[pl, None] * p.horizon_s + 1.0, scale)
            f_comf = comfort_feature(ro.d_m, p.features)
            edges, risk, penalty = self._pair_tables(world, ro, und, local, followers, leader, lead_s,
                                                     length, width, pl)
            rules = detour = off_path_penalty(ro.d_m, world.d_m[pl], p.max_offset_m) + self._skew_penalty(table, pidx[pl], ro)
            if p.keep_clear:
                rules = rules + self._right_of_way(world, local, ro, length, speed, leader, lead_s)
            theta_n = np.asarray(p.assumed_theta, dtype=float)
            own = lambda th: th[EFFICIENCY] * f_eff + th[COMFORT] * f_comf - rules  # noqa: E731
            game = PairwiseGame(own(theta_n), np.full(len(pl), theta_n[SAFETY]), edges, risk, penalty)
            # 4. Equilibria: [D6] variants for HVs whose θ is not the assumed one.
            variants = {}
            for k in np.flatnonzero(deciders[pl]):
                th = world.info[pl[k]].driver.theta
                if tuple(th) != tuple(p.assumed_theta):
                    th = np.asarray(th, dtype=float)
                    variants[int(k)] = (own(th)[k], float(th[SAFETY]))
            dist = np.array([self.conflict_distance(world, int(k)) for k in pl])
            uniform = None
            if p.choice_temperature > 0.0:  # one draw per vehicle and frame (reproducible)
                frame = int(round(world.time_s / p.tracking.dt_s))
                uniform = np.random.default_rng([p.choice_seed, frame]).random(world.n)[pl]
            profiles: dict[int, tuple[np.ndarray, bool]] | None = {} if _recorders else None
            not_converged = self._equilibria(game, und, deciders[pl], done[pl], dist, variants, choice, uniform,
                                             profiles)
            if profiles:
                self._record(world, pl, ro, game, und, variants, profiles, choice, (f_eff, f_comf, rules, detour),
                             length, width)

        # 5. Commands: the first frame of each HV's chosen action; used-up paths go straight.
        idx = np.flatnonzero(mask)
        dt = p.tracking.dt_s
        v = world.speed_mps[idx]
        cmd = [world.x_m[idx] + v * np.cos(world.yaw_rad[idx]) * dt, world.y_m[idx] + v * np.sin(world.yaw_rad[idx]) * dt,
               world.yaw_rad[idx].copy(), v.copy(), np.zeros(len(idx)), world.s_m[idx] + v * dt, world.d_m[idx].copy()]
        go = ~done[idx]
        if go.any():
            k = local[idx[go]]
            a = choice[k]
            for arr, src in zip(cmd, (ro.x_m, ro.y_m, ro.yaw_rad, ro.speed_mps, ro.accel_mps2, ro.s_m, ro.d_m)):
                arr[go] = src[k, a, 0]
        events = {"nash_not_converged": not_converged} if not_converged else {}
        return Commands([world.ids[i] for i in idx], *cmd, np.full(len(idx), -1, dtype=int), events)

    def _skew_penalty(self, table: PathTable, pidx: np.ndarray, ro: Rollout) -> np.ndarray:
        return skew_penalty(table, pidx, ro, self.params.max_skew_rad)

    def _players(self, world: World, table: PathTable, pidx: np.ndarray, speed: np.ndarray, length: np.ndarray,
                 width: np.ndarray, deciders: np.ndarray) -> tuple[np.ndarray, ...]:
        """Players (world indices), undirected player edges (local indices), followers (world
        indices of players whose leader is a player), and everyone's leader / leader s."""
        p = self.params
        times = np.arange(0.0, p.interaction_time_s + 1e-9, p.interaction_step_s)
        px, py, pyaw = table.to_cartesian(pidx[:, None], world.s_m[:, None] + speed[:, None] * times,
                                          world.d_m[:, None])
        pi, pj = interacting_pairs(px, py, pyaw, length, width, p.interaction_distance_m)
        leader, lead_s = find_leaders(table, pidx, world.x_m, world.y_m, world.yaw_rad, world.s_m,
                                      p.leader_lookahead_m, p.leader_lateral_m)
        players = deciders.copy()
        players[pj[deciders[pi]]] = True
        players[pi[deciders[pj]]] = True
        players[leader[deciders & (leader >= 0)]] = True
        pl = np.flatnonzero(players)
        local = np.full(world.n, -1)
        local[pl] = np.arange(len(pl))
        followers = np.flatnonzero(players & (leader >= 0))
        followers = followers[players[leader[followers]]]
        ei = np.concatenate([pi, followers])
        ej = np.concatenate([pj, leader[followers]])
        keep = players[ei] & players[ej]
        pairs = np.sort(np.stack([local[ei[keep]], local[ej[keep]]], axis=1), axis=1)
        und = np.unique(pairs, axis=0) if len(pairs) else np.zeros((0, 2), dtype=np.int64)
        return pl, und, followers, leader, lead_s

    def _pair_tables(self, world: World, ro: Rollout, und: np.ndarray, local: np.ndarray, followers: np.ndarray,
                     leader: np.ndarray, lead_s: np.ndarray, length: np.ndarray, width: np.ndarray,
                     pl: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Directed edges (both ways of each pair) with their (A, A) risk and penalty tables."""
        u, v = und[:, 0], und[:, 1]
        risk, depth = self._pair_risk(ro, u, v, length[pl], width[pl])
        edges = np.concatenate([und, und[:, ::-1]])
        risk_dir = np.concatenate([risk, risk.transpose(0, 2, 1)])
        # Only contact beyond the present one counts: a pair already within the margin of each
        # other must still be free to move apart.
        gu, gv = pl[u], pl[v]
        now = lambda g: (world.x_m[g, None], world.y_m[g, None], world.yaw_rad[g, None], world.speed_mps[g, None])  # noqa: E731
        depth_now = box_contact_depth(Footprints(*now(gu), length[gu, None], width[gu, None]),
                                      Footprints(*now(gv), length[gv, None], width[gv, None]),
                                      self.params.contact_margin_m)[:, 0, None, None]
        worse = depth - depth_now
        hit = np.flatnonzero((worse > 1e-9).any(axis=(1, 2)))  # pairs the margin penalises at all
        k = hit[self._waiting_for_committed(world, gu[hit], gv[hit])] if hit.size else hit
        if k.size:
            # A committed vehicle passing one that waits for it at its entry keeps real
            # clearance, not the margin: the margin held a right turn whose rear swings past the
            # car waiting beside it on the next lane, which waited for the turn for good (skewed
            # net, ROP 0.6, seed 2: nine vehicles deadlocked behind the two).
            _, depth0 = self._pair_risk(ro, u[k], v[k], length[pl], width[pl], margin_m=0.0)
            depth0_now = box_contact_depth(Footprints(*now(gu[k]), length[gu[k], None], width[gu[k], None]),
                                           Footprints(*now(gv[k]), length[gv[k], None], width[gv[k], None]),
                                           0.0)[:, 0, None, None]
            worse[k] = depth0 - depth0_now
        contact = np.where(worse > 1e-9, LEADER_PENALTY * (1.0 + worse), 0.0)
        penalty = np.concatenate([contact, contact.transpose(0, 2, 1)])
        if len(followers):
            fl, ll = local[followers], local[leader[followers]]
            pen = leader_penalty(_take(ro, fl), _take(ro, ll), world.s_m[leader[followers]], lead_s[followers],
                                 length[leader[followers]], self.params)
            row = {(int(x), int(y)): k for k, (x, y) in enumerate(edges)}
            penalty[[row[(int(x), int(y))] for x, y in zip(fl, ll)]] += pen
        return edges, risk_dir, penalty

    def _equilibria(self, game: PairwiseGame, und: np.ndarray, deciding: np.ndarray, fixed: np.ndarray,
                    dist: np.ndarray, variants: dict[int, tuple[np.ndarray, float]], choice: np.ndarray,
                    uniform: np.ndarray | None = None,
                    profiles: dict[int, tuple[np.ndarray, bool]] | None = None) -> int:
        """Solve each connected group of players; write the HVs' actions into ``choice``: their
        equilibrium actions, or with ``uniform`` (one draw per player) their logit responses to
        the others' equilibrium actions. Returns how many HVs fell back to maximin
        (``nash_not_converged``). ``profiles`` (recording): each HV's equilibrium profile and
        whether it converged."""
        n = game.n_players
        graph = coo_matrix((np.ones(len(und)), (und[:, 0], und[:, 1])), shape=(n, n))
        n_comp, comp = connected_components(graph, directed=False)
        not_converged = 0
        for members in np.split(np.argsort(comp, kind="stable"), np.cumsum(np.bincount(comp, minlength=n_comp))[:-1]):
            hv = members[deciding[members]]
            if len(hv) == 0:
                continue
            key = dist[members] if self.params.nearest_first else -dist[members]
            order = members[np.lexsort((members, key))]
            own = {int(k): variants[int(k)] for k in hv if int(k) in variants}
            res, own_res = game.solve(CAUTION_RANK, order=order, max_sweeps=self.params.max_sweeps, fixed=fixed,
                                      variants=own)
            for k in hv:
                r = own_res.get(int(k), res)
                choice[k] = r.actions[k] if uniform is None else \
                    self._logit_choice(game, int(k), r.actions, variants.get(int(k)), float(uniform[k]))
                not_converged += 0 if r.converged else 1
                if profiles is not None:
                    profiles[int(k)] = (r.actions, bool(r.converged))
        return not_converged

    def _record(self, world: World, pl: np.ndarray, ro: Rollout, game: PairwiseGame, und: np.ndarray,
                variants: dict[int, tuple[np.ndarray, float]], profiles: dict[int, tuple[np.ndarray, bool]],
                choice: np.ndarray, own_terms: tuple[np.ndarray, ...], length: np.ndarray,
                width: np.ndarray) -> None:
        """Hand every deciding HV's decision to the recorders (:func:`recording`); reads only."""
        f_eff, f_comf, rules, detour = own_terms
        nbrs = {int(k): np.r_[und[und[:, 0] == k, 1], und[und[:, 1] == k, 0]] for k in profiles}
        for k, (profile, converged) in profiles.items():
            g = int(pl[k])
            th = np.asarray(world.info[g].driver.theta, dtype=float)
            base, weight = variants.get(k, (None, None))
            payoff = np.asarray(game.payoffs(k, profile, base, weight), dtype=float)
            worst, pen = game.terms(k, profile)
            js = np.sort(nbrs[k])
            acts = profile[js]
            rec = DecisionRecord(
                float(world.time_s), world.ids[g], int(choice[k]), int(profile[k]), converged,
                (float(th[0]), float(th[1]), float(th[2])), f_eff[k].copy(), f_comf[k].copy(), -worst,
                rules[k].copy(), detour[k].copy(), pen, payoff,
                np.array([world.x_m[g], world.y_m[g], world.yaw_rad[g],
                          min(world.speed_mps[g], world.info[g].driver.vstar_mps), world.s_m[g], world.d_m[g]]),
                float(world.info[g].path.length_m), float(world.info[g].driver.vstar_mps),
                np.stack([ro.x_m[k], ro.y_m[k]], axis=-1), ro.yaw_rad[k].copy(), ro.speed_mps[k].copy(),
                tuple(world.ids[int(pl[j])] for j in js), tuple(int(a) for a in acts),
                np.stack([ro.x_m[js, acts], ro.y_m[js, acts]], axis=-1), ro.yaw_rad[js, acts], ro.speed_mps[js, acts],
                np.column_stack([length[pl[js]], width[pl[js]]]))
            for sink in _recorders:
                sink(rec)

    def _logit_choice(self, game: PairwiseGame, k: int, profile: np.ndarray,
                      variant: tuple[np.ndarray, float] | None, u: float) -> int:
        """Player k's logit response (``choice_temperature`` > 0): P(a) ∝ exp(R(a) / T), R its
        payoffs (its own θ, [D6]) with the others at their equilibrium actions ``profile``;
        ``u`` the uniform draw."""
        base, weight = variant if variant is not None else (None, None)
        r = np.asarray(game.payoffs(k, profile, base, weight), dtype=float) / self.params.choice_temperature
        cdf = np.cumsum(np.exp(r - r.max()))
        return min(int(np.searchsorted(cdf / cdf[-1], u, side="right")), len(cdf) - 1)

    def _waiting_for_committed(self, world: World, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(E,) bool per pair (world indices a, b): one of the two is committed to a junction
        (:func:`~ncl_sumo.models.hv_rules.committed_rows`, its rear not past the area) and the
        other stands waiting at an entry of it, uncommitted (:func:`waiting_rows`)."""
        if not self.params.keep_clear or len(a) == 0:
            return np.zeros(len(a), dtype=bool)
        rw, n = self.params.right_of_way, world.n
        owner, rows = self._rows(world)
        if not len(rows):
            return np.zeros(len(a), dtype=bool)
        speed = np.maximum(world.speed_mps, 0.0)
        rear = world.s_m[owner] - np.array([inf.length_m for inf in world.info])[owner]
        committed = np.bincount(owner, committed_rows(world.s_m, speed, rows, owner, rw) & (rear < rows[:, S_OUT]),
                                minlength=n) > 0
        waiting = (np.bincount(owner, waiting_rows(world.s_m, speed, rows, owner, rw), minlength=n) > 0) & ~committed
        return (committed[a] & waiting[b]) | (committed[b] & waiting[a])

    def _pair_risk(self, ro: Rollout, u: np.ndarray, v: np.ndarray, length: np.ndarray,
                   width: np.ndarray, margin_m: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(E, A, A) tables for each player pair (u, v): risk = max over the horizon samples of
        min(τ_min/TTC, 1) (every ``ttc_stride``-th sample), and the deepest overlap of the
        boxes grown by the contact margin over all horizon samples [m]."""
        if len(u) == 0:
            empty = np.zeros((0, len(ACTIONS), len(ACTIONS)))
            return empty, empty
        T = ro.n_steps
        ks = np.unique(np.r_[0:T:self.params.ttc_stride, T - 1])  # first and last sample always in
        sz = lambda arr, idx: arr[idx][:, None, None, None]  # noqa: E731

        def pair(k: np.ndarray) -> tuple[Footprints, Footprints]:
            pick = lambda arr, idx: arr[idx][:, :, k]  # noqa: E731
            fa = Footprints(pick(ro.x_m, u)[:, :, None], pick(ro.y_m, u)[:, :, None], pick(ro.yaw_rad, u)[:, :, None],
                            pick(ro.speed_mps, u)[:, :, None], sz(length, u), sz(width, u))
            fb = Footprints(pick(ro.x_m, v)[:, None], pick(ro.y_m, v)[:, None], pick(ro.yaw_rad, v)[:, None],
                            pick(ro.speed_mps, v)[:, None], sz(length, v), sz(width, v))
            return fa, fb

        margin = self.params.contact_margin_m if margin_m is None else margin_m
        depth = box_contact_depth(*pair(np.arange(T)), margin).max(axis=-1)
        return max_risk(*pair(ks), self.params.features), depth

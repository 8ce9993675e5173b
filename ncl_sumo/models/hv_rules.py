"""Right of way inside an unsignalized junction: the HVs' social norm on top of the game.

The 1 s game of paper §III-C alone lets drivers creep into a junction until they block each
other for good (closed-loop SUMO runs at 300 veh/h per lane gridlock within a minute). Real
drivers follow a simple norm, which these functions turn into stop positions (the HV
controller penalises rollouts that pass them, so the Nash solver still picks the actions):

- **commitment**: a vehicle is *committed* to a junction once its front is past the junction
  entry or it can no longer stop before it with a comfortable deceleration (``v²/2b``).
  Until then its conflict areas there are all "needed"; afterwards until its rear clears them;
- **wait before the junction, not in it**: an uncommitted vehicle does not enter the junction
  while a committed vehicle of another stream still needs a conflict area they share; it
  waits with its front ``entry_margin_m`` before the entry (the stop line), so it blocks
  nobody's way through;
- **the first committed goes first**: a committed vehicle waits ``keep_clear_margin_m``
  before a shared conflict area that a vehicle committed earlier still needs, or that a
  vehicle of another stream occupies now — unless it already occupies an area that vehicle
  still needs (waiting would then lock both; the game and the no-contact rule resolve it).

- **patience**: a vehicle that has waited at the entry for longer than its patience *claims*
  the junction: uncommitted vehicles of other streams sharing an area with it wait at their
  entries too (of two claimants, the one over its patience for longer goes first). Without
  it, a continuous major flow (vehicles too close to stop are committed) starves the minor
  one for good. Patience scales with the driver's safety weight (aggressive drivers lose it
  sooner). A claim does not hold a vehicle that would clear every area it shares with the
  claimant (starting now, plus ``gap_margin_s``) before the claimant can reach them once the
  committed vehicles it is itself waiting for have released theirs: gap acceptance. Without it, with slow drivers a claimant
  stuck behind a crossing vehicle also stops the compatible streams, the junction serves one
  vehicle at a time and the queue heads wait beyond 30 s. A vehicle that committed as the
  longer claimant counts among those the claimant waits for (it went by the claims' order, not
  through the gap). And a claimant does not wait at its entry for a moving committed vehicle
  that will have cleared their shared area before the claimant can reach it: it starts behind
  it (the first-committed rule still stops it before the area if it has not cleared). With
  both, all-HV runs at 300 veh/h (``tools/hv_check.py``, seeds 0–9) went from 24 to 0
  deadlocks with conservative drivers and from 13 to 5 with the XXJH mix, and the junction
  crossed 9.6 instead of 6.3 (conservative) and 10.4 instead of 8.7 (XXJH) cars per minute.
- **clear the junction**: a vehicle inside the junction whose way the norm leaves free does
  not stand there: actions that would leave it standing are penalised (``move_on_penalty``)
  while another action keeps it moving. The game alone does not get it going again: over its
  1 s horizon starting from rest gains a driver almost nothing in efficiency (0.01 of f_eff),
  while the TTC of f_safe, extrapolated straight along the heading, sees a turning car head
  for whatever stands beside its curve (skewed net, ROP 0.6, seed 2: an HV turning right stood
  in the junction from t = 64 s to the end, 1.07 m clear of a car waiting at its line, its
  "accelerate" 1.6 below "maintain"; everybody around it locked). The no-contact and leader
  rules still stop it where moving would touch someone.
- **vehicles outside the norm**: a CAV follows its own planner, which may stop it inside the
  junction to let the HVs waiting at their entries go first. A committed vehicle that stands
  aside like that (the caller says which) does not go first, where it does not occupy the
  area yet, for a vehicle that has waited beyond its patience; the game, with its no-contact
  rule, then lets the two sort it out.

Waiting thus only ever points from an uncommitted vehicle to a committed one or to a longer
claimant, or from a later committed vehicle to an earlier one, so the rules themselves cannot
form a waiting cycle. Which of two uncommitted vehicles enters first is otherwise left to the
game (the sweep order, the drivers' θ). The norm is not in the paper; SPEC [D1]'s yield-to-the-right is what SUMO's
own drivers do, the game decides it for ours.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, DECEL_MPS2

# Columns of the conflict rows: one row per (vehicle, conflict area on its path).
S_IN, S_OUT, AREA, STREAM, ENTRY = range(5)


@dataclass(frozen=True)
class RightOfWayParams:
    """Attributes:
        commit_decel_mps2: a vehicle that cannot stop before the junction entry with this
            deceleration is committed (Table 2's "decelerate").
        entry_margin_m: an uncommitted vehicle that must wait stops its front this far
            before the junction entry.
        keep_clear_margin_m: a committed vehicle that must wait stops this far before the
            conflict area (areas are swept at exactly the vehicle width).
        patience_s: how long a driver with the normal θ waits at the entry before claiming
            the junction; others' patience is this × θ_safety / θ_safety(normal).
        waiting_zone_m / waiting_speed_mps: a vehicle waits while its front is within this
            distance before the entry and it is slower than this.
        gap_margin_s: a claim does not hold a vehicle that clears the shared areas this long
            before the claimant can reach them (module docstring: gap acceptance).
        start_accel_mps2: the acceleration that vehicle is assumed to start with (Table 2's
            "accelerate").
        move_on_penalty: payoff penalty on the actions that leave a vehicle standing inside
            the junction (slower than ``waiting_speed_mps`` at the horizon's end) while the norm
            leaves its way free and an action would keep it moving (module docstring: clear the
            junction); 0: off. In payoff units: moving on wins while its extra safety cost is
            below it, for the normal θ_safety = 5.7 while the TTC (f_safe) stays above about
            1.1 s — a mild collision course such as a turning car's straight extrapolation
            towards a car beside its curve, not a real one. The hard rules' horizon is 1 s: a
            penalty above every feature difference (tried: 100) pushed an HV starting on a
            tight curve into a car standing beside it, which f_safe alone had kept it from.
    """

    commit_decel_mps2: float = DECEL_MPS2
    entry_margin_m: float = 0.5
    keep_clear_margin_m: float = 1.0
    patience_s: float = 4.0
    waiting_zone_m: float = 3.0
    waiting_speed_mps: float = 0.5
    gap_margin_s: float = 0.5
    start_accel_mps2: float = ACCEL_MPS2
    move_on_penalty: float = 2.5

    def __post_init__(self) -> None:
        if not self.commit_decel_mps2 > 0.0:
            raise ValueError(f"RightOfWayParams.commit_decel_mps2 must be > 0, got {self.commit_decel_mps2}")
        if min(self.entry_margin_m, self.keep_clear_margin_m, self.patience_s, self.waiting_zone_m,
               self.waiting_speed_mps, self.gap_margin_s, self.move_on_penalty) < 0.0 or not self.start_accel_mps2 > 0.0:
            raise ValueError("RightOfWayParams: margins, patience_s, waiting_zone_m, waiting_speed_mps, "
                             "gap_margin_s and move_on_penalty must be >= 0, start_accel_mps2 > 0")


def committed_rows(s_m: np.ndarray, speed_mps: np.ndarray, rows: np.ndarray, owner: np.ndarray,
                   params: RightOfWayParams) -> np.ndarray:
    """(R,) bool: the row's vehicle is committed to the junction of that row's stream.

    ``s_m``, ``speed_mps`` (n,) per vehicle; ``rows`` (R, 5) [s_in, s_out, area, stream,
    junction entry], s on the owner's path; ``owner`` (R,) vehicle index of each row."""
    v = speed_mps[owner]
    return s_m[owner] + v * v / (2.0 * params.commit_decel_mps2) >= rows[:, ENTRY]


def waiting_rows(s_m: np.ndarray, speed_mps: np.ndarray, rows: np.ndarray, owner: np.ndarray,
                 params: RightOfWayParams) -> np.ndarray:
    """(R,) bool: the row's vehicle is waiting at that row's junction entry (to add up its
    waiting time); arguments as :func:`committed_rows`."""
    gap = rows[:, ENTRY] - s_m[owner]
    return (gap > 0.0) & (gap <= params.waiting_zone_m) & (speed_mps[owner] < params.waiting_speed_mps)


def move_on_penalty(s_m: np.ndarray, length_m: np.ndarray, rows: np.ndarray, owner: np.ndarray, stop_m: np.ndarray,
                    end_speed_mps: np.ndarray, params: RightOfWayParams) -> np.ndarray:
    """(n, A) penalty of each vehicle's actions under "clear the junction" (module docstring).

    ``stop_m`` (n,) the norm's stops (:func:`right_of_way`); ``end_speed_mps`` (n, A) each
    action's speed at the horizon's end; other arguments as :func:`committed_rows`. A vehicle
    is inside the junction when its front is past the entry of a row whose area it still needs."""
    out = np.zeros(end_speed_mps.shape)
    if params.move_on_penalty <= 0.0 or len(rows) == 0:
        return out
    s = s_m[owner]
    inside = np.zeros(len(s_m), dtype=bool)
    inside[owner[(s >= rows[:, ENTRY]) & (s - length_m[owner] < rows[:, S_OUT])]] = True
    v = params.waiting_speed_mps
    standing = end_speed_mps < v
    k = inside & ~np.isfinite(stop_m) & (end_speed_mps >= v).any(axis=1)
    out[k] = np.where(standing[k], params.move_on_penalty, 0.0)
    return out


def right_of_way_stops(s_m: np.ndarray, speed_mps: np.ndarray, length_m: np.ndarray, rows: np.ndarray, owner: np.ndarray,
                       commit_time_s: np.ndarray, overdue_s: np.ndarray, params: RightOfWayParams,
                       vstar_mps: np.ndarray | None = None, standing_aside: np.ndarray | None = None,
                       time_s: float | None = None, claim_at_commit_s: np.ndarray | None = None,
                       follows_norm: np.ndarray | None = None) -> np.ndarray:
    """(n,) the farthest each vehicle's front may go under the norm (module docstring); ∞: free.
    Arguments as :func:`right_of_way`."""
    return right_of_way(s_m, speed_mps, length_m, rows, owner, commit_time_s, overdue_s, params, vstar_mps,
                        standing_aside, time_s, claim_at_commit_s, follows_norm)[0]


def right_of_way(s_m: np.ndarray, speed_mps: np.ndarray, length_m: np.ndarray, rows: np.ndarray, owner: np.ndarray,
                 commit_time_s: np.ndarray, overdue_s: np.ndarray, params: RightOfWayParams,
                 vstar_mps: np.ndarray | None = None, standing_aside: np.ndarray | None = None,
                 time_s: float | None = None, claim_at_commit_s: np.ndarray | None = None,
                 follows_norm: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(stop (n,), waits (W, 2)): the farthest each vehicle's front may go under the norm
    (module docstring; ∞: free), and the pairs (waiter, other) of vehicle indices where the norm
    holds ``waiter`` at its junction entry for ``other`` (a committed vehicle, or a longer
    claimant, that needs an area they share; once per shared area, so a pair may repeat).

    ``s_m``, ``speed_mps``, ``length_m`` (n,) per vehicle; ``rows``, ``owner`` as
    :func:`committed_rows`.
    ``commit_time_s`` (R,): when the row's vehicle became committed to that junction (NaN:
    not committed). Among vehicles committed at the same time, the one deeper into its
    junction counts as the earlier. ``overdue_s`` (R,): how long the row's vehicle has waited
    at that entry beyond its patience (< 0: not yet a claimant). ``vstar_mps`` (n,): target
    speeds, for the claims' gap acceptance (None: claims hold every uncommitted vehicle).
    ``standing_aside`` (n,) bool: vehicles that do not follow this norm and stand still (CAVs
    waiting for others by their own planner): for claimants, they go first only where they
    occupy an area. ``time_s``: now; then only vehicles committed before the claim began
    make the claimant wait in the gap acceptance (the vehicles let through do not extend the
    gap, else a stream of them starves the claimant). ``claim_at_commit_s`` (R,): how long the
    row's vehicle had been over its patience when it committed (NaN: not committed): a vehicle
    that committed as the longer claimant went first by the claims' order, not through the gap,
    so it makes the claimant wait in the gap acceptance too (None: not known). ``follows_norm``
    (n,) bool: vehicles that follow this norm (HVs; None: all); a claimant starts behind a
    committed one only if it does — a CAV's planner may stop it for the claimant instead."""
    n = len(s_m)
    stop = np.full(n, np.inf)
    none = np.zeros((0, 2), dtype=int)
    if len(rows) == 0:
        return stop, none
    s = s_m[owner]
    needed = s - length_m[owner] < rows[:, S_OUT]
    entered = rows[:, S_IN] <= s
    occupied = needed & entered
    committed = ~np.isnan(commit_time_s)
    # Shared areas still needed by both: same area, other stream, other vehicle.
    share = ((rows[:, AREA][:, None] == rows[:, AREA][None]) & (rows[:, STREAM][:, None] != rows[:, STREAM][None])
             & (owner[:, None] != owner[None]) & needed[:, None] & needed[None])
    if not share.any():
        return stop, none
    # Commitment order: earlier commitment, then deeper into the junction.
    order = np.lexsort((-(s - rows[:, ENTRY]), np.where(committed, commit_time_s, np.inf)))
    rank = np.empty(len(rows))
    rank[order] = np.arange(len(rows))
    # holds[a, b]: vehicle a occupies an area vehicle b still needs.
    holds = np.zeros((n, n), dtype=bool)
    p, q = np.nonzero(share & occupied[:, None])
    holds[owner[p], owner[q]] = True

    mine, theirs = np.nonzero(share)
    o1, o2 = owner[mine], owner[theirs]
    # Who goes first: committed vehicles, except those standing aside before the shared area
    # (a CAV waiting in the junction for the HVs that wait for it would lock both for good).
    claim_mine, claim_theirs = overdue_s[mine], overdue_s[theirs]
    first = committed[theirs]
    if standing_aside is not None:
        first &= ~(standing_aside[o2] & ~occupied[theirs] & (claim_mine >= 0.0))
    longer = (claim_theirs > claim_mine) | ((claim_theirs == claim_mine) & (o2 < o1))
    claim = (claim_theirs >= 0.0) & longer
    if vstar_mps is not None and claim.any():
        # Gap acceptance: time until each row's vehicle has its rear past the area, cruising at
        # v* (``clear_s``), or from its present speed accelerating to v* (``go_clear_s``).
        vs = np.maximum(vstar_mps[owner], 0.1)
        clear_s = np.maximum(rows[:, S_OUT] + length_m[owner] - s, 0.0) / vs
        go_clear_s = clear_s + np.maximum(vs - speed_mps[owner], 0.0) ** 2 / (2.0 * params.start_accel_mps2 * vs)
        # When each vehicle's committed blockers will have cleared the areas it shares with them,
        # and when the claimant then reaches the area it shares with the other vehicle.
        blocked = ~committed[mine] & first
        if time_s is not None:
            before = commit_time_s[theirs] <= time_s - np.maximum(claim_mine, 0.0)
            if claim_at_commit_s is not None:
                # Found in an all-HV XXJH run: a claimant waiting for a longer claimant that had
                # just gone held the compatible stream too, and its queue head waited 30 s.
                before |= claim_at_commit_s[theirs] > claim_mine - (time_s - commit_time_s[theirs])
            blocked &= before
        free_at = np.zeros(n)
        np.maximum.at(free_at, o1[blocked], clear_s[theirs[blocked]])
        arrive_s = free_at[o2] + np.maximum(rows[theirs, S_IN] - s[theirs], 0.0) / vs[theirs]
        claim &= go_clear_s[mine] + params.gap_margin_s > arrive_s
    first_at_entry = first
    if vstar_mps is not None:
        # A claimant may enter behind a moving committed vehicle that, at its present speed,
        # will have cleared the shared area before the claimant can reach it at v* (the
        # wait-area rule below still stops it before the area if not). Waiting at the entry
        # for it instead, the claimant let the junction stand idle while the vehicles let
        # through its gap passed.
        vs_mine = np.maximum(vstar_mps[o1], 0.1)
        reach_s = np.maximum(rows[mine, S_IN] - s[mine], 0.0) / vs_mine
        moving = speed_mps[o2] >= params.waiting_speed_mps
        if follows_norm is not None:
            # Found in case 2 (ROP 0.6): an HV started behind a committed CAV, whose planner then
            # stopped it for the HV (predicted at constant speed): both stood in the junction.
            moving &= follows_norm[o2]
        clear_now_s = np.maximum(rows[theirs, S_OUT] + length_m[o2] - s[theirs], 0.0) / np.maximum(speed_mps[o2], 0.1)
        behind = (claim_mine >= 0.0) & moving & ~occupied[mine] & (clear_now_s + params.gap_margin_s <= reach_s)
        first_at_entry = first & ~behind
    wait_entry = ~committed[mine] & (first_at_entry | claim)
    wait_area = (committed[mine] & ~entered[mine]
                 & ((first & (rank[theirs] < rank[mine])) | occupied[theirs]) & ~holds[o1, o2])
    limit = np.full(len(mine), np.inf)
    limit[wait_area] = rows[mine[wait_area], S_IN] - params.keep_clear_margin_m
    limit[wait_entry] = rows[mine[wait_entry], ENTRY] - params.entry_margin_m
    np.minimum.at(stop, o1, limit)
    return stop, np.stack([o1[wait_entry], o2[wait_entry]], axis=1)

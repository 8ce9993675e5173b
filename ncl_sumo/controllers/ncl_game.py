"""The parts of the NCL game that do not depend on a frame (SPEC §5): its settings, the
k-allocations of Algorithm 2 and the normalised objective (Eqs. 14–17 with [D11])."""
from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ncl_sumo.config import DECEL_MPS2
from ncl_sumo.errors import UserError
from ncl_sumo.models.lattice import LatticeConfig, Zone


@dataclass(frozen=True)
class GameConfig:
    """NCL game settings; ``normalized=False`` gives CL."""

    normalized: bool = True
    turn_slope: float = 1.44  # Eq. 17 as fixed by [D11]: d_turn = 1.44 d_gs − 25.4
    turn_intercept_m: float = 25.4
    min_distance_m: float = 1.0  # O sums 1 / max(d̄, this)
    exit_memory_s: float = 10.0  # how long a conflict-area exit is remembered for the gap
    # a stream whose front CAV waited (below waiting_speed_mps) this long goes first (inf: off); below the 10 s after
    # which a vehicle standing inside a junction counts as blocked (SPEC §7 deadlocks). Every firing re-orders
    # streams whose cars then brake: with 15 s plans (300 veh/h, 10 seeds) 4 s stopped 14.2 % of NCL's CAVs,
    # 8 s 8.4 %, 12 s 7.6 % (docs/results/README.md, "15 s plans"); 8 s until the 15 s plans became the default
    starvation_s: float = 12.0
    waiting_speed_mps: float = 0.5  # slower than this counts as waiting, for starvation_s
    per_vehicle_objective: bool = False  # O = Σ over vehicles of 1/d̄_i instead of over streams
    # Ablation, not the paper's objective: O = −Σ over every vehicle of its time-mean remaining
    # distance (a delay proxy: each metre still to go counts the same, whoever's it is)
    delay_objective: bool = False
    queue_gap_m: float = 10.0  # an HV this close behind its leader is queued (see NCLController.static_rows)
    # an HV that can still stop before its junction entry braking at this (the HV norm's
    # commitment, hv_rules.RightOfWayParams.commit_decel_mps2) yields to committed CAVs
    hv_commit_decel_mps2: float = DECEL_MPS2
    hv_crawl_mps: float = 0.5  # an HV slower than this before an area waits (see NCLController.static_rows)
    # An HV whose claim under the HV norm (hv_rules: how long past its patience it has waited at its
    # entry) is this old reserves its areas as if it started now (see NCLController.static_rows): the
    # HVs' counterpart of starvation_s, not in the paper; inf: off. Without it single HVs waited 30 s
    # at their line while CAV streams passed (four-arm two-lane net, ROP 0.6: NCL 1, CL 2 deadlocks
    # in seeds 0-4; with it 0 on every net, docs/results/README.md). It once locked the skewed net,
    # before the HV norm's "clear the junction" and hv_norm_waits below.
    hv_claim_s: float = 4.0
    # A CAV does not plan around an HV that the HV norm holds at its entry for that very CAV
    # (hv_rules: the CAV is committed, or a longer claimant) while the HV can still stop there: the
    # two controllers then agree on who goes first (see NCLController.static_rows).
    hv_norm_waits: bool = True
    # An uncommitted vehicle plans with this much more than the separation around the windows that
    # may still move (uncommitted CAVs' plans, predicted HVs), a committed one with the separation
    # itself: the slack absorbs the difference between a plan and what the other vehicle then does
    # (a late exit), so that commitment rarely finds the separation broken. Committed plans (made
    # first, in a fixed order) and exits that happened get none (with it: NCL 0.006 m/s below Batch
    # at 100 veh/h, significantly; docs/results/README.md).
    plan_slack_s: float = 0.2
    lattice: LatticeConfig = field(default_factory=LatticeConfig)

    # An HV that can still stop at its junction entry but whose window at a conflict area has begun
    # (moving: within hv_margin_m of it; standing: inside it, where an area begins before the entry)
    # is planned around even by committed CAVs and by those the norm holds it for. On the skewed net
    # a committed CAV that set off across the nose of an HV standing at its line touched it (CL,
    # ROP 0.6, seed 2, 15 s plans; docs/results/README.md). On since the 15 s plans became the default.
    hv_at_area_blocks: bool = True

    # A committed CAV not yet in a conflict area (past the junction entry only) whose plans cannot
    # keep the separation to an earlier committed CAV may stop short of its first area instead of
    # relaxing the separation (Frame._relaxed). Off, a car that had just set off from its line
    # crossed 1.06 s behind a CAV slowed by a conservative HV (Case 3b, 15 s plans, seed 1).
    wait_before_area: bool = True
    # An allocation that keeps the last frame's order between the streams present in both frames
    # scores its objective this much (relative) higher: the receding-horizon game otherwise flips a
    # yielding stream's level frame after frame (cars delayed 10-20 s: 14.7 level changes each). 0: off.
    allocation_hysteresis: float = 0.0
    # A CAV that can no longer stop before its hold line braking at this joins the committed order
    # among CAVs (0: off), as if committed [D12] (it still plans around every HV as an uncommitted
    # car: the HVs' commitment stays hv_commit_decel_mps2). Committed only at 2 m/s², a car that
    # crawled to its line and set off for its slot was re-ordered 1-6 m before the line at 1.3-4.4
    # m/s, braked to a stop there and stood 8-14 s until starvation_s (most of NCL's stops at 300 veh/h).
    # 1.0 at 300 veh/h: seeds 0-9 36 -> 20 of 380 CAVs stopped, seeds 10-19 21 -> 24 of 422 (20 seeds:
    # 7.1 % -> 5.5 %, Wilcoxon p = 0.09; mean speed +0.02 m/s, p = 0.14); 500 veh/h unchanged.
    cav_order_decel_mps2: float = 0.0
    # Keep the CAV–CAV separation also at stream pairs whose bodies never touch (they only come within
    # the HVs' contact margin and NCL's 0.1 m footprint margin: ncl_paths.near_only_zones), where FCFS and
    # Batch let two CAVs pass at once and PET is not measured. On, the Y-junction's NCL at ROP 1 was
    # 0.108 m/s below FCFS (an unequal zone margin); off, level with it (4.082 -> 4.194 m/s, seeds 0-4).
    # Off is the default since the waiting cycle it first ran into (four-arm two-lane, ROP 0.6, seed 3:
    # a starving HV short of an area reserved it from -inf) was removed (docs/results/README.md).
    # None on the default, skewed and five-arm nets.
    near_areas_separate_cavs: bool = False

    def __post_init__(self) -> None:
        if self.turn_slope <= 0 or self.min_distance_m <= 0 or self.exit_memory_s < 0 or self.starvation_s <= 0 \
                or not self.plan_slack_s >= 0 or not self.hv_claim_s >= 0 or not self.cav_order_decel_mps2 >= 0:
            raise UserError("NCL game: turn_slope, min_distance_m, starvation_s must be > 0, "
                            "exit_memory_s, plan_slack_s, hv_claim_s, cav_order_decel_mps2 >= 0")


def allocations(stream_ids: Sequence[str]) -> list[dict[str, int]]:
    """Algorithm 2's ``A ← A²_lane`` [D9]: one stream at level 0, another at 1, the rest at 2."""
    ids = list(stream_ids)
    if len(ids) <= 1:
        return [{s: 0 for s in ids}] if ids else []
    return [{s: 0 if s == a else 1 if s == b else 2 for s in ids} for a, b in itertools.permutations(ids, 2)]


def same_order(order: frozenset[tuple[str, str]], ids: frozenset[str],
               last_order: frozenset[tuple[str, str]], last_ids: frozenset[str]) -> bool:
    """Whether an allocation's order (pairs (stream, stream it plans around)) agrees with the last
    frame's on every pair of streams present in both frames (``allocation_hysteresis``)."""
    common = ids & last_ids
    return {p for p in order if p[0] in common and p[1] in common} == \
        {p for p in last_order if p[0] in common and p[1] in common}


def straight_equivalent_m(d_mean_m: float, is_turn: bool, cfg: GameConfig) -> float:
    """[D11] d_gs = (d̄_turn + 25.4) / 1.44 for turning streams under NCL; d̄ otherwise."""
    if cfg.normalized and is_turn:
        return (d_mean_m + cfg.turn_intercept_m) / cfg.turn_slope
    return d_mean_m


def objective(d_mean_m: dict[str, float], is_turn: dict[str, bool], cfg: GameConfig) -> float:
    """Eq. 17 with [D11]: O = Σ_j 1 / max(d_gs,j, 1 m)."""
    return sum(1.0 / max(straight_equivalent_m(d, is_turn[j], cfg), cfg.min_distance_m) for j, d in d_mean_m.items())


@dataclass
class GameVehicle:
    """One vehicle in this frame, in the terms the game needs."""

    i: int
    stream: str | None  # current junction stream
    zones: tuple[Zone, ...]  # that stream's conflict areas on the vehicle's own path
    others: tuple[str, ...]  # per zone: the other stream of the area
    junction_out_s_m: float
    junction_in_s_m: float = np.inf

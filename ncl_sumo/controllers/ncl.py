"""CAV decision: the NCL game (normalised cooperative game × level-k), paper §IV, Algorithm 2.

Every frame and junction (SPEC §5):

0. Commitment [D12]: a CAV that can no longer stop before its hold line (the junction entry,
   or its first conflict area where that comes first) braking at the HV norm's comfortable
   ``hv_commit_decel_mps2`` is committed until it leaves that stream — the same rule by which
   HVs (:mod:`ncl_sumo.models.hv_rules`) judge who is committed, so both agree. So is every
   CAV that the last plan of a committed one let go first at a shared area (the order of
   the last plans is kept). Committed CAVs are planned first, in a fixed order (see Liveness
   below), and every allocation's plans avoid them: no level, starvation guard or objective
   can make another stream drive into one, and the game re-orders only vehicles that can
   still yield comfortably.
1. Active streams: streams holding an uncommitted controlled CAV that has not cleared the
   junction [D9] (a stream of committed CAVs only adds the same constant to every O).
2. k-allocations ``A ← A²_lane``: an ordered pair of distinct active streams at levels 0 and 1,
   all others at level 2 — m(m−1) allocations (one when m = 1).
3. Level-k planning with the lattice (:mod:`ncl_sumo.models.lattice`): level 0 ignores other
   streams, level 1 keeps the gap to level-0 plans, level 2 to levels 0 and 1 and to the level-2
   streams whose leaders arrive first at their conflict areas [D10]. Within a stream each vehicle
   plans behind its leader's plan. Everybody avoids predicted HVs (constant velocity along their
   path, widened by a margin) and keeps the gap to whoever left a conflict area recently.
4. Objective (Eqs. 14–17, [D11]): d̄_j = mean remaining distance over stream j's vehicles and
   the plans' time samples (up to ``lattice.cost_horizon_s``, 15 s); turning streams use d_gs = (d̄ + 25.4) / 1.44
   (NCL; CL skips this); O = Σ_j 1 / max(d̄_j, 1 m), committed vehicles included in d̄. The
   best allocation is the one with the fewest fallback plans, then the largest O.
5. Every CAV executes the first step of its plan; the game is replayed next frame.

Trajectories realise the allocation [D14]: besides polynomials to target speeds and stop points,
every uncommitted CAV samples profiles that reach its first conflict area at chosen times with
the speed to cross it (the earliest, then a grid fixed on the simulation clock, so that the slot
chosen in one frame is on offer in the next), and the cost values the state at a 15 s horizon (position plus the
distance still to be lost regaining v*), so a car that must yield slows early and meets its
slot instead of stopping at the line. Each lattice also holds the vehicle's last plan, continued
from where it is (:class:`~ncl_sumo.controllers.ncl_frame.Memory` ``last_plan``), so a plan that stays
the best is executed as made instead of re-started softly every frame. Every CAV–CAV passage keeps ``separation_s`` [D13]
(``lattice.cav_gap_s``); an uncommitted vehicle plans with ``plan_slack_s`` more around windows
that may still move (uncommitted CAVs' plans, predicted HVs), not around committed plans or past exits.

Liveness — why plans cannot wait on each other in a cycle (CAVs among themselves):

- Waiting happens only outside the junction: the only stops a plan may contain are before
  the hold line (``stop_margin_m`` short of the junction entry or of the first area, whichever
  comes first) or behind a leader; past the hold line a plan may not stop until the junction
  is cleared [D12]. So a vehicle inside the junction is committed, and a waiting vehicle
  blocks no area. (Waiting past the junction entry, short of the first area, looked committed
  to the HVs' norm, which then waited for the CAV while it waited for them: a gridlock.)
- Committed vehicles are planned first, in one total order that later frames keep (the order
  their previous plans held at every area they share, then when each committed), each
  around those before it only. The first of them avoids nobody but its same-lane leader, so it
  always has a plan through; each next one committed behind the earlier ones when its previous
  plan went through behind them, so that order is a total order at every area. When a real
  trajectory deviates from its plan (a late exit) and no plan keeps the full separation, a
  committed vehicle keeps half of it, else only the order (``separation_relaxed`` events)
  rather than braking to a stop inside the junction: it still leaves the junction.
- Uncommitted vehicles are then planned per allocation around everything committed; their
  level (0, 1, 2 with first-come order among level 2 [D10]) is a total order too. A cycle of
  waits would need a vehicle inside the junction waiting for one outside it, which the order
  excludes.
- Starvation (a stream the objective keeps at level 1 or 2) is not a cycle but unbounded
  waiting; the guard gives a stream whose front waited ``starvation_s`` level 0 (not in the paper).

With HVs the argument is weaker, because HVs follow their own game: CAVs avoid predicted HV
occupancy, an HV standing or crawling before an area is taken as waiting (it reserves nothing
until its claim under the HV norm is ``hv_claim_s`` old, 4 s by default:
then it reserves its areas against every uncommitted CAV with a younger claim, the vehicles the
norm does not make it wait for). Where the HV norm holds an HV at its entry for a CAV (the CAV is
committed, or a longer claimant; the HV controller's ``waits_for``), that CAV does not plan around
the HV while the HV can still stop there (``hv_norm_waits``): both controllers then agree who goes
first, so no CAV waits for an HV that waits for it. The norm keeps HVs from stopping inside the
junction (they wait at their entry, and one inside it with its way free moves on, hv_rules' "clear
the junction"); an HV whose game still stops it there (the no-contact rule) reserves its area for
good. That can still hold CAVs, and the sweeps count such deadlocks (docs/results).

Plans that do not depend on the allocation (level 0, leaders' plans, HV predictions, every
vehicle's candidate lattice) are made once per frame; level-k plans are cached by the exact
plans they avoid, so allocations that pose a vehicle the same problem share its answer.
"""

import dataclasses
import time
from collections.abc import Callable, Hashable, Mapping

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, STEP_S
from ncl_sumo.controllers.ncl_frame import Frame, Memory
from ncl_sumo.controllers.ncl_game import GameConfig, GameVehicle, allocations, objective, straight_equivalent_m
from ncl_sumo.controllers.ncl_paths import PathMaps, earliest_s, near_only_zones, stream_zones
from ncl_sumo.models.lattice import LeaderTrack, Reservations, Zone
from ncl_sumo.world import Commands, Scenario, World

__all__ = ["GameConfig", "Memory", "NCLController", "allocations", "objective", "straight_equivalent_m"]


class NCLController:
    """CAV controller (``Controller`` protocol): the NCL game, or CL with ``normalized=False``.

    ``allocation_log``: (time [s], junction id, {stream id: k}) of every frame's chosen allocation.
    ``frame_ms``: wall time of every :meth:`decide` call [ms]. ``Commands.level_k`` is each CAV's
    level (-1 once it has cleared every junction); ``Commands.events``: ``fallback`` (vehicles
    that fell back to emergency braking this frame, once per episode), ``fallback_frames``
    (vehicles on a fallback plan this frame) and, in such frames, ``lattice_reject_<check>``:
    how many of those vehicles' candidates each named lattice check rejected (why they fell
    back; :meth:`~ncl_sumo.models.lattice.EgoPlanner.rejections`). ``memory``: what the next frame starts from
    (:class:`~ncl_sumo.controllers.ncl_frame.Memory`); everything else here is fixed by the
    scenario and the settings, or a cache of pure functions of them.
    """

    def __init__(self, scenario: Scenario, normalized: bool = True, config: GameConfig | None = None,
                 hv_claims: Callable[[], Mapping[str, float]] | None = None,
                 hv_waits: Callable[[], Mapping[str, frozenset[str]]] | None = None):
        """``hv_claims``: the HV norm's claims of the last frame per vehicle id (the HV
        controller's ``claims_s``); without it, or with ``hv_claim_s`` infinite, no HV reserves
        while it waits (see :meth:`static_rows`). ``hv_waits``: the norm's entry
        waits of the last frame (the HV controller's ``waits_for``: HV id → the vehicles it is
        held for); without it, or with ``hv_norm_waits`` off, CAVs plan around every HV."""
        self.cfg = dataclasses.replace(config if config is not None else GameConfig(), normalized=normalized)
        self.hv_claims = hv_claims
        self.hv_waits = hv_waits
        self.scenario = scenario
        self.allocation_log: list[tuple[float, str, dict[str, int]]] = []
        self.frame_ms: list[float] = []
        self.memory = Memory()
        self.zones = {sid: sorted(rows, key=lambda r: r[1]) for sid, rows in stream_zones(scenario).items()}
        self.conflicting = {sid: {r[3] for r in rows} for sid, rows in self.zones.items()}  # stream → foes
        # zones where CAVs keep no separation from each other (GameConfig.near_areas_separate_cavs)
        keys = {r[0] for rows in self.zones.values() for r in rows}
        self.cav_free = frozenset() if self.cfg.near_areas_separate_cavs else near_only_zones(scenario, keys)
        self.path_map = PathMaps()  # path_map, cached
        self._path_zones: dict[str, list[tuple[Hashable, float, str]]] = {}  # cache: zones on each vehicle's path

    # --- per-frame context -----------------------------------------------------------------
    def vehicle(self, world: World, i: int) -> GameVehicle:
        info, s = world.info[i], float(world.s_m[i])
        cur = info.stream_at(s, self.scenario) if s < info.path.length_m else None
        if cur is None:
            return GameVehicle(i, None, (), (), -np.inf, np.inf)
        sid, off = cur
        rows = self.zones.get(sid, [])
        zones = tuple(Zone(k, s_in + off, s_out + off) for k, s_in, s_out, _ in rows)
        st = self.scenario.stream(sid)
        return GameVehicle(i, sid, zones, tuple(r[3] for r in rows), st.junction_out_s_m + off, st.junction_in_s_m + off)

    def remember_exits(self, world: World, exits: Mapping[tuple[str, Hashable], tuple[float, str]]
                       ) -> dict[tuple[str, Hashable], tuple[float, str]]:
        """``exits`` plus when each vehicle's rear left each conflict area on its path this frame
        (all its streams, so that a merge area left in the frame the junction is cleared
        counts), less those older than ``exit_memory_s``."""
        now = world.time_s
        exits = dict(exits)
        for i, info in enumerate(world.info):
            if info.veh_id not in self._path_zones:
                self._path_zones[info.veh_id] = [(k, s_out + off, sid) for sid, off in info.streams
                                                 for k, _, s_out, _ in self.zones.get(sid, [])]
            rear = float(world.s_m[i]) - info.length_m
            for k, s_out, sid in self._path_zones[info.veh_id]:
                key = (info.veh_id, k)
                if rear >= s_out and key not in exits:
                    late = (rear - s_out) / max(float(world.speed_mps[i]), 0.1)
                    exits[key] = (now - min(late, STEP_S), sid)
        for key in [k for k, (t, _) in exits.items() if t < now - self.cfg.exit_memory_s]:
            del exits[key]
        if len(self._path_zones) > 2 * world.n + 64:  # forget vehicles that left
            present = set(world.ids)
            self._path_zones = {v: z for v, z in self._path_zones.items() if v in present}
        return exits

    def static_rows(self, world: World, vehs: list[GameVehicle], mask: np.ndarray, queued: np.ndarray,
                    exits: Mapping[tuple[str, Hashable], tuple[float, str]],
                    starving: Mapping[int, float] | None = None,
                    waits: Mapping[str, frozenset[str]] | None = None) -> dict[tuple[Hashable, str], list]:
        """Rows (veh, t_enter, t_exit, gap, yields, claim, held_for) per (zone, stream of the
        occupant): predicted HVs and recent exits of everybody; ``yields``: an HV that can still
        stop before its junction entry (see :meth:`static_for`); ``claim``: only vehicles with a
        shorter claim under the HV norm plan around the row (∞: everybody); ``held_for``: the
        vehicles the HV norm holds that HV at its entry for (``waits``, the HV controller's last
        frame) — they do not plan around it while it ``yields``. Planning around an approaching
        HV that the norm stops for the CAV made the CAV wait at its line for the HV, which then
        waited at its own line for the CAV (skewed net, ROP 0.6: a 4 s standoff per such pair).

        An HV leaves a zone as at constant speed; a free one (``queued`` False) may also arrive
        early by speeding up to its v*. A queued HV is held by its leader, so its arrival is taken
        at constant speed too: assuming both early arrival and late exit would, for an HV
        creeping in a queue, block the area for a minute and starve the very CAVs it waits for.
        An HV standing or crawling (below ``hv_crawl_mps``, the HV norm's waiting speed) before
        the area is waiting (the HV norm, :mod:`ncl_sumo.models.hv_rules`): its position is
        known and it starts from rest, so it reserves nothing there. Predicting it at its crawl
        (arriving early, leaving at 0.1 m/s after minutes) held committed CAVs in the junction
        while those HVs waited for them (case2 gridlocks).

        Waiting must end, though: on a busy net the CAV streams, planning around nothing, could
        keep one HV at its line for a minute (the nets sweep's remaining deadlocks). An HV in
        ``starving`` (index → its claim under the HV norm, :mod:`ncl_sumo.models.hv_rules`:
        before its junction entry, its claim at least ``hv_claim_s`` old) reserves its areas as
        if it set off now from rest — entering no earlier than at full acceleration, leaving no
        later than at half of it — so CAVs yield and its game sees the gap it waits for. Two
        kinds of CAV ignore it, because the norm makes the HV wait for them and a CAV waiting
        for it would close a cycle: committed ones (``yields``) and those whose own claim is at
        least as old (``claim``). The claims are the HV controller's own (last frame), not an
        estimate: waiting times measured here differ from the norm's (a car creeping at its line
        keeps its claim there), and on the corridor net that difference locked a CAV and an HV
        that each waited for the other.
        """
        lat = self.cfg.lattice
        rows: dict[tuple[Hashable, str], list] = {}
        for (vid, key), (t_exit, sid) in exits.items():
            rows.setdefault((key, sid), []).append((vid, -np.inf, t_exit - world.time_s, None, False, np.inf, ()))
        starving = starving or {}
        waits = waits or {}
        for vh in vehs:
            if mask[vh.i] or vh.stream is None:
                continue
            s, v, L = float(world.s_m[vh.i]), max(float(world.speed_mps[vh.i]), 0.0), world.info[vh.i].length_m
            vmax = max(world.info[vh.i].driver.vstar_mps, v)
            yields = s + v * v / (2.0 * self.cfg.hv_commit_decel_mps2) < vh.junction_in_s_m
            claim = starving.get(vh.i, np.inf)
            held_for = waits.get(world.ids[vh.i], ())
            for z in vh.zones:
                lo, hi = z.s_in_m - lat.hv_margin_m, z.s_out_m + lat.hv_margin_m + L  # front enters / rear leaves
                if s >= hi:
                    continue
                if s < z.s_in_m and v < self.cfg.hv_crawl_mps:
                    if vh.i not in starving:
                        continue  # standing or crawling before it: waiting, its position is known
                    # its window begins now at the earliest, not already: it stands before the area
                    # (hv_at_area_blocks must not make a committed CAV wait for an HV held for it)
                    te = earliest_s(max(lo - s, 0.0), v, vmax, ACCEL_MPS2)
                    tx = earliest_s(hi - s, v, vmax, 0.5 * ACCEL_MPS2)
                elif v <= 1e-3:  # standing in the zone: there for good
                    te, tx = -np.inf, np.inf
                else:
                    if s >= lo:
                        te = -np.inf
                    else:
                        te = (lo - s) / v if queued[vh.i] else earliest_s(lo - s, v, vmax, lat.accel_max_mps2)
                    tx = (hi - s) / v
                rows.setdefault((z.key, vh.stream), []).append((world.ids[vh.i], te, tx, lat.hv_gap_s, yields, claim,
                                                                 held_for))
        return rows

    def static_for(self, vid: str, s_m: float, vh: GameVehicle, rows: dict, mask_cav: dict[str, bool],
                    committed: bool, claim_s: float = -np.inf) -> Reservations:
        """The static rows that concern vehicle ``vid`` at ``s_m``. Zones it has entered are
        skipped: the gap to whoever left before was checked when it entered. A committed CAV
        [D12] does not plan around HVs that can still stop before their junction entry: under
        the HV norm (:mod:`ncl_sumo.models.hv_rules`) they wait there for a committed vehicle,
        and a CAV that cannot stop any more has no plan that would give them the area (it
        fell back to emergency braking inside the junction, where it then blocked everyone).
        ``claim_s``: the vehicle's own claim under the HV norm (−∞: none), for the rows of
        starving HVs (see :meth:`static_rows`)."""
        lat = self.cfg.lattice
        slack = 0.0 if committed else self.cfg.plan_slack_s
        blocks = self.cfg.hv_at_area_blocks
        z_idx, te, tx, gap = [], [], [], []
        for k, (z, other) in enumerate(zip(vh.zones, vh.others)):
            if s_m >= z.s_in_m:
                continue
            free = z.key in self.cav_free  # no separation from CAVs here: skip their exits
            for owner, a, b, g, yields, claim, held_for in rows.get((z.key, other), ()):
                if free and g is None and mask_cav.get(owner, False):
                    continue
                # An HV that may still stop at its entry is left to stop there (with
                # hv_at_area_blocks: unless it is at the area already, its window begun)
                ahead = a > -np.inf or not blocks
                if owner == vid or (yields and ahead and (committed or vid in held_for)) or claim_s >= claim:
                    continue
                z_idx.append(k)
                te.append(a)
                tx.append(b)
                # exits (g None) happened: no slack; predicted HVs (g given) may still move
                gap.append(slack + g if g is not None else (lat.cav_gap_s if mask_cav.get(owner, False) else lat.hv_gap_s))
        return Reservations.of(z_idx, te, tx, gap) if z_idx else Reservations()

    def prediction(self, world: World, j: int) -> tuple[np.ndarray, np.ndarray]:
        """A non-planned leader: constant speed, or its current braking until it stops."""
        t = self.cfg.lattice.t_s
        v0, a0 = max(float(world.speed_mps[j]), 0.0), min(float(world.accel_mps2[j]), 0.0)
        tt = np.minimum(t, v0 / -a0) if a0 < 0 else t
        return float(world.s_m[j]) + v0 * tt + 0.5 * a0 * tt**2, np.maximum(v0 + a0 * tt, 0.0)

    def track(self, world: World, i: int, j: int, front_s: np.ndarray, speed: np.ndarray) -> LeaderTrack | None:
        f = self.path_map(world.info[i].path, world.info[j].path)
        if f is None:
            return None
        return LeaderTrack(f(front_s - world.info[j].length_m), speed)

    # --- the frame -------------------------------------------------------------------------
    def decide(self, world: World, mask: np.ndarray) -> Commands:
        tic = time.perf_counter()
        frame = Frame(self, world, np.asarray(mask, dtype=bool), self.memory)
        cmd, self.memory = frame.run()
        self.allocation_log.extend(frame.allocations)
        self.frame_ms.append((time.perf_counter() - tic) * 1e3)
        return cmd

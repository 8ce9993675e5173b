"""CAV decision: the NCL game (normalised cooperative game × level-k), paper §IV, Algorithm 2.

Every frame and junction (SPEC §5):

0. Commitment [D12]: a CAV that can no longer stop before its first conflict area (the
   lattice's hardest braking, :func:`~ncl_sumo.models.lattice.braking_distance_m`) is
   committed until it clears the junction. Committed CAVs are planned first, in the order their
   last plans entered the conflict areas, and every allocation's plans avoid them: no level,
   starvation guard or objective can make another stream drive into one.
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
   the plans' time samples (the 5 s cost horizon); turning streams use d_gs = (d̄ + 25.4) / 1.44
   (NCL; CL skips this); O = Σ_j 1 / max(d̄_j, 1 m), committed vehicles included in d̄. The
   best allocation is the one with the fewest fallback plans, then the largest O.
5. Every CAV executes the first step of its plan; the game is replayed next frame.

Plans that do not depend on the allocation (level 0, leaders' plans, HV predictions, every
vehicle's candidate lattice) are made once per frame; level-k plans are cached by the exact
plans they avoid, so allocations that pose a vehicle the same problem share its answer.
"""
from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ncl_sumo.config import STEP_S
from ncl_sumo.controllers.ncl_paths import earliest_s, path_map, stream_zones
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path, wrap_angle
from ncl_sumo.models.lattice import (Ego, EgoPlanner, LatticeConfig, LeaderTrack, Occupancy, Plan, Reservations, Zone,
                                     braking_distance_m, make_planners)
from ncl_sumo.world import Commands, Junction, Scenario, World

_TOL_M = 1e-6


@dataclass(frozen=True)
class GameConfig:
    """NCL game settings; ``normalized=False`` gives CL."""

    normalized: bool = True
    turn_slope: float = 1.44  # Eq. 17 as fixed by [D11]: d_turn = 1.44 d_gs − 25.4
    turn_intercept_m: float = 25.4
    min_distance_m: float = 1.0  # O sums 1 / max(d̄, this)
    exit_memory_s: float = 10.0  # how long a conflict-area exit is remembered for the gap
    # a stream whose front CAV stood still this long goes first (inf: off); below the 10 s after
    # which a vehicle standing inside a junction counts as blocked (SPEC §7 deadlocks)
    starvation_s: float = 8.0
    per_vehicle_objective: bool = False  # O = Σ over vehicles of 1/d̄_i instead of over streams
    queue_gap_m: float = 10.0  # an HV this close behind its leader is queued (see NCLController._static)
    hv_crawl_mps: float = 0.5  # an HV slower than this before an area waits (see NCLController._static)
    lattice: LatticeConfig = field(default_factory=LatticeConfig)

    def __post_init__(self) -> None:
        if self.turn_slope <= 0 or self.min_distance_m <= 0 or self.exit_memory_s < 0 or self.starvation_s <= 0:
            raise UserError("NCL game: turn_slope, min_distance_m, starvation_s must be > 0, exit_memory_s >= 0")


def allocations(stream_ids: Sequence[str]) -> list[dict[str, int]]:
    """Algorithm 2's ``A ← A²_lane`` [D9]: one stream at level 0, another at 1, the rest at 2."""
    ids = list(stream_ids)
    if len(ids) <= 1:
        return [{s: 0 for s in ids}] if ids else []
    return [{s: 0 if s == a else 1 if s == b else 2 for s in ids} for a, b in itertools.permutations(ids, 2)]


def straight_equivalent_m(d_mean_m: float, is_turn: bool, cfg: GameConfig) -> float:
    """[D11] d_gs = (d̄_turn + 25.4) / 1.44 for turning streams under NCL; d̄ otherwise."""
    if cfg.normalized and is_turn:
        return (d_mean_m + cfg.turn_intercept_m) / cfg.turn_slope
    return d_mean_m


def objective(d_mean_m: dict[str, float], is_turn: dict[str, bool], cfg: GameConfig) -> float:
    """Eq. 17 with [D11]: O = Σ_j 1 / max(d_gs,j, 1 m)."""
    return sum(1.0 / max(straight_equivalent_m(d, is_turn[j], cfg), cfg.min_distance_m) for j, d in d_mean_m.items())


@dataclass
class _Veh:
    """One vehicle in this frame, in the terms the game needs."""

    i: int
    stream: str | None  # current junction stream
    zones: tuple[Zone, ...]  # that stream's conflict areas on the vehicle's own path
    others: tuple[str, ...]  # per zone: the other stream of the area
    junction_out_s_m: float


class NCLController:
    """CAV controller (``Controller`` protocol): the NCL game, or CL with ``normalized=False``.

    ``allocation_log``: (time [s], junction id, {stream id: k}) of every frame's chosen allocation.
    ``frame_ms``: wall time of every :meth:`decide` call [ms]. ``Commands.level_k`` is each CAV's
    level (-1 once it has cleared every junction); ``Commands.events``: ``fallback`` (vehicles
    that fell back to emergency braking this frame, once per episode) and ``fallback_frames``
    (vehicles on a fallback plan this frame).
    """

    def __init__(self, scenario: Scenario, normalized: bool = True, config: GameConfig | None = None):
        self.cfg = dataclasses.replace(config if config is not None else GameConfig(), normalized=normalized)
        self.scenario = scenario
        self.allocation_log: list[tuple[float, str, dict[str, int]]] = []
        self.frame_ms: list[float] = []
        self._zones = {sid: sorted(rows, key=lambda r: r[1]) for sid, rows in stream_zones(scenario).items()}
        self._conflicting = {sid: {r[3] for r in rows} for sid, rows in self._zones.items()}
        self._exits: dict[tuple[str, Hashable], tuple[float, str]] = {}  # (veh, zone) → (exit time, stream)
        self._maps: dict[tuple[Path, Path], object] = {}
        self._path_zones: dict[str, list[tuple[Hashable, float, str]]] = {}
        self._lateral_acc: dict[str, float] = {}  # last commanded lateral acceleration (not in World)
        self._falling_back: set[str] = set()  # vehicles on their fallback plan in the last frame
        self._still_since: dict[str, float] = {}  # when each vehicle last stood still after moving
        self._last_entry: dict[str, float] = {}  # first conflict-area entry of each vehicle's last plan
        self._last_zone_entry: dict[str, dict[Hashable, float]] = {}  # per zone, of the last plan [s, absolute]
        self._committed_at: dict[str, float] = {}  # when each committed vehicle became committed [s]

    # --- per-frame context -----------------------------------------------------------------
    def _vehicle(self, world: World, i: int) -> _Veh:
        info, s = world.info[i], float(world.s_m[i])
        cur = info.stream_at(s, self.scenario) if s < info.path.length_m else None
        if cur is None:
            return _Veh(i, None, (), (), -np.inf)
        sid, off = cur
        rows = self._zones.get(sid, [])
        zones = tuple(Zone(k, s_in + off, s_out + off) for k, s_in, s_out, _ in rows)
        return _Veh(i, sid, zones, tuple(r[3] for r in rows), self.scenario.stream(sid).junction_out_s_m + off)

    def _remember_exits(self, world: World) -> None:
        """Record when each vehicle's rear leaves each conflict area on its path (all its
        streams, so that a merge area left in the frame the junction is cleared counts)."""
        now = world.time_s
        for i, info in enumerate(world.info):
            if info.veh_id not in self._path_zones:
                self._path_zones[info.veh_id] = [(k, s_out + off, sid) for sid, off in info.streams
                                                 for k, _, s_out, _ in self._zones.get(sid, [])]
            rear = float(world.s_m[i]) - info.length_m
            for k, s_out, sid in self._path_zones[info.veh_id]:
                key = (info.veh_id, k)
                if rear >= s_out and key not in self._exits:
                    late = (rear - s_out) / max(float(world.speed_mps[i]), 0.1)
                    self._exits[key] = (now - min(late, STEP_S), sid)
        for key in [k for k, (t, _) in self._exits.items() if t < now - self.cfg.exit_memory_s]:
            del self._exits[key]
        if len(self._path_zones) > 2 * world.n + 64:  # forget vehicles that left
            present = set(world.ids)
            self._path_zones = {v: z for v, z in self._path_zones.items() if v in present}

    def _static(self, world: World, vehs: list[_Veh], mask: np.ndarray,
                queued: np.ndarray) -> dict[tuple[Hashable, str], list]:
        """Rows (veh, t_enter, t_exit, gap) per (zone, stream of the occupant): predicted HVs and
        recent exits of everybody.

        An HV leaves a zone as at constant speed; a free one (``queued`` False) may also arrive
        early by speeding up to its v*. A queued HV is held by its leader, so its arrival is taken
        at constant speed too: assuming both early arrival and late exit would, for an HV
        creeping in a queue, block the area for a minute and starve the very CAVs it waits for.
        An HV standing or crawling (below ``hv_crawl_mps``, the HV norm's waiting speed) before
        the area is waiting (the HV norm, :mod:`ncl_sumo.models.hv_rules`): its position is
        known and it starts from rest, so it reserves nothing there. Predicting it at its crawl
        (arriving early, leaving at 0.1 m/s after minutes) held committed CAVs in the junction
        while those HVs waited for them (case2 gridlocks).
        """
        lat = self.cfg.lattice
        rows: dict[tuple[Hashable, str], list] = {}
        for (vid, key), (t_exit, sid) in self._exits.items():
            rows.setdefault((key, sid), []).append((vid, -np.inf, t_exit - world.time_s, None))
        for vh in vehs:
            if mask[vh.i] or vh.stream is None:
                continue
            s, v, L = float(world.s_m[vh.i]), max(float(world.speed_mps[vh.i]), 0.0), world.info[vh.i].length_m
            vmax = max(world.info[vh.i].driver.vstar_mps, v)
            for z in vh.zones:
                lo, hi = z.s_in_m - lat.hv_margin_m, z.s_out_m + lat.hv_margin_m + L  # front enters / rear leaves
                if s >= hi:
                    continue
                if s < z.s_in_m and v < self.cfg.hv_crawl_mps:
                    continue  # standing or crawling before it: waiting, its position is known
                if v <= 1e-3:  # standing in the zone: there for good
                    te, tx = -np.inf, np.inf
                else:
                    if s >= lo:
                        te = -np.inf
                    else:
                        te = (lo - s) / v if queued[vh.i] else earliest_s(lo - s, v, vmax, lat.accel_max_mps2)
                    tx = (hi - s) / v
                rows.setdefault((z.key, vh.stream), []).append((world.ids[vh.i], te, tx, lat.hv_gap_s))
        return rows

    def _static_for(self, vid: str, s_m: float, vh: _Veh, rows: dict, mask_cav: dict[str, bool]) -> Reservations:
        """The static rows that concern vehicle ``vid`` at ``s_m``. Zones it has entered are
        skipped: the gap to whoever left before was checked when it entered."""
        lat = self.cfg.lattice
        z_idx, te, tx, gap = [], [], [], []
        for k, (z, other) in enumerate(zip(vh.zones, vh.others)):
            if s_m >= z.s_in_m:
                continue
            for owner, a, b, g in rows.get((z.key, other), ()):
                if owner == vid:
                    continue
                z_idx.append(k)
                te.append(a)
                tx.append(b)
                gap.append(g if g is not None else (lat.cav_gap_s if mask_cav.get(owner, False) else lat.hv_gap_s))
        return Reservations.of(z_idx, te, tx, gap) if z_idx else Reservations()

    def _prediction(self, world: World, j: int) -> tuple[np.ndarray, np.ndarray]:
        """A non-planned leader: constant speed, or its current braking until it stops."""
        t = self.cfg.lattice.t_s
        v0, a0 = max(float(world.speed_mps[j]), 0.0), min(float(world.accel_mps2[j]), 0.0)
        tt = np.minimum(t, v0 / -a0) if a0 < 0 else t
        return float(world.s_m[j]) + v0 * tt + 0.5 * a0 * tt**2, np.maximum(v0 + a0 * tt, 0.0)

    def _map(self, a: Path, b: Path):
        key = (a, b)  # Paths hash by identity; the key keeps them alive, so ids cannot be reused
        if key not in self._maps:
            self._maps[key] = path_map(a, b)
        return self._maps[key]

    def _track(self, world: World, i: int, j: int, front_s: np.ndarray, speed: np.ndarray) -> LeaderTrack | None:
        f = self._map(world.info[i].path, world.info[j].path)
        if f is None:
            return None
        return LeaderTrack(f(front_s - world.info[j].length_m), speed)

    # --- the frame -------------------------------------------------------------------------
    def decide(self, world: World, mask: np.ndarray) -> Commands:
        tic = time.perf_counter()
        cmd = _Frame(self, world, np.asarray(mask, dtype=bool)).run()
        self.frame_ms.append((time.perf_counter() - tic) * 1e3)
        return cmd


class _Frame:
    """Everything computed for one :meth:`NCLController.decide` call."""

    def __init__(self, ctrl: NCLController, world: World, mask: np.ndarray):
        self.c, self.w, self.mask = ctrl, world, mask
        self.lat = ctrl.cfg.lattice
        self.vehs = [ctrl._vehicle(world, i) for i in range(world.n)]
        ctrl._remember_exits(world)
        self.planned = [int(i) for i in np.flatnonzero(mask) if world.s_m[i] < world.info[i].path.length_m]
        still = {}
        for i in range(world.n):
            if world.speed_mps[i] < ctrl.cfg.lattice.stop_speed_mps:
                still[world.ids[i]] = ctrl._still_since.get(world.ids[i], world.time_s)
        ctrl._still_since = still
        self.leader = self._leaders()
        queued = np.zeros(world.n, dtype=bool)
        for i in range(world.n):
            j = int(self.leader[i])
            if j >= 0 and not mask[i]:
                gap = float(world.s_m[j]) - world.info[j].length_m - float(world.s_m[i])  # approximate, own path
                queued[i] = gap < ctrl.cfg.queue_gap_m
        rows = ctrl._static(world, self.vehs, mask, queued)
        mask_cav = {world.ids[i]: bool(mask[i]) for i in range(world.n)}
        egos, statics = [], []
        for i in self.planned:
            egos.append(self._ego(i))
            statics.append(ctrl._static_for(world.ids[i], float(world.s_m[i]), self.vehs[i], rows, mask_cav))
        self.planners: dict[int, EgoPlanner] = dict(zip(self.planned, make_planners(egos, statics, self.lat)))
        self.final: dict[int, Plan] = {}
        self.level: dict[int, int] = {}
        self.memo: dict[tuple, Plan] = {}
        self.shared: dict[tuple[int, str | None], list[tuple[int, Hashable]]] = {}
        self.tracks: dict[tuple[int, int], LeaderTrack | None] = {}
        self.remain: dict[int, tuple[Plan, float]] = {}  # holds the plan so that its id stays unique
        self.committed = {i for i in self.planned if self._is_committed(i)}
        since = ctrl._committed_at
        ctrl._committed_at = {world.ids[i]: since.get(world.ids[i], world.time_s) for i in self.committed}

    def _is_committed(self, i: int) -> bool:
        """[D12] A vehicle is committed once it can no longer stop before its first conflict area
        (where the planner deems it entered, margin included) braking as hard as the lattice may:
        it will enter that area whatever the allocation, so every allocation must plan around it."""
        ego = self.planners[i].ego
        if not np.isfinite(ego.junction_out_s_m) or not ego.zones:
            return False
        entry = ego.commit_s_m - self.lat.zone_margin_m
        return ego.s_m + braking_distance_m(ego.v_mps, self.lat) > entry + _TOL_M

    def _leaders(self) -> np.ndarray:
        """The vehicle whose rear is nearest ahead on each planned vehicle's path (-1: none),
        found through the path maps, so that vehicles on a diverging connection still count
        until they are clear (SUMO's same-lane leader loses them as soon as the front turns)."""
        w = self.w
        lead = np.full(w.n, -1, dtype=int)
        groups: dict[Path, list[int]] = {}
        for j, inf in enumerate(w.info):
            groups.setdefault(inf.path, []).append(j)
        rears = {p: np.array([w.s_m[j] - w.info[j].length_m for j in js]) for p, js in groups.items()}
        for i in range(w.n):  # planned CAVs follow their leaders; HVs' leaders tell who is queued
            pa, s_i, rear_i = w.info[i].path, float(w.s_m[i]), float(w.s_m[i]) - w.info[i].length_m
            best = np.inf
            for pb, js in groups.items():
                f = self.c._map(pa, pb)
                if f is None:
                    continue
                r = f(rears[pb])
                for j, rj in zip(js, r):
                    if j != i and rj > rear_i and rj - s_i < best:  # NaN compares False
                        best, lead[i] = rj - s_i, j
        return lead

    def _ego(self, i: int) -> Ego:
        w, vh, info = self.w, self.vehs[i], self.w.info[i]
        s, v = float(w.s_m[i]), max(float(w.speed_mps[i]), 0.0)
        stops: tuple[float, ...] = ()
        follow: tuple[float, ...] = ()
        j = self.leader[i]
        if j >= 0:  # behind the leader where it is now and where braking would leave it; its speed
            s_pred, _ = self.c._prediction(w, j)
            tr = self.c._track(w, i, j, np.array([w.s_m[j], s_pred[-1]]), np.zeros(2))
            if tr is not None:
                stops = tuple(float(x) - self.lat.min_gap_m for x in tr.rear_s_m if np.isfinite(x))
                follow = (max(float(w.speed_mps[j]), 0.0),)
        dd = v * float(np.sin(wrap_angle(w.yaw_rad[i] - info.path.heading(s))))
        ddd = self.c._lateral_acc.get(info.veh_id, 0.0)
        return Ego(info.path, s, v, float(w.accel_mps2[i]), float(w.d_m[i]), dd, ddd, info.driver.vstar_mps,
                   info.driver.theta, info.length_m, vh.zones, vh.junction_out_s_m, stops, follow)

    def leader_track(self, i: int, plans: dict[int, Plan] | None) -> LeaderTrack | None:
        """Leader of i: its plan in this allocation, else its final plan, else a prediction."""
        j = int(self.leader[i])
        if j < 0:
            return None
        p = (plans or {}).get(j) or self.final.get(j)
        key = (i, id(p) if p is not None else -1)
        if key not in self.tracks:
            front, speed = (p.s_m, p.v_mps) if p is not None else self.c._prediction(self.w, j)
            self.tracks[key] = self.c._track(self.w, i, j, front, speed)
        return self.tracks[key]

    def _shared(self, i: int, stream: str | None) -> list[tuple[int, Hashable]]:
        """(index, key) of i's zones shared with ``stream``."""
        hit = self.shared.get((i, stream))
        if hit is None:
            vh = self.vehs[i]
            hit = [(k, z.key) for k, (z, other) in enumerate(zip(vh.zones, vh.others)) if other == stream]
            self.shared[(i, stream)] = hit
        return hit

    def plan(self, i: int, lead: LeaderTrack | None, avoid: list[tuple[int, Plan]]) -> Plan:
        """i's lattice plan behind ``lead`` keeping the CAV gap to the windows of ``avoid``."""
        z_idx, te, tx = [], [], []
        used = []
        for j, p in avoid:
            win_of = p.window_of
            for k, key in self._shared(i, self.vehs[j].stream):
                win = win_of.get(key)
                if win is not None and win[0] < np.inf and win[1] > -np.inf:
                    z_idx.append(k)
                    te.append(win[0])
                    tx.append(win[1])
                    used.append(id(p))
        key = (i, id(lead), tuple(sorted(set(used))))
        if key not in self.memo:
            res = Reservations.of(z_idx, te, tx, self.lat.cav_gap_s) if z_idx else Reservations()
            self.memo[key] = self.planners[i].plan(Occupancy(res, lead))
        return self.memo[key]

    def run(self) -> Commands:
        w = self.w
        by_junction: dict[str, dict[str, list[int]]] = {}
        free = []
        for i in self.planned:
            sid = self.vehs[i].stream
            if sid is None:
                free.append(i)
            else:
                by_junction.setdefault(sid.split(":", 1)[0], {}).setdefault(sid, []).append(i)
        for i in sorted(free, key=lambda i: -w.s_m[i]):  # cleared every junction: follow the leader
            self.final[i] = self.plan(i, self.leader_track(i, None), [])
            self.level[i] = -1
        events = {"fallback": 0}
        for jid in sorted(by_junction):
            streams = {s: sorted(v, key=lambda i: -w.s_m[i]) for s, v in by_junction[jid].items()}
            self._plan_committed([i for v in streams.values() for i in v if i in self.committed])
            open_ = {s: [i for i in v if i not in self.committed] for s, v in streams.items()}
            open_ = {s: v for s, v in open_.items() if v}
            alloc, plans = self._play(self.c.scenario.junction(jid), open_, streams) if open_ else ({}, {})
            self.c.allocation_log.append((w.time_s, jid, alloc))
            for s, members in open_.items():
                for i in members:
                    self.final[i], self.level[i] = plans[i], alloc[s]
        # A fallback is counted once when a vehicle falls back (a vehicle stuck in the junction
        # falls back every frame until a gap opens); ``fallback_frames`` counts vehicle-frames.
        now = {w.ids[i] for i in self.planned if self.final[i].fallback}
        events["fallback"] = len(now - self.c._falling_back)
        events["fallback_frames"] = len(now)
        self.c._falling_back = now
        return self._commands(events)

    def _commit_order(self, members: list[int]) -> list[int]:
        """The fixed order in which committed vehicles [D12] are planned: by when they became
        committed (a later commitment never reorders, hence never slows, an earlier one), and
        among those committed in the same frame by who their last plans had first at every
        conflict area they share (those plans were separated when they were made, so this
        order keeps them feasible); then by first entry, then furthest past the commitment point."""
        w, c = self.w, self.c
        entry = {i: c._last_zone_entry.get(w.ids[i], {}) for i in members}

        def key(i: int) -> tuple:
            return (c._last_entry.get(w.ids[i], np.inf), -(w.s_m[i] - self.planners[i].ego.commit_s_m), w.ids[i])

        def before(j: int, i: int) -> bool:  # j's last plan entered a zone shared with i first
            return any(t < entry[i][k] for k, t in entry[j].items() if k in entry[i])

        groups: dict[float, list[int]] = {}
        for i in members:
            groups.setdefault(c._committed_at.get(w.ids[i], w.time_s), []).append(i)
        order: list[int] = []
        for t in sorted(groups):
            todo = sorted(groups[t], key=key)
            while todo:  # topological order of "before"; a cycle (rare) falls back to the key
                head = next((i for i in todo if not any(before(j, i) for j in todo if j != i)), todo[0])
                order.append(head)
                todo.remove(head)
        return order

    def _plan_committed(self, members: list[int]) -> None:
        """Committed vehicles [D12] are planned before the game, whatever the allocation, each
        behind its leader and keeping the gap to the committed vehicles planned before it, in
        :meth:`_commit_order`. A committed vehicle standing still (it could not keep a gap and
        stopped) is where it is for everyone planned before it too: its standstill is avoided
        until its own plan moves it. Their plans are level 0 (``self.level``) and every
        allocation avoids them."""
        w = self.w
        order = self._commit_order(members)
        standing = {i for i in order if w.speed_mps[i] < self.lat.stop_speed_mps}
        done: list[tuple[int, Plan]] = []
        for k, i in enumerate(order):
            conflicting = self.c._conflicting.get(self.vehs[i].stream, ())
            avoid = [(j, p) for j, p in done if self.vehs[j].stream in conflicting]
            avoid += [(j, self.planners[j].fallback()) for j in order[k + 1:]
                      if j in standing and self.vehs[j].stream in conflicting]
            self.final[i] = self.plan(i, self.leader_track(i, None), avoid)
            self.level[i] = 0
            done.append((i, self.final[i]))

    def _play(self, junction: Junction, streams: dict[str, list[int]],
              members: dict[str, list[int]]) -> tuple[dict[str, int], dict[int, Plan]]:
        """The game among the uncommitted vehicles ``streams``; ``members`` also holds each
        stream's committed vehicles (planned already), which count in d̄."""
        ids = sorted(streams)
        conflicting = self.c._conflicting
        # Level-0 plans (allocation independent) give the first-come order of level 2 [D10].
        level0 = self._plans_for({s: 0 for s in ids}, streams, {})
        arrival = {}
        for s in ids:
            win = level0[streams[s][0]].windows_s
            arrival[s] = float(win[:, 0].min()) if win.size else np.inf
        rank = {s: r for r, s in enumerate(sorted(ids, key=lambda s: (arrival[s], s)))}
        h = self.lat.n_horizon
        is_turn = {s: junction.stream(s).is_turn for s in ids}
        best = None
        seen: set[tuple] = set()
        for alloc in self._admissible(allocations(ids), streams):
            avoid = {}
            for s in ids:
                k = alloc[s]
                ahead = [o for o in ids
                         if o != s and (alloc[o] < k or (k == 2 and alloc[o] == 2 and rank[o] < rank[s]))]
                avoid[s] = [o for o in ahead if o in conflicting.get(s, ())]
            # Allocations that make every stream avoid the same streams give the same plans and
            # the same objective; the first of them is kept (ties keep the first anyway).
            same = tuple((s, tuple(sorted(avoid[s]))) for s in ids)
            if same in seen:
                continue
            seen.add(same)
            plans = level0 if all(not a for a in avoid.values()) else self._plans_for(alloc, streams, avoid)
            def plan_of(i: int) -> Plan:
                return plans[i] if i in plans else self.final[i]

            if self.c.cfg.per_vehicle_objective:  # Σ over vehicles (another reading of Algorithm 2)
                o = objective({(s, i): self._remaining(i, plan_of(i), h) for s in ids for i in members[s]},
                              {(s, i): is_turn[s] for s in ids for i in members[s]}, self.c.cfg)
            else:  # [D11]: d̄ per stream, mean over its vehicles
                d_mean = {s: sum(self._remaining(i, plan_of(i), h) for i in members[s]) / len(members[s])
                          for s in ids}
                o = objective(d_mean, is_turn, self.c.cfg)
            score = (sum(plans[i].fallback for s in ids for i in streams[s]), -o)
            if best is None or score < best[0]:
                best = (score, alloc, plans)
        return best[1], best[2]

    def _admissible(self, allocs: list[dict[str, int]], streams: dict[str, list[int]]) -> list[dict[str, int]]:
        """Liveness guard (not in the paper): streams whose front CAV has stood still for
        ``starvation_s`` go first — the longest-waiting at level 0, the next at level 1."""
        limit = self.c.cfg.starvation_s
        now = self.w.time_s
        waited = {s: now - self.c._still_since.get(self.w.ids[v[0]], now) for s, v in streams.items()}
        urgent = sorted((s for s in streams if waited[s] >= limit), key=lambda s: (-waited[s], s))
        if not urgent or len(allocs) == 1:
            return allocs
        keep = [a for a in allocs if a[urgent[0]] == 0 and (len(urgent) < 2 or a[urgent[1]] == 1)]
        return keep or allocs

    def _remaining(self, i: int, p: Plan, h: int) -> float:
        """Mean remaining path of plan p over the cost horizon's samples [m] (cached per plan)."""
        key = id(p)
        if key not in self.remain:
            self.remain[key] = (p, self.w.info[i].path.length_m - float(p.s_m[: h + 1].mean()))
        return self.remain[key][1]

    def _plans_for(self, alloc: dict[str, int], streams: dict[str, list[int]],
                   avoid: dict[str, list[str]]) -> dict[int, Plan]:
        """Every vehicle's plan under one allocation; leaders and avoided streams first."""
        plans: dict[int, Plan] = {}
        busy: set[int] = set()
        member = {i: s for s, v in streams.items() for i in v}
        fixed = [(i, self.final[i]) for i in self.committed if i in self.final]  # [D12] committed go first

        def get(i: int) -> Plan:
            if i in plans:
                return plans[i]
            if i in busy:  # a dependency cycle (rare): fall back to the free plan
                return self.plan(i, self.leader_track(i, None), [])
            busy.add(i)
            j = int(self.leader[i])
            if j >= 0 and j in member:
                get(j)
            lead = self.leader_track(i, plans)
            others = [(o_i, get(o_i)) for o in avoid.get(member[i], ()) for o_i in streams[o]]
            mine = self.c._conflicting.get(member[i], ())
            others += [(j, p) for j, p in fixed if self.vehs[j].stream in mine]
            plans[i] = self.plan(i, lead, others)
            busy.discard(i)
            return plans[i]

        for s in sorted(streams, key=lambda s: alloc[s]):
            for i in streams[s]:
                get(i)
        return plans

    def _commands(self, events: dict[str, int]) -> Commands:
        w = self.w
        idx = np.flatnonzero(self.mask)
        m = idx.size
        x, y, yaw, v, a, s, d = (np.zeros(m) for _ in range(7))
        level = np.full(m, -1, dtype=int)
        lat_acc: dict[str, float] = {}
        for k, i in enumerate(idx):
            p = self.final.get(i)
            if p is None:  # released: straight on at the current speed
                v[k] = w.speed_mps[i]
                x[k] = w.x_m[i] + v[k] * np.cos(w.yaw_rad[i]) * STEP_S
                y[k] = w.y_m[i] + v[k] * np.sin(w.yaw_rad[i]) * STEP_S
                yaw[k], s[k], d[k] = w.yaw_rad[i], w.s_m[i] + v[k] * STEP_S, w.d_m[i]
                continue
            s[k], d[k] = p.s_m[1], p.d_m[1]
            v[k], a[k] = max(float(p.v_mps[1]), 0.0), p.a_mps2[1]
            xy, heading = w.info[i].path.to_cartesian(s[k], d[k])
            x[k], y[k] = xy[0], xy[1]
            yaw[k] = float(heading) + (float(np.arctan2(p.dd_mps[1], v[k])) if v[k] > 0.1 else 0.0)
            level[k] = self.level.get(i, -1)
            lat_acc[w.ids[i]] = float(p.ddd_mps2[1])
        self.c._lateral_acc = lat_acc
        # When each plan enters its first conflict area [s, absolute; −inf: entered]: the order of commitment.
        self.c._last_entry = {w.ids[i]: w.time_s + float(p.windows_s[:, 0].min(initial=np.inf))
                              for i, p in self.final.items()}
        self.c._last_zone_entry = {w.ids[i]: {k: w.time_s + float(e) for k, e in zip(p.zone_keys, p.windows_s[:, 0])}
                                   for i, p in self.final.items()}
        return Commands([w.ids[i] for i in idx], x, y, yaw, v, a, s, d, level, events)

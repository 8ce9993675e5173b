"""One frame of the NCL game (:class:`Frame`): commitment, level-k planning of every
allocation, the choice of the best one, and the commands (the steps are listed in
:mod:`ncl_sumo.controllers.ncl`).

A frame is a function of (the controller's fixed context, the world, the :class:`Memory` of the
previous frame): :meth:`Frame.run` returns the commands and the next :class:`Memory`, and
touches nothing else, so one frame can be replayed and tested on its own.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ncl_sumo.config import STEP_S
from ncl_sumo.controllers.ncl_game import allocations, objective, same_order
from ncl_sumo.geometry import wrap_angle
from ncl_sumo.models.lattice import CHECKS, Ego, EgoPlanner, LeaderTrack, Occupancy, Plan, Reservations, make_planners
from ncl_sumo.models.lattice_types import time_mean
from ncl_sumo.models.leaders import path_leaders
from ncl_sumo.world import Commands, Junction, World

if TYPE_CHECKING:
    from ncl_sumo.controllers.ncl import NCLController

_TOL_M = 1e-6
_CONTINUE_MAX_S = 0.25  # a last plan older than this (a skipped frame) is not continued
_CONTINUE_TOL_M, _CONTINUE_TOL_MPS = 0.2, 0.1  # ... nor one the vehicle did not follow


@dataclass(frozen=True)
class Memory:
    """Everything NCL carries from one frame to the next, keyed by vehicle id.

    exits: (vehicle, zone) → (when its rear left that conflict area [s], its stream), for the
        separation to whoever left recently.
    still_since: since when each vehicle has been waiting (slower than ``waiting_speed_mps``).
    committed_at: when each committed vehicle [D12] became committed [s].
    commit_stream: the stream on which it committed (commitment holds until it leaves it).
    last_entry: when each vehicle's last plan entered its first conflict area [s, absolute].
    last_zone_entry: the same per conflict area.
    lateral_acc: the last commanded lateral acceleration (the world does not report it).
    falling_back: vehicles on their fallback plan in the last frame (a fallback counts once).
    urgent: stream fronts the starvation guard put first in the last frame; their wait clock
        holds until they commit, however fast they start.
    last_plan: each vehicle's final plan of the last frame that was not a fallback, as (when it
        was made [s], its s, v, a on the lattice grid): continued, it is one more candidate.
    last_order: per junction, the streams in the game and the chosen allocation's (stream, stream
        it plans around) pairs, for ``allocation_hysteresis``.
    """

    exits: Mapping[tuple[str, Hashable], tuple[float, str]] = field(default_factory=dict)
    still_since: Mapping[str, float] = field(default_factory=dict)
    committed_at: Mapping[str, float] = field(default_factory=dict)
    commit_stream: Mapping[str, str] = field(default_factory=dict)
    last_entry: Mapping[str, float] = field(default_factory=dict)
    last_zone_entry: Mapping[str, Mapping[Hashable, float]] = field(default_factory=dict)
    lateral_acc: Mapping[str, float] = field(default_factory=dict)
    falling_back: frozenset[str] = frozenset()
    urgent: frozenset[str] = frozenset()
    # arrays: not in ==; compare them with np.array_equal
    last_plan: Mapping[str, tuple[float, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=dict, compare=False)
    last_order: Mapping[str, tuple[frozenset[str], frozenset[tuple[str, str]]]] = field(default_factory=dict)


def _order(avoid: Mapping[str, list[str]]) -> frozenset[tuple[str, str]]:
    """An allocation's order: the (stream, stream it plans around) pairs."""
    return frozenset((s, o) for s, others in avoid.items() for o in others)


class Frame:
    """Everything computed for one :meth:`NCLController.decide` call."""

    def __init__(self, ctrl: NCLController, world: World, mask: np.ndarray, memory: Memory = Memory()):
        self.c, self.w, self.mask, self.mem = ctrl, world, mask, memory
        self.lat = ctrl.cfg.lattice
        self.allocations: list[tuple[float, str, dict[str, int]]] = []  # (time, junction, chosen allocation)
        self.vehs = [ctrl.vehicle(world, i) for i in range(world.n)]
        self.exits = ctrl.remember_exits(world, memory.exits)
        self.planned = [int(i) for i in np.flatnonzero(mask) if world.s_m[i] < world.info[i].path.length_m]
        self.still_since = {world.ids[i]: memory.still_since.get(world.ids[i], world.time_s) for i in range(world.n)
                            if world.speed_mps[i] < ctrl.cfg.waiting_speed_mps}  # creeping up a few cm is still waiting
        self.urgent: set[str] = set()  # fronts the guard puts first this frame (Memory.urgent)
        self.leader = self._leaders()
        own, self.ordered = self._make_planners()
        self.relaxed: set[int] = set()  # committed vehicles that kept less than the separation this frame
        self.waited: set[int] = set()  # committed vehicles planned to wait short of their first area instead
        self.order: dict[str, tuple[frozenset[str], frozenset[tuple[str, str]]]] = {}  # Memory.last_order
        self.final: dict[int, Plan] = {}
        self.level: dict[int, int] = {}
        self.memo: dict[tuple, Plan] = {}
        # Why vehicles fell back: the memo key of each vehicle's last query, the (windows, leader)
        # of the queries that gave a fallback, and the query of each final fallback plan.
        self.last_key: dict[int, tuple] = {}
        self.queries: dict[tuple, tuple[Reservations, LeaderTrack | None]] = {}
        self.fell: dict[int, tuple] = {}
        self.why: dict[int, tuple[dict[int, Plan], dict[int, tuple]]] = {}  # id(plans) → (plans, i → key)
        self.shared: dict[tuple[int, str | None], list[tuple[int, Hashable]]] = {}
        self.tracks: dict[tuple[int, int], LeaderTrack | None] = {}
        self.remain: dict[int, tuple[Plan, float]] = {}  # holds the plan so that its id stays unique
        self.own = own  # committed by their own state (the others joined through _yielded_to)
        sticky = {i for i in self.planned
                  if self.vehs[i].stream is not None and memory.commit_stream.get(world.ids[i]) == self.vehs[i].stream}
        self.committed = self._yielded_to(own | sticky | self.ordered)  # committed stays committed on its stream
        since = memory.committed_at
        self.committed_at = {world.ids[i]: since.get(world.ids[i], world.time_s) for i in self.committed}
        self.commit_stream = {world.ids[i]: str(self.vehs[i].stream) for i in self.committed}

    def _make_planners(self) -> tuple[set[int], set[int]]:
        """Every planned vehicle's lattice (``self.planners``) with its static reservations
        (``self.statics``); returns those committed by their own state [D12], and those that join
        the CAVs' committed order only (``GameConfig.cav_order_decel_mps2``)."""
        w, ctrl = self.w, self.c
        queued = self._queued()
        on = ctrl.hv_claims is not None and np.isfinite(ctrl.cfg.hv_claim_s)  # hv_claim_s = inf: off
        self._claims = ctrl.hv_claims() if on else {}
        waits = ctrl.hv_waits() if ctrl.hv_waits is not None and ctrl.cfg.hv_norm_waits else {}
        rows = ctrl.static_rows(w, self.vehs, self.mask, queued, self.exits, self._starving_hvs(queued), waits)
        mask_cav = {w.ids[i]: bool(self.mask[i]) for i in range(w.n)}
        egos = [self._ego(i) for i in self.planned]
        committed = [self._committed_ego(e) for e in egos]
        claims = self._claims
        statics = [ctrl.static_for(w.ids[i], float(w.s_m[i]), self.vehs[i], rows, mask_cav, c,
                                   claims.get(w.ids[i], -np.inf))
                   for i, c in zip(self.planned, committed)]
        self.planners: dict[int, EgoPlanner] = dict(zip(self.planned, make_planners(egos, statics, self.lat)))
        self.statics = dict(zip(self.planned, statics))
        decel = ctrl.cfg.cav_order_decel_mps2
        ordered = {i for i, e in zip(self.planned, egos) if decel > 0 and self._committed_ego(e, decel)}
        return {i for i, c in zip(self.planned, committed) if c}, ordered

    def _starving_hvs(self, queued: np.ndarray) -> dict[int, float]:
        """HVs before their junction entry, not queued, whose claim under the HV norm is at least
        ``hv_claim_s`` old → that claim (they reserve their areas, see
        ``NCLController.static_rows``)."""
        w, limit = self.w, self.c.cfg.hv_claim_s
        out: dict[int, float] = {}
        if not self._claims:
            return out
        for i in range(w.n):
            claim = self._claims.get(w.ids[i], -np.inf)
            if (claim >= limit and not self.mask[i] and not queued[i] and self.vehs[i].stream is not None
                    and float(w.s_m[i]) < self.vehs[i].junction_in_s_m):
                out[i] = claim
        return out

    def _queued(self) -> np.ndarray:
        """(n,) uncontrolled vehicles close behind their leader (see ``NCLController.static_rows``)."""
        w = self.w
        queued = np.zeros(w.n, dtype=bool)
        for i in range(w.n):
            j = int(self.leader[i])
            if j >= 0 and not self.mask[i]:
                gap = float(w.s_m[j]) - w.info[j].length_m - float(w.s_m[i])  # approximate, own path
                queued[i] = gap < self.c.cfg.queue_gap_m
        return queued

    def _committed_ego(self, ego: Ego, decel_mps2: float | None = None) -> bool:
        """[D12] A vehicle is committed once it can no longer stop before its hold line
        (:meth:`~ncl_sumo.models.lattice_types.Ego.hold_s_m`: the junction entry or the first
        conflict area, whichever comes first) braking at ``hv_commit_decel_mps2`` — the HVs'
        norm's own commitment, so that CAVs and HVs agree on who is committed. Every allocation
        plans around it, and it ignores HVs that can still stop (they wait for it).

        Committing at the lattice's hardest braking instead let the receding-horizon game
        re-order a car 5 m from the line at 4.4 m/s: it braked hard and stopped there (most of
        NCL's stops at 300 veh/h)."""
        if not np.isfinite(ego.junction_out_s_m) or not ego.zones:
            return False
        line = ego.hold_s_m(self.lat.zone_margin_m)
        stop_m = max(ego.v_mps, 0.0) ** 2 / (2.0 * (decel_mps2 or self.c.cfg.hv_commit_decel_mps2))
        return ego.s_m + stop_m > line + _TOL_M

    def _yielded_to(self, committed: set[int]) -> set[int]:
        """``committed`` plus every vehicle that the last plan of one in the set let go first at
        a conflict area they share, repeatedly: the order of commitment keeps the order the
        last plans had (``_commit_order``), so a car that commits while yielding to a farther
        one keeps yielding instead of taking its slot (the farther one would then have to brake
        hard). These join the committed order only; they still plan around every HV.

        Only a plan that enters the area within its horizon lets anyone go first there: a plan
        that waits beyond it has placed itself after nobody. Counted as letting everybody go
        first, a committed car waiting at its line pulled every later arrival on a crossing
        stream into the committed order ahead of itself, frame after frame, and waited for good
        (four-arm two-lane net, NCL, ROP 1, seed 4: 30 s at its line while 22 cars crossed)."""
        w, m = self.w, self.mem.last_zone_entry
        out, todo = set(committed), list(committed)
        uncommitted = [i for i in self.planned if i not in out and self.vehs[i].stream is not None]
        while todo:
            a = todo.pop()
            ea = m.get(w.ids[a], {})
            for b in list(uncommitted):
                eb = m.get(w.ids[b], {})
                if self.vehs[b].stream in self.c.conflicting.get(self.vehs[a].stream, ()) and \
                        any(t < ea[k] for k, t in eb.items() if k in ea and ea[k] < np.inf):
                    out.add(b)
                    todo.append(b)
                    uncommitted.remove(b)
        return out

    def _leaders(self) -> np.ndarray:
        """The vehicle whose rear is nearest ahead on each planned vehicle's path (-1: none),
        found through the path maps, so that vehicles on a diverging connection still count
        until they are clear (SUMO's same-lane leader loses them as soon as the front turns)."""
        w = self.w  # planned CAVs follow their leaders; HVs' leaders tell who is queued
        return path_leaders([inf.path for inf in w.info], w.s_m, np.array([inf.length_m for inf in w.info]),
                            self.c.path_map)[0]

    def _ego(self, i: int) -> Ego:
        w, vh, info = self.w, self.vehs[i], self.w.info[i]
        s, v = float(w.s_m[i]), max(float(w.speed_mps[i]), 0.0)
        stops: tuple[float, ...] = ()
        follow: tuple[float, ...] = ()
        rear: tuple[float, ...] = ()
        j = self.leader[i]
        if j >= 0:  # behind the leader where it is now and where braking would leave it; its speed
            s_pred, _ = self.c.prediction(w, j)
            tr = self.c.track(w, i, j, np.array([w.s_m[j], s_pred[-1]]), np.zeros(2))
            if tr is not None:
                stops = tuple(float(x) - self.lat.min_gap_m for x in tr.rear_s_m if np.isfinite(x))
                if np.isfinite(tr.rear_s_m[0]):
                    follow, rear = (max(float(w.speed_mps[j]), 0.0),), (float(tr.rear_s_m[0]),)
        dd = v * float(np.sin(wrap_angle(w.yaw_rad[i] - info.path.heading(s))))
        ddd = self.mem.lateral_acc.get(info.veh_id, 0.0)
        return Ego(info.path, s, v, float(w.accel_mps2[i]), float(w.d_m[i]), dd, ddd, info.driver.vstar_mps,
                   info.driver.theta, info.length_m, vh.zones, vh.junction_out_s_m, stops, follow, rear,
                   vh.junction_in_s_m, w.time_s, self._continuation(info.veh_id, s, v))

    def _continuation(self, vid: str, s_m: float, v_mps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The last frame's plan of ``vid`` from now on the lattice grid (beyond its end at its
        final speed), shifted to where the vehicle is; None if there is none or the vehicle is
        not where that plan put it (it was not executed). Traced in the 8-vehicle case (seed 4):
        a car inserted at 3.31 m/s behind a leader planned every frame to reach 3.9 m/s within
        1 s, yet each frame executed only the soft first step of a new quartic from its current
        acceleration, and took 3.5 s to reach v* where Batch's took 0.6 s."""
        hit = self.mem.last_plan.get(vid)
        if hit is None:
            return None
        t0, ps, pv, pa = hit
        t = self.lat.t_s
        tq = t + (self.w.time_s - t0)
        if not 0.0 < tq[0] <= _CONTINUE_MAX_S:
            return None
        end = float(t[-1])
        sc, vc, ac = np.interp(tq, t, ps), np.interp(tq, t, pv), np.interp(tq, t, pa)
        past = tq > end
        if past.any():
            sc[past] = ps[-1] + pv[-1] * (tq[past] - end)
            vc[past], ac[past] = pv[-1], 0.0
        if abs(sc[0] - s_m) > _CONTINUE_TOL_M or abs(vc[0] - v_mps) > _CONTINUE_TOL_MPS:
            return None
        return sc + (s_m - sc[0]), vc, ac

    def leader_track(self, i: int, plans: dict[int, Plan] | None) -> LeaderTrack | None:
        """Leader of i: its plan in this allocation, else its final plan, else a prediction."""
        j = int(self.leader[i])
        if j < 0:
            return None
        p = (plans or {}).get(j) or self.final.get(j)
        key = (i, id(p) if p is not None else -1)
        if key not in self.tracks:
            front, speed = (p.s_m, p.v_mps) if p is not None else self.c.prediction(self.w, j)
            self.tracks[key] = self.c.track(self.w, i, j, front, speed)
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
        z_idx, te, tx, gap = [], [], [], []
        used = []
        slack = 0.0 if i in self.committed else self.c.cfg.plan_slack_s
        free = self.c.cav_free
        for j, p in avoid:
            win_of = p.window_of
            g = self.lat.cav_gap_s + (0.0 if j in self.committed else slack)
            for k, key in self._shared(i, self.vehs[j].stream):
                if key in free:  # bodies never touch there: no separation between CAVs
                    continue
                win = win_of.get(key)
                if win is not None and win[0] < np.inf and win[1] > -np.inf:
                    z_idx.append(k)
                    te.append(win[0])
                    tx.append(win[1])
                    gap.append(g)
                    used.append(id(p))
        key = (i, id(lead), tuple(sorted(set(used))))
        if key not in self.memo:
            res = Reservations.of(z_idx, te, tx, gap) if z_idx else Reservations()
            p = self.planners[i].plan(Occupancy(res, lead))
            if p.fallback and i in self.own:
                p = self._relaxed(i, res, lead, p)
            self.memo[key] = p
            if p.fallback:
                self.queries[key] = (res, lead)
        self.last_key[i] = key
        return self.memo[key]

    def _final(self, i: int, p: Plan, key: tuple | None) -> None:
        """i's plan for this frame, and the query it came from if it is a fallback."""
        self.final[i] = p
        if p.fallback and key is not None:
            self.fell[i] = key

    def _rejections(self, fallen: list[int]) -> dict[str, int]:
        """Events ``lattice_reject_<check>``: over the vehicles on a fallback plan this frame,
        how many candidates each named check of the lattice rejected in the query that gave
        that plan (:meth:`~ncl_sumo.models.lattice.EgoPlanner.rejections`; a committed vehicle's
        full-separation query, before any relaxation)."""
        total = dict.fromkeys(CHECKS, 0)
        for i in fallen:
            if i in self.fell:
                res, lead = self.queries[self.fell[i]]
                for name, n in self.planners[i].rejections(Occupancy(res, lead)).items():
                    total[name] += n
        return {f"lattice_reject_{name}": n for name, n in total.items() if n}

    def _relaxed(self, i: int, res: Reservations, lead: LeaderTrack | None, p: Plan) -> Plan:
        """A committed vehicle [D12] with no plan that keeps every separation: the plan that
        keeps half of it, else none (entering only after the other has left). Braking hard
        instead would stop it inside an area, where it blocks every stream it crosses
        (on a skewed net a late exit of the car ahead left 0.1 s too little, and such stops
        became gridlocks). Counted as ``separation_relaxed``; a real overlap still falls back.

        With ``wait_before_area``, a vehicle not in a conflict area yet (committed only by being
        past the junction entry) with CAV plans to keep the separation to first tries a plan that
        may stop short of its first area, where a stop blocks no area, keeping every separation
        (event ``waited_before_area``). Then relaxed are first only the static windows (predicted
        HVs, past exits), where an HV may be waiting for it, keeping the full separation to other
        CAVs' plans, which are ahead of it in the committed order and so never wait for it (module
        docstring, Liveness); only a moving vehicle relaxes the CAV separation too; one standing
        (below ``stop_speed_mps``) stands (its fallback) until such a plan exists. Relaxed against a
        CAV, a car that a fallback had stopped past its line merged 0.80 s behind the CAV ahead,
        which was late behind a conservative HV (Case 3a, half conservative HVs, seed 3); and a car
        that had just set off from its line, 7.5 m short of its first area, crossed 1.06 s behind a
        CAV slowed by a conservative HV ahead of it (Case 3b's CAV point, 15 s plans, seed 1)."""
        ego, st = self.planners[i].ego, self.statics[i]
        standing = self.w.speed_mps[i] < self.lat.stop_speed_mps
        early = None
        # Only with CAV plans to keep the separation to (those ahead of it in the committed order):
        # the first in the order waited inside the junction for an HV (which the norm makes wait for
        # a committed car), then set off as the HV cleared, across a CAV that had braked hard for its
        # plan (corridor, CL, ROP 0.6, seed 1: a CAV–CAV PET of 0.20 s).
        if self.c.cfg.wait_before_area and res.size and ego.s_m < ego.commit_s_m - self.lat.stop_margin_m:
            early = dataclasses.replace(ego, junction_in_s_m=np.inf)  # its hold line at the first area
            q = EgoPlanner(early, st, self.lat).plan(Occupancy(res, lead))
            if not q.fallback:  # nothing relaxed: it waits short of the area
                self.waited.add(i)
                return q
        for scale in (0.5, 0.0):
            relaxed_static = Reservations(st.zone, st.t_enter_s, st.t_exit_s, st.gap_s * scale)
            tries = [(ego, res)] + ([(early, res)] if early is not None else [])
            if not standing:
                tries.append((ego, Reservations(res.zone, res.t_enter_s, res.t_exit_s, res.gap_s * scale)))
            for e, windows in tries:
                q = EgoPlanner(e, relaxed_static, self.lat).plan(Occupancy(windows, lead))
                if not q.fallback:
                    self.relaxed.add(i)
                    return q
        return p

    def run(self) -> tuple[Commands, Memory]:
        """The commands of this frame and the memory the next frame starts from."""
        w = self.w
        by_junction, free = self._by_junction()
        for i in sorted(free, key=lambda i: -w.s_m[i]):  # cleared every junction: follow the leader
            self._final(i, self.plan(i, self.leader_track(i, None), []), self.last_key.get(i))
            self.level[i] = -1
        for jid in sorted(by_junction):
            self._junction(jid, {s: sorted(v, key=lambda i: -w.s_m[i]) for s, v in by_junction[jid].items()})
        # A fallback is counted once when a vehicle falls back (a vehicle stuck in the junction
        # falls back every frame until a gap opens); ``fallback_frames`` counts vehicle-frames.
        now = {w.ids[i] for i in self.planned if self.final[i].fallback}
        events = {"fallback": len(now - self.mem.falling_back)}
        if self.relaxed:
            events["separation_relaxed"] = len(self.relaxed)
        if self.waited:
            events["waited_before_area"] = len(self.waited)
        events["fallback_frames"] = len(now)
        if now:
            events.update(self._rejections([i for i in self.planned if self.final[i].fallback]))
        return self._commands(events, frozenset(now))

    def _junction(self, jid: str, streams: dict[str, list[int]]) -> None:
        """One junction: its committed vehicles first, then the game among the others."""
        self._plan_committed([i for v in streams.values() for i in v if i in self.committed])
        open_ = {s: [i for i in v if i not in self.committed] for s, v in streams.items()}
        open_ = {s: v for s, v in open_.items() if v}
        alloc, plans = self._play(self.c.scenario.junction(jid), open_, streams) if open_ else ({}, {})
        self.allocations.append((self.w.time_s, jid, alloc))
        why = self.why.get(id(plans), (None, {}))[1]
        for s, members in open_.items():
            for i in members:
                self._final(i, plans[i], why.get(i))
                self.level[i] = alloc[s]

    def _by_junction(self) -> tuple[dict[str, dict[str, list[int]]], list[int]]:
        """Planned vehicles per junction and stream, and those that cleared every junction."""
        by_junction: dict[str, dict[str, list[int]]] = {}
        free = []
        for i in self.planned:
            sid = self.vehs[i].stream
            if sid is None:
                free.append(i)
            else:
                by_junction.setdefault(sid.split(":", 1)[0], {}).setdefault(sid, []).append(i)
        return by_junction, free

    def _commit_order(self, members: list[int]) -> list[int]:
        """The fixed order in which committed vehicles [D12] are planned: first by who their last
        plans had first at every conflict area they share (those plans were separated when they
        were made, so this order keeps them feasible), otherwise by when they became committed
        (a later commitment never reorders, hence never slows, an earlier one), then by first
        entry, then furthest past the commitment point.

        The last plans' order comes first because a later-committed vehicle may have gone ahead
        of an earlier one: past a committed car standing at its hold line (everyone planned
        before it avoids its standstill, see :meth:`_plan_committed`), or into a gap its slower
        plan left. Ordered by commitment alone, the earlier car then planned as if the later one
        were not there (four-arm two-lane net, CL, seed 1: a car standing 3 mm past its hold line
        since t = 111 s set off at 115 s into the area a car committed at 112 s was crossing; CAV–
        CAV PET 0.47 s)."""
        w, m = self.w, self.mem
        entry = {i: m.last_zone_entry.get(w.ids[i], {}) for i in members}

        def key(i: int) -> tuple:
            return (m.last_entry.get(w.ids[i], np.inf), -(w.s_m[i] - self.planners[i].ego.commit_s_m), w.ids[i])

        def before(j: int, i: int) -> bool:  # j's last plan entered a zone shared with i first
            return any(t < entry[i][k] for k, t in entry[j].items() if k in entry[i])

        todo = sorted(members, key=lambda i: (self.committed_at.get(w.ids[i], w.time_s), key(i)))
        order: list[int] = []
        while todo:  # topological order of "before"; a cycle (rare) falls back to commitment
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
            conflicting = self.c.conflicting.get(self.vehs[i].stream, ())
            avoid = [(j, p) for j, p in done if self.vehs[j].stream in conflicting]
            avoid += [(j, self.planners[j].fallback()) for j in order[k + 1:]
                      if j in standing and self.vehs[j].stream in conflicting]
            self._final(i, self.plan(i, self.leader_track(i, None), avoid), self.last_key.get(i))
            self.level[i] = 0
            done.append((i, self.final[i]))

    def _play(self, junction: Junction, streams: dict[str, list[int]],
              members: dict[str, list[int]]) -> tuple[dict[str, int], dict[int, Plan]]:
        """The game among the uncommitted vehicles ``streams``; ``members`` also holds each
        stream's committed vehicles (planned already), which count in d̄. Level-0 plans and the
        first-come rank, then per admissible allocation: who avoids whom, the plans, the score."""
        ids = sorted(streams)
        # Level-0 plans (allocation independent) give the first-come order of level 2 [D10].
        level0 = self._plans_for({s: 0 for s in ids}, streams, {})
        rank = self._arrival_rank(ids, streams, level0)
        is_turn = {s: junction.stream(s).is_turn for s in ids}
        best = None
        seen: set[tuple] = set()
        h = self.c.cfg.allocation_hysteresis
        last = self.mem.last_order.get(junction.junction_id)
        for alloc in self._admissible(allocations(ids), self._urgent(streams)):
            avoid = self._avoid(alloc, ids, rank)
            # Allocations that make every stream avoid the same streams give the same plans and
            # the same objective; the first of them is kept (ties keep the first anyway).
            same = tuple((s, tuple(sorted(avoid[s]))) for s in ids)
            if same in seen:
                continue
            seen.add(same)
            plans = level0 if all(not a for a in avoid.values()) else self._plans_for(alloc, streams, avoid)
            o = self._score(ids, plans, members, is_turn)
            # the last frame's order between the streams of both frames (hysteresis; 0: the paper's game)
            if h and last is not None and same_order(_order(avoid), frozenset(ids), last[1], last[0]):
                o += h * abs(o)
            score = (sum(plans[i].fallback for s in ids for i in streams[s]), -o)
            if best is None or score < best[0]:
                best = (score, alloc, plans, avoid)
        self.order[junction.junction_id] = (frozenset(ids), _order(best[3]))
        return best[1], best[2]

    def _arrival_rank(self, ids: list[str], streams: dict[str, list[int]], level0: dict[int, Plan]) -> dict[str, int]:
        """Streams ranked by when their front's level-0 plan first enters a conflict area [D10]."""
        arrival = {}
        for s in ids:
            win = level0[streams[s][0]].windows_s
            arrival[s] = float(win[:, 0].min()) if win.size else np.inf
        return {s: r for r, s in enumerate(sorted(ids, key=lambda s: (arrival[s], s)))}

    def _avoid(self, alloc: dict[str, int], ids: list[str], rank: dict[str, int]) -> dict[str, list[str]]:
        """Per stream, the conflicting streams it plans around under ``alloc``: lower levels, and
        at level 2 the level-2 streams that arrive first."""
        conflicting = self.c.conflicting
        avoid = {}
        for s in ids:
            k = alloc[s]
            ahead = [o for o in ids if o != s and (alloc[o] < k or (k == 2 and alloc[o] == 2 and rank[o] < rank[s]))]
            avoid[s] = [o for o in ahead if o in conflicting.get(s, ())]
        return avoid

    def _score(self, ids: list[str], plans: dict[int, Plan], members: dict[str, list[int]],
               is_turn: dict[str, bool]) -> float:
        """The objective O of one allocation's plans (committed members by their final plans)."""
        h, cfg = self.lat.cost_index, self.c.cfg

        def remaining(i: int) -> float:
            return self._remaining(i, plans[i] if i in plans else self.final[i], h)

        if cfg.delay_objective:  # ablation, not the paper: least total remaining distance
            return -sum(remaining(i) for s in ids for i in members[s])
        if cfg.per_vehicle_objective:  # Σ over vehicles (another reading of Algorithm 2)
            return objective({(s, i): remaining(i) for s in ids for i in members[s]},
                             {(s, i): is_turn[s] for s in ids for i in members[s]}, cfg)
        # [D11]: d̄ per stream, mean over its vehicles
        return objective({s: sum(remaining(i) for i in members[s]) / len(members[s]) for s in ids}, is_turn, cfg)

    def _urgent(self, streams: dict[str, list[int]]) -> list[str]:
        """Streams whose front CAV has waited (slower than ``waiting_speed_mps``: creeping up a
        few cm reset the clock of a left turner that waited 31 s at 500 veh/h) for
        ``starvation_s``, longest wait first. A front queued right behind a vehicle of another
        stream (same lane, another movement) waits for that one: its wait counts for the stream
        in front (giving the queued stream level 0 moved nobody while the left turner ahead of
        it starved)."""
        limit, now, w = self.c.cfg.starvation_s, self.w.time_s, self.w
        start = {s: self._wait_start(w.ids[v[0]]) for s, v in streams.items()}
        waited = {s: now - t for s, t in start.items()}
        member = {i: s for s, v in streams.items() for i in v}
        for s, v in streams.items():
            j = int(self.leader[v[0]])
            if j >= 0 and member.get(j, s) != s and waited[s] > 0.0:
                gap = float(w.s_m[j]) - w.info[j].length_m - float(w.s_m[v[0]])
                if gap < self.c.cfg.queue_gap_m:
                    waited[member[j]] = max(waited[member[j]], waited[s])
                    waited[s] = 0.0
        urgent = sorted((s for s in streams if waited[s] >= limit), key=lambda s: (-waited[s], s))
        for s in urgent:  # the clock holds until the front commits (leaves ``streams``)
            fid = w.ids[streams[s][0]]
            self.urgent.add(fid)
            self.still_since[fid] = start[s]
        return urgent

    def _wait_start(self, vid: str) -> float:
        """Since when ``vid`` has waited: while slower than ``waiting_speed_mps``, and for a front
        the guard put first, until it commits — released as soon as it reached 0.5 m/s, a
        left turner handed level 0 lost it again on its way to the line, three times (300
        veh/h, seed 4), and at 400–500 veh/h waited at its line for over 30 s."""
        now = self.w.time_s
        if vid in self.still_since:
            return self.still_since[vid]
        return self.mem.still_since.get(vid, now) if vid in self.mem.urgent else now

    def _admissible(self, allocs: list[dict[str, int]], urgent: list[str]) -> list[dict[str, int]]:
        """Liveness guard (not in the paper): the starving streams (:meth:`_urgent`) go first —
        the longest-waiting at level 0, the next at level 1."""
        if not urgent or len(allocs) == 1:
            return allocs
        keep = [a for a in allocs if a[urgent[0]] == 0 and (len(urgent) < 2 or a[urgent[1]] == 1)]
        return keep or allocs

    def _remaining(self, i: int, p: Plan, h: int) -> float:
        """Time-mean remaining path of plan p over the cost horizon [m] (cached per plan)."""
        key = id(p)
        if key not in self.remain:
            mean_s = float(time_mean(p.s_m[: h + 1], p.t_s[: h + 1]))
            self.remain[key] = (p, self.w.info[i].path.length_m - mean_s)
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
            mine = self.c.conflicting.get(member[i], ())
            others += [(j, p) for j, p in fixed if self.vehs[j].stream in mine]
            plans[i] = self.plan(i, lead, others)
            if plans[i].fallback:
                why[i] = self.last_key[i]
            busy.discard(i)
            return plans[i]

        why: dict[int, tuple] = {}
        for s in sorted(streams, key=lambda s: alloc[s]):
            for i in streams[s]:
                get(i)
        self.why[id(plans)] = (plans, why)  # holds plans, so that its id stays unique
        return plans

    def _commands(self, events: dict[str, int], falling_back: frozenset[str]) -> tuple[Commands, Memory]:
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
        # When each plan enters its first conflict area [s, absolute; −inf: entered]: the order of commitment.
        last_entry = {w.ids[i]: w.time_s + float(p.windows_s[:, 0].min(initial=np.inf))
                              for i, p in self.final.items()}
        last_zone_entry = {w.ids[i]: {k: w.time_s + float(e) for k, e in zip(p.zone_keys, p.windows_s[:, 0])}
                                   for i, p in self.final.items()}
        last_plan = {w.ids[i]: (w.time_s, p.s_m, p.v_mps, p.a_mps2) for i, p in self.final.items() if not p.fallback}
        memory = Memory(self.exits, self.still_since, self.committed_at, self.commit_stream, last_entry,
                        last_zone_entry, lat_acc, falling_back, frozenset(self.urgent), last_plan, self.order)
        return Commands([w.ids[i] for i in idx], x, y, yaw, v, a, s, d, level, events), memory

"""``--method optimal``: receding-horizon minimum-delay schedule (issue 13).

A centralised, perfect-information baseline. It is the reservation controller of
:mod:`ncl_sumo.controllers.fcfs` (requests, footprint zones, same-lane bookkeeping, HV
prediction, commitment, profile following and safety filter are all that class's) with one step
replaced: instead of granting requests one by one in arrival order, every time the set of
requests changes (a new CAV in the control zone, a plan pushed stale by the safety filter, an HV
prediction that now clashes, or every ``resolve_every_s`` if set) it solves the exact
minimum-delay programme of :mod:`ncl_sumo.models.optimal` for all uncommitted CAVs at once:

- **committed** CAVs (they can no longer stop comfortably before their gate, [D12]) keep their
  windows; those windows are fixed occupancies with the separation (buffer_s);
- **HVs** are predicted at constant speed and their windows are fixed occupancies with
  ``hv_buffer_s``, exactly as FCFS treats them;
- **same lane**: uncommitted CAVs of one entry lane keep their lane order in the programme, the
  follower's gate time at least ``(Δσ + L + gap)/v*`` after its leader's; behind a committed CAV
  or an HV the same bound (HV: FCFS's "enter a zone after the HV left it") is a not-before time;
- each CAV then drives the :mod:`ncl_sumo.models.arrival` profile that reaches its gate at its
  scheduled time (the programme's windows contain that profile's windows).

If the programme has no solution (e.g. an HV prediction leaves a vehicle no admissible time) or
HiGHS stops without one, the frame falls back to FCFS's sequential grant and counts an
``optimal_fallback`` event; nothing is relaxed silently. ``optimal_solve`` counts solves.

Decision time (issue 13): a schedule stands until the set of requests or a committed decision
changes. An uncommitted CAV pushed off its profile (the safety filter braked it behind its
leader — at 500 veh/h this was most re-solves, 402 of 447 triggers in 70 s of seed 1) re-fits
the profile that reaches its gate at its *scheduled* time from where it is, if it still can and
the new windows lie inside the scheduled ones (``optimal_refit``); otherwise everything is
re-solved. Each solve is warm-started from the last schedule's order (newcomers inserted where
they cost least) and limited to
``time_limit_s`` (0.2 s); a solve stopped there keeps the better of HiGHS's incumbent and the
warm start (``optimal_time_limit`` counts them, ``solve_log`` holds each solve's size, time and
gap; :mod:`ncl_sumo.models.optimal` states what a stopped solve guarantees). The limit trades
decision time for schedule quality at high volume (500 veh/h, 120 s, total delay, seeds 1 / 2:
0.2 s 318 / 149 s; 0.1 s with the order-only warm start 381 / 192 s, seed 2 with insertion
175 s; before this mechanism, 0.5 s and re-solving on every push: 382 / 146 s with 719 / 393
solves and 319 / 68 s of loop wall time).

Measured (``experiment case1 --methods optimal`` and ``experiment interaction8``, 10 seeds, 120 s,
separation 1.4 s; the other methods from ``docs/results/case1``, same demand per seed): mean total
delay 3.4 / 18.4 / 61.8 / 109.8 / 187.2 s at 100–500 veh/h, the lowest of all methods at every
volume (best other: Batch 3.5, Batch 23.6, CL 88.7, CL 175.1, CL 304.0 s); per seed at 300 veh/h
the lowest in 8 of 10 (seed 5: 61.3 vs NCL 60.8 s; seed 8: 126.5 vs NCL 100.0 s, with 38 completed
trips against NCL's 34). 8-vehicle case: 6.0 s against Batch 7.0 and NCL 8.4 s, the lowest in 10 of
10 seeds; delay / bound 1.23 [1.15, 1.31]. No collision, no deadlock, smallest PET 1.399 s.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ncl_sumo.controllers.fcfs import ReservationController, ReservationParams, _Rec
from ncl_sumo.models.arrival import Profiles, arrival_profiles, earliest_arrival_s, free_profile
from ncl_sumo.models.optimal import (
    InfeasibleSchedule,
    Occupied,
    ProgrammeSettings,
    Schedule,
    Vehicle,
    crossing,
    solve,
)
from ncl_sumo.models.reservation import FCFSSequencer, WindowTable
from ncl_sumo.world import Commands, Scenario, World


@dataclass(frozen=True)
class OptimalParams:
    """Settings of the optimal controller.

    Attributes:
        reservation: the shared reservation settings (buffer_s is the programme's separation, SPEC [D13]).
        time_limit_s: HiGHS time limit per solve [s]; a solve stopped early keeps the better of
            HiGHS's incumbent and the warm start (the last schedule's order), gap reported.
        resolve_every_s: also re-solve this often [s] (0: only when the set of requests or a committed decision changes).
        horizon_s: largest lateness a vehicle may be given [s].
    """

    reservation: ReservationParams = field(default_factory=ReservationParams)
    time_limit_s: float = 0.2
    resolve_every_s: float = 0.0
    horizon_s: float = 120.0


class OptimalController(ReservationController):
    """Receding-horizon MILP schedule, ``level_k = -1`` for every CAV."""

    def __init__(self, scenario: Scenario, params: OptimalParams = OptimalParams()):
        super().__init__(scenario, FCFSSequencer(), params.reservation)
        self.opt = params
        self.settings = ProgrammeSettings(separation_s=params.reservation.grant.buffer_s,
                                 lane_gap_m=params.reservation.grant.min_gap_m, crossing="fixed",
                                 horizon_s=params.horizon_s, time_limit_s=params.time_limit_s)
        self._lane_code: dict[str, int] = {}
        self._last_solve_s = -np.inf
        self._events: dict[str, int] = {}
        self._gate: dict[int, tuple[_Rec, float]] = {}  # id(request) -> (it, its gate time in the last schedule [s])
        self._force = False
        self.solve_ms: list[float] = []
        # per solve: (time [s], vehicles in the programme, binaries, wall [ms], relative gap)
        self.solve_log: list[tuple[float, int, int, float, float]] = []

    def decide(self, world: World, mask: np.ndarray) -> Commands:
        self._force = self.opt.resolve_every_s > 0 and \
            world.time_s - self._last_solve_s >= self.opt.resolve_every_s - 1e-9
        if self._force:
            for r in self._rec.values():
                if not r.committed and r.windows is not None:
                    r.stale = True
        self._events = {}
        cmds = super().decide(world, mask)
        for k, v in self._events.items():
            cmds.events[k] = cmds.events.get(k, 0) + v
        return cmds

    def _count(self, name: str) -> None:
        self._events[name] = self._events.get(name, 0) + 1

    # --- the joint schedule -------------------------------------------------------------------
    def _replan(self, world: World, index: dict[str, int], idx: np.ndarray, need: list[_Rec], pushed: bool,
                hv: WindowTable) -> None:
        now = world.time_s
        by_rec = {id(self._rec[world.ids[i]]): i for i in idx}
        moved = [r for r in self._rec.values() if r.committed and r.stale]
        for r in moved:  # committed and pushed off its profile: fastest profile, as FCFS
            self._grant(world, index, by_rec[id(r)], r, [], hv)
        # The schedule stands unless the set of vehicles or a committed decision changed: an
        # uncommitted vehicle pushed off its profile re-fits a profile to its scheduled gate time.
        if not (moved or self._force) and all(self._refit(world, by_rec[id(r)], r) for r in need if not r.committed):
            self._count("optimal_refit")
            return
        self._last_solve_s = now
        loose = self._zoned(world, by_rec, [r for r in self._rec.values() if not r.committed])
        if not loose:
            return
        try:
            vehicles = self._vehicles(world, index, by_rec, loose, hv)
            listed = [(r, v) for r, v in zip(loose, vehicles) if v is not None]
            rank = [self._gate_of(r, np.inf) for r, _ in listed]  # warm start: the last schedule's order
            sched = solve([v for _, v in listed], self._occupied(hv), self.settings, rank=rank)
        except (InfeasibleSchedule, RuntimeError):
            self._count("optimal_fallback")
            self._gate.clear()
            super()._replan(world, index, idx, loose, True, hv)
            return
        self._count("optimal_solve")
        if sched.status != "optimal":
            self._count("optimal_time_limit")
        self.solve_ms.append(sched.solve_ms)
        self.solve_log.append((now, len(listed), sched.n_binaries, sched.solve_ms, sched.gap))
        self._gate = {id(r): (r, float(g)) for (r, _), g in zip(listed, sched.gate_s)}
        self._apply(world, by_rec, loose, vehicles, sched)

    def _zoned(self, world: World, by_rec: dict[int, int], loose: list[_Rec]) -> list[_Rec]:
        """The requests with a zone on their stream; the others drive freely."""
        for r in [r for r in loose if not r.area.size]:
            i = by_rec[id(r)]
            r.plan = free_profile(r.v_mps, self._limits(world.info[i]))
            r.t0_s, r.s0_m, r.stale = world.time_s, float(world.s_m[i]), False
            r.windows = np.zeros((0, 2))
        return [r for r in loose if r.area.size]

    def _apply(self, world: World, by_rec: dict[int, int], loose: list[_Rec], vehicles: list[Vehicle | None],
               sched: Schedule) -> None:
        """Each scheduled vehicle drives the profile that reaches its gate at its scheduled time."""
        now, k = world.time_s, 0
        for r, veh in zip(loose, vehicles):
            i = by_rec[id(r)]
            s = float(world.s_m[i])
            lim = self._limits(world.info[i])
            r.t0_s, r.s0_m, r.stale = now, s, False
            if veh is None:  # behind a leader that has no window: wait before the gate
                self._stop(r, s, lim)
                continue
            t_rel = max(float(sched.gate_s[k]) - now, earliest_arrival_s(veh.d_gate_m, veh.v0_mps, lim))
            k += 1
            prof = arrival_profiles(veh.d_gate_m, veh.v0_mps, np.array([t_rel]), lim)
            if not prof.valid[0]:
                self._stop(r, s, lim)
                self._count("optimal_fallback")
                continue
            r.plan = Profiles(prof.dur_s, prof.v_mps, prof.acc_mps2, prof.valid)
            r.windows = np.column_stack([now + prof.time_at(r.s_in_m - s)[0], now + prof.time_at(r.s_clear_m - s)[0]])

    def _gate_of(self, r: _Rec, default):
        got = self._gate.get(id(r))
        return got[1] if got is not None and got[0] is r else default

    def _refit(self, world: World, i: int, r: _Rec) -> bool:
        """Re-fit vehicle i's profile to its scheduled gate time from where it is now; False (a
        new solve is needed) if it has none, cannot make it, or would leave its windows."""
        gate = self._gate_of(r, None)
        if gate is None or r.windows is None or not r.area.size:
            return False
        now, s, lim = world.time_s, float(world.s_m[i]), self._limits(world.info[i])
        d_gate = r.gate_m - s
        if d_gate <= 0 or gate - now < earliest_arrival_s(d_gate, r.v_mps, lim) - 1e-9:
            return False
        prof = arrival_profiles(d_gate, r.v_mps, np.array([gate - now]), lim)
        if not prof.valid[0]:
            return False
        w = np.column_stack([now + prof.time_at(r.s_in_m - s)[0], now + prof.time_at(r.s_clear_m - s)[0]])
        if np.any(w[:, 0] < r.windows[:, 0] - 1e-6) or np.any(w[:, 1] > r.windows[:, 1] + 1e-6):
            return False  # the scheduled windows are what the others were scheduled around
        r.plan = Profiles(prof.dur_s, prof.v_mps, prof.acc_mps2, prof.valid)
        r.t0_s, r.s0_m, r.stale = now, s, False
        return True

    def _stop(self, r: _Rec, s: float, lim) -> None:
        from ncl_sumo.models.arrival import stop_profile

        r.plan, _ = stop_profile(r.gate_m - self.params.stop_margin_m - s, r.v_mps, lim, self.params.brake_mps2)
        r.windows = None

    def _occupied(self, hv: WindowTable) -> list[Occupied]:
        fixed = [self._table_of(r) for r in self._rec.values() if r.committed and r.windows is not None]
        t = WindowTable.concat(fixed)
        keep = np.isfinite(t.t_out_s) & (t.t_out_s > -np.inf) if t.size else np.zeros(0, dtype=bool)
        out = []
        if keep.any():
            out.append(Occupied.of(t.area[keep], t.stream[keep], t.t_in_s[keep], t.t_out_s[keep],
                                   self.params.grant.buffer_s))
        if hv.size:
            out.append(Occupied.of(hv.area, hv.stream, hv.t_in_s, hv.t_out_s, self.params.grant.hv_buffer_s))
        return out

    def _sigma(self, r: _Rec) -> float:
        """The gate's position along the entry lane (gate − stop line) [m]."""
        return float(self._areas[r.stream_id][1].min()) - self.scenario.stream(r.stream_id).junction_in_s_m

    def _vehicles(self, world: World, index: dict[str, int], by_rec: dict[int, int], loose: list[_Rec],
                  hv: WindowTable) -> list[Vehicle | None]:
        """The programme's vehicles, in lane order (None: it cannot be scheduled this frame)."""
        now, gap = world.time_s, self.params.grant.min_gap_m
        pos = {}
        for seq in self._lane_seq.values():
            for k, vid in enumerate(seq):
                pos[vid] = k
        loose.sort(key=lambda r: (r.lane, pos.get(world.ids[by_rec[id(r)]], 0)))
        loose_ids = {world.ids[by_rec[id(r)]] for r in loose}
        out: list[Vehicle | None] = []
        held: set[str] = set()  # lanes with a vehicle that cannot be scheduled: its followers wait too
        for r in loose:
            if r.lane in held:
                out.append(None)
                continue
            i = by_rec[id(r)]
            vid, info, s = world.ids[i], world.info[i], float(world.s_m[i])
            lim = self._limits(info)
            lane = self._lane_code.setdefault(r.lane, len(self._lane_code))
            veh = Vehicle(vid, now, r.v_mps, lim, r.area, r.s_in_m - s, r.s_clear_m - s, r.stream_code, lane=lane,
                          lane_pos_m=self._sigma(r), length_m=info.length_m)
            j = self._predecessor(world, index, vid, r.lane)
            not_before = -np.inf
            if j >= 0 and world.ids[j] not in loose_ids:
                lead = self._rec.get(world.ids[j])
                if world.info[j].is_cav and lead is not None and lead.stream_id:
                    if lead.windows is None:
                        out.append(None)
                        held.add(r.lane)
                        continue
                    g = int(np.argmin(lead.s_in_m)) if lead.area.size else -1
                    if g >= 0 and np.isfinite(lead.windows[g, 0]):
                        dist = self._sigma(r) - self._sigma(lead) + world.info[j].length_m + gap
                        not_before = float(lead.windows[g, 0]) + dist / world.info[j].driver.vstar_mps
                elif not world.info[j].is_cav:
                    lo_in, _, _ = self._leader_inputs(world, index, i, r, hv)
                    if np.isposinf(lo_in).any():
                        out.append(None)
                        held.add(r.lane)
                        continue
                    if np.isfinite(lo_in).any():
                        cr = crossing(veh)
                        not_before = float(np.max(np.where(np.isfinite(lo_in), lo_in - cr.a_s, -np.inf)))
            if not_before > -np.inf:
                veh = Vehicle(vid, now, r.v_mps, lim, r.area, r.s_in_m - s, r.s_clear_m - s, r.stream_code,
                              lane=lane, lane_pos_m=self._sigma(r), length_m=info.length_m, not_before_s=not_before)
            out.append(veh)
        return out

"""Reservation baselines: the shared controller, and FCFS (Dresner & Stone 2008; SPEC §6).

Every CAV entering a junction's control zone (on departure, or on leaving the previous
junction) *requests*: its earliest reachable gate time (full acceleration to v* from its current
speed) whose windows at its conflict zones (below) overlap no window already granted to another
stream (± ``buffer_s``) — :func:`ncl_sumo.models.reservation.earliest_grant`. It then drives the
closed-form profile of :mod:`ncl_sumo.models.arrival` that reaches the gate exactly then, never
earlier (its own speed planner: the lattice's sampled ``plan_to_arrive`` cannot hit a granted
time exactly). A window is ``(t_in, t_out)`` per zone — front enters → body clear — from the
planned crossing speed and the vehicle length.

Rules around the grant, every frame:

- **Order**: requests are (re)granted in their sequencer's order — FCFS: request order, each
  request may use any gap; Batch (:mod:`ncl_sumo.controllers.batch`): batch order, whole batches.
- **Same lane**: a follower is bounded by its same-entry-lane predecessor: FCFS enters a zone
  only after the predecessor left it; its profile keeps the predecessor's braking-distance gap.
- **HVs cannot reserve**: their occupancy, predicted at constant speed along their path (zones
  widened by ``hv_margin_m``), is treated as reserved (``hv_buffer_s`` when planning). A grant
  closer than ``hv_check_buffer_s`` to a fresh prediction is re-planned; it keeps its place.
- **Commitment** (deadlock-free by construction, [D12]): a CAV that cannot stop comfortably
  before its gate any more keeps its window; everyone not committed is re-planned around it.
- **Re-planning**: a new, stale (pushed off its profile by the safety filter), ungranted or
  HV-clashing request is re-granted, and with it every later uncommitted request, in order.
- **Level k**: reported as -1 (no allocation in reservation methods).
- **Safety filter**: the next step of the profile is checked against the actual same-lane
  leader (braking-distance gap at 4 m/s²); if it must brake harder than planned the plan is
  stale, and braking harder than ``decel_mps2`` counts a ``fallback`` event.
- A request without an admissible window within the horizon stops before its gate and asks again.

Zones, not bare conflict areas: a reservation is per conflicting stream pair, over the stretch
of front positions where the two streams' 4.5 × 1.8 m footprints can touch
(:func:`~ncl_sumo.models.reservation.footprint_zones`), never shorter than the scenario's
conflict area (front at ``s_in`` → rear past ``s_out``). The scenario's centre-line bands miss
pairs whose bodies still touch: on the default net the two opposing left turns collided
(footprint overlap) in a first 60 s FCFS run until they got a zone of their own. The other way
round, a conflict area that no footprint zone covers (bodies on their paths only within the HVs'
contact margin; each is a right turn's corner brushing another stream's path: the Y-junction's
three pairs of right turns, right turn beside a straight or a right turn on the T-junction and
both corridor junctions, the right lane's right turn beside the left lane's through movement on
the two-lane four-arm net; none on the default, skewed and five-arm nets) is a zone against HVs
only (:func:`hv_only_zones`): CAVs track their paths exactly and are not separated there, HVs
run a few cm off theirs.

Tuning (quick sweep, 120 s runs, ROP 1, default net; mean average travel speed over seeds 0–2,
zero footprint collisions in every run):

- ``buffer_s``: SPEC [D13]'s shared separation (``config.SEPARATION_S``); not tuned.
- ``zone_margin_m = 0``: 0 / 0.1 / 0.2 m gave 3.72 / 3.66 / 3.63 m/s at 300 veh/h and
  2.98 / 2.93 / 2.90 m/s at 500 veh/h. No margin is needed: the heading SUMO reports (and the
  footprint metric uses) is exactly the commanded path heading, and the separation is the margin.
- planning gap ``grant.min_gap_m = 2.5`` m (2.0 / 2.5 / 3.0 m: 3.58 / 3.58 / 3.57 m/s, i.e.
  insensitive); the safety filter keeps 2.2 m, so plans leave it slack and are rarely pushed.
- HV settings (``hv_margin_m = 1``, ``hv_buffer_s = 1.5``, ``hv_check_buffer_s = 1``): at
  ROP 0.6 the alternatives tried (margin 0.5 / 2 m, buffer 1 s) were within seed noise.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, BRAKE_MPS2, CONTACT_MARGIN_M, DECEL_MPS2, STEP_S, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.controllers.ncl_paths import PathMaps
from ncl_sumo.models.arrival import Profiles, SpeedLimits, free_profile, stop_profile
from ncl_sumo.models.leaders import path_leaders
from ncl_sumo.models.reservation import (
    HV_RANK,
    FCFSSequencer,
    GrantRule,
    LeaderTrack,
    Request,
    Sequencer,
    WindowTable,
    Zone,
    conflicts,
    constant_speed_windows,
    earliest_grant,
    footprint_zones,
)
from ncl_sumo.world import Commands, Scenario, Stream, VehicleInfo, World


@dataclass(frozen=True)
class ReservationParams:
    """Settings shared by FCFS and Batch.

    Attributes:
        grant: window separations and search (buffer_s: SPEC [D13]'s separation_s).
        hv_margin_m: predicted HV occupancy widened by this at both ends of each area [m].
        hv_check_buffer_s: a granted window closer than this to a predicted HV window is re-planned.
        accel_mps2 / decel_mps2: planning limits (Table 2's accelerate / decelerate).
        brake_mps2: emergency braking of the safety filter (Table 2's brake).
        min_gap_m: bumper gap the safety filter keeps beyond the braking-distance difference;
            above SUMO's vType ``minGap`` (2 m), which SUMO's collision check counts as contact.
        stop_margin_m: an ungranted CAV stops its front this far before its gate.
        leader_track_s / leader_step_s: span and step of the predecessor track checked by plans.
        deviation_m: a vehicle off its profile by more than this is re-planned.
        vehicle_length_m / vehicle_width_m / zone_margin_m: footprints that define the zones
            (:func:`~ncl_sumo.models.reservation.footprint_zones`), each grown by the margin.
        hv_zone_margin_m: footprints of the zones against HVs only (:func:`hv_only_zones`) are
            grown by this: half the HVs' contact margin on either body.
    """

    grant: GrantRule = field(default_factory=GrantRule)
    hv_margin_m: float = 1.0
    hv_check_buffer_s: float = 1.0
    accel_mps2: float = ACCEL_MPS2
    decel_mps2: float = DECEL_MPS2
    brake_mps2: float = BRAKE_MPS2
    min_gap_m: float = 2.2
    stop_margin_m: float = 0.5
    leader_track_s: float = 40.0
    leader_step_s: float = 0.2
    deviation_m: float = 0.05
    vehicle_length_m: float = VEHICLE_LENGTH_M
    vehicle_width_m: float = VEHICLE_WIDTH_M
    zone_margin_m: float = 0.0
    hv_zone_margin_m: float = CONTACT_MARGIN_M / 2

    def __post_init__(self) -> None:
        if not (0 < self.decel_mps2 <= self.brake_mps2 and self.accel_mps2 > 0):
            raise ValueError("need accel > 0 and 0 < decel <= brake")
        if self.grant.min_gap_m < self.min_gap_m:
            raise ValueError("the planning gap (grant.min_gap_m) must not be below the safety filter's min_gap_m")
        if min(self.hv_margin_m, self.hv_zone_margin_m, self.hv_check_buffer_s, self.stop_margin_m, self.deviation_m) < 0:
            raise ValueError("margins must be >= 0")
        if not (self.leader_track_s > 0 and self.leader_step_s > 0):
            raise ValueError("leader track span and step must be > 0")


@dataclass
class _Rec:
    """One CAV's request at its current junction stream and its plan."""

    key: tuple[int, int]
    stream_id: str
    lane: str
    area: np.ndarray  # (Z,) zone codes
    s_in_m: np.ndarray  # (Z,) front position entering each zone, on the vehicle's path
    s_clear_m: np.ndarray  # (Z,) front position leaving it (the body is clear)
    gate_m: float
    stream_code: int
    plan: Profiles | None = None
    t0_s: float = 0.0
    s0_m: float = 0.0
    windows: np.ndarray | None = None  # (Z, 2); None: ungranted
    committed: bool = False
    stale: bool = True
    v_mps: float = 0.0


class ReservationController:
    """The reservation machinery; ``sequencer`` makes it FCFS or Batch."""

    def __init__(self, scenario: Scenario, sequencer: Sequencer, params: ReservationParams = ReservationParams()):
        self.scenario, self.seq, self.params = scenario, sequencer, params
        self.rule = replace(params.grant, strict_groups=sequencer.strict_groups)
        self._stream_code = {st.stream_id: k for k, st in enumerate(st for j in scenario.junctions for st in j.streams)}
        # per stream: zone codes (Z,), front position entering / leaving each zone (Z,) on its path
        rows: dict[str, list[tuple[int, float, float]]] = {sid: [] for sid in self._stream_code}
        self.zones = [(j, z) for j in scenario.junctions
                      for z in footprint_zones(j, params.vehicle_length_m, params.vehicle_width_m, params.zone_margin_m)]
        for code, (j, z) in enumerate(self.zones):
            for sid, (lo, hi) in ((z.stream_a, z.front_a_m), (z.stream_b, z.front_b_m)):
                if z.area_id is not None:  # never narrower than the scenario's conflict area
                    s_in, s_out = next(c for c in j.conflicts if c.area_id == z.area_id).interval(sid)
                    lo, hi = min(lo, s_in), max(hi, s_out + params.vehicle_length_m)
                rows[sid].append((code, lo, hi))
        # per stream: the zones under which an HV on it is predicted: the same, plus the HV-only zones
        hv_rows = {sid: list(rs) for sid, rs in rows.items()}
        self.hv_zones = hv_only_zones(scenario, {(j.junction_id, z.area_id) for j, z in self.zones},
                                      params.vehicle_length_m, params.vehicle_width_m, params.hv_zone_margin_m)
        for code, (z, sid) in enumerate(self.hv_zones, start=len(self.zones)):
            other = z.stream_b if sid == z.stream_a else z.stream_a
            rows[sid].append((code, *(z.front_a_m if sid == z.stream_a else z.front_b_m)))
            # the HV's side starts inside the junction, its HV margin included: an HV waiting at
            # its line beside the zone stood "in" it for good (window now → +inf) and waited for
            # the CAV it blocked (two-lane four-arm net, FCFS, ROP 0.6, seed 1: 9 deadlocks)
            lo, hi = z.front_a_m if other == z.stream_a else z.front_b_m
            lo = max(lo, scenario.stream(other).junction_in_s_m + params.hv_margin_m)
            hv_rows[other].append((code, lo, max(lo, hi)))
        self._areas = _by_stream(rows)
        self._hv_areas = _by_stream(hv_rows)
        self._rec: dict[str, _Rec] = {}
        self._lane_seq: dict[str, list[str]] = {}
        self._path_map = PathMaps()  # path_map, cached
        self._lane_of: dict[str, str] = {}

    def zones_of(self, stream_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stream's zones: codes (Z,), and the front positions entering / leaving each (Z,) [m, stream path]."""
        return self._areas[stream_id]

    # --- bookkeeping ------------------------------------------------------------------------
    def _limits(self, info: VehicleInfo) -> SpeedLimits:
        return SpeedLimits(info.driver.vstar_mps, self.params.accel_mps2, self.params.decel_mps2)

    def _current(self, info: VehicleInfo, s_m: float):
        cur = info.stream_at(s_m, self.scenario)
        return (cur[0], cur[1], self.scenario.stream(cur[0]).from_lane) if cur is not None else None

    def _update_lanes(self, world: World, cur: list) -> None:
        present = set(world.ids)
        for lane in list(self._lane_seq):
            self._lane_seq[lane] = [v for v in self._lane_seq[lane] if v in present]
        for i in np.argsort(-world.s_m, kind="stable"):
            vid = world.ids[i]
            if cur[i] is not None and self._lane_of.get(vid) != cur[i][2]:
                self._lane_of[vid] = cur[i][2]
                self._lane_seq.setdefault(cur[i][2], []).append(vid)
        for vid in list(self._lane_of):
            if vid not in present:
                del self._lane_of[vid]

    def _new_request(self, vid: str, stream_id: str, offset: float, lane: str, info: VehicleInfo, now: float) -> _Rec:
        area, s_in, s_out = self._areas[stream_id]
        can_join = lambda rank: not any(r.committed and r.key[0] > rank for r in self._rec.values())  # noqa: E731
        key = self.seq.enqueue(vid, lane, now, can_join)
        st = self.scenario.stream(stream_id)
        gate = float(s_in.min()) if s_in.size else st.junction_in_s_m
        return _Rec(key, stream_id, lane, area, s_in + offset, s_out + offset, gate + offset,
                    self._stream_code[stream_id])

    def _hv_table(self, world: World, cur: list, cav: np.ndarray) -> WindowTable:
        parts = []
        for i in np.flatnonzero(~cav):
            if cur[i] is None:
                continue
            sid, off, _ = cur[i]
            area, s_in, s_out = self._hv_areas[sid]
            if not area.size:
                continue
            t_in, t_out = constant_speed_windows(world.s_m[i] - off, world.speed_mps[i], s_in, s_out,
                                                 self.params.hv_margin_m, world.time_s)
            keep = ~np.isnan(t_in)
            parts.append(WindowTable.of(area[keep], self._stream_code[sid], t_in[keep], t_out[keep], HV_RANK))
        return WindowTable.concat(parts)

    @staticmethod
    def _state(rec: _Rec, t_s: float) -> tuple[float, float, float]:
        d, v, a = rec.plan.state_of_first(t_s - rec.t0_s)
        return rec.s0_m + d, v, a

    # --- granting ---------------------------------------------------------------------------
    def _predecessor(self, world: World, index: dict[str, int], vid: str, lane: str) -> int:
        seq = self._lane_seq.get(lane, [])
        k = seq.index(vid) if vid in seq else 0
        return index[seq[k - 1]] if k > 0 else -1

    def _leader_inputs(self, world: World, index: dict[str, int], i: int, rec: _Rec, hv: WindowTable):
        """Same-lane bounds (in, out) (Z,) and the predecessor's track for vehicle i."""
        p = self.params
        z = rec.area.size
        lo_in, lo_out = np.full(z, -np.inf), np.full(z, -np.inf)
        j = self._predecessor(world, index, world.ids[i], rec.lane)
        if j < 0:
            return lo_in, lo_out, None
        now, s_i = world.time_s, float(world.s_m[i])
        lead = self._rec.get(world.ids[j])
        if world.info[j].is_cav and lead is not None and lead.stream_id == rec.stream_id:
            if lead.windows is None:
                return np.full(z, np.inf), lo_out, None  # it has no window yet: neither can its follower
            bi, bo = self.seq.same_lane_bounds(lead.windows)
            lo_in, lo_out = bi, bo
        elif not world.info[j].is_cav and self._lane_of.get(world.ids[j]) == rec.lane:
            cur_j = self._current(world.info[j], float(world.s_m[j]))
            if cur_j is not None and cur_j[0] == rec.stream_id:  # an HV ahead on the same stream
                area, s_in, s_out = self._areas[rec.stream_id]
                d_j = float(world.s_m[j]) - cur_j[1]
                t_in, t_out = constant_speed_windows(d_j, float(world.speed_mps[j]), s_in, s_out, p.hv_margin_m, now)
                not_left = d_j <= s_out + p.hv_margin_m
                lo_in = np.where(np.isnan(t_out), np.where(not_left, np.inf, -np.inf), t_out)
        s_j = _on_path(world.info[j], float(world.s_m[j]), world.info[i].path)
        if np.isnan(s_j):  # turned onto its own lane at a diverge: in the way while its rear is near our path
            f = self._path_map(world.info[i].path, world.info[j].path)
            rear = f(np.array([float(world.s_m[j]) - world.info[j].length_m]))[0] if f is not None else np.nan
            s_j = rear + world.info[j].length_m
        if np.isnan(s_j):
            return lo_in, lo_out, None
        t = np.arange(1, int(round(p.leader_track_s / p.leader_step_s)) + 1) * p.leader_step_s
        if lead is not None and lead.plan is not None and world.info[j].is_cav:
            d, v, _ = lead.plan.state_at(now + t - lead.t0_s)
            front = s_j + (lead.s0_m + d[0] - float(world.s_m[j]))
            v = v[0]
        else:
            v = np.full(t.size, float(world.speed_mps[j]))
            front = s_j + v * t
        return lo_in, lo_out, LeaderTrack(t, front - world.info[j].length_m - s_i, v)

    def _grant(self, world: World, index: dict[str, int], i: int, rec: _Rec, table: list[WindowTable],
               hv: WindowTable) -> None:
        now, s = world.time_s, float(world.s_m[i])
        lim = self._limits(world.info[i])
        rec.t0_s, rec.s0_m, rec.stale = now, s, False
        if rec.committed:  # keeps going: fastest profile, windows updated from it
            rec.plan = free_profile(rec.v_mps, lim)
            t_in = now + rec.plan.time_at(rec.s_in_m - s)[0]
            t_out = now + rec.plan.time_at(rec.s_clear_m - s)[0]
            inside = (rec.s_in_m <= s) & (s < rec.s_clear_m)
            if rec.windows is not None:  # a zone it is in was entered when it was entered
                t_in = np.where(inside, np.minimum(rec.windows[:, 0], now), t_in)
            left = s >= rec.s_clear_m  # zones behind it constrain nobody
            rec.windows = np.column_stack([np.where(left, -np.inf, t_in), np.where(left, -np.inf, t_out)])
            return
        lo_in, lo_out, track = self._leader_inputs(world, index, i, rec, hv)
        req = Request(now, rec.gate_m - s, rec.v_mps, lim, rec.area, rec.s_in_m - s, rec.s_clear_m - s,
                      rec.stream_code, rec.key[0], lo_in, lo_out, track)
        g = None if np.isposinf(lo_in).any() else earliest_grant(req, WindowTable.concat(table), hv, self.rule)
        if g is None:
            rec.plan, _ = stop_profile(rec.gate_m - self.params.stop_margin_m - s, rec.v_mps, lim, self.params.brake_mps2)
            rec.windows = None
            return
        rec.plan, rec.windows = g.profile, g.windows_s

    def _table_of(self, rec: _Rec) -> WindowTable:
        if rec.windows is None or not rec.area.size:
            return WindowTable()
        return WindowTable.of(rec.area, rec.stream_code, rec.windows[:, 0], rec.windows[:, 1], rec.key[0])

    # --- the frame --------------------------------------------------------------------------
    def decide(self, world: World, mask: np.ndarray) -> Commands:
        """One frame: bookkeeping, triage of every controlled CAV's request, re-grant, commands."""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            self._rec.clear()
            return Commands.empty()
        index = world.index()
        cur, hv = self._sync(world, idx)
        need: list[_Rec] = []
        pushed = False
        for i in idx:
            rec = self._triage(world, int(i), cur[i], hv)
            if rec.stale or rec.windows is None and not rec.committed:
                need.append(rec)
                # a committed vehicle pushed off its profile before clearing its zones may now
                # clash with anyone not committed: they are all re-planned around it
                pushed = pushed or (rec.committed and rec.area.size > 0 and float(world.s_m[i]) < rec.s_clear_m.max())
        if need:
            self._replan(world, index, idx, need, pushed, hv)
        for i in idx:
            rec = self._rec[world.ids[i]]
            if rec.plan is None:
                rec.plan = free_profile(rec.v_mps, self._limits(world.info[i]))
                rec.t0_s, rec.s0_m, rec.stale = world.time_s, float(world.s_m[i]), False
        return self._commands(world, idx)

    def _sync(self, world: World, idx: np.ndarray) -> tuple[list, WindowTable]:
        """Drop requests of vehicles no longer controlled; each vehicle's current stream, the lane
        queues and the predicted HV windows."""
        ctl = {world.ids[i] for i in idx}
        for vid in [v for v in self._rec if v not in ctl]:
            del self._rec[vid]
        cur = [self._current(world.info[i], float(world.s_m[i])) for i in range(world.n)]
        self._update_lanes(world, cur)
        cav = np.zeros(world.n, dtype=bool)
        cav[idx] = True
        hv = self._hv_table(world, cur, np.array([inf.is_cav for inf in world.info]) | cav)
        return cur, hv

    def _triage(self, world: World, i: int, cur_i, hv: WindowTable) -> _Rec:
        """Vehicle i's request this frame: new on a new stream, marked stale (off its profile,
        clashing with an HV prediction) and committed once it cannot stop before its gate."""
        p, now = self.params, world.time_s
        vid, info, s = world.ids[i], world.info[i], float(world.s_m[i])
        rec = self._rec.get(vid)
        if cur_i is not None and (rec is None or rec.stream_id != cur_i[0]):
            v = rec.v_mps if rec is not None else min(float(world.speed_mps[i]), info.driver.vstar_mps)
            rec = self._rec[vid] = self._new_request(vid, cur_i[0], cur_i[1], cur_i[2], info, now)
            rec.v_mps = v
        elif rec is None:  # past its last junction without a request: drive on freely
            rec = self._rec[vid] = _Rec((-1, 0), "", "", np.zeros(0, int), np.zeros(0), np.zeros(0), -np.inf, -1,
                                        committed=True, v_mps=min(float(world.speed_mps[i]), info.driver.vstar_mps))
        if rec.plan is not None and abs(self._state(rec, now)[0] - s) > p.deviation_m:
            rec.stale = True
        d_gate = rec.gate_m - s
        if not rec.committed and (d_gate <= 0.0 or (rec.windows is not None and
                                                      d_gate < rec.v_mps ** 2 / (2 * p.decel_mps2) + 1e-3)):
            rec.committed = True
            rec.stale = rec.stale or rec.windows is None  # forced in without a window: plan it through
        if rec.windows is not None and not rec.committed and rec.area.size and _clash(rec, hv, p.hv_check_buffer_s):
            rec.stale = True
        return rec

    def _replan(self, world: World, index: dict[str, int], idx: np.ndarray, need: list[_Rec], pushed: bool,
                hv: WindowTable) -> None:
        """Re-grant ``need`` and every later uncommitted request, in sequencer order (the
        optimal controller replaces this step with one joint schedule)."""
        loose = [r for r in (self._rec.values() if pushed else need) if not r.committed]
        first = min(r.key for r in loose) if loose else None
        redo = [r for r in self._rec.values() if (r.stale and r.committed)
                or (first is not None and not r.committed and r.key >= first)]
        redo_ids = {id(r) for r in redo}
        table = [self._table_of(r) for r in self._rec.values() if id(r) not in redo_ids]
        by_rec = {id(self._rec[world.ids[i]]): i for i in idx}
        for r in sorted(redo, key=lambda r: (not r.committed, r.key)):
            self._grant(world, index, by_rec[id(r)], r, table, hv)
            table.append(self._table_of(r))

    def _commands(self, world: World, idx: np.ndarray) -> Commands:
        p, now, dt = self.params, world.time_s, STEP_S
        nxt: dict[int, tuple[float, float]] = {}
        out_s, out_v, out_a = np.empty(idx.size), np.empty(idx.size), np.empty(idx.size)
        fallbacks = 0
        # Leaders through the path maps, not SUMO's lanes: at a diverge the car ahead that has
        # turned onto its own internal lane is still in the way (skewed net, ROP 0.6, seed 0: a
        # CAV–CAV contact when the follower lost it as a leader).
        lead_idx, lead_gap = path_leaders([inf.path for inf in world.info], world.s_m,
                                          np.array([inf.length_m for inf in world.info]), self._path_map)
        for k in _leaders_first(lead_idx, idx):
            i = idx[k]
            rec = self._rec[world.ids[i]]
            s, v = float(world.s_m[i]), rec.v_mps
            s1, v1, _ = self._state(rec, now + dt)
            a_plan = (v1 - v) / dt
            j = int(lead_idx[i])
            if j >= 0 and np.isfinite(lead_gap[i]):
                ds_j, v_j = nxt.get(j, (float(world.speed_mps[j]) * dt, float(world.speed_mps[j])))
                vstar = world.info[i].driver.vstar_mps
                acc = np.linspace(min(a_plan, p.accel_mps2), -p.brake_mps2, 25)
                v_try = np.clip(v + acc * dt, 0.0, vstar)
                gap1 = float(lead_gap[i]) + ds_j - 0.5 * (v + v_try) * dt
                ok = gap1 >= p.min_gap_m + np.maximum(v_try ** 2 - v_j ** 2, 0.0) / (2 * p.brake_mps2)
                if not ok[0]:
                    m = int(np.argmax(ok)) if ok.any() else acc.size - 1
                    v1 = float(v_try[m])
                    s1 = s + 0.5 * (v + v1) * dt
                    rec.stale = True
                    if (v - v1) / dt > p.decel_mps2 + 1e-6:
                        fallbacks += 1
            nxt[i] = (s1 - s, v1)
            out_s[k], out_v[k], out_a[k] = s1, v1, (v1 - v) / dt
            rec.v_mps = v1
        xs, ys, yaws = np.empty(idx.size), np.empty(idx.size), np.empty(idx.size)
        groups: dict[int, list[int]] = {}
        for k, i in enumerate(idx):  # vehicles of one route share their Path object
            groups.setdefault(id(world.info[i].path), []).append(k)
        for ks in groups.values():
            xy, yaw = world.info[idx[ks[0]]].path.to_cartesian(out_s[ks], np.zeros(len(ks)))
            xs[ks], ys[ks], yaws[ks] = xy[:, 0], xy[:, 1], yaw
        return Commands([world.ids[i] for i in idx], xs, ys, yaws, out_v, out_a, out_s, np.zeros(idx.size),
                        np.full(idx.size, -1, dtype=int), {"fallback": fallbacks} if fallbacks else {})


def hv_only_zones(scenario: Scenario, covered: set[tuple[str, int]], length_m: float, width_m: float,
                  margin_m: float) -> list[tuple[Zone, str]]:
    """Zones of the scenario's conflict areas that no reservation zone covers (``covered``:
    (junction id, area id) of those), as (zone, stream of the CAV it binds), one per side whose
    other stream turns in the junction (:func:`_turns`: HVs run off their paths only there).

    They are the pairs whose bodies on their paths only come within the HVs' contact margin
    (:func:`ncl_sumo.scenario.conflict_areas`, ``touching`` False; at the reservation's zero zone
    margin their footprints never meet). Two CAVs, which track their paths exactly, cannot touch
    there and are not separated; an HV can: it runs a few cm off its path and its heading lags
    the path's on a turn. The front ranges are where footprints grown by ``margin_m`` meet
    (:func:`~ncl_sumo.models.reservation.footprint_zones`; the area's own interval where they do
    not): on the side that only brushes the area the interval (front at ``s_in`` → rear past
    ``s_out``, a whole body length) is ~3 m longer. Without these zones the CAV had no zone
    against that HV: on the Y-junction two right turns pass 0.09 m apart, and an HV 0.04 m off
    its path and 0.03 rad behind its heading touched the CAV that drove through beside it
    (Batch, ROP 0.6, seed 3, t = 110.3 s).
    """
    out: list[tuple[Zone, str]] = []
    for j in scenario.junctions:
        todo = [c for c in j.conflicts if (j.junction_id, c.area_id) not in covered]
        if not todo:
            continue
        grown = {z.area_id: z for z in footprint_zones(j, length_m, width_m, margin_m) if z.area_id is not None}
        for c in todo:
            z = grown.get(c.area_id)
            if z is None:
                a, b = c.interval(c.stream_a), c.interval(c.stream_b)
                z = Zone(c.stream_a, c.stream_b, (a[0], a[1] + length_m), (b[0], b[1] + length_m), c.area_id)
            # a CAV's zone against HVs of the other stream, where those can run off their path
            other = {z.stream_a: z.stream_b, z.stream_b: z.stream_a}
            out += [(z, sid) for sid in (z.stream_a, z.stream_b) if _turns(j.stream(other[sid]))]
    return out


TURN_CURVATURE_1PM = 1e-3  # a path through the junction curved more than this somewhere is a turn


def _turns(stream: Stream) -> bool:
    """Whether the stream's path curves inside the junction. HVs run off their paths only on turns
    (|d| at the 99.9th percentile inside the junction, two-lane four-arm net, ROP 0.6: ≤ 0.004 m
    on the straights, 0.04–0.09 m on the turns); an HV-only zone against an HV on a straight only
    held CAVs back: its side starts at the line, where HVs creep up to wait, each predicted slow
    one occupying it for tens of seconds (FCFS, ROP 0.6, seed 1: a CAV's grant pushed back for 40 s)."""
    s = np.arange(stream.junction_in_s_m, stream.junction_out_s_m, 0.1)
    return bool(s.size) and float(np.abs(stream.path.curvature(s)).max()) > TURN_CURVATURE_1PM


def _by_stream(rows: dict[str, list[tuple[int, float, float]]]) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per stream: zone codes (Z,), entering / leaving front positions (Z,), sorted by entry."""
    out = {}
    for sid, rs in rows.items():
        rs = sorted(rs, key=lambda r: r[1])
        out[sid] = (np.array([r[0] for r in rs], dtype=int), np.array([r[1] for r in rs]), np.array([r[2] for r in rs]))
    return out


def _clash(rec: _Rec, hv: WindowTable, buffer_s: float) -> bool:
    return bool(conflicts(rec.windows[None, :, 0], rec.windows[None, :, 1], rec.area, rec.stream_code, hv, buffer_s)[0])


def _on_path(info: VehicleInfo, s_m: float, path) -> float:
    """Arc length on ``path`` of the point at ``s_m`` on ``info``'s path, via the shared lane (NaN if none)."""
    own = info.path
    if own is path:
        return s_m
    k = int(np.searchsorted(own.lane_start_s_m, s_m, side="right")) - 1
    if k < 0 or not own.lane_ids:
        return float("nan")
    pos = (s_m - own.lane_start_s_m[k]) / max(own.lane_scale[k], 1e-9)
    return path.s_from_lane(own.lane_ids[k], pos)


def _leaders_first(lead: np.ndarray, idx: np.ndarray) -> list[int]:
    """Positions in ``idx`` ordered so that each vehicle's leader (``lead``, -1: none) comes before it."""
    n = lead.size
    depth = np.zeros(n, dtype=int)
    for _ in range(n):
        new = np.where(lead >= 0, depth[np.maximum(lead, 0)] + 1, 0)
        new = np.minimum(new, n)
        if np.array_equal(new, depth):
            break
        depth = new
    return sorted(range(idx.size), key=lambda k: depth[idx[k]])


class FCFSController(ReservationController):
    """FCFS reservation (Dresner & Stone AIM), ``level_k = -1`` for every CAV."""

    def __init__(self, scenario: Scenario, params: ReservationParams = ReservationParams()):
        super().__init__(scenario, FCFSSequencer(), params)

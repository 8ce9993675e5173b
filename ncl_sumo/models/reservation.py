"""Reservation scheduling for the FCFS and Batch baselines (SPEC §6; paper §V-A, Case 1).

Pure bookkeeping, no SUMO and no World: the :class:`Zone` of each conflicting stream pair
(:func:`footprint_zones`), a :class:`WindowTable` of occupancy windows per zone,
:func:`earliest_grant` that finds a vehicle's earliest admissible arrival at its gate
(Dresner & Stone's "earliest window that overlaps no window already granted"), HV occupancy
predicted at constant speed (:func:`constant_speed_windows`), and the two ways of ordering
requests (:class:`FCFSSequencer`, :class:`BatchSequencer` with :class:`BatchBook`).

A window is ``(t_in, t_out)`` [s, absolute]: the vehicle's front bumper enters its zone at
``t_in`` and leaves it (the body is then clear of the other stream's sweep) at ``t_out``. Two windows of *different*
streams at the same area conflict when they come closer than the buffer; windows of one stream
never conflict (its vehicles queue in one lane), the same-lane rule orders them instead.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
import shapely

from ncl_sumo.config import BRAKE_MPS2, SEPARATION_S
from ncl_sumo.geometry import Path
from ncl_sumo.models.arrival import Profiles, SpeedLimits, arrival_profiles, earliest_arrival_s
from ncl_sumo.models.kinematics import TrackingParams, offtracking_m
from ncl_sumo.world import Junction, Stream

HV_RANK = -1  # rank of predicted HV windows: they belong to no service group


@dataclass(frozen=True)
class WindowTable:
    """Occupancy windows, flat arrays of shape (R,).

    Attributes:
        area: conflict-area code (the caller numbers areas of all junctions).
        stream: stream code of the occupying vehicle.
        t_in_s, t_out_s: the window [s, absolute]; ``t_out_s`` may be +inf (a stopped HV inside).
        rank: service group (FCFS request number, Batch batch number; :data:`HV_RANK` for HVs).
    """

    area: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    stream: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    t_in_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_out_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rank: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def size(self) -> int:
        return int(self.area.size)

    @staticmethod
    def of(area, stream, t_in_s, t_out_s, rank) -> "WindowTable":
        z = np.asarray(area, dtype=int).ravel()
        b = lambda x, dt: np.broadcast_to(np.asarray(x, dtype=dt), z.shape).ravel().copy()  # noqa: E731
        return WindowTable(z, b(stream, int), b(t_in_s, float), b(t_out_s, float), b(rank, int))

    @staticmethod
    def concat(parts: list["WindowTable"]) -> "WindowTable":
        parts = [p for p in parts if p.size]
        if not parts:
            return WindowTable()
        return WindowTable(*(np.concatenate([getattr(p, n) for p in parts])
                             for n in ("area", "stream", "t_in_s", "t_out_s", "rank")))


@dataclass(frozen=True, eq=False)
class LeaderTrack:
    """The same-lane predecessor over the grid ``t_s`` (N,) [s from now]: its rear bumper
    ``rear_d_m`` (N,) as distance ahead of the requesting vehicle's front now, and its speed."""

    t_s: np.ndarray
    rear_d_m: np.ndarray
    v_mps: np.ndarray


@dataclass(frozen=True, eq=False)
class Request:
    """What a vehicle asks for; distances are from its front bumper now, arrays (Z,) per area.

    Attributes:
        now_s: current time [s].
        d_gate_m: distance to the gate (where the front enters its first zone).
        v_mps: current speed.
        limits: the vehicle's planning limits.
        area: (Z,) zone codes; ``d_in_m`` / ``d_out_m``: where the front enters / leaves each zone.
        stream: stream code; ``rank``: the request's service group.
        in_not_before_s, out_not_before_s: (Z,) earliest entry / exit per area from the
            same-lane rule [s, absolute; −inf: none].
        leader: the same-lane predecessor's predicted track, if it constrains the vehicle.
    """

    now_s: float
    d_gate_m: float
    v_mps: float
    limits: SpeedLimits
    area: np.ndarray
    d_in_m: np.ndarray
    d_out_m: np.ndarray
    stream: int
    rank: int
    in_not_before_s: np.ndarray | None = None
    out_not_before_s: np.ndarray | None = None
    leader: LeaderTrack | None = None


@dataclass(frozen=True)
class GrantRule:
    """How windows are granted.

    Attributes:
        buffer_s: separation between windows of conflicting streams at an area [s] (SPEC [D13]:
            ``config.SEPARATION_S``, the same for every CAV method).
        hv_buffer_s: separation from predicted HV windows when planning [s].
        strict_groups: windows of a group start only after every conflicting window of earlier
            groups at that area (Batch: "each batch passes as a whole"); False lets a later
            request use any gap (FCFS).
        step_s: resolution of the arrival times tried [s].
        horizon_s: latest arrival tried, from the earliest reachable one [s].
        min_gap_m: bumper gap kept to the same-lane predecessor, beyond the braking-distance
            difference at ``brake_mps2`` (so the follower can always stop behind it).
        brake_mps2: emergency deceleration both are assumed to have.
    """

    buffer_s: float = SEPARATION_S  # SPEC [D13], the same for every CAV method
    hv_buffer_s: float = 1.5
    strict_groups: bool = False
    step_s: float = 0.1
    horizon_s: float = 120.0
    min_gap_m: float = 2.5
    brake_mps2: float = BRAKE_MPS2

    def __post_init__(self) -> None:
        if self.buffer_s < 0 or self.hv_buffer_s < 0:
            raise ValueError("buffers must be >= 0")
        if not (self.step_s > 0 and self.horizon_s > 0 and self.brake_mps2 > 0 and self.min_gap_m >= 0):
            raise ValueError(f"invalid grant rule {self}")


@dataclass(frozen=True, eq=False)
class Grant:
    """The admitted arrival: gate time [s, absolute], the profile (K = 1, from ``now_s``) and
    the windows (Z, 2) [s, absolute] it occupies."""

    t_gate_s: float
    profile: Profiles
    windows_s: np.ndarray


def conflicts(t_in: np.ndarray, t_out: np.ndarray, area: np.ndarray, stream: int, table: WindowTable,
              buffer_s: float) -> np.ndarray:
    """(K,) True where a candidate's windows ``t_in``/``t_out`` (K, Z) at ``area`` (Z,) come
    within ``buffer_s`` of a window of another stream in ``table``."""
    bad = np.zeros(t_in.shape[0], dtype=bool)
    if not table.size:
        return bad
    for z in range(area.size):
        rows = (table.area == area[z]) & (table.stream != stream)
        if not rows.any():
            continue
        r_in, r_out = table.t_in_s[rows], table.t_out_s[rows]
        hit = (t_in[:, z, None] < r_out[None, :] + buffer_s) & (r_in[None, :] < t_out[:, z, None] + buffer_s)
        bad |= hit.any(axis=1)
    return bad


def group_floor(area: np.ndarray, stream: int, rank: int, table: WindowTable, buffer_s: float) -> np.ndarray:
    """(Z,) earliest entry at each area after every conflicting window of earlier groups."""
    floor = np.full(area.size, -np.inf)
    for z in range(area.size):
        rows = (table.area == area[z]) & (table.stream != stream) & (table.rank >= 0) & (table.rank < rank)
        if rows.any():
            floor[z] = float(table.t_out_s[rows].max()) + buffer_s
    return floor


def _leader_ok(prof: Profiles, leader: LeaderTrack, rule: GrantRule) -> np.ndarray:
    d, v, _ = prof.state_at(leader.t_s)  # (K, N)
    need = rule.min_gap_m + np.maximum(v * v - leader.v_mps[None, :] ** 2, 0.0) / (2.0 * rule.brake_mps2)
    return np.all(d <= leader.rear_d_m[None, :] - need + 1e-6, axis=1)


def earliest_grant(req: Request, table: WindowTable, hv_table: WindowTable, rule: GrantRule) -> Grant | None:
    """The earliest reachable gate time whose windows keep ``rule``'s separations (None: none
    within ``rule.horizon_s``).

    Candidates are gate times ``T_min + k·step`` (T_min: full acceleration to v*), each with its
    :func:`~ncl_sumo.models.arrival.arrival_profiles` profile; a candidate is admitted when its
    windows overlap no conflicting window of ``table`` (± ``buffer_s``) or ``hv_table``
    (± ``hv_buffer_s``), respect the same-lane bounds and, with ``strict_groups``, start after
    the earlier groups' windows, and its profile keeps the gap to ``req.leader``.
    """
    t_min = earliest_arrival_s(req.d_gate_m, req.v_mps, req.limits)
    floor_in = np.full(req.area.size, -np.inf) if req.in_not_before_s is None else req.in_not_before_s
    if rule.strict_groups:
        floor_in = np.maximum(floor_in, group_floor(req.area, req.stream, req.rank, table, rule.buffer_s))
    floor_out = np.full(req.area.size, -np.inf) if req.out_not_before_s is None else req.out_not_before_s
    n_total = int(np.ceil(rule.horizon_s / rule.step_s)) + 1
    # small blocks first: at low demand the first few candidates usually pass
    edges = [0, 40, 200, n_total] if req.d_gate_m > 0.0 else [0, 1]
    for start, stop in zip(edges[:-1], edges[1:]):
        if start >= min(stop, n_total):
            continue
        T = t_min + rule.step_s * np.arange(start, min(stop, n_total)) if req.d_gate_m > 0.0 else np.zeros(1)
        prof = arrival_profiles(req.d_gate_m, req.v_mps, T, req.limits)
        t_in = req.now_s + prof.time_at(req.d_in_m)
        t_out = req.now_s + prof.time_at(req.d_out_m)
        ok = (prof.valid & np.all(t_in >= floor_in[None, :] - 1e-9, axis=1)
              & np.all(t_out >= floor_out[None, :] - 1e-9, axis=1))
        ok &= ~conflicts(t_in, t_out, req.area, req.stream, table, rule.buffer_s)
        ok &= ~conflicts(t_in, t_out, req.area, req.stream, hv_table, rule.hv_buffer_s)
        if req.leader is not None and ok.any():
            cand = np.flatnonzero(ok)
            sub = Profiles(prof.dur_s[cand], prof.v_mps[cand], prof.acc_mps2[cand], prof.valid[cand])
            ok[cand] = _leader_ok(sub, req.leader, rule)
        hit = np.flatnonzero(ok)
        if hit.size:
            k = int(hit[0])
            one = Profiles(prof.dur_s[k:k + 1], prof.v_mps[k:k + 1], prof.acc_mps2[k:k + 1], prof.valid[k:k + 1])
            return Grant(req.now_s + float(T[k]), one, np.column_stack([t_in[k], t_out[k]]))
    return None


def constant_speed_windows(d_front_m: float, v_mps: float, front_lo_m: np.ndarray, front_hi_m: np.ndarray,
                           margin_m: float, now_s: float, v_stop_mps: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Predicted windows of a vehicle moving on at constant speed (an HV: it cannot reserve).

    ``d_front_m`` is its front position and ``front_lo_m``/``front_hi_m`` (Z,) its zones on the
    same path, each widened by ``margin_m`` at both ends. Returns ``(t_in, t_out)`` (Z,)
    [s, absolute]: ``(now, +inf)`` for a zone it stands in; NaN for zones it has left or, when
    stopped, will not reach.
    """
    lo = np.asarray(front_lo_m, dtype=float) - margin_m
    hi = np.asarray(front_hi_m, dtype=float) + margin_m
    inside = (d_front_m >= lo) & (d_front_m <= hi)
    ahead = d_front_m < lo
    if v_mps < v_stop_mps:
        return np.where(inside, now_s, np.nan), np.where(inside, np.inf, np.nan)
    t_in = np.where(inside, now_s, np.where(ahead, now_s + (lo - d_front_m) / v_mps, np.nan))
    t_out = np.where(inside | ahead, now_s + (hi - d_front_m) / v_mps, np.nan)
    return t_in, t_out


# --- where reservations apply -----------------------------------------------------------------
@dataclass(frozen=True)
class Zone:
    """Where two streams' vehicle footprints can touch: while the front bumper of a vehicle of
    ``stream_a`` is in ``front_a_m`` (lo, hi) (its own path), or one of ``stream_b`` in ``front_b_m``.

    ``area_id`` is the scenario's conflict area of the pair, or None for a pair SUMO calls foes
    whose centre-line bands miss each other but whose footprints do not (opposing left turns:
    a 4.5 m body on a curve swings well inside the centre line).
    """

    stream_a: str
    stream_b: str
    front_a_m: tuple[float, float]
    front_b_m: tuple[float, float]
    area_id: int | None


def _footprints(path: Path, fronts_m: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """(n,) shapely boxes ``length × width`` behind each front position, along the path heading."""
    xy, yaw = path.to_cartesian(fronts_m, np.zeros_like(fronts_m))
    u = np.column_stack([np.cos(yaw), np.sin(yaw)])
    n = np.column_stack([-u[:, 1], u[:, 0]]) * (width_m / 2.0)
    rear = xy - u * length_m
    ring = np.stack([xy + n, xy - n, rear - n, rear + n], axis=1)
    return shapely.polygons(ring)


OFFTRACK_TOL_M = 0.1  # an HV's off-tracking up to this lies within NCL's 0.1 m footprint margin


def offtrack_excess_m(stream: Stream, params: TrackingParams = TrackingParams()) -> float:
    """How far [m] an HV on ``stream`` runs wide of its path beyond ``OFFTRACK_TOL_M``
    (:func:`~ncl_sumo.models.kinematics.offtracking_m`; 0 where the path is nowhere tighter than
    the HV's turning circle). Footprints on the path missed an HV running 0.6 m wide on the
    skewed net's 70° corners: it touched a CAV turning out of the lane beside (CL, ROP 0.6, seed 2)."""
    if float(np.abs(stream.path.curvature_1pm).max(initial=0.0)) <= params.max_curvature_1pm:
        return 0.0
    off = offtracking_m(stream.path, max(stream.junction_in_s_m - 10.0, 0.0), stream.junction_out_s_m + 5.0, params)
    return max(off - OFFTRACK_TOL_M, 0.0)


def footprint_zones(junction: Junction, length_m: float, width_m: float, margin_m: float = 0.3,
                    step_m: float = 0.2) -> list[Zone]:
    """Conflict zones of every pair of streams with different entry lanes, from footprints.

    Stream b's *sweep* is the union of its footprints (grown by ``margin_m``) for fronts inside
    the junction; stream a's zone is the stretch of front positions whose footprint (grown by
    ``margin_m``) touches b's sweep, and the other way round. Two vehicles of the pair can only
    touch while both are in their zones, so disjoint time windows there keep them apart; it
    covers the scenario's conflict areas (front edge in the overlap → rear clear of it) and the
    pairs those miss. A stream on which an HV runs wide of its path (:func:`offtrack_excess_m`)
    has its footprints grown by that much more.
    """
    streams = junction.streams
    spans, sweeps, boxes = [], [], []
    for st in streams:
        grow = margin_m + offtrack_excess_m(st)
        own = np.arange(st.junction_in_s_m, st.junction_out_s_m + 1.0 + step_m / 2, step_m)
        sweeps.append(shapely.union_all(shapely.buffer(_footprints(st.path, own, length_m, width_m), grow)))
        scan = np.arange(st.junction_in_s_m - 1.0, st.junction_out_s_m + length_m + 1.0 + step_m / 2, step_m)
        spans.append(scan)
        boxes.append(shapely.buffer(_footprints(st.path, scan, length_m, width_m), grow))
    by_pair = {frozenset((c.stream_a, c.stream_b)): c.area_id for c in junction.conflicts}
    zones: list[Zone] = []
    for i in range(len(streams)):
        for j in range(i + 1, len(streams)):
            a, b = streams[i], streams[j]
            if a.from_lane == b.from_lane:
                continue  # a diverge: one queue, ordered by the same-lane rule
            hit_a = shapely.intersects(boxes[i], sweeps[j])
            hit_b = shapely.intersects(boxes[j], sweeps[i])
            if not (hit_a.any() and hit_b.any()):
                continue
            zones.append(Zone(a.stream_id, b.stream_id, (float(spans[i][hit_a].min()), float(spans[i][hit_a].max())),
                              (float(spans[j][hit_b].min()), float(spans[j][hit_b].max())),
                              by_pair.get(frozenset((a.stream_id, b.stream_id)))))
    return zones


# --- ordering of requests -------------------------------------------------------------------
class Sequencer(Protocol):
    """How requests are ranked and how a vehicle is bounded by its same-lane predecessor."""

    strict_groups: bool

    def enqueue(self, veh_id: str, lane: str, arrival_s: float, can_join: Callable[[int], bool]) -> tuple[int, int]:
        """Sort key ``(group rank, member index)`` of a new request."""
        ...

    def same_lane_bounds(self, leader_windows_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(in_not_before, out_not_before) (Z,) from the predecessor's windows (Z, 2) at shared areas."""
        ...


class FCFSSequencer:
    """Dresner & Stone FCFS: one group per request, in request order; a follower enters an area
    only after its same-lane predecessor has left it."""

    strict_groups = False

    def __init__(self) -> None:
        self._n = 0

    def enqueue(self, veh_id: str, lane: str, arrival_s: float, can_join: Callable[[int], bool]) -> tuple[int, int]:
        self._n += 1
        return self._n - 1, 0

    def same_lane_bounds(self, leader_windows_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.asarray(leader_windows_s, dtype=float).reshape(-1, 2)
        return w[:, 1], np.full(w.shape[0], -np.inf)


@dataclass(frozen=True)
class BatchRule:
    """Batch formation (SPEC §6).

    Attributes:
        headway_s: a vehicle whose arrival follows the previous one of its lane by less than
            this joins that vehicle's batch [s].
        max_size: most vehicles in one batch (0: no limit).
        platoon_headway_s: time gap inside a batch between consecutive same-lane vehicles at
            every shared area (entry after entry, exit after exit) [s].
    """

    headway_s: float = 3.0
    max_size: int = 0
    platoon_headway_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.headway_s >= 0 and self.max_size >= 0 and self.platoon_headway_s >= 0):
            raise ValueError(f"invalid batch rule {self}")


@dataclass
class Batch:
    rank: int
    lane: str
    members: list[str]
    last_arrival_s: float


class BatchBook:
    """Online batch formation: consecutive arrivals of one entry lane closer than the headway
    threshold share a batch; batches are ranked by their head's arrival."""

    def __init__(self, rule: BatchRule):
        self.rule = rule
        self.batches: list[Batch] = []
        self._last_of_lane: dict[str, Batch] = {}

    def assign(self, veh_id: str, lane: str, arrival_s: float,
               can_join: Callable[[int], bool] = lambda rank: True) -> tuple[int, int]:
        """Batch of a new arrival; ``can_join(rank)`` may veto joining an open batch (e.g. when
        a later batch is already crossing). Returns (batch rank, member index)."""
        last = self._last_of_lane.get(lane)
        if (last is not None and arrival_s - last.last_arrival_s < self.rule.headway_s
                and (self.rule.max_size == 0 or len(last.members) < self.rule.max_size) and can_join(last.rank)):
            last.members.append(veh_id)
            last.last_arrival_s = arrival_s
            return last.rank, len(last.members) - 1
        b = Batch(len(self.batches), lane, [veh_id], arrival_s)
        self.batches.append(b)
        self._last_of_lane[lane] = b
        return b.rank, 0


def group_batches(arrival_s: np.ndarray, lanes: list[str], rule: BatchRule) -> np.ndarray:
    """Batch rank of each arrival (given in arrival order), as :class:`BatchBook` forms them."""
    book = BatchBook(rule)
    return np.array([book.assign(f"v{i}", lane, float(t))[0] for i, (t, lane) in enumerate(zip(arrival_s, lanes))],
                    dtype=int)


class BatchSequencer:
    """Batch strategy: requests ranked by batch (head's arrival), then within the batch; a
    batch's windows come after every conflicting window of earlier batches; inside a batch
    same-lane vehicles follow at the platoon headway."""

    strict_groups = True

    def __init__(self, rule: BatchRule = BatchRule()):
        self.book = BatchBook(rule)

    def enqueue(self, veh_id: str, lane: str, arrival_s: float, can_join: Callable[[int], bool]) -> tuple[int, int]:
        return self.book.assign(veh_id, lane, arrival_s, can_join)

    def same_lane_bounds(self, leader_windows_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = np.asarray(leader_windows_s, dtype=float).reshape(-1, 2)
        h = self.book.rule.platoon_headway_s
        return w[:, 0] + h, w[:, 1] + h

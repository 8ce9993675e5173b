"""Minimum-delay schedules at conflict areas: a mixed-integer linear programme (issue 13).

Pure (numpy, scipy): no SUMO, no World. Given vehicles (their state when they enter the control
zone, or now), the conflict areas on their paths and ``separation_s`` (the least time between one
vehicle's *exit* from an area and another's *entry*), :func:`solve` returns the schedule — entry
and exit time of every vehicle at every area on its path — that minimises the total delay, solved
exactly by HiGHS through :func:`scipy.optimize.milp` (branch and bound is HiGHS's, not ours).

Decisions the paper leaves to the modeller
------------------------------------------

**Time variable.** A vehicle's schedule is one number in the drivable model (``crossing="fixed"``,
the controller's): ``T``, the time its front reaches its *gate* (the entry of its first area).
The vehicle reaches the gate exactly at ``T`` with the closed-form profile of
:mod:`ncl_sumo.models.arrival` (the one FCFS and Batch use for a granted time), then accelerates
to v* and cruises. So every schedule is drivable by construction.

**Crossing duration.** Along that profile a vehicle far enough from its gate
(``d ≥ v0²/2b + v*²/2a``, every vehicle when it enters the control zone) passes the gate at v*
for *every* admissible ``T`` (regimes R1/R2), so it crosses all its areas at v*: entry at area z
is ``T + (d_in_z − d_gate)/v*``, exit ``T + (d_out_z − d_gate)/v*`` — exit = entry + a constant,
and the programme is linear. A vehicle closer than that (it may have to slow so much that it
passes the gate below v*, regimes R3/R4) gets the *envelope* of its profiles over the admissible
``T``: entry offset = the smallest, exit offset = the largest over a 0.05 s grid of ``T``. Its
windows are then conservative (the profile actually driven stays inside them), still linear.
A vehicle that can no longer wait arbitrarily (it cannot stop before its gate) has an upper
bound on ``T``: the last admissible time of the family.

**Delay.** The objective is Σ w·(T − T_min), ``T_min`` the earliest arrival at the gate (full
acceleration to v*). With the profile family the vehicle is at v* from the gate on, so its trip
delay (time spent − length / v*) is this lateness plus a constant (the unavoidable acceleration
from v0 to v*): minimising one minimises the other. Nothing after the gate adds delay in the
model (for the near vehicles of the envelope case that is an approximation: their re-acceleration
after a slow gate passage is not counted).

**Order variables.** One binary per pair of vehicles of different streams sharing an area (on
the nets here two streams share at most one area, so that is one per vehicle pair), big-M
disjunction ``exit_i + sep ≤ entry_j  or  exit_j + sep ≤ entry_i``; one binary per (vehicle,
fixed window) likewise. M is the tightest value the variables' bounds allow. Vehicles of one
stream never conflict (they queue in one lane; FCFS's rule too).

**Same lane.** Vehicles given the same ``lane`` code keep the order in which they are listed,
the follower reaching its gate no earlier than ``T_l + (σ_f − σ_l + L_l + gap)/v*_l`` (σ: the
gate's position along the lane, L_l the leader's length, ``lane_gap_m`` the bumper gap): the
follower's front reaches a point of the lane only after the leader's rear has passed it.

**Fixed windows** (committed vehicles, predicted HVs): occupancies that may not move, each with
its own separation; a vehicle goes before or after each one it shares an area with. A window
that never ends (a stopped HV inside) must be gone before.

**Infeasible input** — a vehicle that cannot stop before an occupied area, fixed windows that
cannot be met, a not-before time a vehicle can no longer wait for — raises
:class:`InfeasibleSchedule`; nothing is relaxed silently.

**What a solve guarantees.** ``status == "optimal"``: the exact minimum of the programme (HiGHS
with ``mip_rel_gap = 0``). With a time limit (``ProgrammeSettings.time_limit_s``) a solve may stop
early (``status == "time_limit"``); its schedule is then the better of HiGHS's incumbent and the
*warm start* — greedy earliest placement in the order of ``rank`` (the controller passes each
vehicle's gate time in its previous schedule, so the previous decisions extended by the newcomers)
and in first-come order — each checked against every constraint (:func:`feasible`). So a stopped
solve is always drivable and never worse than the last schedule carried forward; how far it may
be from the optimum is ``Schedule.gap`` = (total − HiGHS's dual bound) / total. Without a
feasible incumbent and without HiGHS's, it raises ``RuntimeError`` (the controller falls back to
FCFS's grant and counts it).

The bound (``crossing="relaxed"``)
----------------------------------

:func:`optimal_bound` / :func:`bound_from_run` compute a *lower bound* on the total delay any
controller can reach on a run's demand. There every (vehicle, area) entry is a variable of its
own, bounded only by what no controller can beat: entry no earlier than the earliest arrival
there, no earlier than the previous area's entry plus the distance at v*, occupancy at least the
crossing at v* (front in → rear clear), the same-stream follower at each point no earlier than
its leader + L/v* (bumpers may touch), separation ``separation_s`` (by default ``config.SEPARATION_S``,
which every method keeps; a run with NCL ``separation_relaxed`` events kept less, and is not
bounded by it). Every recorded run maps onto a feasible point of that programme, so its optimum
(the delay at the last area plus the free run to the path's end) is below every method's
measured total delay. A demand too large to solve at once is cut into windows of consecutive
vehicles (at the largest gaps in earliest arrival); the constraints *between* windows are
dropped (not fixed to earlier windows' decisions), so the sum of the windows' optima is still a
lower bound; a window stopped by the time limit contributes HiGHS's dual bound, not its
incumbent.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_matrix

from ncl_sumo.config import ACCEL_MPS2, DECEL_MPS2, SEPARATION_S
from ncl_sumo.models.arrival import SpeedLimits, arrival_profiles, earliest_arrival_s, free_profile

_TOL = 1e-6
GRID_STEP_S = 0.05
GRID_SPAN_S = 30.0


class InfeasibleSchedule(ValueError):
    """No schedule meets the constraints (reported, never relaxed)."""


@dataclass(frozen=True, eq=False)
class Vehicle:
    """One vehicle to schedule; distances from its front bumper at ``t0_s``, arrays (Z,) per area.

    Attributes:
        veh_id: label.
        t0_s: time of the state [s, absolute].
        v0_mps: speed then.
        limits: v*, planning acceleration and deceleration (the profile family's).
        area: (Z,) area codes; ``d_in_m`` / ``d_out_m``: front position entering / leaving each
            (leaving = the body is clear), distances ahead [m].
        stream: stream code (vehicles of one stream never conflict).
        lane: lane code for the same-lane order (-1: none); ``lane_pos_m``: the gate's position
            along the lane (e.g. gate − stop line) [m].
        length_m: body length (the same-lane headway).
        not_before_s: earliest gate time from outside (e.g. a fixed same-lane leader) [s, absolute].
        weight: weight of its delay in the objective (> 0).
    """

    veh_id: str
    t0_s: float
    v0_mps: float
    limits: SpeedLimits
    area: np.ndarray
    d_in_m: np.ndarray
    d_out_m: np.ndarray
    stream: int
    lane: int = -1
    lane_pos_m: float = 0.0
    length_m: float = 4.5
    not_before_s: float = -np.inf
    weight: float = 1.0

    def __post_init__(self) -> None:
        for name in ("area", "d_in_m", "d_out_m"):
            object.__setattr__(self, name, np.atleast_1d(np.asarray(getattr(self, name),
                                                                     dtype=int if name == "area" else float)))
        if not (self.area.size == self.d_in_m.size == self.d_out_m.size and self.area.size > 0):
            raise ValueError(f"{self.veh_id}: need one d_in/d_out per area and at least one area")
        if np.any(self.d_out_m < self.d_in_m - _TOL):
            raise ValueError(f"{self.veh_id}: an area ends before it starts")
        if not self.weight > 0:
            raise ValueError(f"{self.veh_id}: weight must be > 0")

    @property
    def d_gate_m(self) -> float:
        return float(self.d_in_m.min())


@dataclass(frozen=True, eq=False)
class Occupied:
    """Fixed windows (R,) that the schedule must keep ``separation_s`` from (``t_out_s`` may be +inf)."""

    area: np.ndarray
    stream: np.ndarray
    t_in_s: np.ndarray
    t_out_s: np.ndarray
    separation_s: float

    @staticmethod
    def of(area, stream, t_in_s, t_out_s, separation_s: float) -> "Occupied":
        z = np.atleast_1d(np.asarray(area, dtype=int))
        b = lambda x, dt: np.broadcast_to(np.asarray(x, dtype=dt), z.shape).copy()  # noqa: E731
        return Occupied(z, b(stream, int), b(t_in_s, float), b(t_out_s, float), float(separation_s))


@dataclass(frozen=True)
class ProgrammeSettings:
    """How the programme is built.

    Attributes:
        separation_s: exit → entry separation between conflicting vehicles at an area [s].
        lane_gap_m: bumper gap of the same-lane headway [m].
        crossing: ``"fixed"`` (drivable: one gate time per vehicle, v* crossing) or ``"relaxed"``
            (one entry per vehicle and area; a lower bound, see the module docstring).
        horizon_s: largest lateness a vehicle is allowed [s] (the big-M range; the greedy
            schedule usually gives a much tighter one).
        time_limit_s: HiGHS time limit [s] (None: none).
        mip_rel_gap: HiGHS relative gap (0: exact).
    """

    separation_s: float = SEPARATION_S
    lane_gap_m: float = 2.5
    crossing: str = "fixed"
    horizon_s: float = 120.0
    time_limit_s: float | None = None
    mip_rel_gap: float = 0.0

    def __post_init__(self) -> None:
        if self.crossing not in ("fixed", "relaxed"):
            raise ValueError(f"crossing must be 'fixed' or 'relaxed', got {self.crossing!r}")
        if not (self.separation_s >= 0 and self.lane_gap_m >= 0 and self.horizon_s > 0):
            raise ValueError(f"invalid settings {self}")


# --- crossing model -------------------------------------------------------------------------
@dataclass(frozen=True)
class Crossing:
    """A vehicle's gate-time range and its window offsets from the gate time (fixed model).

    ``t_min_s``/``t_max_s``: earliest / latest admissible gate time [s from t0] (``t_max`` = inf:
    it can wait as long as needed); ``a_s``/``b_s`` (Z,): entry / exit offsets from the gate time.
    ``exact``: the offsets are the same for every admissible gate time (v* from the gate on).
    """

    t_min_s: float
    t_max_s: float
    a_s: np.ndarray
    b_s: np.ndarray
    exact: bool


def crossing(veh: Vehicle) -> Crossing:
    """The profile family's gate-time range and window offsets (module docstring)."""
    lim = veh.limits
    a, b, vs = lim.accel_mps2, lim.decel_mps2, lim.vstar_mps
    v0 = min(max(veh.v0_mps, 0.0), vs)
    D = veh.d_gate_m
    if D <= 0.0:  # at or past its gate: it goes now, at its fastest
        p = free_profile(v0, lim)
        return Crossing(0.0, 0.0, p.time_at(veh.d_in_m)[0], p.time_at(veh.d_out_m)[0], True)
    t_min = earliest_arrival_s(D, v0, lim)
    if D >= v0 * v0 / (2 * b) + vs * vs / (2 * a) - 1e-9:  # R1/R2 for every T: at v* through the gate
        return Crossing(t_min, np.inf, (veh.d_in_m - D) / vs, (veh.d_out_m - D) / vs, True)
    T = t_min + np.arange(0.0, GRID_SPAN_S + GRID_STEP_S / 2, GRID_STEP_S)
    T = np.append(T, t_min + 1e4)  # far out: can it wait indefinitely (R4)?
    prof = arrival_profiles(D, v0, T, lim)
    ok = prof.valid
    n_ok = int(np.argmin(ok)) if not ok.all() else ok.size
    if n_ok == 0:
        raise InfeasibleSchedule(f"{veh.veh_id}: cannot reach its gate {D:.2f} m ahead at its earliest time")
    n_grid = min(n_ok, T.size - 1)
    t_max = np.inf if ok.all() else float(T[n_ok - 1])
    sel = np.arange(n_grid)
    if ok.all():
        sel = np.append(sel, T.size - 1)
    t_in = prof.time_at(np.broadcast_to(veh.d_in_m, (ok.size, veh.d_in_m.size)))[sel] - T[sel, None]
    t_out = prof.time_at(np.broadcast_to(veh.d_out_m, (ok.size, veh.d_out_m.size)))[sel] - T[sel, None]
    return Crossing(t_min, t_max, t_in.min(axis=0), t_out.max(axis=0), False)


# --- the programme ----------------------------------------------------------------------------
@dataclass
class Programme:
    """The compiled problem: nodes (time variables), difference edges, area uses and disjunctions.

    Attributes:
        lb, ub: (N,) node bounds [s, absolute]; ``obj`` (N,) objective weights, ``obj_lb`` (N,)
            the reference each weighted node's lateness is measured from.
        edges: (E, 3) rows (u, v, δ): ``x_v ≥ x_u + δ``.
        use_node, use_a, use_b, use_area, use_stream, use_veh: (U,) each area use of a vehicle:
            window ``[x_node + a, x_node + b]``.
        pairs: (P, 2) use indices of conflicting pairs; ``fixed``: (F,) use index per fixed
            window, ``fixed_in``/``fixed_out``/``fixed_sep`` (F,).
        veh_nodes: per vehicle, its node indices (gate first); ``veh_obj`` its objective node.
    """

    lb: np.ndarray
    ub: np.ndarray
    obj: np.ndarray
    obj_lb: np.ndarray
    edges: np.ndarray
    use_node: np.ndarray
    use_a: np.ndarray
    use_b: np.ndarray
    use_area: np.ndarray
    use_stream: np.ndarray
    use_veh: np.ndarray
    pairs: np.ndarray
    fixed: np.ndarray
    fixed_in: np.ndarray
    fixed_out: np.ndarray
    fixed_sep: np.ndarray
    separation_s: float
    veh_nodes: list[np.ndarray] = field(default_factory=list)
    veh_obj: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    incumbent: np.ndarray | None = None  # node times of the best greedy schedule (feasible), if any

    @property
    def n_nodes(self) -> int:
        return int(self.lb.size)


@dataclass
class _Builder:
    """The programme's lists while it is compiled: nodes, edges and area uses."""

    settings: ProgrammeSettings
    lb: list[float] = field(default_factory=list)
    ub: list[float] = field(default_factory=list)
    obj: list[float] = field(default_factory=list)
    obj_lb: list[float] = field(default_factory=list)
    edges: list[tuple[int, int, float]] = field(default_factory=list)
    un: list[int] = field(default_factory=list)  # per use: node, entry / exit offsets, area, stream, vehicle
    ua: list[float] = field(default_factory=list)
    ub_: list[float] = field(default_factory=list)
    uz: list[int] = field(default_factory=list)
    us: list[int] = field(default_factory=list)
    uv: list[int] = field(default_factory=list)
    veh_nodes: list[np.ndarray] = field(default_factory=list)
    veh_obj: list[int] = field(default_factory=list)
    gate_node: list[int] = field(default_factory=list)

    def node(self, lo: float, hi: float, weight: float, ref: float) -> int:
        self.lb.append(lo), self.ub.append(hi), self.obj.append(weight), self.obj_lb.append(ref)
        return len(self.lb) - 1

    def use(self, node: int, a: float, b: float, area: int, stream: int, k: int) -> None:
        self.un.append(node), self.ua.append(a), self.ub_.append(b)
        self.uz.append(area), self.us.append(stream), self.uv.append(k)

    def add_relaxed(self, k: int, veh: Vehicle) -> None:
        """One node per (vehicle, area): entry no earlier than the earliest arrival there, chained at v*."""
        vs, order = veh.limits.vstar_mps, np.argsort(veh.d_in_m, kind="stable")
        nodes = []
        for m, z in enumerate(order):
            d = float(veh.d_in_m[z])
            t_e = veh.t0_s + (earliest_arrival_s(d, veh.v0_mps, veh.limits) if d > 0 else 0.0)
            lo = max(t_e, veh.not_before_s) if m == 0 else t_e
            nodes.append(self.node(lo, lo + self.settings.horizon_s, 0.0, t_e))
            if m > 0:
                self.edges.append((nodes[m - 1], nodes[m], float(d - veh.d_in_m[order[m - 1]]) / vs))
            self.use(nodes[m], 0.0, max(float(veh.d_out_m[z]) - d, 0.0) / vs, int(veh.area[z]), veh.stream, k)
        self.obj[nodes[-1]] = veh.weight
        # upper bounds: each node at most the horizon before its last one
        for m in range(len(nodes) - 1):
            self.ub[nodes[m]] = self.ub[nodes[-1]] - float(veh.d_in_m[order[-1]] - veh.d_in_m[order[m]]) / vs
        self.veh_nodes.append(np.array(nodes)), self.veh_obj.append(nodes[-1]), self.gate_node.append(nodes[0])

    def add_fixed(self, k: int, veh: Vehicle) -> None:
        """One node per vehicle (its gate time); its windows are constant offsets from it."""
        cr = crossing(veh)
        t_e = veh.t0_s + cr.t_min_s
        lo = max(t_e, veh.not_before_s)
        hi = min(veh.t0_s + cr.t_max_s, lo + self.settings.horizon_s)
        if hi < lo - _TOL:
            raise InfeasibleSchedule(f"{veh.veh_id}: cannot wait until {veh.not_before_s:.2f} s "
                                     f"(latest gate time {veh.t0_s + cr.t_max_s:.2f} s)")
        n = self.node(lo, max(hi, lo), veh.weight, t_e)
        for z in range(veh.area.size):
            self.use(n, float(cr.a_s[z]), float(cr.b_s[z]), int(veh.area[z]), veh.stream, k)
        self.veh_nodes.append(np.array([n])), self.veh_obj.append(n), self.gate_node.append(n)

    def add_lanes(self, vehicles: Sequence[Vehicle]) -> None:
        """Same lane: listed order, headway at the gate (relaxed: also at every shared area)."""
        relaxed, gap = self.settings.crossing == "relaxed", self.settings.lane_gap_m
        last_of_lane: dict[int, int] = {}
        use_of: dict[int, dict[int, int]] = {}
        for u in range(len(self.un)):
            use_of.setdefault(self.uv[u], {})[self.uz[u]] = u
        for k, veh in enumerate(vehicles):
            if veh.lane < 0:
                continue
            if veh.lane in last_of_lane:
                j = last_of_lane[veh.lane]
                lead = vehicles[j]
                vs = lead.limits.vstar_mps
                h = (veh.lane_pos_m - lead.lane_pos_m + lead.length_m + gap) / vs
                self.edges.append((self.gate_node[j], self.gate_node[k], h))
                if relaxed:
                    for z, u in use_of[k].items():
                        if z in use_of[j] and self.un[u] != self.gate_node[k]:
                            self.edges.append((self.un[use_of[j][z]], self.un[u], (lead.length_m + gap) / vs))
            last_of_lane[veh.lane] = k

    def build(self, occupied: Sequence[Occupied]) -> Programme:
        """The programme: conflicting use pairs (same area, other stream, other vehicle) and the
        uses each fixed window constrains."""
        un_a, uz_a, us_a, uv_a = (np.array(x, dtype=int) for x in (self.un, self.uz, self.us, self.uv))
        pairs = [(p, q) for p in range(len(self.un)) for q in range(p + 1, len(self.un))
                 if uz_a[p] == uz_a[q] and us_a[p] != us_a[q] and uv_a[p] != uv_a[q]]
        fx, fi, fo, fs = [], [], [], []
        for occ in occupied:
            for r in range(occ.area.size):
                for u in np.flatnonzero((uz_a == occ.area[r]) & (us_a != occ.stream[r])):
                    fx.append(int(u)), fi.append(float(occ.t_in_s[r])), fo.append(float(occ.t_out_s[r]))
                    fs.append(occ.separation_s)
        return Programme(np.array(self.lb, float), np.array(self.ub, float), np.array(self.obj, float),
                         np.array(self.obj_lb, float), np.array(self.edges, float).reshape(-1, 3), un_a,
                         np.array(self.ua, float), np.array(self.ub_, float), uz_a, us_a, uv_a,
                         np.array(pairs, dtype=int).reshape(-1, 2), np.array(fx, dtype=int), np.array(fi, float),
                         np.array(fo, float), np.array(fs, float), self.settings.separation_s, self.veh_nodes,
                         np.array(self.veh_obj, dtype=int))


def compile_programme(vehicles: Sequence[Vehicle], occupied: Sequence[Occupied] = (),
                      settings: ProgrammeSettings = ProgrammeSettings(), tighten: bool = True,
                      rank: Sequence[float] | None = None) -> Programme:
    """Nodes, bounds, edges and disjunctions of the problem; ``tighten`` narrows the upper bounds
    with a greedy schedule (valid: no vehicle of an optimum is later than the greedy total delay).
    ``rank`` (one number per vehicle, e.g. its gate time in the previous schedule) is a warm
    start: a second greedy schedule in that order; the better feasible one is ``incumbent``."""
    b = _Builder(settings)
    for k, veh in enumerate(vehicles):
        (b.add_relaxed if settings.crossing == "relaxed" else b.add_fixed)(k, veh)
    b.add_lanes(vehicles)
    prog = b.build(occupied)
    _propagate(prog)
    if tighten:
        cands = [greedy(prog)] + (_warm(prog, rank) if rank is not None else [])
        cands = [g for g in cands if g is not None and feasible(prog, g)]
        if cands:
            totals = [objective(prog, g) for g in cands]
            prog.incumbent = cands[int(np.argmin(totals))]
            _tighten(prog, min(totals))
    return prog


WARM_TRIES = 24  # greedy placements the warm start may spend on inserting newcomers


def _warm(prog: Programme, rank: Sequence[float]) -> list[np.ndarray | None]:
    """Warm starts: greedy placement in ``rank`` order (unranked vehicles — newcomers — last, first
    come first), and the same order with each newcomer inserted where it costs least (positions
    tried from the back, at most ``WARM_TRIES`` placements)."""
    n = len(prog.veh_nodes)
    lb0 = [float(prog.lb[prog.veh_nodes[k][0]]) for k in range(n)]
    order = sorted((k for k in range(n) if np.isfinite(rank[k])), key=lambda k: (rank[k], lb0[k]))
    new = sorted((k for k in range(n) if not np.isfinite(rank[k])), key=lambda k: lb0[k])

    def place(seq: list[int]) -> np.ndarray | None:
        r = np.full(n, np.inf)
        r[seq] = np.arange(len(seq))
        return greedy(prog, list(r))

    out = [place(order)]
    tries = 0
    for k in new:
        best, best_obj = order + [k], np.inf
        for pos in range(len(order), -1, -1):
            if tries >= WARM_TRIES:
                break
            tries += 1
            x = place(order[:pos] + [k] + order[pos:])
            if x is not None and feasible(prog, x) and objective(prog, x) < best_obj - 1e-9:
                best, best_obj = order[:pos] + [k] + order[pos:], objective(prog, x)
        order = best
    if new:
        out.append(place(order))
    return out


def objective(prog: Programme, x: np.ndarray) -> float:
    """Σ w·lateness of node times ``x``."""
    return float(np.sum(prog.obj * (x[:prog.n_nodes] - prog.obj_lb)))


def feasible(prog: Programme, x: np.ndarray, tol: float = 1e-6) -> bool:
    """Node times ``x`` meet every bound, edge, pair separation and fixed window of ``prog``."""
    if np.any(x < prog.lb - tol) or np.any(x > prog.ub + tol) or not np.all(np.isfinite(x)):
        return False
    e = prog.edges
    if e.size and np.any(x[e[:, 1].astype(int)] < x[e[:, 0].astype(int)] + e[:, 2] - tol):
        return False
    t_in, t_out = x[prog.use_node] + prog.use_a, x[prog.use_node] + prog.use_b
    if prog.pairs.size:
        p, q = prog.pairs[:, 0], prog.pairs[:, 1]
        sep = prog.separation_s - tol
        if not np.all((t_out[p] + sep <= t_in[q]) | (t_out[q] + sep <= t_in[p])):
            return False
    f, sep_f = prog.fixed, prog.fixed_sep - tol
    return bool(np.all((t_out[f] + sep_f <= prog.fixed_in) | (prog.fixed_out + sep_f <= t_in[f])))


def _propagate(prog: Programme) -> None:
    """Lower bounds pushed along the edges (longest path); a positive cycle or lb > ub is infeasible."""
    lb = prog.lb
    for _ in range(prog.n_nodes + 1):
        changed = False
        for u, v, d in prog.edges:
            u, v = int(u), int(v)
            if lb[u] + d > lb[v] + 1e-9:
                lb[v] = lb[u] + d
                changed = True
        if not changed:
            break
    else:
        raise InfeasibleSchedule("the same-lane and chain constraints form a positive cycle")
    for u, v, d in prog.edges[::-1]:  # upper bounds backwards
        u, v = int(u), int(v)
        prog.ub[u] = min(prog.ub[u], prog.ub[v] - d)
    bad = np.flatnonzero(prog.lb > prog.ub + _TOL)
    if bad.size:
        k = int(prog.use_veh[np.flatnonzero(prog.use_node == bad[0])[0]]) if (prog.use_node == bad[0]).any() else -1
        raise InfeasibleSchedule(f"vehicle #{k}: its earliest admissible time {prog.lb[bad[0]]:.2f} s is after its "
                                 f"latest {prog.ub[bad[0]]:.2f} s (it cannot wait for the vehicle ahead)")


def _tighten(prog: Programme, total: float) -> None:
    for k, nodes in enumerate(prog.veh_nodes):
        o = int(prog.veh_obj[k])
        new = prog.obj_lb[o] + total / prog.obj[o] + 1e-6
        if new < prog.ub[o]:
            shift = prog.ub[o] - new
            for n in nodes:
                prog.ub[n] = max(prog.ub[n] - shift, prog.lb[n])


def greedy(prog: Programme, rank: Sequence[float] | None = None) -> np.ndarray | None:
    """A feasible schedule (node times) by earliest placement, one vehicle after the other — in
    the order of ``rank`` (ties and ``None``: first come, first served) — or None."""
    x = prog.lb.copy()
    n_veh = len(prog.veh_nodes)
    key = (lambda k: (rank[k], prog.lb[prog.veh_nodes[k][0]])) if rank is not None else \
        (lambda k: (0.0, prog.lb[prog.veh_nodes[k][0]]))
    placed_nodes: set[int] = set()
    placed_uses: list[int] = []
    uses_of = [np.flatnonzero(prog.use_veh == k) for k in range(n_veh)]
    for k in sorted(range(n_veh), key=key):
        nodes = prog.veh_nodes[k]
        for _ in range(10_000):
            # edges from placed nodes and within the vehicle
            for u, v, d in prog.edges:
                u, v = int(u), int(v)
                if v in nodes and (u in placed_nodes or u in nodes) and x[u] + d > x[v]:
                    x[v] = x[u] + d
            if not _push(prog, x, uses_of[k], placed_uses):
                break
        if np.any(x[nodes] > prog.ub[nodes] + _TOL) or not np.all(np.isfinite(x[nodes])):
            return None
        placed_nodes.update(int(n) for n in nodes)
        placed_uses.extend(int(u) for u in uses_of[k])
    return x


def _push(prog: Programme, x: np.ndarray, uses: np.ndarray, placed_uses: list[int]) -> bool:
    """Move each of ``uses`` after every placed use and fixed window it overlaps; True if any moved."""
    moved = False
    sep = prog.separation_s
    for p in uses:
        t_in, t_out = x[prog.use_node[p]] + prog.use_a[p], x[prog.use_node[p]] + prog.use_b[p]
        push = -np.inf
        for q in placed_uses:
            if prog.use_area[q] == prog.use_area[p] and prog.use_stream[q] != prog.use_stream[p]:
                q_in, q_out = x[prog.use_node[q]] + prog.use_a[q], x[prog.use_node[q]] + prog.use_b[q]
                if t_in < q_out + sep - 1e-9 and q_in < t_out + sep - 1e-9:
                    push = max(push, q_out + sep - prog.use_a[p])
        for f in np.flatnonzero(prog.fixed == p):
            s = prog.fixed_sep[f]
            if t_in < prog.fixed_out[f] + s - 1e-9 and prog.fixed_in[f] < t_out + s - 1e-9:
                push = max(push, prog.fixed_out[f] + s - prog.use_a[p])
        if push > -np.inf:
            x[prog.use_node[p]] = push + 1e-9
            moved = True
    return moved


@dataclass(frozen=True, eq=False)
class Schedule:
    """A solved programme.

    Attributes:
        status: ``"optimal"``, ``"time_limit"`` or ``"solver_error"`` (HiGHS failed even on the
            shifted programme; the greedy incumbent); the last two are feasible, not proven optimal.
        gate_s: (n,) gate time of each vehicle [s, absolute] (relaxed: entry at its first area).
        windows: per vehicle, (Z, 2) [entry, exit] at its areas, in the vehicle's area order.
        delay_s: (n,) lateness of each vehicle (objective term, unweighted) [s].
        total_delay_s: the objective Σ w·lateness [s]; ``dual_bound_s``: HiGHS's lower bound on it.
        n_binaries: order variables; ``solve_ms``: wall time of the solve.
    """

    status: str
    gate_s: np.ndarray
    windows: list[np.ndarray]
    delay_s: np.ndarray
    total_delay_s: float
    dual_bound_s: float
    n_binaries: int
    solve_ms: float

    @property
    def gap(self) -> float:
        """Relative optimality gap (total − dual bound) / total; 0 when proven optimal."""
        return 0.0 if self.status == "optimal" else (self.total_delay_s - self.dual_bound_s) / max(self.total_delay_s, 1e-9)


@dataclass
class _Rows:
    """Constraint rows ``a·x ≤ rhs`` of the MILP: difference rows and the order binaries' big-M rows."""

    n_nodes: int
    rows: list[tuple[dict[int, float], float]] = field(default_factory=list)
    bin_rows: list[tuple[dict[int, float], float]] = field(default_factory=list)
    n_bin: int = 0

    def binary(self) -> int:
        self.n_bin += 1
        return self.n_nodes + self.n_bin - 1


def _pair_rows(prog: Programme, lb: np.ndarray, ub: np.ndarray, out: _Rows) -> None:
    """Each conflicting pair: nothing if one order holds whatever the times, a plain row if only
    one order is possible, else an order binary."""
    sep, node, a, b = prog.separation_s, prog.use_node, prog.use_a, prog.use_b
    for p, q in prog.pairs:
        i, j = int(node[p]), int(node[q])
        lo_pq = lb[i] + b[p] + sep - a[q]  # x_j ≥ x_i + this when p goes first
        lo_qp = lb[j] + b[q] + sep - a[p]
        c_pq, c_qp = b[p] + sep - a[q], b[q] + sep - a[p]
        if ub[i] + c_pq <= lb[j] + 1e-9 or ub[j] + c_qp <= lb[i] + 1e-9:
            continue  # one order holds whatever the times
        can_pq = lo_pq <= ub[j] + 1e-9
        can_qp = lo_qp <= ub[i] + 1e-9
        if not (can_pq or can_qp):
            raise InfeasibleSchedule(f"vehicles #{prog.use_veh[p]} and #{prog.use_veh[q]} cannot both use area "
                                     f"{prog.use_area[p]} within their time ranges")
        if not can_qp:
            out.rows.append(({i: 1.0, j: -1.0}, -c_pq))
            continue
        if not can_pq:
            out.rows.append(({j: 1.0, i: -1.0}, -c_qp))
            continue
        y = out.binary()
        M = max(ub[i] - lb[j] + c_pq, ub[j] - lb[i] + c_qp, 0.0)
        out.bin_rows.append(({i: 1.0, j: -1.0, y: M}, M - c_pq))  # y = 1: p first
        out.bin_rows.append(({j: 1.0, i: -1.0, y: -M}, -c_qp))  # y = 0: q first


def _fixed_rows(prog: Programme, lb: np.ndarray, ub: np.ndarray, out: _Rows) -> None:
    """Each (use, fixed window): before or after it — a bound if only one side is possible
    (``lb``/``ub`` narrowed in place), else an order binary."""
    node, a, b = prog.use_node, prog.use_a, prog.use_b
    for f, p in enumerate(prog.fixed):
        i, s = int(node[p]), float(prog.fixed_sep[f])
        t_in, t_out = float(prog.fixed_in[f]), float(prog.fixed_out[f])
        before_hi = t_in - b[p] - s  # x_i ≤ this: p goes before the window
        after_lo = t_out + s - a[p]  # x_i ≥ this: p goes after it
        if ub[i] <= before_hi + 1e-9 or lb[i] >= after_lo - 1e-9:
            continue
        can_before = lb[i] <= before_hi + 1e-9
        can_after = np.isfinite(after_lo) and after_lo <= ub[i] + 1e-9
        if not (can_before or can_after):
            raise InfeasibleSchedule(f"vehicle #{prog.use_veh[p]} can neither clear area {prog.use_area[p]} before "
                                     f"the window [{t_in:.2f}, {t_out:.2f}] s nor wait for it to end")
        if not can_after:
            ub[i] = min(ub[i], before_hi)
            continue
        if not can_before:
            lb[i] = max(lb[i], after_lo)
            continue
        y = out.binary()
        M = max(ub[i] - before_hi, after_lo - lb[i], 0.0)
        out.bin_rows.append(({i: 1.0, y: M}, before_hi + M))  # y = 1: before
        out.bin_rows.append(({i: -1.0, y: -M}, -after_lo))  # y = 0: after


def _matrix(all_rows: list[tuple[dict[int, float], float]], n_var: int) -> list[LinearConstraint]:
    if not all_rows:
        return []
    r_idx, c_idx, val = [], [], []
    for r, (coef, _) in enumerate(all_rows):
        for col, v in coef.items():
            r_idx.append(r), c_idx.append(col), val.append(v)
    A = coo_matrix((val, (r_idx, c_idx)), shape=(len(all_rows), n_var)).tocsr()
    return [LinearConstraint(A, -np.inf, np.array([rhs for _, rhs in all_rows]))]


def _milp(c: np.ndarray, integrality: np.ndarray, bounds: Bounds, constraints: list[LinearConstraint],
          opts: dict, n_times: int):
    """SciPy's milp, retried on an equivalent programme when HiGHS reports a solve error (status 4).

    HiGHS 1.x as bundled with SciPy 1.17 fails with "Solve error" on some small, well-posed
    programmes (a 17-variable one with a 40.85 s optimum found by enumeration is in
    tests/test_optimal_warm.py); shifting the time variables to start at their lower bounds gives
    the same programme other numerics, and HiGHS solves it."""
    res = milp(c, integrality=integrality, bounds=bounds, constraints=constraints, options=opts)
    if res.status != 4:
        return res
    shift = np.concatenate([bounds.lb[:n_times], np.zeros(len(c) - n_times)])
    (con,) = constraints
    shifted = milp(c, integrality=integrality, bounds=Bounds(bounds.lb - shift, bounds.ub - shift),
                   constraints=[LinearConstraint(con.A, con.lb, con.ub - con.A @ shift)], options=opts)
    if shifted.status == 4:
        return res
    if shifted.x is not None:
        shifted.x = shifted.x + shift
        shifted.fun = float(shifted.fun) + float(c @ shift)
    dual = getattr(shifted, "mip_dual_bound", None)
    if dual is not None:
        shifted.mip_dual_bound = float(dual) + float(c @ shift)
    return shifted


def solve_programme(prog: Programme, settings: ProgrammeSettings = ProgrammeSettings()
                    ) -> tuple[str, np.ndarray, float, float, int]:
    """(status, node times, objective, dual bound, binaries) of the MILP; raises InfeasibleSchedule."""
    N = prog.n_nodes
    lb, ub = prog.lb.copy(), prog.ub.copy()
    out = _Rows(N, [({int(u): 1.0, int(v): -1.0}, -float(d)) for u, v, d in prog.edges])
    _pair_rows(prog, lb, ub, out)
    _fixed_rows(prog, lb, ub, out)
    if np.any(lb > ub + _TOL):
        raise InfeasibleSchedule("a fixed window leaves a vehicle no admissible time")
    ub = np.maximum(ub, lb)
    n_bin = out.n_bin
    c = np.concatenate([prog.obj, np.zeros(n_bin)])
    const = float(np.sum(prog.obj * prog.obj_lb))
    integrality = np.concatenate([np.zeros(N), np.ones(n_bin)])
    bounds = Bounds(np.concatenate([lb, np.zeros(n_bin)]), np.concatenate([ub, np.ones(n_bin)]))
    opts = {"mip_rel_gap": settings.mip_rel_gap, "presolve": True}
    if settings.time_limit_s is not None:
        opts["time_limit"] = settings.time_limit_s
    res = _milp(c, integrality, bounds, _matrix(out.rows + out.bin_rows, N + n_bin), opts, N)
    if res.status == 2:
        raise InfeasibleSchedule(f"no schedule meets the constraints ({res.message})")
    inc = prog.incumbent
    if res.x is None and inc is None:
        raise RuntimeError(f"HiGHS stopped without a schedule: {res.message}")
    status = {0: "optimal", 1: "time_limit"}.get(res.status, "solver_error")
    x, fun = (res.x[:N], float(res.fun) - const) if res.x is not None else (inc, np.inf)
    if status != "optimal" and inc is not None and objective(prog, inc) < fun:
        x, fun = inc, objective(prog, inc)  # stopped early: the better of HiGHS's incumbent and the greedy one
    dual = getattr(res, "mip_dual_bound", None)
    dual = float(dual) - const if dual is not None and np.isfinite(dual) else (fun if status == "optimal" else 0.0)
    return status, x, fun, min(dual, fun), n_bin


def solve(vehicles: Sequence[Vehicle], occupied: Sequence[Occupied] = (),
          settings: ProgrammeSettings = ProgrammeSettings(), rank: Sequence[float] | None = None) -> Schedule:
    """The minimum-delay schedule of ``vehicles`` around the ``occupied`` windows (module docstring);
    ``rank`` warm-starts it (:func:`compile_programme`).

    Raises:
        InfeasibleSchedule: no schedule exists (e.g. a vehicle cannot stop before an occupied area).
    """
    t0 = time.perf_counter()
    if not vehicles:
        return Schedule("optimal", np.zeros(0), [], np.zeros(0), 0.0, 0.0, 0, 0.0)
    prog = compile_programme(vehicles, occupied, settings, rank=rank)
    status, x, total, dual, n_bin = solve_programme(prog, settings)
    return _schedule(prog, vehicles, status, x, total, dual, n_bin, (time.perf_counter() - t0) * 1e3)


def _schedule(prog: Programme, vehicles, status, x, total, dual, n_bin, ms) -> Schedule:
    gate = np.array([x[nodes[0]] for nodes in prog.veh_nodes])
    delay = np.array([x[o] - prog.obj_lb[o] for o in prog.veh_obj])
    windows = []
    for k, veh in enumerate(vehicles):
        w = np.zeros((veh.area.size, 2))
        uses = np.flatnonzero(prog.use_veh == k)
        for z, u in zip(np.argsort(veh.d_in_m, kind="stable") if prog.veh_nodes[k].size > 1 else range(uses.size),
                        uses):
            w[z] = x[prog.use_node[u]] + prog.use_a[u], x[prog.use_node[u]] + prog.use_b[u]
        windows.append(w)
    return Schedule(status, gate, windows, np.maximum(delay, 0.0), total, dual, n_bin, ms)


# --- the bound over a run ---------------------------------------------------------------------
@dataclass(frozen=True)
class Bound:
    """A lower bound on a demand's total delay.

    Attributes:
        total_delay_s: the bound [s], comparable with metrics.json's ``total_delay_s``
            (lateness optimum + every vehicle's unavoidable acceleration delay).
        lateness_s: the programme part of it; ``free_delay_s``: the unavoidable part.
        exact: one window solved to optimality (the optimum of the relaxed programme itself).
        windows: vehicles per window; ``statuses``: HiGHS status per window.
    """

    total_delay_s: float
    lateness_s: float
    free_delay_s: float
    exact: bool
    windows: tuple[int, ...]
    statuses: tuple[str, ...]


def optimal_bound(vehicles: Sequence[Vehicle], free_delay_s: float = 0.0, separation_s: float = SEPARATION_S,
                  max_window: int = 24, time_limit_s: float = 5.0) -> Bound:
    """Lower bound of Σ lateness at the last area over ``vehicles`` (relaxed programme, module
    docstring), plus ``free_delay_s``. Demands above ``max_window`` vehicles are cut into windows
    of consecutive earliest arrivals at their largest gaps; windows are solved independently (the
    coupling between them dropped), each contributing its optimum or, if stopped by
    ``time_limit_s``, HiGHS's dual bound."""
    st = ProgrammeSettings(separation_s=separation_s, lane_gap_m=0.0, crossing="relaxed", horizon_s=600.0,
                  time_limit_s=time_limit_s)
    vehicles = list(vehicles)
    if not vehicles:
        return Bound(free_delay_s, 0.0, free_delay_s, True, (), ())
    t_e = np.array([v.t0_s + earliest_arrival_s(v.d_gate_m, v.v0_mps, v.limits) for v in vehicles])
    order = np.argsort(t_e, kind="stable")
    groups = _cut(t_e[order], max_window)
    total, statuses, sizes = 0.0, [], []
    for lo, hi in groups:
        part = [vehicles[k] for k in sorted(order[lo:hi])]  # keep the listed (same-lane) order
        prog = compile_programme(part, (), st)
        status, _, obj, dual, _ = solve_programme(prog, st)
        total += obj if status == "optimal" else max(dual, 0.0)
        statuses.append(status), sizes.append(hi - lo)
    exact = len(groups) == 1 and statuses[0] == "optimal"
    return Bound(total + free_delay_s, total, free_delay_s, exact, tuple(sizes), tuple(statuses))


def _cut(t_sorted: np.ndarray, max_window: int) -> list[tuple[int, int]]:
    """Index ranges of at most ``max_window`` consecutive entries, cut at the largest gaps."""
    n = t_sorted.size
    if n <= max_window:
        return [(0, n)]
    lo, out = 0, []
    while n - lo > max_window:
        # cut at the largest gap in the back half of the next window (not a tiny first window)
        cand = np.arange(lo + max(1, max_window // 2), lo + max_window)
        gaps = t_sorted[cand] - t_sorted[cand - 1]
        cut = int(cand[int(np.argmax(gaps))])
        out.append((lo, cut))
        lo = cut
    out.append((lo, n))
    return out


def run_vehicles(run_dir: FsPath | str, lim_accel_mps2: float = ACCEL_MPS2, lim_decel_mps2: float = DECEL_MPS2,
                 completed_only: bool = True) -> tuple[list[Vehicle], float]:
    """The bound's vehicles from a run directory (vehicles.csv, trajectories.csv, scenario.json)
    and the summed unavoidable delay of the counted trips (free run from the first recorded state
    at ``lim_accel_mps2``, against ``path_length / v*`` as metrics' ``total_delay_s``).

    Only completed trips count (as in ``total_delay_s``); dropping the others removes constraints,
    so the bound stays a bound. Areas are the scenario's conflict areas (front at ``s_in`` → rear
    past ``s_out``, as the PET metric), same-stream vehicles keep their order.
    """
    import pandas as pd

    run_dir = FsPath(run_dir)
    veh = pd.read_csv(run_dir / "vehicles.csv")
    traj = pd.read_csv(run_dir / "trajectories.csv", usecols=["time_s", "veh_id", "s_m", "speed_mps"])
    sc = json.loads((run_dir / "scenario.json").read_text())
    sides: dict[str, list[tuple[int, float, float]]] = {}
    junction_in: dict[str, float] = {}
    path_end: dict[str, float] = {}
    code = 0
    for j in sc["junctions"]:
        for s in j["streams"]:
            junction_in[s["stream_id"]] = float(s["junction_in_s_m"])
            path_end[s["stream_id"]] = float(s["path_length_m"])
        for c in j["conflicts"]:
            sides.setdefault(c["stream_a"], []).append((code, c["s_in_a_m"], c["s_out_a_m"]))
            sides.setdefault(c["stream_b"], []).append((code, c["s_in_b_m"], c["s_out_b_m"]))
            code += 1
    stream_code = {sid: k for k, sid in enumerate(sorted(junction_in))}
    traj = traj.sort_values(["veh_id", "time_s"], kind="stable")
    first = traj.groupby("veh_id").first()
    last_s = traj.groupby("veh_id")["s_m"].max()
    out: list[Vehicle] = []
    free = 0.0
    rows = veh.sort_values("depart_s", kind="stable")
    for vid, g in rows.groupby("veh_id", sort=False):
        r0 = g.iloc[0]
        if vid not in first.index or (completed_only and pd.isna(r0["arrived_s"])):
            continue
        lim = SpeedLimits(float(r0["vstar_mps"]), lim_accel_mps2, lim_decel_mps2)
        t0, s0, v0 = float(first.loc[vid, "time_s"]), float(first.loc[vid, "s_m"]), float(first.loc[vid, "speed_mps"])
        length = float(r0["length_m"])
        area, d_in, d_out = [], [], []
        for _, r in g.iterrows():
            for z, s_in, s_out in sides.get(r["stream"], []):
                area.append(z), d_in.append(s_in + r["s_offset_m"] - s0), d_out.append(s_out + r["s_offset_m"] + length - s0)
        # the path's end (the last stream's path end); the last recorded position if that is unknown
        ends = [path_end[r["stream"]] + float(r["s_offset_m"]) for _, r in g.iterrows() if r["stream"] in path_end]
        end = max(ends) if ends else float(last_s.loc[vid])
        vs = lim.vstar_mps
        if area:
            d_in_a, d_out_a = np.array(d_in), np.array(d_out)
            ok = d_in_a > 0
            if ok.any():
                d_last = float(d_in_a[ok].max())
                t_last = t0 + earliest_arrival_s(d_last, v0, lim)
                free += t_last + max(end - s0 - d_last, 0.0) / vs - float(r0["depart_s"]) - float(r0["path_length_m"]) / vs
                sid = g.iloc[0]["stream"]
                out.append(Vehicle(str(vid), t0, v0, lim, np.array(area)[ok], d_in_a[ok], d_out_a[ok],
                                   stream_code[sid], lane=stream_code[sid],
                                   lane_pos_m=float(d_in_a[ok].min() + s0 - g.iloc[0]["s_offset_m"] - junction_in[sid]),
                                   length_m=length))
                continue
        free += (t0 + earliest_arrival_s(max(end - s0, 0.0), v0, lim) - float(r0["depart_s"])
                 - float(r0["path_length_m"]) / vs)
    return out, free


def bound_from_run(run_dir: FsPath | str, separation_s: float = SEPARATION_S, max_window: int = 24,
                   time_limit_s: float = 5.0) -> float:
    """Lower bound on the run's ``total_delay_s`` [s] (every CAV's demand as recorded; intended
    for 100 % CAV runs — HVs, if any, are scheduled as if they were CAVs)."""
    vehicles, free = run_vehicles(run_dir)
    return optimal_bound(vehicles, free, separation_s, max_window, time_limit_s).total_delay_s

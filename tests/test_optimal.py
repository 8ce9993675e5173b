"""The minimum-delay MILP (models/optimal.py) and ``--method optimal`` (controllers/optimal.py)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scenes import any_overlap, crossing_paths, crossing_scenario, events_of, make_world, simulate, stream_offsets, vehicle

from ncl_sumo.config import CAV, Method, RunConfig
from ncl_sumo.controllers.fcfs import FCFSController
from ncl_sumo.controllers.optimal import OptimalController
from ncl_sumo.models.arrival import SpeedLimits, arrival_profiles
from ncl_sumo.models.optimal import (
    InfeasibleSchedule,
    Occupied,
    ProgrammeSettings,
    Vehicle,
    compile_programme,
    crossing,
    optimal_bound,
)
from ncl_sumo.models.optimal import solve as _solve

VS = 4.42
LIM = SpeedLimits(VS)
C = 6.5 / VS  # occupancy of a 2 m area (front in → rear clear: 2 + 4.5 m) at v*


SEP_1S = ProgrammeSettings(separation_s=1.0)  # the hand-worked scenes below use a 1 s separation


def solve(vehicles, occupied=(), settings=SEP_1S):
    return _solve(vehicles, occupied, settings)


def car(vid, stream, d, v0=VS, lane=-1, **kw):
    """A vehicle ``d`` m before its one area (code 0), 2 m long."""
    return Vehicle(vid, 0.0, v0, LIM, [0], [d], [d + 6.5], stream, lane=lane, **kw)


# --- hand-made scenes -------------------------------------------------------------------------
def test_two_vehicles_the_nearer_goes_first():
    """a 40 m, b 42 m out, both at v*: a first costs b (40 + 6.5 − 42)/v* + 1 s; b first would
    cost a (42 + 6.5 − 40)/v* + 1 s."""
    s = solve([car("a", 0, 40.0), car("b", 1, 42.0)])
    assert s.status == "optimal" and s.n_binaries <= 1  # the greedy bound may already decide the order
    assert s.total_delay_s == pytest.approx(4.5 / VS + 1.0, abs=1e-6)
    assert s.gate_s[0] == pytest.approx(40.0 / VS, abs=1e-6)
    assert s.gate_s[1] == pytest.approx(40.0 / VS + C + 1.0, abs=1e-6)
    assert s.windows[1][0, 0] - s.windows[0][0, 1] == pytest.approx(1.0, abs=1e-6)  # exactly the separation
    assert s.windows[0][0, 1] - s.windows[0][0, 0] == pytest.approx(C, abs=1e-9)  # exit = entry + constant


def test_three_vehicles_the_platoon_goes_first_unlike_fcfs():
    """a (40 m) alone, b1 (41 m) and b2 (48 m) one lane, b2 exactly at the lane headway
    (4.5 + 2.5 m at v*) behind b1. FCFS order a, b1, b2 costs 2·(5.5/v* + 1); b1, b2, a costs
    a only: T_b2 + C + 1 − T_a = 14.5/v* + 1 — the optimum; b1, a, b2 is worse than both."""
    cars = [car("a", 0, 40.0), car("b1", 1, 41.0, lane=1), car("b2", 1, 48.0, lane=1)]
    s = solve(cars)
    assert s.total_delay_s == pytest.approx(14.5 / VS + 1.0, abs=1e-6)
    assert s.delay_s[1] == pytest.approx(0.0, abs=1e-6) and s.delay_s[2] == pytest.approx(0.0, abs=1e-6)
    assert s.gate_s[0] == pytest.approx(48.0 / VS + C + 1.0, abs=1e-6)
    fcfs = 2 * (5.5 / VS + 1.0)
    assert s.total_delay_s < fcfs


def test_same_lane_order_is_kept_even_when_swapping_would_pay():
    """b2 (lane follower) may not pass b1 although b1 is the one the crossing car a blocks."""
    cars = [car("b1", 1, 41.0, lane=1), car("b2", 1, 60.0, lane=1), car("a", 0, 40.0)]
    s = solve(cars)
    assert s.gate_s[1] >= s.gate_s[0] + (4.5 + 2.5) / VS - 1e-6


def test_fixed_window_and_hv_buffer():
    """A committed window [9, 11] s at the area with a 1.5 s buffer: a car reaching the area at
    40/v* ≈ 9.05 s can't make it before (it would need to clear by 7.5 s): it waits until 12.5 s."""
    occ = Occupied.of([0], [5], [9.0], [11.0], 1.5)
    s = solve([car("a", 0, 40.0)], [occ])
    assert s.gate_s[0] == pytest.approx(12.5, abs=1e-6)


def test_far_vehicles_cross_at_vstar_and_near_ones_get_an_envelope():
    far = crossing(Vehicle("f", 0.0, 3.31, LIM, [0, 1], [30.0, 33.0], [36.5, 39.5], 0))
    assert far.exact and np.isinf(far.t_max_s)
    assert far.a_s == pytest.approx([0.0, 3.0 / VS]) and far.b_s == pytest.approx([6.5 / VS, 9.5 / VS])
    near_v = Vehicle("n", 0.0, 3.31, LIM, [0, 1], [4.0, 6.0], [10.5, 12.5], 0)
    near = crossing(near_v)
    assert not near.exact and np.isinf(near.t_max_s)  # it can still stop and wait
    T = near.t_min_s + np.linspace(0.0, 25.0, 300)
    prof = arrival_profiles(near_v.d_gate_m, near_v.v0_mps, T, LIM)
    assert prof.valid.all()
    t_in = prof.time_at(np.broadcast_to(near_v.d_in_m, (T.size, 2))) - T[:, None]
    t_out = prof.time_at(np.broadcast_to(near_v.d_out_m, (T.size, 2))) - T[:, None]
    assert np.all(t_in >= near.a_s - 1e-6) and np.all(t_out <= near.b_s + 1e-6)  # the driven windows fit inside


# --- infeasible input is reported ---------------------------------------------------------------
def test_a_vehicle_that_cannot_stop_before_an_occupied_area_is_reported():
    """3 m before its area at v* (it needs 4.9 m to stop at 2 m/s²), the area occupied for 10 s."""
    occ = Occupied.of([0], [5], [0.0], [10.0], 1.0)
    with pytest.raises(InfeasibleSchedule):
        solve([car("a", 0, 3.0)], [occ])


def test_a_window_that_never_ends_is_reported():
    occ = Occupied.of([0], [5], [0.0], [np.inf], 1.5)  # a stopped HV inside the area
    with pytest.raises(InfeasibleSchedule):
        solve([car("a", 0, 40.0)], [occ])


def test_a_not_before_time_a_vehicle_cannot_wait_for_is_reported():
    with pytest.raises(InfeasibleSchedule):
        solve([car("a", 0, 3.0, not_before_s=30.0)])


def test_two_committed_vehicles_that_cannot_both_pass_are_reported():
    """Both too close to stop, both on the area within 1 s of each other."""
    with pytest.raises(InfeasibleSchedule):
        solve([car("a", 0, 3.0), car("b", 1, 3.2)])


# --- agreement with brute force over all crossing orders -----------------------------------------
def brute_force(prog) -> float | None:
    """Minimum objective over every assignment of the order variables (difference constraints:
    the earliest times of an assignment are optimal for it), None if none is feasible."""
    P, F = len(prog.pairs), len(prog.fixed)
    B = P + F
    bits = ((np.arange(2 ** B)[:, None] >> np.arange(B)[None, :]) & 1).astype(bool)
    A, N = bits.shape[0], prog.n_nodes
    X = np.broadcast_to(prog.lb, (A, N)).copy()
    U = np.broadcast_to(prog.ub, (A, N)).copy()
    node, a, b, sep = prog.use_node, prog.use_a, prog.use_b, prog.separation_s
    for f, p in enumerate(prog.fixed):
        s = prog.fixed_sep[f]
        before = bits[:, P + f]
        U[before, node[p]] = np.minimum(U[before, node[p]], prog.fixed_in[f] - b[p] - s)
        X[~before, node[p]] = np.maximum(X[~before, node[p]], prog.fixed_out[f] + s - a[p])

    def relax(X):
        for u, v, d in prog.edges:
            X[:, int(v)] = np.maximum(X[:, int(v)], X[:, int(u)] + d)
        for k, (p, q) in enumerate(prog.pairs):
            i, j = node[p], node[q]
            first = bits[:, k]
            X[first, j] = np.maximum(X[first, j], X[first, i] + b[p] + sep - a[q])
            X[~first, i] = np.maximum(X[~first, i], X[~first, j] + b[q] + sep - a[p])

    for _ in range(N + 1):  # longest paths need at most N − 1 rounds
        relax(X)
    old = X.copy()
    relax(X)
    ok = np.all(np.abs(X - old) <= 1e-9, axis=1)  # still growing: a positive cycle
    ok &= np.all(np.isfinite(X) & (X <= U + 1e-7), axis=1)
    if not ok.any():
        return None
    obj = np.sum(prog.obj * (X - prog.obj_lb), axis=1)
    return float(obj[ok].min())


@st.composite
def scenes(draw):
    n = draw(st.integers(2, 6))
    n_streams = draw(st.integers(2, 4))
    # area of stream pair (s, t): position offsets after the gate on each side
    offs = {}
    code = 0
    for s, t in itertools.combinations(range(n_streams), 2):
        offs[(s, t)] = (code, draw(st.floats(0.0, 6.0)), draw(st.floats(0.0, 6.0)), draw(st.floats(1.0, 5.0)))
        code += 1
    streams = draw(st.lists(st.integers(0, n_streams - 1), min_size=n, max_size=n))
    vehicles = []
    last_d = {}
    for k, s in enumerate(streams):
        d = draw(st.floats(15.0, 45.0))
        if s in last_d:
            d = last_d[s] + draw(st.floats(3.0, 20.0))  # listed in lane order: the follower is behind
        last_d[s] = d
        v0 = draw(st.floats(1.0, VS))
        area, off, span = [], [], []
        for (p, q), (z, off_p, off_q, length) in offs.items():
            if s in (p, q):
                area.append(z), off.append(off_p if s == p else off_q), span.append(length + 4.5)
        d_in = d + np.array(off) - min(off)  # the gate at d
        vehicles.append(Vehicle(f"v{k}", 0.0, v0, LIM, area, d_in, d_in + np.array(span), s, lane=s))
    occupied = []
    if draw(st.booleans()):
        z = draw(st.integers(0, code - 1))
        t_in = draw(st.floats(5.0, 15.0))
        occupied.append(Occupied.of([z], [n_streams], [t_in], [t_in + draw(st.floats(0.5, 3.0))], 1.5))
    mode = draw(st.sampled_from(["fixed", "relaxed"]))
    return vehicles, occupied, mode


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_solver_agrees_with_brute_force_over_all_orders(scene):
    vehicles, occupied, mode = scene
    st_ = ProgrammeSettings(separation_s=1.0, crossing=mode, horizon_s=60.0)
    prog = compile_programme(vehicles, occupied, st_, tighten=False)
    assume(len(prog.pairs) + len(prog.fixed) <= 15)
    best = brute_force(prog)
    if best is None:
        with pytest.raises(InfeasibleSchedule):
            solve(vehicles, occupied, st_)
        return
    s = solve(vehicles, occupied, st_)
    assert s.status == "optimal"
    assert s.total_delay_s == pytest.approx(best, abs=1e-5)
    # the schedule keeps the separation at every shared area of different streams
    for i, j in itertools.combinations(range(len(vehicles)), 2):
        vi, vj = vehicles[i], vehicles[j]
        if vi.stream == vj.stream:
            continue
        for zi, z in enumerate(vi.area):
            for zj in np.flatnonzero(vj.area == z):
                wi, wj = s.windows[i][zi], s.windows[j][zj]
                assert wj[0] >= wi[1] + 1.0 - 1e-5 or wi[0] >= wj[1] + 1.0 - 1e-5


def test_windowed_bound_is_below_the_whole_demand_bound():
    rng = np.random.default_rng(3)
    cars = [car(f"v{k}", int(rng.integers(0, 3)), 20.0 + 4.0 * k + float(rng.uniform(0, 3))) for k in range(10)]
    whole = optimal_bound(cars, max_window=100, time_limit_s=120.0)
    cut = optimal_bound(cars, max_window=4, time_limit_s=120.0)
    assert whole.exact and len(cut.windows) >= 3 and sum(cut.windows) == len(cars)
    assert cut.total_delay_s <= whole.total_delay_s + 1e-6
    # and the relaxed bound is below the drivable (fixed) optimum of the same demand
    assert whole.total_delay_s <= solve(cars, settings=ProgrammeSettings(lane_gap_m=0.0)).total_delay_s + 1e-6


# --- the controller, no SUMO --------------------------------------------------------------------
def test_controller_schedules_the_platoon_first_and_nobody_touches():
    """a0 alone, b0..b2 a platoon on the crossing stream (as test_fcfs' Fig. 7 scene): the
    optimal controller's total lateness is no worse than FCFS's, with no footprint overlap."""
    a, b = crossing_paths(50.0, 50.0)
    scenario = crossing_scenario(a, b)
    paths = {"a": a, "b": b}
    spec = [("a0", "a", 32.0), ("b0", "b", 30.0), ("b1", "b", 22.0), ("b2", "b", 14.0)]
    out = {}
    for name, ctrl in (("optimal", OptimalController(scenario)), ("fcfs", FCFSController(scenario))):
        infos = [vehicle(vid, paths[s], CAV, streams=stream_offsets(scenario, s), is_cav=True) for vid, s, _ in spec]
        world = make_world(infos, [x[2] for x in spec], [3.31] * len(spec))
        events: dict[str, int] = {}
        worlds = simulate(world, events_of(lambda w, c=ctrl: c.decide(w, np.ones(w.n, dtype=bool)), events), 300)
        assert not any(any_overlap(w) for w in worlds)
        exit_t = {}
        for w in worlds:
            for i, vid in enumerate(w.ids):
                if vid not in exit_t and w.s_m[i] >= 70.0:
                    exit_t[vid] = w.time_s
        assert set(exit_t) == {x[0] for x in spec}
        out[name] = sum(exit_t.values())
        if name == "optimal":
            assert events.get("optimal_solve", 0) >= 1 and events.get("optimal_fallback", 0) == 0
    assert out["optimal"] <= out["fcfs"] + 0.2


# --- one real SUMO run ----------------------------------------------------------------------------
@pytest.mark.sumo
def test_optimal_in_sumo_has_no_collision_and_keeps_the_separation(tmp_path, xxjh_net):
    from ncl_sumo.models.optimal import bound_from_run
    from ncl_sumo.run import run

    run_dir, m = run(RunConfig(xxjh_net, tmp_path / "optimal", Method.OPTIMAL, rop=1.0, volume_veh_h=300.0,
                               duration_s=30.0, seed=0))
    assert m["vehicles_arrived"] >= 2
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0
    assert m["deadlocks"] == 0
    # 100 % CAV: every PET is CAV-CAV; the 1 s separation, less a frame's discretisation
    assert m["pet_s"] and min(m["pet_s"]) >= 1.0 - 0.15
    assert bound_from_run(run_dir) <= m["total_delay_s"] + 0.5

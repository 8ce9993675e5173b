"""The optimal controller's decision-time mechanism (issue 13): warm start, time limit with the
incumbent kept, and re-fitting instead of re-solving."""
from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from test_optimal import scenes

from ncl_sumo.models.optimal import ProgrammeSettings, compile_programme, feasible, greedy, objective, solve


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes())
def test_a_warm_start_in_any_order_leaves_the_optimum_unchanged(scene):
    vehicles, occupied, mode = scene
    st = ProgrammeSettings(separation_s=1.0, crossing="fixed", horizon_s=60.0)
    try:
        cold = solve(vehicles, occupied, st)
    except ValueError:  # InfeasibleSchedule: nothing to warm-start
        return
    rank = list(np.random.default_rng(len(vehicles)).permutation(len(vehicles)).astype(float))
    warm = solve(vehicles, occupied, st, rank=rank)
    assert cold.status == warm.status == "optimal"
    assert warm.total_delay_s == pytest.approx(cold.total_delay_s, abs=1e-5)
    # the warm schedule in the optimum's own order is itself optimal, and feasible
    prog = compile_programme(vehicles, occupied, st, tighten=False)
    g = greedy(prog, list(cold.gate_s))
    if g is not None and feasible(prog, g):
        assert objective(prog, g) >= cold.total_delay_s - 1e-5


def _many(n: int):
    """n cars on 4 streams crossing at one area each pair, close together: hard for HiGHS to prove."""
    from ncl_sumo.models.arrival import SpeedLimits
    from ncl_sumo.models.optimal import Vehicle
    rng = np.random.default_rng(7)
    lim = SpeedLimits(4.42)
    pair_code = {(s, t): k for k, (s, t) in enumerate((s, t) for s in range(4) for t in range(s + 1, 4))}
    out, last = [], {}
    for k in range(n):
        s = int(rng.integers(0, 4))
        d = last.get(s, 10.0) + float(rng.uniform(7.5, 12.0))
        last[s] = d
        codes = [c for (p, q), c in pair_code.items() if s in (p, q)]
        d_in = d + np.arange(len(codes)) * 2.0
        out.append(Vehicle(f"v{k}", 0.0, 4.42, lim, codes, d_in, d_in + 6.5, s, lane=s))
    return out


def test_a_solve_stopped_by_the_time_limit_keeps_a_feasible_schedule_and_reports_its_gap():
    cars = _many(14)
    st = ProgrammeSettings(separation_s=1.4, time_limit_s=1e-3)
    s = solve(cars, (), st)
    prog = compile_programme(cars, (), st)
    assert prog.incumbent is not None and feasible(prog, prog.incumbent)
    if s.status == "optimal":  # HiGHS proved it within the limit: the exact optimum
        exact = solve(cars, (), replace(st, time_limit_s=None))
        assert s.total_delay_s == pytest.approx(exact.total_delay_s, abs=1e-5) and s.gap == 0.0
        return
    assert s.total_delay_s <= objective(prog, prog.incumbent) + 1e-6  # never worse than the warm/greedy incumbent
    assert 0.0 <= s.gap <= 1.0 and s.dual_bound_s <= s.total_delay_s + 1e-9
    x = np.array([g for g in s.gate_s])
    assert feasible(prog, x)


def test_a_pushed_vehicle_refits_to_its_scheduled_gate_time_without_a_new_solve():
    from scenes import crossing_paths, crossing_scenario, make_world, stream_offsets, vehicle

    from ncl_sumo.config import CAV
    from ncl_sumo.controllers.optimal import OptimalController

    a, b = crossing_paths(50.0, 50.0)
    scenario = crossing_scenario(a, b)
    ctrl = OptimalController(scenario)
    infos = [vehicle("a0", a, CAV, streams=stream_offsets(scenario, "a"), is_cav=True),
             vehicle("b0", b, CAV, streams=stream_offsets(scenario, "b"), is_cav=True)]
    w0 = make_world(infos, [20.0, 22.0], [3.0, 3.0])
    c0 = ctrl.decide(w0, np.ones(2, dtype=bool))
    assert c0.events.get("optimal_solve") == 1
    windows = {vid: r.windows.copy() for vid, r in ctrl._rec.items()}
    gates = {v: ctrl._gate_of(ctrl._rec[v], None) for v in ("a0", "b0")}
    # next frame: a0 is 0.2 m behind its profile (as the safety filter would leave it), b0 on it
    s1 = np.array([float(c0.s_m[0]) - 0.2, float(c0.s_m[1])])
    w1 = replace(make_world(infos, list(s1), [float(c0.speed_mps[0]), float(c0.speed_mps[1])]), time_s=w0.time_s + 0.1)
    c1 = ctrl.decide(w1, np.ones(2, dtype=bool))
    assert c1.events.get("optimal_refit") == 1 and "optimal_solve" not in c1.events
    for vid, r in ctrl._rec.items():
        assert np.array_equal(r.windows, windows[vid]) and ctrl._gate_of(r, None) == gates[vid]
        # the re-fitted profile reaches the gate exactly at the scheduled time
        assert r.t0_s + r.plan.time_at(np.array([r.gate_m - r.s0_m]))[0][0] == pytest.approx(gates[vid], abs=1e-6)
    assert pickle.dumps(ctrl.settings)  # the settings stay plain data


def test_resolve_every_s_re_solves_instead_of_re_fitting():
    from scenes import crossing_paths, crossing_scenario, make_world, stream_offsets, vehicle

    from ncl_sumo.config import CAV
    from ncl_sumo.controllers.optimal import OptimalController, OptimalParams

    a, b = crossing_paths(50.0, 50.0)
    scenario = crossing_scenario(a, b)
    ctrl = OptimalController(scenario, OptimalParams(resolve_every_s=0.1))
    infos = [vehicle("a0", a, CAV, streams=stream_offsets(scenario, "a"), is_cav=True),
             vehicle("b0", b, CAV, streams=stream_offsets(scenario, "b"), is_cav=True)]
    w0 = make_world(infos, [20.0, 22.0], [3.0, 3.0])
    c0 = ctrl.decide(w0, np.ones(2, dtype=bool))
    w1 = replace(make_world(infos, [float(c0.s_m[0]), float(c0.s_m[1])], [float(c0.speed_mps[0]), float(c0.speed_mps[1])]),
                 time_s=w0.time_s + 0.1)
    c1 = ctrl.decide(w1, np.ones(2, dtype=bool))
    assert c1.events.get("optimal_solve") == 1 and "optimal_refit" not in c1.events


def test_a_programme_highs_reports_a_solve_error_on_is_solved_on_its_shifted_twin():
    """Found by Hypothesis 6.177 in CI: on this five-car scene SciPy 1.17's HiGHS returns "Solve
    error" (status 4) for the warm-started programme, presolve on or off. The solver retries with
    the time variables shifted to their lower bounds; the result must be the proven optimum, equal
    to brute force over every crossing order."""
    from test_optimal import brute_force

    from ncl_sumo.models.arrival import SpeedLimits
    from ncl_sumo.models.optimal import Occupied, Vehicle
    lim = SpeedLimits(4.42)
    spec = [("v0", 1.0, [1, 3, 5], 25.0, [30.5, 30.5, 31.0], 2), ("v1", 2.0, [2, 4, 5], 25.0, [30.5, 30.5, 31.0], 3),
            ("v2", 1.0, [0, 3, 4], 15.0, [20.5] * 3, 1), ("v3", 1.0, [0, 1, 2], 16.0, [21.5] * 3, 0),
            ("v4", 1.0, [0, 1, 2], 19.0, [24.5] * 3, 0)]
    cars = [Vehicle(v, 0.0, v0, lim, a, [d] * 3, d_out, s, lane=s) for v, v0, a, d, d_out, s in spec]
    occ = [Occupied.of([1], [4], [13.0], [14.0], 1.5)]
    st = ProgrammeSettings(separation_s=1.0, crossing="fixed", horizon_s=60.0)
    rank = list(np.random.default_rng(5).permutation(5).astype(float))
    for r in (None, rank):
        s = solve(cars, occ, st, rank=r)
        assert s.status == "optimal"
        assert s.total_delay_s == pytest.approx(brute_force(compile_programme(cars, occ, st, tighten=False)), abs=1e-5)

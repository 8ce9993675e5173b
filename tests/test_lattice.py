"""Frenet lattice planner (SPEC §5): polynomials, feasibility, reservations, leaders, fallback.

Closed loops here execute each plan's first step and replan, as the controller does; windows
of scripted obstacles are shifted by Δt every step.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.config import CAV
from ncl_sumo.geometry import Path
from ncl_sumo.models.arrival import SpeedLimits, arrival_profiles, earliest_arrival_s
from ncl_sumo.models.lattice import (
    CHECKS,
    Ego,
    EgoPlanner,
    LatticeConfig,
    LeaderTrack,
    Occupancy,
    Reservations,
    Zone,
    _build_batch,
    _first_separated,
    _sample_rows,
    _slot_times,
    braking_distance_m,
    crossing_times,
    leader_risk,
    make_planners,
    plan_to_arrive,
    plan_trajectory,
    separated,
)
from ncl_sumo.models.polynomials import evaluate, quartic, quintic

CFG = LatticeConfig()
DT = CFG.step_s
VSTAR = CAV.vstar_mps
ROAD = Path.from_polyline(np.array([[0.0, 0.0], [120.0, 0.0]]))
ZONE = Zone("X", 30.0, 33.0)
LENGTH = 4.5  # Ego's default vehicle length [m]
BLOCKED = Reservations.of([0], [-np.inf], [np.inf], [CFG.cav_gap_s])  # somebody stays in the zone


def drive(ego: Ego, steps: int, windows=None, leader=None, cfg: LatticeConfig = CFG):
    """Execute first steps for ``steps`` frames. ``windows(k)`` / ``leader(k)`` give the
    occupancy at frame k. Returns arrays t, s, v, a, d and the plans."""
    s, v, a, d, dd, ddd = ego.s_m, ego.v_mps, ego.a_mps2, ego.d_m, ego.dd_mps, ego.ddd_mps2
    out, plans = [(0.0, s, v, a, d)], []
    for k in range(steps):
        lead = leader(k) if leader else None
        rear = (float(lead.rear_s_m[0]),) * len(ego.follow_speeds_mps) if lead is not None else ()
        e = Ego(ego.path, s, v, a, d, dd, ddd, ego.vstar_mps, ego.theta, ego.length_m, ego.zones, ego.junction_out_s_m,
                ego.stop_points_m, ego.follow_speeds_mps, rear, ego.junction_in_s_m, ego.clock_s + k * DT)
        occ = Occupancy(windows(k) if windows else Reservations(), lead)
        p = plan_trajectory(e, occ, cfg)
        plans.append(p)
        s, v, a, d, dd, ddd = p.s_m[1], p.v_mps[1], p.a_mps2[1], p.d_m[1], p.dd_mps[1], p.ddd_mps2[1]
        out.append(((k + 1) * DT, s, v, a, d))
    t, s, v, a, d = (np.array(x) for x in zip(*out))
    return t, s, v, a, d, plans


def first_time(t: np.ndarray, s: np.ndarray, threshold: float) -> float:
    hit = np.flatnonzero(s >= threshold)
    return float(t[hit[0]]) if hit.size else np.inf


# --- polynomials -------------------------------------------------------------------------
@given(st.floats(0, 50), st.floats(0, 6), st.floats(-4, 2), st.floats(0, 6), st.floats(0.5, 10))
def test_quartic_meets_its_end_conditions(x0: float, v0: float, a0: float, v1: float, T: float) -> None:
    t = np.array([0.0, T, T + 2.0])
    x, v, a = evaluate(quartic(x0, v0, a0, np.array([v1]), np.array([T])), t, np.array([T]))
    assert x[0, 0] == pytest.approx(x0) and v[0, 0] == pytest.approx(v0) and a[0, 0] == pytest.approx(a0)
    assert v[0, 1] == pytest.approx(v1, abs=1e-7) and a[0, 1] == pytest.approx(0.0, abs=1e-7)
    assert x[0, 2] - x[0, 1] == pytest.approx(2.0 * v1, abs=1e-6)  # continued at the end rate


@given(st.floats(0, 50), st.floats(0, 6), st.floats(-4, 2), st.floats(-5, 40), st.floats(0.5, 10))
def test_quintic_meets_its_end_conditions(x0: float, v0: float, a0: float, h: float, T: float) -> None:
    t = np.array([0.0, T, T + 1.0])
    x, v, a = evaluate(quintic(x0, v0, a0, np.array([x0 + h]), 0.0, 0.0, np.array([T])), t, np.array([T]))
    assert x[0, 0] == pytest.approx(x0) and v[0, 0] == pytest.approx(v0) and a[0, 0] == pytest.approx(a0)
    assert x[0, 1] == pytest.approx(x0 + h, abs=1e-6) and v[0, 1] == pytest.approx(0.0, abs=1e-6)
    assert a[0, 1] == pytest.approx(0.0, abs=1e-6) and x[0, 2] == pytest.approx(x0 + h, abs=1e-6)


def test_crossing_times_interpolate_extrapolate_and_mark_past_and_never() -> None:
    t = np.array([0.0, 1.0, 2.0])
    s = np.array([[0.0, 2.0, 4.0], [5.0, 5.0, 5.0]])
    got = crossing_times(s, np.array([2.0, 0.0]), t, np.array([1.0, 7.0, 0.0]))
    assert got[0].tolist() == pytest.approx([0.5, 3.5, -np.inf])
    assert got[1].tolist() == [-np.inf, np.inf, -np.inf]


# --- free road, blocked area, crossing obstacle ---------------------------------------------
def test_free_road_reaches_vstar_within_limits() -> None:
    t, s, v, a, d, plans = drive(Ego(ROAD, 0.0, CAV.v0_mps), 60)
    assert v[-1] == pytest.approx(VSTAR, abs=0.02)
    assert v.max() <= VSTAR + 1e-6 and a.max() <= CFG.accel_max_mps2 + 1e-6 and a.min() >= CFG.accel_min_mps2 - 1e-6
    assert not any(p.fallback for p in plans) and np.all(d == 0.0)
    # It accelerates at once (no dawdling): v* is 1.1 m/s above v0 and a <= 2 m/s², so >= 0.55 s.
    assert first_time(t, v, VSTAR - 0.05) <= 2.5


def test_stops_before_a_blocked_conflict_area_and_close_to_it() -> None:
    t, s, v, a, d, plans = drive(Ego(ROAD, 5.0, VSTAR, zones=(ZONE,)), 150, windows=lambda k: BLOCKED)
    assert s.max() < ZONE.s_in_m - CFG.zone_margin_m  # never enters, margin included
    assert v[-1] < 0.05
    assert s[-1] > ZONE.s_in_m - 1.5  # and waits at the area, not far upstream
    assert a.min() >= CFG.accel_min_mps2 - 1e-6 and not any(p.fallback for p in plans)


def test_waits_before_the_junction_entry_when_it_comes_before_the_first_area() -> None:
    """The hold line is the junction entry when that comes first [D12]: a CAV standing past
    the entry, short of its first area, looked committed to the HVs' norm (a gridlock)."""
    entry = ZONE.s_in_m - 4.5
    ego = Ego(ROAD, 5.0, VSTAR, zones=(ZONE,), junction_out_s_m=ZONE.s_out_m + 5.0, junction_in_s_m=entry)
    assert ego.hold_s_m(CFG.zone_margin_m) == entry
    t, s, v, a, d, plans = drive(ego, 150, windows=lambda k: BLOCKED)
    assert s.max() < entry  # stands before the junction, not between its entry and the area
    assert v[-1] < 0.05 and s[-1] > entry - 1.5 and not any(p.fallback for p in plans)
    # no plan that gets past the entry may stop before the junction is cleared
    free = plan_trajectory(dataclasses.replace(ego, s_m=entry + 0.5, v_mps=1.0), Occupancy(BLOCKED))
    assert free.fallback
    # nor crawl to wait (inside, slower than junction_min_speed_mps only while accelerating): the
    # area is busy for 5 s; crawling at 0.5 m/s would make it, so only the crawl rule rejects it
    inside = dataclasses.replace(ego, s_m=entry + 0.5, v_mps=0.7)
    busy = Occupancy(Reservations.of([0], [-np.inf], [5.0], [CFG.cav_gap_s]))
    assert plan_trajectory(inside, busy).fallback
    assert not plan_trajectory(inside, busy, dataclasses.replace(CFG, junction_min_speed_mps=CFG.stop_speed_mps)).fallback


def test_yields_to_a_crossing_obstacle_and_passes_behind_it_with_the_gap() -> None:
    # Alone, the ego would reach the area at ~3.4 s; the obstacle occupies it over [3, 4.5] s.
    def windows(k: int) -> Reservations:
        return Reservations.of([0], [3.0 - k * DT], [4.5 - k * DT], [CFG.cav_gap_s])

    t, s, v, a, d, plans = drive(Ego(ROAD, 15.0, VSTAR, zones=(ZONE,)), 150, windows=windows)
    enter = first_time(t, s, ZONE.s_in_m - CFG.zone_margin_m)
    leave = first_time(t, s - LENGTH, ZONE.s_out_m + CFG.zone_margin_m)
    assert enter >= 4.5 + CFG.cav_gap_s - 1e-6  # behind it, with the 1.5 s gap
    assert enter <= 4.5 + CFG.cav_gap_s + 1.5  # and without waiting much longer
    assert leave < 15.0 and not any(p.fallback for p in plans)


def test_passes_in_front_when_the_obstacle_comes_late() -> None:
    def windows(k: int) -> Reservations:
        return Reservations.of([0], [9.0 - k * DT], [10.0 - k * DT], [CFG.cav_gap_s])

    t, s, v, a, d, _ = drive(Ego(ROAD, 15.0, VSTAR, zones=(ZONE,)), 80, windows=windows)
    assert first_time(t, s - LENGTH, ZONE.s_out_m + CFG.zone_margin_m) <= 9.0 - CFG.cav_gap_s
    assert v.min() > VSTAR - 0.05  # no need to slow down


def test_plan_windows_match_its_trajectory() -> None:
    p = plan_trajectory(Ego(ROAD, 10.0, 3.0, zones=(ZONE, Zone("Y", 36.0, 37.0))))
    for k, z in enumerate((ZONE, Zone("Y", 36.0, 37.0))):
        te, tx = p.windows_s[k]
        assert np.interp(te, p.t_s, p.s_m) == pytest.approx(z.s_in_m - CFG.zone_margin_m, abs=1e-6)
        assert np.interp(tx, p.t_s, p.s_m) - LENGTH == pytest.approx(z.s_out_m + CFG.zone_margin_m, abs=1e-6)
    assert p.window("Y") == tuple(p.windows_s[1]) and p.window("nope") is None


# --- feasibility invariants -----------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.floats(0, 25), st.floats(0, VSTAR), st.floats(-4, 2), st.floats(-5, 12), st.floats(0.2, 6))
def test_plans_respect_limits_and_windows(s0: float, v0: float, a0: float, t_enter: float, dur: float) -> None:
    res = Reservations.of([0], [t_enter], [t_enter + dur], [CFG.cav_gap_s])
    p = plan_trajectory(Ego(ROAD, s0, v0, a0, zones=(ZONE,)), Occupancy(res))
    if p.fallback:
        assert np.all(np.diff(p.v_mps) <= 1e-9) and p.a_mps2.min() >= CFG.accel_min_mps2 - 1e-9
        return
    assert p.a_mps2.min() >= CFG.accel_min_mps2 - 1e-3 and p.a_mps2.max() <= CFG.accel_max_mps2 + 1e-3
    assert p.v_mps.min() >= -1e-3 and p.v_mps.max() <= VSTAR + 1e-3
    te, tx = p.windows_s[0]
    assert te >= t_enter + dur + CFG.cav_gap_s - 1e-9 or tx + CFG.cav_gap_s <= t_enter + 1e-9


JUNCTION_OUT = 45.0
IN_JUNCTION = (Zone("A", 30.0, 33.0), Zone("B", 36.0, 39.0))


@settings(max_examples=40, deadline=None)
@given(st.floats(30.5, 40.0), st.floats(0, VSTAR), st.floats(-2, 2), st.floats(-1, 8), st.floats(0.5, 20))
def test_a_committed_vehicle_is_never_planned_to_stop_inside_the_junction(s0, v0, a0, t_enter, dur) -> None:
    """[D12]: past the first area's entry, plans either clear the junction or are the fallback."""
    res = Reservations.of([1], [t_enter], [t_enter + dur], [CFG.cav_gap_s])
    ego = Ego(ROAD, s0, v0, a0, zones=IN_JUNCTION, junction_out_s_m=JUNCTION_OUT)
    p = plan_trajectory(ego, Occupancy(res))
    if p.fallback:
        return
    inside = (p.s_m > ego.commit_s_m) & (p.s_m - LENGTH < JUNCTION_OUT)
    stopped = (p.v_mps < CFG.stop_speed_mps) & (p.a_mps2 <= 0)
    assert not np.any((stopped & inside)[1:])  # t = 0 is the given state
    assert p.s_m[-1] - LENGTH >= JUNCTION_OUT or p.v_mps[-1] > CFG.stop_speed_mps


def test_committed_vehicle_facing_a_blocked_area_falls_back_rather_than_stopping_inside() -> None:
    ego = Ego(ROAD, 31.0, 2.0, zones=IN_JUNCTION, junction_out_s_m=JUNCTION_OUT)
    blocked_b = Reservations.of([1], [-np.inf], [np.inf], [CFG.cav_gap_s])
    assert plan_trajectory(ego, Occupancy(blocked_b)).fallback
    uncommitted = Ego(ROAD, 20.0, 2.0, zones=IN_JUNCTION, junction_out_s_m=JUNCTION_OUT)
    p = plan_trajectory(uncommitted, Occupancy(blocked_b))
    assert not p.fallback and p.s_m.max() < IN_JUNCTION[0].s_in_m  # waits before the first area


def test_no_stopping_distance_left_gives_emergency_braking() -> None:
    p = plan_trajectory(Ego(ROAD, 29.0, VSTAR, zones=(ZONE,)), Occupancy(BLOCKED))
    assert p.fallback and p.a_mps2[0] == CFG.accel_min_mps2 and p.v_mps[-1] == 0.0
    assert p.s_m[-1] == pytest.approx(29.0 + VSTAR**2 / 8.0)


@given(st.floats(0.0, VSTAR), st.floats(0.02, 2.0))
def test_a_vehicle_that_has_its_braking_distance_left_can_still_stop_before_the_area(v0: float, spare: float) -> None:
    """The controller's commitment test ([D12]) relies on it: braking_distance_m is a stop the
    lattice can always plan, so an uncommitted vehicle never has to fall back."""
    s0 = ZONE.s_in_m - CFG.zone_margin_m - braking_distance_m(v0, CFG) - spare
    p = plan_trajectory(Ego(ROAD, s0, v0, zones=(ZONE,)), Occupancy(BLOCKED))
    assert not p.fallback and p.s_m.max() < ZONE.s_in_m - CFG.zone_margin_m


def test_sampling_is_widened_before_falling_back() -> None:
    # A lattice of only 5 s speed keeping, 10 s stops and 0.5 m/s² braking cannot stop 10 m
    # ahead from v*; the widened one can.
    narrow = LatticeConfig(horizons_s=(5.0,), stop_horizons_s=(10.0,), n_speeds=2, brake_decels_mps2=(0.5,))
    ego = Ego(ROAD, 20.0, VSTAR, zones=(ZONE,))
    planner = EgoPlanner(ego, BLOCKED, narrow)
    assert not planner._candidates(False).ok.any()
    p = planner.plan()
    assert not p.fallback and p.s_m.max() < ZONE.s_in_m


def _tried(planner: EgoPlanner) -> int:
    return sum(planner._candidates(wide).ok.size for wide in (False, True))


@pytest.mark.parametrize("scene", ["windows", "static", "leader", "hold_line"])
def test_a_fallback_reports_the_checks_that_rejected_its_candidates(scene: str) -> None:
    """Each constructed scene leaves no feasible candidate for one reason; the rejection counts
    add up to the candidates tried (base and widened lattice), the check that made the scene
    infeasible rejects some, checks that do not apply reject none, and without that obstacle
    the same vehicle has a plan."""
    static, occ, cause = None, Occupancy(), scene
    ego = Ego(ROAD, 29.0, VSTAR, zones=(ZONE,))  # at v* 1 m short of an area blocked for good
    if scene == "windows":
        occ, cause = Occupancy(BLOCKED), "plan_windows"
    elif scene == "static":
        static, cause = BLOCKED, "static_windows"
    elif scene == "leader":  # a standing leader's rear 1 m ahead: no candidate keeps the gap
        ego = Ego(ROAD, 20.0, 3.0)
        occ, cause = Occupancy(leader=LeaderTrack(np.full(CFG.t_s.size, 21.0), np.zeros(CFG.t_s.size))), "leader_gap"
    else:  # past the first area of the junction, the second one blocked: stopping inside is all that is left
        ego = Ego(ROAD, 31.0, 2.0, zones=IN_JUNCTION, junction_out_s_m=JUNCTION_OUT)
        static, cause = Reservations.of([1], [-np.inf], [np.inf], [CFG.cav_gap_s]), "hold_line"
    planner = EgoPlanner(ego, static)
    assert planner.plan(occ).fallback
    counts = planner.rejections(occ)
    assert set(counts) == set(CHECKS)
    assert sum(counts.values()) == _tried(planner)
    assert counts[cause] > 0
    inapplicable = {"windows": ("static_windows", "leader_gap", "curvature"),
                    "static": ("plan_windows", "leader_gap", "curvature"),
                    "leader": ("plan_windows", "static_windows", "hold_line", "curvature"),
                    "hold_line": ("plan_windows", "leader_gap", "curvature")}[scene]
    assert all(counts[c] == 0 for c in inapplicable)
    assert not EgoPlanner(ego).plan().fallback  # the obstacle, not the vehicle, left nothing


def test_a_feasible_plan_leaves_candidates_no_check_rejected() -> None:
    planner = EgoPlanner(Ego(ROAD, 0.0, VSTAR, d_m=0.5, zones=(ZONE,)))
    assert not planner.plan().fallback
    counts = planner.rejections()
    assert 0 < sum(counts.values()) < _tried(planner)


# --- leader, lateral, reuse, arrival ---------------------------------------------------------
def test_leader_risk_is_the_feature_s_capped_inverse_ttc_and_zero_beyond_its_horizon() -> None:
    # Rows: TTC 20 s (beyond 10 s), 5 s, 0.2 s (capped at 1/τ_min), opening, no leader.
    gap = np.array([[20.0, 20.0], [10.0, 10.0], [2.0, 2.0], [5.0, 5.0], [np.nan, np.nan]])
    closing = np.array([[1.0, 1.0], [2.0, 2.0], [10.0, 10.0], [-1.0, -1.0], [1.0, 1.0]])
    risk = leader_risk(gap, closing, CFG)
    assert risk.tolist() == pytest.approx([0.0, 0.2 * CFG.tau_min_s, 1.0, 0.0, 0.0])
    assert leader_risk(np.array([[5.0, 5.0]]), np.array([[np.nan, np.nan]]), CFG)[0] == 0.0
    # The worst sample counts: a contact within the horizon at the second sample only.
    assert leader_risk(np.array([[20.0, 8.0]]), np.array([[1.0, 1.0]]), CFG)[0] == pytest.approx(CFG.tau_min_s / 8.0)
    assert leader_risk(gap[:1], closing[:1], dataclasses.replace(CFG, ttc_horizon_s=30.0))[0] == pytest.approx(
        CFG.tau_min_s / 20.0)


def test_stops_behind_a_stopped_leader_at_the_minimum_gap() -> None:
    rear = 50.0
    track = LeaderTrack(np.full(CFG.t_s.size, rear), np.zeros(CFG.t_s.size))
    t, s, v, a, d, plans = drive(Ego(ROAD, 10.0, VSTAR, stop_points_m=(rear - CFG.min_gap_m,)), 200,
                                 leader=lambda k: track)
    # Safe distance to a stopped leader: min gap + v² / (2 · 4 m/s²).
    assert (rear - s - v**2 / 8.0).min() >= CFG.min_gap_m - 1e-3
    assert rear - s[-1] == pytest.approx(CFG.min_gap_m, abs=0.2) and v[-1] < 0.05
    assert not any(p.fallback for p in plans)


def test_follows_a_slower_leader_at_its_speed() -> None:
    def leader(k: int) -> LeaderTrack:
        return LeaderTrack(30.0 + 2.0 * (k * DT + CFG.t_s), np.full(CFG.t_s.size, 2.0))

    t, s, v, a, d, plans = drive(Ego(ROAD, 20.0, VSTAR, follow_speeds_mps=(2.0,)), 200, leader=leader)
    gap = 30.0 + 2.0 * t - s
    assert (gap - np.maximum(v**2 - 4.0, 0.0) / 8.0).min() >= CFG.min_gap_m - 1e-3
    assert v[-20:] == pytest.approx(2.0, abs=0.05) and gap[-1] == pytest.approx(CFG.min_gap_m, abs=0.5)
    assert not any(p.fallback for p in plans)


def test_lateral_offset_returns_to_the_centre_line() -> None:
    t, s, v, a, d, _ = drive(Ego(ROAD, 0.0, 3.0, d_m=0.6), 50)
    assert abs(d[-1]) < 0.02 and np.all(np.abs(d) <= 0.6 + 1e-9)


def test_plan_reuses_the_free_plan_when_windows_do_not_bind_and_batches_agree() -> None:
    ego = Ego(ROAD, 10.0, 3.0, zones=(ZONE,))
    planner = EgoPlanner(ego)
    free = planner.plan()
    far = Reservations.of([0], [30.0], [31.0], [1.5])
    assert planner.plan(Occupancy(far)) is free
    egos = [ego, Ego(ROAD, 12.0, 1.0, zones=(ZONE, Zone("Y", 40.0, 41.0)))]
    batch = make_planners(egos)
    for e, b in zip(egos, batch):
        single = EgoPlanner(e).plan(Occupancy(BLOCKED))
        assert np.allclose(b.plan(Occupancy(BLOCKED)).s_m, single.s_m)


def test_reservations_key_ignores_row_order_and_drops_inert_windows() -> None:
    a = Reservations.of([0, 1, 0], [1.0, 2.0, np.inf], [2.0, 3.0, np.inf], 1.5)
    b = Reservations.of([1, 0], [2.0, 1.0], [3.0, 2.0], 1.5)
    assert a.size == 2 and a.key() == b.key()


def test_plan_to_arrive_does_not_reach_the_target_early() -> None:
    target, earliest = 40.0, 9.0

    t, s, v = [0.0], [10.0], [VSTAR]
    a = 0.0
    for k in range(120):
        p = plan_to_arrive(ROAD, s[-1], v[-1], a, target, earliest - k * DT, VSTAR)
        assert not p.fallback
        s.append(p.s_m[1])
        v.append(p.v_mps[1])
        a = p.a_mps2[1]
        t.append((k + 1) * DT)
    arrive = first_time(np.array(t), np.array(s), target)
    assert earliest - 1e-6 <= arrive <= earliest + 1.0
    assert np.array(v)[np.array(t) >= arrive].min() > 1.0  # it arrives moving, not from a stop


def test_config_checks() -> None:
    from ncl_sumo.errors import UserError
    with pytest.raises(UserError):
        LatticeConfig(horizon_s=5.05)
    with pytest.raises(UserError):
        LatticeConfig(horizons_s=(16.0,))
    with pytest.raises(UserError):
        LatticeConfig(accel_min_mps2=1.0)


# --- speed-ups that must not change a bit (issue 12) -------------------------------------------
def test_slot_times_start_at_the_earliest_then_follow_the_clock() -> None:
    got = _slot_times(np.array([1.23, 1.0]), np.array([5.6, 5.0]), 4, 0.5)
    # 5.6 + 1.23 = 6.83 → 7.0, 7.5, 8.0 on the clock; 6.0 is the earliest itself → from 6.5
    np.testing.assert_allclose(got, [[1.23, 1.4, 1.9, 2.4], [1.0, 1.5, 2.0, 2.5]])


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 12.0), st.floats(0.0, 30.0), st.floats(-0.1, 0.5))
def test_a_slot_chosen_in_one_frame_is_a_candidate_in_the_next(earliest: float, clock: float, slip: float) -> None:
    """[D14] receding horizon: one frame later (the earliest arrival having moved by ``slip``)
    every clock slot of this frame that is still reachable and within the span is sampled again,
    at the same clock time."""
    n, step = int(CFG.slot_span_s / CFG.slot_step_s) + 1, CFG.slot_step_s
    now = _slot_times(np.array([earliest]), np.array([clock]), n, step)[0] + clock
    later_e = max(earliest + slip - DT, 0.0)
    nxt = _slot_times(np.array([later_e]), np.array([clock + DT]), n, step)[0] + clock + DT
    keep = now[1:][(now[1:] > nxt[0] + 1e-3) & (now[1:] <= nxt[-1])]
    assert keep.size >= n - 3
    assert np.abs(nxt[None, :] - keep[:, None]).min(1).max() < 1e-9


def _arrival_reference(d_m, v0_mps, T: np.ndarray, lim) -> tuple[np.ndarray, ...]:
    """The regime-by-regime arrival_profiles as it was before the speed-up (masked assignment
    per regime; the first regime that fits a row fills it): the bit-exact reference."""
    k, (a, b, vs) = T.size, (lim.accel_mps2, lim.decel_mps2, lim.vstar_mps)
    v0 = np.broadcast_to(np.clip(np.asarray(v0_mps, dtype=float), 0.0, vs), (k,))
    D = np.broadcast_to(np.asarray(d_m, dtype=float), (k,))
    dur, v, acc = np.zeros((k, 4)), np.zeros((k, 4)), np.zeros((k, 4))
    past = D <= 0.0
    dur[past, 3], v[past, :], acc[past, 3] = ((vs - v0) / a)[past], v0[past, None], a
    done = past & (T <= 1e-6)
    free = ~past & (T >= earliest_arrival_s(D, v0, lim) - 1e-6)

    def put(mask, vm, rate1, c, vt) -> None:
        m = mask & ~done & free
        vm, rate1, c, vt = (np.broadcast_to(np.asarray(x, dtype=float), (k,))[m] for x in (vm, rate1, c, vt))
        dur[m, 0], v[m, 0], acc[m, 0] = np.abs(vm - v0[m]) / rate1, v0[m], np.where(vm >= v0[m], rate1, -rate1)
        dur[m, 1], v[m, 1] = c, vm
        dur[m, 2], v[m, 2], acc[m, 2] = (vt - vm) / a, vm, a
        dur[m, 3], v[m, 3], acc[m, 3] = (vs - vt) / a, vt, a
        done[m] = True

    with np.errstate(divide="ignore", invalid="ignore"):
        d_acc = (vs * vs - v0 * v0) / (2.0 * a)
        c1 = T - (vs - v0) / a
        vm1 = np.where(c1 > 1e-9, (D - d_acc) / np.where(c1 > 1e-9, c1, 1.0), np.inf)
        put((D >= d_acc) & (vm1 >= v0 - 1e-6) & (vm1 <= vs + 1e-6), np.clip(vm1, v0, vs), a, np.maximum(c1, 0.0), vs)
        alpha, beta = 0.5 * (1.0 / a + 1.0 / b), T - v0 / b - vs / a
        disc = beta * beta - 4.0 * alpha * (v0 * v0 / (2.0 * b) + vs * vs / (2.0 * a) - D)
        vm2 = (-beta + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * alpha)
        ok2 = (disc >= 0.0) & (vm2 >= -1e-6) & (vm2 <= v0 + 1e-6)
        vm2 = np.clip(vm2, 0.0, v0)
        c2 = T - (v0 - vm2) / b - (vs - vm2) / a
        put(ok2 & (c2 >= -1e-6), vm2, b, np.maximum(c2, 0.0), vs)
        q = a * (T - v0 / b)
        A, B, C = a * (a + b) / b, 2.0 * (a + b) * q, b * q * q + a * v0 * v0 - 2.0 * a * b * D
        disc3 = B * B - 4.0 * A * C
        for sign in (1.0, -1.0):
            vm3 = (-B + sign * np.sqrt(np.maximum(disc3, 0.0))) / (2.0 * A)
            vt3 = vm3 * (1.0 + a / b) + q
            ok3 = ((disc3 >= 0.0) & (vm3 >= -1e-6) & (vm3 <= v0 + 1e-6) & (vt3 >= vm3 - 1e-6) & (vt3 <= vs + 1e-6)
                   & (vt3 >= 0.05))
            vm3c = np.clip(vm3, 0.0, v0)
            put(ok3, vm3c, b, 0.0, np.clip(vt3, vm3c, vs))
        vt4 = np.sqrt(2.0 * a * np.maximum(D - v0 * v0 / (2.0 * b), 0.0))
        w = T - v0 / b - vt4 / a
        put((vt4 >= 0.05) & (vt4 < vs) & (w >= -1e-6), 0.0, b, np.maximum(w, 0.0), vt4)
    return dur, v, acc, done


def test_arrival_profiles_are_bit_identical_to_the_regime_by_regime_reference() -> None:
    rng = np.random.default_rng(7)
    regimes = set()
    for it in range(300):
        lim = SpeedLimits(float(rng.choice([VSTAR, rng.uniform(2.0, 20.0)])), float(rng.uniform(0.5, 3.0)),
                          float(rng.uniform(0.5, 4.0)))
        k = int(rng.integers(1, 50))
        d = rng.uniform(-2.0, 80.0, k) if it % 3 else float(rng.uniform(-1.0, 40.0))
        v0 = rng.choice([0.0, 0.05, lim.vstar_mps, 3.0, 25.0], k) if it % 2 else rng.uniform(-1.0, 20.0, k)
        earliest = earliest_arrival_s(np.broadcast_to(d, (k,)), v0, lim)
        T = earliest + rng.choice([0.0, 1e-7, -0.5, 0.5, 2.0, 6.0], k) + rng.uniform(0.0, 5.0, k) * (it % 4 == 0)
        ref = _arrival_reference(d, v0, T, lim)
        for prof in (arrival_profiles(d, v0, T, lim), arrival_profiles(d, v0, T, lim, earliest)):
            for x, y in zip(ref, (prof.dur_s, prof.v_mps, prof.acc_mps2, prof.valid)):
                assert x.dtype == y.dtype and x.tobytes() == y.tobytes()
        regimes |= {(bool(c > 0), bool(r < 0)) for c, r in zip(ref[0][:, 1], ref[2][:, 0])}
    assert len(regimes) == 4  # cruising and not, speeding up and slowing down: every branch was met


def test_first_separated_finds_the_cheapest_candidate_that_keeps_the_windows() -> None:
    ego = Ego(ROAD, 10.0, 6.0, zones=(ZONE, Zone("Y", 40.0, 42.0)))
    planner = EgoPlanner(ego)
    c = planner._candidates(False)
    ranked = planner._ranked(c, None)
    for t_enter in np.arange(0.0, 8.0, 0.25):
        res = Reservations.of([0, 1], [t_enter, t_enter + 1.0], [t_enter + 1.0, t_enter + 2.0], 1.5)
        passed = [separated(c.windows[k:k + 1], res)[0] for k in ranked.rows]
        expect = passed.index(True) if any(passed) else None
        assert _first_separated(ranked, c.windows, res) == expect


def test_sampled_rows_and_lattices_of_a_batch_equal_those_of_single_egos() -> None:
    egos = [Ego(ROAD, 10.0, 3.0, 0.5, zones=(ZONE,), junction_out_s_m=36.0, stop_points_m=(20.0,),
                follow_speeds_mps=(2.0,), follow_rear_m=(25.0,)),
            Ego(ROAD, 22.0, 0.0, zones=(ZONE, Zone("Y", 40.0, 41.0)), junction_out_s_m=45.0),
            Ego(ROAD, 5.0, 9.0, -1.0)]
    for wide in (False, True):
        batch = _build_batch(egos, [Reservations()] * len(egos), CFG, wide)
        for e, b in zip(egos, batch):
            one = _build_batch([e], [Reservations()], CFG, wide)[0]
            for name in ("s", "v", "a", "ok", "cost"):
                assert np.allclose(getattr(b, name), getattr(one, name), rtol=0.0, atol=1e-9, equal_nan=True)
        rows = _sample_rows(egos, CFG, wide)
        assert rows.kind.dtype == rows.owner.dtype and rows.T.size == rows.target.size == rows.v_end.size == rows.kind.size
        assert (np.bincount(rows.owner) == rows.n_rows).all()


def test_crossing_times_of_some_rows_are_bit_identical_to_those_of_all_rows() -> None:
    rng = np.random.default_rng(3)
    t = CFG.t_s
    for _ in range(50):
        C = int(rng.integers(1, 40))
        s = np.cumsum(rng.uniform(-0.05, 1.0, (C, t.size)), axis=1) + rng.uniform(0.0, 50.0, (C, 1))  # some rows dip
        v_end = rng.choice([0.0, 1e-7, 3.0], C)
        thr = rng.uniform(0.0, 90.0, (C, 6))
        thr[:, 4:] = np.inf  # padding: never reached
        rows = np.flatnonzero(rng.random(C) < 0.6)
        before = s.copy()
        some = crossing_times(s, v_end, t, thr, rows=rows)
        assert np.array_equal(s, before)  # the caller's candidates are left as they were
        full = crossing_times(s, v_end, t, thr)
        assert some.shape == (rows.size, 6) and some.tobytes() == full[rows].tobytes()


def test_the_last_plan_continued_is_a_candidate() -> None:
    """A receding-horizon lattice re-plans from the current acceleration every frame; without
    the last plan among its candidates nothing guarantees that the plan it chose a frame ago is
    still on offer, and a soft-starting quartic could be put off frame after frame. The last
    plan, shifted by one frame, is a candidate: the chosen plan costs no more than it or than the
    choice without it."""
    ego = Ego(ROAD, 0.0, CAV.v0_mps)
    first = plan_trajectory(ego)
    t = CFG.t_s
    k = 1  # one frame later the vehicle is where the plan put it
    tq = t + k * DT
    s_c, v_c, a_c = (np.interp(tq, t, x) for x in (first.s_m, first.v_mps, first.a_mps2))
    past = tq > t[-1]
    s_c[past] = first.s_m[-1] + first.v_mps[-1] * (tq[past] - t[-1])
    v_c[past], a_c[past] = first.v_mps[-1], 0.0
    nxt = dataclasses.replace(ego, s_m=float(first.s_m[k]), v_mps=float(first.v_mps[k]), a_mps2=float(first.a_mps2[k]),
                              clock_s=k * DT, continuation=(s_c, v_c, a_c))
    planner = EgoPlanner(nxt, None, CFG)
    cand = planner._candidates(False)
    row = np.flatnonzero(np.all(np.isclose(cand.s, s_c[None, :]), axis=1))
    assert row.size  # on offer
    p = planner.plan()
    assert p.cost <= float(cand.cost[row].min()) + 1e-12
    without = EgoPlanner(dataclasses.replace(nxt, continuation=None), None, CFG).plan()
    assert p.cost <= without.cost + 1e-12


# --- where a waiting car stands (lattice.slot_rest_m, off by default) -------------------------
REST = dataclasses.replace(CFG, slot_rest_m=1.0)  # the default
ANYWHERE = dataclasses.replace(CFG, slot_rest_m=np.inf)  # the default before the 15 s plans


def test_a_slot_profile_that_waits_is_flagged_only_when_it_waits_short_of_the_stop_point() -> None:
    from ncl_sumo.models.lattice import _rests_short

    lim = SpeedLimits(VSTAR, CFG.accel_max_mps2, CFG.slot_decel_mps2)
    # From 4 m/s, arriving 6 m ahead at 12 s: brake to rest (4 m), stand, go; 10 m ahead: brake
    # to a 0.14 m/s crawl; 5 s: only slow down to above the crawl speed.
    prof = arrival_profiles(np.array([6.0, 10.0, 10.0]), 4.0, np.array([12.0, 12.0, 5.0]), lim)
    assert prof.valid.all() and prof.v_mps[0, 1] == 0.0
    assert 0.0 < prof.v_mps[1, 1] < REST.slot_crawl_mps < prof.v_mps[2, 1]
    brake_d = (4.0**2 - prof.v_mps[:, 1] ** 2) / (2.0 * REST.slot_decel_mps2)
    far = _rests_short(prof, np.full(3, 9.5), REST)  # the stop point 9.5 m ahead: they wait 5.5 / 1.5 m short
    near = _rests_short(prof, brake_d + 0.5 * REST.slot_rest_m, REST)
    assert far.tolist() == [True, True, False] and near.tolist() == [False, False, False]
    assert not _rests_short(prof, np.full(3, 9.5), ANYWHERE).any()  # inf: anywhere


@pytest.mark.parametrize("rest", [True, False])
def test_a_car_standing_short_of_its_line_moves_up_to_it_while_it_waits(rest: bool) -> None:
    """Standing 6 m short of its stop point with the area taken for 8 s: with ``slot_rest_m``
    the car waits (stands or crawls below the HV norm's 0.5 m/s) only within it of its stop
    point, where the HV norm sees it waiting (within 3 m of the entry), then crosses; with inf
    it waits where it stands, for a run-up."""
    cfg = REST if rest else ANYWHERE
    stop = ZONE.s_in_m - CFG.zone_margin_m - CFG.stop_margin_m
    ego = Ego(ROAD, stop - 6.0, 0.0, zones=(ZONE,), junction_out_s_m=ZONE.s_out_m + 5.0, junction_in_s_m=ZONE.s_in_m)
    t, s, v, a, d, plans = drive(ego, 120, windows=lambda k: Reservations.of([0], [-np.inf], [8.0 - k * DT], [CFG.cav_gap_s]),
                                 cfg=cfg)
    assert not any(p.fallback for p in plans)
    waiting = (v < REST.slot_crawl_mps) & (t > 3.0) & (s < ZONE.s_in_m)
    assert waiting.any() and (s[waiting].min() >= stop - REST.slot_rest_m - 0.05) == rest
    assert first_time(t, s, ZONE.s_in_m) >= 8.0 + CFG.cav_gap_s - 0.05 and s[-1] > ZONE.s_out_m


@pytest.mark.parametrize("extra, closes", [((), False), ((6.5, 8.0, 10.0), True)])
def test_with_15_s_plans_a_follower_closes_up_only_with_long_following_quintics(extra: tuple, closes: bool) -> None:
    """With 15 s plans (lookahead, cost horizon, slot span) a follower stayed 4.6 m behind a leader
    at a constant 2 m/s: continued for 15 s, a quartic a little faster than the leader breaks the
    gap, and the 1–5 s following quintics close 2.6 m too fast for the dynamic gap mid-way.
    ``follow_extra_s`` adds slower following quintics (the default); 10 s plans close up without."""
    cfg = dataclasses.replace(CFG, lookahead_s=15.0, cost_horizon_s=15.0, slot_span_s=15.0,
                              stop_horizons_s=(1.0, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 12.5, 15.0), follow_extra_s=extra)

    def leader(k: int) -> LeaderTrack:
        return LeaderTrack(30.0 + 2.0 * (k * DT + cfg.t_s), np.full(cfg.t_s.size, 2.0))

    t, s, v, a, d, plans = drive(Ego(ROAD, 20.0, VSTAR, follow_speeds_mps=(2.0,)), 200, leader=leader, cfg=cfg)
    gap = 30.0 + 2.0 * t - s
    assert (gap - np.maximum(v**2 - 4.0, 0.0) / 8.0).min() >= CFG.min_gap_m - 1e-3 and not any(p.fallback for p in plans)
    assert (abs(gap[-1] - CFG.min_gap_m) < 0.5) == closes

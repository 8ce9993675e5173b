"""The junction norm of :mod:`ncl_sumo.models.hv_rules` on hand-written conflict rows."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.models.hv_rules import (
    RightOfWayParams,
    committed_rows,
    move_on_penalty,
    right_of_way,
    right_of_way_stops,
    waiting_rows,
)

P = RightOfWayParams()
LENGTH = np.array([4.5, 4.5, 4.5])
ENTRY_M = 40.0
# Vehicle 0 on stream 0, vehicle 1 on stream 1: one shared area (code 7) at s 45–48 on both paths.
ROWS = np.array([[45.0, 48.0, 7, 0, ENTRY_M], [45.0, 48.0, 7, 1, ENTRY_M]])
OWNER = np.array([0, 1])
NEVER = np.full(2, -1.0)  # nobody over their patience


def _stops(s: list[float], commit: list[float], overdue: np.ndarray = NEVER, rows: np.ndarray = ROWS,
           owner: np.ndarray = OWNER) -> np.ndarray:
    n = int(owner.max()) + 1
    return right_of_way_stops(np.asarray(s, dtype=float), np.zeros(n), LENGTH[:n], rows, owner, np.asarray(commit, dtype=float),
                              overdue, P)


def test_commitment_past_the_entry_or_too_fast_to_stop_comfortably() -> None:
    s = np.array([41.0, 30.0, 30.0])
    v = np.array([0.0, 1.0, 6.0])          # 6 m/s: 9 m to stop at 2 m/s², 10 m left: not committed
    rows = np.array([[45.0, 48.0, 7, k, ENTRY_M] for k in range(3)])
    assert committed_rows(s, v, rows, np.arange(3), P).tolist() == [True, False, False]
    v[2] = 7.0                             # 12.25 m to stop: committed
    assert committed_rows(s, v, rows, np.arange(3), P).tolist() == [True, False, True]


def test_waiting_means_slow_and_just_before_the_entry() -> None:
    s = np.array([38.0, 38.0, 30.0, 41.0])
    v = np.array([0.1, 2.0, 0.0, 0.0])
    rows = np.array([[45.0, 48.0, 7, k, ENTRY_M] for k in range(4)])
    assert waiting_rows(s, v, rows, np.arange(4), P).tolist() == [True, False, False, False]


def test_an_uncommitted_vehicle_waits_at_the_entry_for_a_committed_one() -> None:
    stop = _stops([41.0, 30.0], [0.0, np.nan])
    assert stop[0] == np.inf
    assert stop[1] == pytest.approx(ENTRY_M - P.entry_margin_m)


def test_two_uncommitted_vehicles_are_left_to_the_game() -> None:
    assert np.all(np.isinf(_stops([30.0, 31.0], [np.nan, np.nan])))


def test_the_later_committed_vehicle_waits_before_the_shared_area() -> None:
    stop = _stops([41.0, 40.5], [2.0, 1.0])
    assert stop[1] == np.inf
    assert stop[0] == pytest.approx(45.0 - P.keep_clear_margin_m)


def test_same_commit_time_the_deeper_vehicle_goes_first() -> None:
    stop = _stops([41.0, 42.0], [1.0, 1.0])
    assert stop[1] == np.inf and stop[0] == pytest.approx(45.0 - P.keep_clear_margin_m)


def test_an_area_cleared_by_the_rear_is_no_longer_needed() -> None:
    # Vehicle 1's rear (s − 4.5) is past the area's end: vehicle 0 is free.
    assert np.all(np.isinf(_stops([30.0, 48.0 + 4.6], [np.nan, 0.0])))


def test_the_same_stream_never_waits_for_itself() -> None:
    rows = ROWS.copy()
    rows[:, 3] = 0
    assert np.all(np.isinf(_stops([30.0, 41.0], [np.nan, 0.0], rows=rows)))


def test_a_claimant_over_its_patience_holds_uncommitted_others_at_their_entry() -> None:
    stop = _stops([39.0, 30.0], [np.nan, np.nan], overdue=np.array([1.0, -1.0]))
    assert stop[0] == np.inf
    assert stop[1] == pytest.approx(ENTRY_M - P.entry_margin_m)
    # Of two claimants, the one over its patience for longer goes first.
    stop = _stops([39.0, 39.0], [np.nan, np.nan], overdue=np.array([1.0, 2.0]))
    assert stop[1] == np.inf and np.isfinite(stop[0])


def test_params_are_checked() -> None:
    with pytest.raises(ValueError):
        RightOfWayParams(commit_decel_mps2=0.0)
    with pytest.raises(ValueError):
        RightOfWayParams(patience_s=-1.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(20.0, 60.0), st.one_of(st.just(np.nan), st.floats(0.0, 5.0)),
                          st.floats(-3.0, 3.0)), min_size=2, max_size=5))
def test_the_norm_never_makes_everybody_wait(vehicles: list[tuple[float, float, float]]) -> None:
    # Vehicles on distinct streams all sharing one area: waiting points from uncommitted to
    # committed or to longer claimants, from later to earlier committed, so somebody is free.
    n = len(vehicles)
    s = np.array([v[0] for v in vehicles])
    commit = np.array([v[1] for v in vehicles])
    commit[(s >= ENTRY_M) & np.isnan(commit)] = 5.0   # past the entry means committed
    overdue = np.array([v[2] for v in vehicles])
    rows = np.array([[45.0, 48.0, 7, k, ENTRY_M] for k in range(n)])
    stop = right_of_way_stops(s, np.zeros(n), np.full(n, 4.5), rows, np.arange(n), commit, overdue, P)
    needs = s - 4.5 < 48.0
    if needs.sum() >= 1:
        assert np.isinf(stop[needs]).any()


def test_a_claim_lets_through_a_vehicle_that_clears_before_the_claimant_can_go() -> None:
    # Claimant 0 (stream 0) waits for committed vehicle 1 (stream 1), which needs area 8 for
    # a long while yet; vehicle 2 (stream 2) shares only area 7 with the claimant, near its entry.
    rows = np.array([[50.0, 53.0, 8, 0, ENTRY_M], [41.0, 44.0, 8, 1, ENTRY_M],   # claimant / blocker
                     [42.0, 44.0, 7, 0, ENTRY_M], [42.0, 44.0, 7, 2, ENTRY_M]])  # claimant / vehicle 2
    owner = np.array([0, 1, 0, 2])
    s = np.array([39.5, 40.5, 39.5])
    commit = np.array([np.nan, 0.0, np.nan, np.nan])
    overdue = np.array([1.0, -1.0, 1.0, -1.0])
    length = np.full(3, 4.5)
    held = right_of_way_stops(s, np.zeros(3), length, rows, owner, commit, overdue, P)
    assert held[2] == pytest.approx(ENTRY_M - P.entry_margin_m)           # no target speeds: the claim holds
    slow_blocker = np.array([4.0, 0.5, 4.0])     # vehicle 1 clears area 8 in (44 + 4.5 − 40.5) / 0.5 = 16 s
    gap = right_of_way_stops(s, np.zeros(3), length, rows, owner, commit, overdue, P, slow_blocker)
    assert gap[2] == np.inf      # 2 clears in (44 + 4.5 − 39.5) / 4 + 1 s (its start from rest)
    assert gap[0] == pytest.approx(ENTRY_M - P.entry_margin_m)            # the claimant still waits for 1
    fast_blocker = np.array([4.0, 16.0, 4.0])    # 1 clears in 0.5 s, the claimant reaches area 7 2.6 s later
    assert right_of_way_stops(s, np.zeros(3), length, rows, owner, commit, overdue, P, fast_blocker)[2] == pytest.approx(
        ENTRY_M - P.entry_margin_m)


def test_a_cav_standing_aside_in_the_junction_does_not_hold_the_hvs_for_good() -> None:
    # Vehicle 1 (a CAV) is committed, stands in the junction before the shared area: the HV
    # (vehicle 0, uncommitted) waits at its entry unless the CAV is flagged as standing aside.
    aside = np.array([False, True])
    assert _stops([39.5, 43.0], [np.nan, 0.0])[0] == pytest.approx(ENTRY_M - P.entry_margin_m)
    patient = right_of_way_stops(np.array([39.5, 43.0]), np.zeros(2), LENGTH[:2], ROWS, OWNER,
                                 np.array([np.nan, 0.0]), NEVER, P, None, aside)
    assert patient[0] == pytest.approx(ENTRY_M - P.entry_margin_m)     # within its patience it waits
    overdue = np.array([0.5, -1.0])
    free = right_of_way_stops(np.array([39.5, 43.0]), np.zeros(2), LENGTH[:2], ROWS, OWNER, np.array([np.nan, 0.0]),
                              overdue, P, None, aside)
    assert free[0] == np.inf
    # Where it occupies the area already, it still goes first.
    inside = right_of_way_stops(np.array([39.5, 46.0]), np.zeros(2), LENGTH[:2], ROWS, OWNER,
                                np.array([np.nan, 0.0]), overdue, P, None, aside)
    assert inside[0] == pytest.approx(ENTRY_M - P.entry_margin_m)


# The gap scene: claimant 0 (overdue 1 s) waits for vehicle 1, committed at t = 0, slow to clear
# area 8; vehicle 2 shares only area 7 with the claimant. Arguments of right_of_way_stops up to
# ``standing_aside``.
GAP_ARGS = (np.array([39.5, 40.5, 39.5]), np.zeros(3), np.full(3, 4.5),
            np.array([[50.0, 53.0, 8, 0, ENTRY_M], [41.0, 44.0, 8, 1, ENTRY_M],
                      [42.0, 44.0, 7, 0, ENTRY_M], [42.0, 44.0, 7, 2, ENTRY_M]]), np.array([0, 1, 0, 2]),
            np.array([np.nan, 0.0, np.nan, np.nan]), np.array([1.0, -1.0, 1.0, -1.0]), P, np.array([4.0, 0.5, 4.0]),
            None)


def test_vehicles_let_through_by_a_gap_do_not_extend_it() -> None:
    # The claim began at t − 1.
    args = GAP_ARGS
    assert right_of_way_stops(*args, time_s=2.0)[2] == np.inf          # committed before the claim: a gap
    assert right_of_way_stops(*args, time_s=0.5)[2] == pytest.approx(ENTRY_M - P.entry_margin_m)  # after it


def test_a_longer_claimant_that_went_first_makes_a_gap_for_the_compatible_streams() -> None:
    # The gap scene, the blocker committed after the claim began (t = 0.5): had it gone through
    # the gap (a shorter claim: 0.2 s over its patience), it would not extend it; it committed as
    # the longer claimant (2 s over), so vehicle 2 may use the time the claimant waits for it.
    args = (*GAP_ARGS, 0.5)
    shorter = np.array([np.nan, 0.2, np.nan, np.nan])
    longer = np.array([np.nan, 2.0, np.nan, np.nan])
    assert right_of_way_stops(*args, shorter)[2] == pytest.approx(ENTRY_M - P.entry_margin_m)
    assert right_of_way_stops(*args, longer)[2] == np.inf


def test_a_claimant_enters_behind_a_committed_vehicle_that_clears_before_it_gets_there() -> None:
    # Claimant 0 at its entry shares area 8 (s 50–53 on its path, 10.5 m ahead) with committed
    # vehicle 1, whose rear leaves the area in (44 + 4.5 − 42) / v1 s. At v* = 1.6 m/s the
    # claimant needs 6.6 s to get there: it may start now behind a vehicle moving at 2 m/s
    # (3.25 s); it waits at the entry for one creeping at 0.6 m/s (10.8 s), or standing still.
    rows = np.array([[50.0, 53.0, 8, 0, ENTRY_M], [41.0, 44.0, 8, 1, ENTRY_M]])
    owner = np.array([0, 1])
    s = np.array([39.5, 42.0])
    commit = np.array([np.nan, 0.0])
    vstar = np.array([1.6, 4.0])
    at_entry = ENTRY_M - P.entry_margin_m
    for v1_mps, stop_expected in ((2.0, np.inf), (0.6, at_entry), (0.0, at_entry)):
        for overdue, claimant in ((np.array([1.0, -1.0]), True), (NEVER, False)):
            stop = right_of_way_stops(s, np.array([0.0, v1_mps]), LENGTH[:2], rows, owner, commit, overdue, P, vstar)
            assert stop[0] == pytest.approx(stop_expected if claimant else at_entry), (v1_mps, claimant)


def test_a_claimant_does_not_start_behind_a_vehicle_outside_the_norm() -> None:
    # The scene above with vehicle 1 a CAV: its planner may stop it for the claimant, so the
    # claimant keeps waiting at its entry however fast the CAV goes.
    rows = np.array([[50.0, 53.0, 8, 0, ENTRY_M], [41.0, 44.0, 8, 1, ENTRY_M]])
    args = (np.array([39.5, 42.0]), np.array([0.0, 2.0]), LENGTH[:2], rows, np.array([0, 1]), np.array([np.nan, 0.0]),
            np.array([1.0, -1.0]), P, np.array([1.6, 4.0]), None, None, None)
    assert right_of_way_stops(*args, np.array([True, True]))[0] == np.inf
    assert right_of_way_stops(*args, np.array([True, False]))[0] == pytest.approx(ENTRY_M - P.entry_margin_m)


def test_the_norm_reports_whom_it_holds_each_vehicle_at_its_entry_for() -> None:
    """Vehicle 0 committed (inside the junction), vehicle 1 before its entry: the norm holds 1 at
    its entry for 0, and says so (the NCL game reads these pairs: HVController.waits_for)."""
    s = np.array([42.0, 30.0])
    stop, waits = right_of_way(s, np.zeros(2), LENGTH[:2], ROWS, OWNER, np.array([0.0, np.nan]), NEVER, P)
    assert stop[1] == pytest.approx(ENTRY_M - P.entry_margin_m) and np.isinf(stop[0])
    assert waits.tolist() == [[1, 0]]
    # nobody committed, nobody over their patience: nobody is held
    stop, waits = right_of_way(np.array([30.0, 30.0]), np.zeros(2), LENGTH[:2], ROWS, OWNER, np.full(2, np.nan), NEVER, P)
    assert np.isinf(stop).all() and waits.shape == (0, 2)


def test_a_vehicle_inside_the_junction_with_its_way_free_is_not_left_standing() -> None:
    """Clear the junction: inside it with a free way, actions that leave it standing are
    penalised — unless no action moves it, or the norm stops it, or it is not inside yet."""
    end = np.array([[0.0, 2.0, 0.0, 0.0, 0.0, 0.0]] * 2)  # from rest: only "accelerate" moves
    free = np.full(2, np.inf)
    pen = move_on_penalty(np.array([42.0, 30.0]), LENGTH[:2], ROWS, OWNER, free, end, P)
    assert pen[0].tolist() == [P.move_on_penalty, 0.0] + [P.move_on_penalty] * 4
    assert not pen[1].any()                                  # before its entry: it may wait
    stopped = move_on_penalty(np.array([42.0, 30.0]), LENGTH[:2], ROWS, OWNER, np.array([44.0, np.inf]), end, P)
    assert not stopped.any()                                 # the norm stops it before the area
    blocked = move_on_penalty(np.array([42.0, 30.0]), LENGTH[:2], ROWS, OWNER, free, np.zeros((2, 6)), P)
    assert not blocked.any()                                 # nothing moves it
    cleared = move_on_penalty(np.array([53.0, 30.0]), LENGTH[:2], ROWS, OWNER, free, end, P)
    assert not cleared.any()                                 # its rear has left the area
    off = move_on_penalty(np.array([42.0, 30.0]), LENGTH[:2], ROWS, OWNER, free, end, RightOfWayParams(move_on_penalty=0.0))
    assert not off.any()

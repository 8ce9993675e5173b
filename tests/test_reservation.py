"""Reservation scheduling without SUMO: arrival profiles, FCFS / Batch grants, HV windows, batches, zones."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scenes import JUNCTION_ID, make_stream

from ncl_sumo.geometry import Path
from ncl_sumo.models.arrival import SpeedLimits, arrival_profiles, earliest_arrival_s, free_profile, stop_profile
from ncl_sumo.models.reservation import (
    BatchBook,
    BatchRule,
    BatchSequencer,
    FCFSSequencer,
    GrantRule,
    LeaderTrack,
    Request,
    WindowTable,
    conflicts,
    constant_speed_windows,
    earliest_grant,
    footprint_zones,
    group_batches,
)
from ncl_sumo.scenario import load_scenario
from ncl_sumo.world import Junction

LIM = SpeedLimits(4.42)
RULE = GrantRule()
# Three streams meeting pairwise: zone code -> {stream: (enter, leave) as distance past the gate}
ZONES = {0: {0: (0.0, 8.0), 1: (3.0, 11.0)}, 1: {0: (4.0, 12.0), 2: (0.0, 9.0)}, 2: {1: (0.0, 7.5), 2: (2.5, 10.0)}}


def request(stream: int, d_gate: float, v: float, rank: int = 0, now: float = 0.0, **kw) -> Request:
    codes = sorted(c for c, z in ZONES.items() if stream in z)
    d_in = np.array([d_gate + ZONES[c][stream][0] for c in codes])
    d_out = np.array([d_gate + ZONES[c][stream][1] for c in codes])
    return Request(now, d_gate, v, LIM, np.array(codes), d_in, d_out, stream, rank, **kw)


def grant_all(reqs: list[Request], rule: GrantRule = RULE) -> list:
    table, grants = WindowTable(), []
    for r in reqs:
        g = earliest_grant(r, table, WindowTable(), rule)
        assert g is not None
        grants.append(g)
        table = WindowTable.concat([table, WindowTable.of(r.area, r.stream, g.windows_s[:, 0], g.windows_s[:, 1], r.rank)])
    return grants


def separated(w1: np.ndarray, w2: np.ndarray, gap: float) -> bool:
    return bool(w1[1] + gap <= w2[0] + 1e-6 or w2[1] + gap <= w1[0] + 1e-6)


def windows_by_zone(reqs: list[Request], grants: list) -> dict[int, list[tuple[int, int, np.ndarray]]]:
    out: dict[int, list] = {}
    for k, (r, g) in enumerate(zip(reqs, grants)):
        for z, code in enumerate(r.area):
            out.setdefault(int(code), []).append((k, r.stream, g.windows_s[z]))
    return out


# --- arrival profiles ------------------------------------------------------------------------
@settings(max_examples=150, deadline=None)
@given(d=st.floats(0.5, 60.0), v0=st.floats(0.0, 4.42), extra=st.floats(0.0, 30.0))
def test_profile_arrives_exactly_at_t_never_earlier_within_limits(d, v0, extra):
    t_arr = earliest_arrival_s(d, v0, LIM) + extra
    p = arrival_profiles(d, v0, np.array([t_arr]), LIM)
    if not p.valid[0]:
        assert d < v0 ** 2 / (2 * LIM.decel_mps2) + 0.01  # only when it cannot slow down enough
        return
    assert p.time_at(np.array([d]))[0, 0] == pytest.approx(t_arr, abs=1e-6)
    t = np.linspace(0.0, t_arr + 10.0, 2001)
    s, v, a = p.state_at(t)
    assert np.all(s[0, t < t_arr - 1e-6] < d + 1e-6)
    assert np.all(np.diff(s[0]) >= -1e-9)
    assert v.min() >= 0.0 and v.max() <= LIM.vstar_mps + 1e-9
    assert a.min() >= -LIM.decel_mps2 - 1e-9 and a.max() <= LIM.accel_mps2 + 1e-9
    assert v[0, 0] == pytest.approx(v0, abs=1e-9)
    assert v[0, -1] == pytest.approx(LIM.vstar_mps, abs=1e-6)  # on to v* after the gate


def test_earliest_arrival_is_full_acceleration_and_earlier_is_unreachable():
    d, v0 = 30.0, 2.0
    t_min = earliest_arrival_s(d, v0, LIM)
    t_acc = (4.42 - v0) / 2.0
    assert t_min == pytest.approx(t_acc + (d - (4.42 ** 2 - v0 ** 2) / 4.0) / 4.42)
    assert not arrival_profiles(d, v0, np.array([t_min - 0.05]), LIM).valid[0]
    assert arrival_profiles(d, v0, np.array([t_min]), LIM).valid[0]


def test_free_and_stop_profiles():
    f = free_profile(2.0, LIM)
    assert f.state_at(np.array([1.21]))[1][0, 0] == pytest.approx(4.42)
    p, rate = stop_profile(10.0, 4.0, LIM)
    s, v, _ = p.state_at(np.array([20.0]))
    assert s[0, 0] == pytest.approx(10.0) and v[0, 0] == 0.0 and rate == LIM.decel_mps2
    p, rate = stop_profile(2.5, 4.0, LIM)  # too close for 2 m/s²: 3.2 m/s² stops it there
    assert p.state_at(np.array([20.0]))[0][0, 0] == pytest.approx(2.5) and rate == pytest.approx(3.2)


# --- FCFS grants -----------------------------------------------------------------------------
# (stream, distance to the gate, speed) of requests, each far enough to stop comfortably before its gate
arrivals = st.lists(st.tuples(st.integers(0, 2), st.floats(3.0, 40.0), st.floats(0.0, 4.42))
                    .filter(lambda r: r[1] >= r[2] ** 2 / (2 * LIM.decel_mps2) + 0.5), min_size=2, max_size=8)


@settings(max_examples=80, deadline=None)
@given(arr=arrivals)
def test_fcfs_grants_never_overlap_and_each_is_the_earliest(arr):
    reqs = [request(s, d, v, rank=k) for k, (s, d, v) in enumerate(arr)]
    grants = grant_all(reqs)
    for rows in windows_by_zone(reqs, grants).values():
        for a in range(len(rows)):
            for b in range(a + 1, len(rows)):
                if rows[a][1] != rows[b][1]:
                    assert separated(rows[a][2], rows[b][2], RULE.buffer_s)
    # earliest: one step earlier was unreachable or clashed with a window granted before it
    table = WindowTable()
    for r, g in zip(reqs, grants):
        t_min = earliest_arrival_s(r.d_gate_m, r.v_mps, LIM)
        if g.t_gate_s > t_min + 1e-6:
            p = arrival_profiles(r.d_gate_m, r.v_mps, np.array([g.t_gate_s - RULE.step_s]), LIM)
            t_in, t_out = p.time_at(r.d_in_m), p.time_at(r.d_out_m)
            assert not p.valid[0] or conflicts(t_in, t_out, r.area, r.stream, table, RULE.buffer_s)[0]
        # the granted windows are where its own profile enters and leaves the zones
        assert np.allclose(g.windows_s[:, 0], g.profile.time_at(r.d_in_m)[0])
        table = WindowTable.concat([table, WindowTable.of(r.area, r.stream, g.windows_s[:, 0], g.windows_s[:, 1], r.rank)])


def test_fcfs_serves_conflicting_equal_arrivals_in_request_order():
    reqs = [request(1, 20.0, 3.31, rank=0), request(0, 20.0, 3.31, rank=1), request(2, 20.0, 3.31, rank=2)]
    g = grant_all(reqs)
    assert g[0].t_gate_s == pytest.approx(earliest_arrival_s(20.0, 3.31, LIM))
    assert g[0].t_gate_s < g[1].t_gate_s < g[2].t_gate_s


def test_fcfs_lets_a_later_request_use_a_gap_batch_does_not():
    # stream 0 twice, far apart; a stream-1 request between them fits into the gap under FCFS
    reqs = [request(0, 10.0, 4.0, rank=0), request(0, 60.0, 4.0, rank=1), request(1, 30.0, 4.0, rank=2)]
    fcfs = grant_all(reqs)
    assert fcfs[2].t_gate_s < fcfs[1].t_gate_s
    strict = GrantRule(strict_groups=True)
    batch = grant_all(reqs, strict)
    zone0 = [batch[k].windows_s[0] for k in (0, 1)]
    assert batch[2].windows_s[0][0] >= max(w[1] for w in zone0) + strict.buffer_s - 1e-6


def test_strict_groups_put_every_window_after_earlier_groups():
    # the rank-2 vehicle is the closest: without strict groups it would go first at zone 2
    reqs = [request(0, 30.0, 3.0, rank=0), request(0, 40.0, 3.0, rank=0), request(1, 25.0, 3.0, rank=1),
            request(2, 6.0, 3.0, rank=2)]
    fcfs = grant_all(reqs)
    assert fcfs[3].windows_s[1][1] < fcfs[2].windows_s[1][0] and fcfs[3].windows_s[0][1] < fcfs[0].windows_s[1][0]
    rule = GrantRule(strict_groups=True)
    g = grant_all(reqs, rule)
    for code, rows in windows_by_zone(reqs, g).items():
        for a in rows:
            for b in rows:
                if reqs[a[0]].rank < reqs[b[0]].rank and a[1] != b[1]:
                    assert b[2][0] >= a[2][1] + rule.buffer_s - 1e-6, code


def test_same_lane_bounds_of_the_two_sequencers():
    w = np.array([[10.0, 12.0], [11.0, 13.5]])
    lo_in, lo_out = FCFSSequencer().same_lane_bounds(w)
    assert np.allclose(lo_in, [12.0, 13.5]) and np.all(np.isneginf(lo_out))
    lo_in, lo_out = BatchSequencer(BatchRule(platoon_headway_s=1.2)).same_lane_bounds(w)
    assert np.allclose(lo_in, [11.2, 12.2]) and np.allclose(lo_out, [13.2, 14.7])
    g = earliest_grant(request(0, 5.0, 4.0, in_not_before_s=np.array([20.0, -np.inf])), WindowTable(), WindowTable(), RULE)
    assert g.windows_s[0, 0] >= 20.0 - 1e-9


def test_follower_profile_stays_behind_a_waiting_leader():
    t = np.arange(1, 201) * 0.2
    rear = np.where(t < 10.0, 8.0, 8.0 + 4.42 * (t - 10.0))  # stands 8 m ahead for 10 s, then goes
    lead = LeaderTrack(t, rear, np.where(t < 10.0, 0.0, 4.42))
    g = earliest_grant(request(0, 12.0, 3.0, leader=lead), WindowTable(), WindowTable(), RULE)
    d, v, _ = g.profile.state_at(t)
    assert np.all(d[0] <= rear - RULE.min_gap_m + 1e-6)
    assert g.t_gate_s > 10.0


def test_hv_windows_block_like_reservations():
    t_in, t_out = constant_speed_windows(10.0, 4.0, np.array([20.0, 30.0]), np.array([28.0, 36.0]), 1.0, 5.0)
    assert np.allclose(t_in, [5.0 + 9.0 / 4.0, 5.0 + 19.0 / 4.0]) and np.allclose(t_out, [5.0 + 19.0 / 4.0, 5.0 + 27.0 / 4.0])
    inside = constant_speed_windows(25.0, 0.0, np.array([20.0, 30.0]), np.array([28.0, 36.0]), 1.0, 5.0)
    assert inside[0][0] == 5.0 and np.isposinf(inside[1][0]) and np.isnan(inside[0][1])  # stopped: never reaches zone 2
    hv = WindowTable.of([0], 1, [3.0], [6.0], -1)
    g = earliest_grant(request(0, 10.0, 4.0), WindowTable(), hv, RULE)
    assert separated(g.windows_s[0], np.array([3.0, 6.0]), RULE.hv_buffer_s)


# --- batches ---------------------------------------------------------------------------------
def test_batches_group_close_arrivals_of_one_lane():
    rule = BatchRule(headway_s=3.0)
    ranks = group_batches(np.array([0.0, 1.5, 2.0, 2.5, 4.0, 9.0, 10.0]), ["N", "N", "E", "N", "N", "N", "E"], rule)
    # N: 0, 1.5, 2.5, 4.0 chain under 3 s -> one batch; 9.0 starts another; E: 2.0 and 10.0 apart
    assert list(ranks) == [0, 0, 1, 0, 0, 2, 3]
    assert list(group_batches(np.arange(5.0), ["N"] * 5, BatchRule(headway_s=3.0, max_size=2))) == [0, 0, 1, 1, 2]


def test_batch_join_is_vetoed_when_a_later_batch_is_crossing():
    book = BatchBook(BatchRule(headway_s=3.0))
    assert book.assign("a", "N", 0.0) == (0, 0)
    assert book.assign("b", "E", 0.5) == (1, 0)
    assert book.assign("c", "N", 1.0, can_join=lambda rank: False) == (2, 0)
    assert book.assign("d", "N", 2.0) == (2, 1)


# --- zones -----------------------------------------------------------------------------------
def test_footprint_zones_cover_every_conflict_area_and_opposing_lefts(xxjh_net):
    scenario, _ = load_scenario(xxjh_net)
    j = scenario.junctions[0]
    zones = footprint_zones(j, 4.5, 1.8)
    pairs = {frozenset((z.stream_a, z.stream_b)) for z in zones}
    assert all(frozenset((c.stream_a, c.stream_b)) in pairs for c in j.conflicts)
    lefts = [s.stream_id for s in j.streams if s.direction == "l"]
    assert frozenset(lefts) in pairs  # bodies of opposing left turners touch although their centre bands do not
    assert all(not j.diverging(z.stream_a, z.stream_b) for z in zones)
    for z in zones:
        assert z.front_a_m[0] < z.front_a_m[1] and z.front_b_m[0] < z.front_b_m[1]


def _corner(radius_m: float) -> Path:
    """A 90° right turn of ``radius_m`` between two 30 m straights (polyline, 0.25 m steps)."""
    th = np.linspace(0.0, np.pi / 2, max(int(radius_m * np.pi / 2 / 0.25), 8))
    arc = np.column_stack([radius_m * np.sin(th), -radius_m * (1.0 - np.cos(th))])
    before = np.column_stack([np.linspace(-30.0, 0.0, 121)[:-1], np.zeros(120)])
    after = np.column_stack([np.full(120, radius_m), -radius_m - np.linspace(0.0, 30.0, 121)[1:]])
    return Path.from_polyline(np.vstack([before, arc, after]))


def test_an_hv_runs_wide_only_where_its_path_is_tighter_than_its_turning_circle() -> None:
    """The HV's yaw rate is capped at v / 4 m [D3]: on a 2.5 m corner it runs wide (the skewed net's 70°
    corners, κ up to 0.36 1/m: 0.71 m), on a 6 m one it stays within the 0.1 m the footprints' margin
    absorbs; only the excess grows a stream's footprints."""
    from ncl_sumo.models.kinematics import TrackingParams, offtracking_m
    from ncl_sumo.models.reservation import OFFTRACK_TOL_M, offtrack_excess_m

    assert 1.0 / 2.5 > TrackingParams().max_curvature_1pm > 1.0 / 6.0
    tight, wide = (offtracking_m(_corner(r), 20.0, 45.0) for r in (2.5, 6.0))
    assert tight > 0.3 and wide < OFFTRACK_TOL_M
    assert offtrack_excess_m(make_stream("t", _corner(2.5), 30.0, 34.0)) == pytest.approx(tight - OFFTRACK_TOL_M)
    assert offtrack_excess_m(make_stream("w", _corner(6.0), 30.0, 40.0)) == 0.0


def test_a_stream_that_runs_wide_has_a_zone_with_the_lane_beside_its_exit() -> None:
    """Found on the skewed net (CL, ROP 0.6, seed 2): an HV running 0.6 m wide out of a tight right
    turn touched a CAV in the lane beside its exit, and the footprints on the path had no zone for
    the pair. A lane 2.3 m beside the turn's exit, the other way: a zone only because of the corner."""
    from ncl_sumo.models.reservation import offtrack_excess_m

    def pair(radius_m: float) -> list:
        turn = make_stream("t", _corner(radius_m), 30.0, 30.0 + radius_m * np.pi / 2 + 4.0)
        x = radius_m + 2.3  # the other lane's centre line, parallel to the exit, driven the other way
        other = make_stream("o", Path.from_polyline(np.column_stack([np.full(241, x), np.linspace(-60.0, 0.0, 241)])),
                            60.0 - radius_m - 6.0, 60.0 - radius_m + 2.0)
        j = Junction(JUNCTION_ID, (turn, other), ())
        return footprint_zones(j, 4.5, 1.8, 0.1), offtrack_excess_m(turn)

    (tight, grow), (gentle, none) = pair(2.5), pair(6.0)
    assert grow > 0.2 and none == 0.0
    assert len(tight) == 1 and gentle == []

"""FCFS controller on hand-built crossings (no SUMO), and one real-SUMO run."""
from __future__ import annotations

import numpy as np
import pytest
from scenes import (
    any_overlap,
    apply_commands,
    crossing_paths,
    crossing_scenario,
    events_of,
    footprint_distance,
    make_world,
    simulate,
    stream_offsets,
    vehicle,
)

from ncl_sumo.config import CAV, CONTACT_MARGIN_M, NORMAL, VEHICLE_LENGTH_M, Method, RunConfig
from ncl_sumo.controllers.fcfs import FCFSController, ReservationParams
from ncl_sumo.scenario import load_scenario
from ncl_sumo.world import World

APPROACH_M = 50.0  # crossing_scenario puts the junction box at the middle of the path


def scene(vehicles: list[tuple[str, str, float, float, bool]]):
    """Streams "a" (west→east) and "b" (south→north) crossing at s = 50 m; vehicles as
    (id, stream, s, speed, is_cav), listed in order of arrival."""
    a, b = crossing_paths(APPROACH_M, APPROACH_M)
    scenario = crossing_scenario(a, b)
    paths = {"a": a, "b": b}
    infos = [vehicle(vid, paths[st], CAV if cav else NORMAL, streams=stream_offsets(scenario, st), is_cav=cav)
             for vid, st, _, _, cav in vehicles]
    world = make_world(infos, [v[2] for v in vehicles], [v[3] for v in vehicles])
    return scenario, world


def cav_mask(world: World) -> np.ndarray:
    return np.array([inf.is_cav for inf in world.info])


def zone_entries(ctrl, worlds: list[World], leave: bool = False) -> dict[str, float]:
    """First time each vehicle's front enters (``leave``: leaves) its zone of the crossing pair."""
    out: dict[str, float] = {}
    for w in worlds:
        for i, vid in enumerate(w.ids):
            edge = float(ctrl.zones_of(w.info[i].streams[0][0])[2 if leave else 1][0])
            if vid not in out and w.s_m[i] >= edge:
                out[vid] = w.time_s
    return out


def zone_exit_b(ctrl) -> float:
    return float(ctrl.zones_of("J:b_in->b_out")[2][0])


def run_scene(ctrl, world: World, frames: int = 300):
    events: dict[str, int] = {}
    worlds = simulate(world, events_of(lambda w: ctrl.decide(w, cav_mask(w)), events), frames)
    return worlds, events


def test_lone_early_vehicle_is_served_first():
    """Fig. 7's situation: one vehicle alone in its stream arrives first; FCFS lets it pass first."""
    scenario, world = scene([("a0", "a", 32.0, 3.31, True), ("b0", "b", 30.0, 3.31, True), ("b1", "b", 22.0, 3.31, True),
                             ("b2", "b", 14.0, 3.31, True)])
    ctrl = FCFSController(scenario)
    worlds, events = run_scene(ctrl, world)
    t = zone_entries(ctrl, worlds)
    assert set(t) == {"a0", "b0", "b1", "b2"}
    assert t["a0"] < t["b0"] < t["b1"] < t["b2"]
    out = zone_entries(ctrl, worlds, leave=True)
    assert t["b1"] >= out["b0"] and t["b2"] >= out["b1"]  # same lane: enter after the predecessor left
    assert not any(any_overlap(w) for w in worlds)
    assert events.get("fallback", 0) == 0


def test_fcfs_interleaves_by_request_order():
    """Request order b0, a0, b1: FCFS puts a0 between the two b vehicles (Batch would not)."""
    scenario, world = scene([("b0", "b", 30.0, 3.31, True), ("a0", "a", 26.0, 3.31, True), ("b1", "b", 22.0, 3.31, True)])
    ctrl = FCFSController(scenario)
    worlds, _ = run_scene(ctrl, world)
    t = zone_entries(ctrl, worlds)
    assert t["b0"] < t["a0"] < t["b1"]
    assert not any(any_overlap(w) for w in worlds)


def test_commands_cover_the_mask_with_level_minus_one_and_respect_limits():
    scenario, world = scene([("a0", "a", 20.0, 3.31, True), ("b0", "b", 21.0, 3.31, True), ("h0", "b", 10.0, 3.0, False)])
    ctrl = FCFSController(scenario)
    worlds = simulate(world, lambda w: ctrl.decide(w, cav_mask(w)), 200)
    cmd = ctrl.decide(worlds[-1], cav_mask(worlds[-1]))
    assert cmd.ids == ["a0", "b0"] and np.all(cmd.level_k == -1)
    for w0, w1 in zip(worlds, worlds[1:]):
        acc = (w1.speed_mps[:2] - w0.speed_mps[:2]) / 0.1
        assert acc.min() >= -2.0 - 1e-6 and acc.max() <= 2.0 + 1e-6
        assert w1.speed_mps[:2].max() <= CAV.vstar_mps + 1e-9


def test_cav_yields_to_the_predicted_hv_and_keeps_its_place():
    """An HV cannot reserve: its constant-speed occupancy is avoided, with the HV buffer."""
    scenario, world = scene([("a0", "a", 30.0, 3.31, True), ("h0", "b", 34.0, 4.0, False)])
    p = ReservationParams()
    ctrl = FCFSController(scenario, p)
    worlds, _ = run_scene(ctrl, world)
    t_h_out = next(w.time_s for w in worlds if w.s_m[1] >= zone_exit_b(ctrl))
    t_a_in = zone_entries(ctrl, worlds)["a0"]
    assert t_a_in >= t_h_out + p.grant.buffer_s - 0.1
    assert not any(any_overlap(w) for w in worlds)


def test_hv_that_speeds_up_makes_the_cav_replan():
    """Granted while the HV crawls; when it speeds up, its new prediction clashes: the CAV,
    still able to stop, re-plans behind it."""
    scenario, world = scene([("a0", "a", 30.0, 3.31, True), ("h0", "b", 32.0, 0.5, False)])
    ctrl = FCFSController(scenario)
    worlds = [world]
    for k in range(250):
        w = worlds[-1]
        if k == 20:  # the HV suddenly drives on at 4.4 m/s: its new prediction clashes with the grant
            w.speed_mps[1] = 4.4
        worlds.append(apply_commands(w, ctrl.decide(w, cav_mask(w))))
    assert not any(any_overlap(w) for w in worlds)
    t_h_out = next(w.time_s for w in worlds if w.s_m[1] >= zone_exit_b(ctrl))
    assert zone_entries(ctrl, worlds)["a0"] >= t_h_out + 1.0 - 0.1


def test_emergency_braking_behind_a_stopped_leader_counts_a_fallback():
    scenario, world = scene([("a0", "a", 30.0, 4.42, True), ("h0", "a", 38.0, 0.0, False)])
    world.leader_idx = np.array([1, -1])
    world.leader_gap_m = np.array([38.0 - 4.5 - 30.0, np.inf])
    cmd = FCFSController(scenario).decide(world, cav_mask(world))
    assert cmd.events.get("fallback", 0) == 1
    assert cmd.accel_mps2[0] == pytest.approx(-4.0)


def test_params_are_checked():
    with pytest.raises(ValueError):
        ReservationParams(decel_mps2=5.0)
    with pytest.raises(ValueError):
        ReservationParams(min_gap_m=3.0)  # above the planning gap


@pytest.mark.sumo
def test_fcfs_in_sumo_has_no_collision_and_no_deadlock(tmp_path, xxjh_net):
    from ncl_sumo.run import run

    _, m = run(RunConfig(xxjh_net, tmp_path / "fcfs", Method.FCFS, rop=1.0, volume_veh_h=300.0, duration_s=60.0, seed=0))
    assert m["vehicles_arrived"] > 5
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0
    assert m["deadlocks"] == 0
    # 100 % CAV: the minimum-delay bound of the run's own demand (issue 13) is recorded, and FCFS is
    # not below it (tolerance: 0.1 s frames per completed trip)
    assert 0.0 < m["optimal_delay_s"] <= m["total_delay_s"] + 0.1 * m["vehicles_arrived"]


def test_cav_keeps_clear_of_an_hv_where_their_bodies_only_come_within_the_contact_margin(yjunction_net):
    """Y-junction (held-out net), two right turns whose bodies on their paths pass 0.09 m apart:
    the scenario has a (non-touching) conflict area for them but footprints at the reservation's
    zero margin never meet, so the CAV had no zone against that HV and drove through beside it;
    the HV, off its path by a few cm, touched it (Batch, ROP 0.6, seed 3, t = 110.3 s). Against
    HVs every conflict area of the scenario is a zone: the CAV waits until the HV has cleared."""
    scenario, _ = load_scenario(yjunction_net)
    j = scenario.junctions[0]
    hv_sid, cav_sid = "C:SE2C_0->C2N_0", "C:SW2C_0->C2SE_0"
    area = next(c for c in j.conflicts if {c.stream_a, c.stream_b} == {hv_sid, cav_sid})
    assert not area.touching
    _, hv_out = area.interval(hv_sid)
    cav_in, _ = area.interval(cav_sid)
    infos = [vehicle("c0", j.stream(cav_sid).path, CAV, streams=((cav_sid, 0.0),), is_cav=True),
             vehicle("h0", j.stream(hv_sid).path, NORMAL, streams=((hv_sid, 0.0),))]
    world = make_world(infos, [37.7, 33.0], [2.81, 4.42])  # as at t = 108.2 s in that run
    ctrl = FCFSController(scenario)
    worlds = simulate(world, lambda w: ctrl.decide(w, cav_mask(w)), 60)
    hv_clear = next(w.time_s for w in worlds if w.s_m[1] - VEHICLE_LENGTH_M >= hv_out)
    cav_enters = next((w.time_s for w in worlds if w.s_m[0] >= cav_in), np.inf)
    assert cav_enters >= hv_clear
    assert min(footprint_distance(w, 0, 1) for w in worlds) > CONTACT_MARGIN_M


def test_two_cavs_are_not_separated_where_their_bodies_only_come_within_the_contact_margin(yjunction_net):
    """The zones of such areas hold only predicted HV windows: a CAV in the HV's place leaves
    the other CAV's plan as if it were alone (CAVs track their paths exactly, 0.09 m apart)."""
    scenario, _ = load_scenario(yjunction_net)
    j = scenario.junctions[0]
    other_sid, cav_sid = "C:SE2C_0->C2N_0", "C:SW2C_0->C2SE_0"
    c0 = vehicle("c0", j.stream(cav_sid).path, CAV, streams=((cav_sid, 0.0),), is_cav=True)
    c1 = vehicle("c1", j.stream(other_sid).path, CAV, streams=((other_sid, 0.0),), is_cav=True)
    alone = FCFSController(scenario)
    solo = simulate(make_world([c0], [37.7], [2.81]), lambda w: alone.decide(w, cav_mask(w)), 60)
    ctrl = FCFSController(scenario)
    both = simulate(make_world([c0, c1], [37.7, 33.0], [2.81, 4.42]), lambda w: ctrl.decide(w, cav_mask(w)), 60)
    assert np.allclose([w.s_m[0] for w in both], [w.s_m[0] for w in solo])
    assert not any(any_overlap(w) for w in both)


def test_an_hv_waiting_at_its_line_beside_such_an_area_does_not_block_the_cav(fourarm2lane_net):
    """Two-lane four-arm net: the right turn from the right lane comes within the contact margin
    of the left lane's through movement from before its stop line. An HV of the through lane
    waiting at its line must not stand in its HV-only zone (window now → +inf: the CAV turning
    beside it never got a grant, and the HV waited for it: 9 deadlocks in FCFS, ROP 0.6, seed 1)."""
    scenario, _ = load_scenario(fourarm2lane_net)
    j = scenario.junctions[0]
    cav_sid, hv_sid = "C:W2C_0->C2S_0", "C:W2C_1->C2E_1"
    assert any(c.interval(hv_sid)[0] <= j.stream(hv_sid).junction_in_s_m + 1e-6 and not c.touching
               for c in j.conflicts if {c.stream_a, c.stream_b} == {cav_sid, hv_sid})
    cav, hv = j.stream(cav_sid), j.stream(hv_sid)
    infos = [vehicle("c0", cav.path, CAV, streams=((cav_sid, 0.0),), is_cav=True),
             vehicle("h0", hv.path, NORMAL, streams=((hv_sid, 0.0),))]
    world = make_world(infos, [30.0, hv.junction_in_s_m - 0.5], [4.0, 0.0])
    ctrl = FCFSController(scenario)
    worlds = simulate(world, lambda w: ctrl.decide(w, cav_mask(w)), 100)
    assert worlds[-1].s_m[0] > cav.junction_out_s_m

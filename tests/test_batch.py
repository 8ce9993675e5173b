"""Batch controller on hand-built crossings (no SUMO), and one real-SUMO run."""
from __future__ import annotations

import numpy as np
import pytest
from scenes import any_overlap, crossing_paths, crossing_scenario, events_of, make_world, simulate, stream_offsets, vehicle

from ncl_sumo.config import CAV, Method, RunConfig
from ncl_sumo.controllers.batch import BatchController, BatchParams
from ncl_sumo.controllers.fcfs import FCFSController
from ncl_sumo.models.reservation import BatchRule
from ncl_sumo.world import World

APPROACH_M = 50.0  # crossing_scenario puts the junction box at the middle of the path


def scene(vehicles: list[tuple[str, str, float, float]]):
    """CAVs on streams "a" (west→east) and "b" (south→north) crossing at s = 50 m, as
    (id, stream, s, speed), listed in order of arrival."""
    a, b = crossing_paths(APPROACH_M, APPROACH_M)
    scenario = crossing_scenario(a, b)
    paths = {"a": a, "b": b}
    infos = [vehicle(vid, paths[st], CAV, streams=stream_offsets(scenario, st), is_cav=True) for vid, st, _, _ in vehicles]
    return scenario, make_world(infos, [v[2] for v in vehicles], [v[3] for v in vehicles])


def run_scene(ctrl, scenario, world: World, frames: int = 300) -> tuple[dict[str, float], dict[str, float], bool, dict]:
    """(zone entry times, zone exit times, any footprint overlap, events)."""
    events: dict[str, int] = {}
    worlds = simulate(world, events_of(lambda w: ctrl.decide(w, np.ones(w.n, dtype=bool)), events), frames)
    t_in: dict[str, float] = {}
    t_out: dict[str, float] = {}
    for w in worlds:
        for i, vid in enumerate(w.ids):
            _, lo, hi = (float(x[0]) for x in ctrl.zones_of(w.info[i].streams[0][0]))
            if vid not in t_in and w.s_m[i] >= lo:
                t_in[vid] = w.time_s
            if vid not in t_out and w.s_m[i] >= hi:
                t_out[vid] = w.time_s
    return t_in, t_out, any(any_overlap(w) for w in worlds), events


PLATOON = [("b0", "b", 30.0, 3.31), ("a0", "a", 26.0, 3.31), ("b1", "b", 22.0, 3.31), ("b2", "b", 14.0, 3.31)]


def test_batch_serves_a_platoon_whole():
    """b0, b1, b2 queue in one lane and arrive together: one batch, ahead of a0, who requested
    after b0 but before b1; FCFS instead slots a0 in after b0."""
    scenario, world = scene(PLATOON)
    t_in, t_out, overlap, events = run_scene(BatchController(scenario), scenario, world)
    assert t_in["b0"] < t_in["b1"] < t_in["b2"] < t_in["a0"]
    assert t_in["a0"] >= t_out["b2"] + 1.0 - 0.1  # the whole batch has left, plus the buffer
    assert not overlap and events.get("fallback", 0) == 0
    t_in_f, _, overlap_f, _ = run_scene(FCFSController(scenario), scenario, world)
    assert t_in_f["b0"] < t_in_f["a0"] < t_in_f["b1"]
    assert not overlap_f


def test_no_other_stream_uses_a_gap_inside_a_batch():
    """b1 is far behind b0 but arrived with it: a0 waits for the whole batch, where FCFS would
    slip it into the gap."""
    scenario, world = scene([("b0", "b", 30.0, 3.31), ("a0", "a", 26.0, 3.31), ("b1", "b", 5.0, 3.31)])
    t_in, t_out, overlap, _ = run_scene(BatchController(scenario), scenario, world)
    assert t_in["a0"] >= t_out["b1"] + 1.0 - 0.1 and not overlap
    t_in_f, _, _, _ = run_scene(FCFSController(scenario), scenario, world)
    assert t_in_f["a0"] < t_in_f["b1"]


def test_lone_early_vehicle_is_served_first():
    """Fig. 7: V1, alone in its stream and first to arrive, passes before the fuller approach."""
    scenario, world = scene([("a0", "a", 32.0, 3.31), ("b0", "b", 30.0, 3.31), ("b1", "b", 22.0, 3.31),
                             ("b2", "b", 14.0, 3.31)])
    t_in, _, overlap, _ = run_scene(BatchController(scenario), scenario, world)
    assert t_in["a0"] < t_in["b0"] < t_in["b1"] < t_in["b2"]
    assert not overlap


def test_a_far_follower_starts_a_new_batch():
    """Arrivals more than the headway apart are separate batches: a0 (between them) goes second."""
    scenario, world = scene([("b0", "b", 30.0, 3.31), ("a0", "a", 26.0, 3.31)])
    ctrl = BatchController(scenario, BatchParams(rule=BatchRule(headway_s=2.0)))
    worlds = simulate(world, lambda w: ctrl.decide(w, np.ones(w.n, dtype=bool)), 30)  # 3 s later b1 enters
    a, b = crossing_paths(APPROACH_M, APPROACH_M)
    w = worlds[-1]
    late = vehicle("b1", b, CAV, streams=stream_offsets(scenario, "b"), is_cav=True)
    w2 = make_world([*w.info, late], [*w.s_m, 10.0], [*w.speed_mps, 3.31], time_s=w.time_s)
    t_in, _, overlap, _ = run_scene(ctrl, scenario, w2)
    assert t_in["b0"] < t_in["a0"] < t_in["b1"]
    assert not overlap
    assert [b.members for b in ctrl.seq.book.batches] == [["b0"], ["a0"], ["b1"]]


@pytest.mark.sumo
def test_batch_in_sumo_has_no_collision_and_no_deadlock(tmp_path, xxjh_net):
    from ncl_sumo.run import run

    _, m = run(RunConfig(xxjh_net, tmp_path / "batch", Method.BATCH, rop=1.0, volume_veh_h=300.0, duration_s=60.0, seed=0))
    assert m["vehicles_arrived"] > 5
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0
    assert m["deadlocks"] == 0

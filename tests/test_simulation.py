"""Issue 17 item 3: the stepper behind run_loop — its phases driven by hand give the run's own trajectories."""
from __future__ import annotations

import shutil

import pandas as pd
import pytest

from ncl_sumo.config import Method, RunConfig
from ncl_sumo.controllers.follower import PathFollower
from ncl_sumo.run import run
from ncl_sumo.scenario import load_scenario
from ncl_sumo.simulation import Simulation, driver_types

pytestmark = pytest.mark.sumo


def _frames(sim: Simulation, steps: int) -> pd.DataFrame:
    rows = []
    sim.reset()
    for _ in range(steps):
        world = sim.observe()
        cmd = sim.decide(world)
        assert set(cmd.ids) <= set(world.ids)
        sim.apply(world, cmd)
        rows += [(round(world.time_s, 3), v, round(float(world.x_m[i]), 4), round(float(world.s_m[i]), 4))
                 for i, v in enumerate(world.ids)]
    sim.close()
    return pd.DataFrame(rows, columns=["time_s", "veh_id", "x_m", "s_m"])


def test_stepping_by_hand_reproduces_the_run_and_reset_repeats_it(tmp_path, tjunction_net):
    cfg = RunConfig(tjunction_net, tmp_path / "run", Method.FOLLOWER, rop=0.5, volume_veh_h=400.0, duration_s=30.0, seed=2)
    run_dir, metrics = run(cfg)
    work = tmp_path / "again"
    shutil.copytree(run_dir, work)
    scenario, net = load_scenario(tjunction_net)
    sim = Simulation(scenario, net, work, driver_types(cfg), PathFollower(), PathFollower(), record=False)
    first = _frames(sim, cfg.steps)
    reg = sim.registry
    assert len(reg.departed_s) == metrics["vehicles_departed"] and len(reg.arrived_s) == metrics["vehicles_arrived"] > 0
    assert reg.released >= set(reg.arrived_s)  # a controlled vehicle is released before SUMO lets it arrive
    recorded = pd.read_csv(run_dir / "trajectories.csv")[["time_s", "veh_id", "x_m", "s_m"]]
    pd.testing.assert_frame_equal(first, recorded, check_exact=False, atol=1e-4)
    second = _frames(sim, cfg.steps)  # a second episode in the same process: the same run
    pd.testing.assert_frame_equal(first, second)
    res = sim.result()
    assert res.trajectories.empty and len(res.decision_ms) > 0.9 * cfg.steps  # record=False: timed, nothing kept

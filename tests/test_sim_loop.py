"""Real SUMO through libsumo: the loop's bookkeeping for SUMO's own driving and the path follower."""
from __future__ import annotations

import json
import re
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest
import sumolib

from ncl_sumo.config import Method, RunConfig
from ncl_sumo.run import run

pytestmark = pytest.mark.sumo
DURATION_S = 100.0
FREE_FLOW_S = 94.4 / 4.42


@pytest.fixture(scope="module")
def runs(tmp_path_factory, xxjh_net, tjunction_net):
    out = {}
    for net_name, net in (("xxjh", xxjh_net), ("tjunction", tjunction_net)):
        for method in (Method.SUMO, Method.FOLLOWER):
            d = tmp_path_factory.mktemp(f"{net_name}_{method.value}") / "run"
            cfg = RunConfig(net, d, method, rop=1.0, volume_veh_h=250.0, duration_s=DURATION_S, seed=1)
            out[(net_name, method)] = run(cfg)
    return out


CASES = [(n, m) for n in ("xxjh", "tjunction") for m in (Method.SUMO, Method.FOLLOWER)]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1].value}")
def test_run_directory_has_every_file(runs, case):
    run_dir, metrics = runs[case]
    for f in ("run.sumocfg", "routes.rou.xml", "fcd.xml", "tripinfo.xml", "ssm.xml", "collisions.xml",
              "trajectories.csv", "metrics.json", "replay.sumocfg", "gui.settings.xml"):
        assert (run_dir / f).is_file(), f
    on_disk = json.loads((run_dir / "metrics.json").read_text())
    for key in ("method", "rop", "volume_veh_h", "seed", "duration_s", "vehicles_departed", "vehicles_arrived",
                "avg_travel_speed_mps", "total_delay_s", "sumo_timeloss_total_s", "pet_s", "ssm_pet_s", "pet_classes",
                "min_pet_s", "low_speed_share", "collisions", "deadlocks", "fallbacks", "wall_time_s",
                "decision_ms_p50", "decision_ms_p99"):
        assert key in on_disk, key
    assert set(on_disk["pet_classes"]) == {"serious", "general", "slight", "potential"}
    assert not list(run_dir.parent.glob(".*.partial"))


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1].value}")
def test_vehicles_with_enough_time_arrive(runs, case):
    run_dir, metrics = runs[case]
    veh = pd.read_csv(run_dir / "vehicles.csv").drop_duplicates("veh_id")
    early = veh[veh.depart_s < DURATION_S - 2.5 * FREE_FLOW_S]
    assert len(early) > 5
    assert early.arrived_s.notna().all()
    trips = list(ET.parse(run_dir / "tripinfo.xml").getroot().iter("tripinfo"))
    assert metrics["vehicles_arrived"] == len(trips) == veh.arrived_s.notna().sum()
    assert metrics["vehicles_departed"] == len(veh)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1].value}")
def test_delay_agrees_with_sumo_timeloss(runs, case):
    _, m = runs[case]
    assert m["sumo_timeloss_total_s"] > 0
    assert abs(m["total_delay_s"] - m["sumo_timeloss_total_s"]) <= 0.05 * m["sumo_timeloss_total_s"]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-{c[1].value}")
def test_trajectory_table_matches_fcd(runs, case):
    """Our recorded positions are SUMO's own: the FCD at the same (time, vehicle)."""
    run_dir, _ = runs[case]
    traj = pd.read_csv(run_dir / "trajectories.csv")
    fcd = _fcd(run_dir / "fcd.xml")
    both = traj.merge(fcd, on=["time_s", "veh_id"], suffixes=("", "_fcd"))
    assert len(both) > 0.9 * len(traj)
    assert np.abs(both.x_m - both.x_fcd).max() < 0.01 and np.abs(both.y_m - both.y_fcd).max() < 0.01


def _fcd(path) -> pd.DataFrame:
    rows = []
    for ts in ET.parse(path).getroot().iter("timestep"):
        t = round(float(ts.get("time")), 3)
        for v in ts.iter("vehicle"):
            rows.append((t, v.get("id"), float(v.get("x")), float(v.get("y"))))
    return pd.DataFrame(rows, columns=["time_s", "veh_id", "x_fcd", "y_fcd"])


@pytest.mark.parametrize("case", [("xxjh", Method.FOLLOWER), ("xxjh", Method.SUMO)], ids=["follower", "sumo"])
def test_headless_replay_reproduces_fcd(runs, case, tmp_path):
    run_dir, _ = runs[case]
    replay = tmp_path / "replay_fcd.xml"
    subprocess.run([sumolib.checkBinary("sumo"), "-c", str(run_dir / "replay.sumocfg"), "--fcd-output", str(replay),
                    "--no-warnings", "true"], check=True, capture_output=True)
    a, b = _fcd(run_dir / "fcd.xml"), _fcd(replay)
    both = a.merge(b, on=["time_s", "veh_id"], suffixes=("", "_r"))
    assert len(both) >= 0.95 * len(a)
    assert np.hypot(both.x_fcd - both.x_fcd_r, both.y_fcd - both.y_fcd_r).max() < 0.01


def _strip(text: str) -> str:
    return re.sub(r"<!--.*?-->", "", text, flags=re.S)


def test_same_seed_same_results(runs, tmp_path, xxjh_net):
    first_dir, first = runs[("xxjh", Method.FOLLOWER)]
    cfg = RunConfig(xxjh_net, tmp_path / "again", Method.FOLLOWER, rop=1.0, volume_veh_h=250.0, duration_s=DURATION_S, seed=1)
    again_dir, again = run(cfg)
    wall = {"wall_time_s", "loop_wall_time_s", "decision_ms_p50", "decision_ms_p99"}
    assert {k: v for k, v in first.items() if k not in wall} == {k: v for k, v in again.items() if k not in wall}
    assert _strip((first_dir / "fcd.xml").read_text()) == _strip((again_dir / "fcd.xml").read_text())


def test_follower_controls_vehicles_on_their_lane(runs):
    run_dir, _ = runs[("xxjh", Method.FOLLOWER)]
    traj = pd.read_csv(run_dir / "trajectories.csv")
    assert traj.d_m.abs().max() < 1e-6  # the follower tracks the centre line
    assert (traj.speed_mps <= 4.42 + 1e-6).all() and (traj.speed_mps >= 0).all()


def test_our_pet_beside_sumo_ssm(runs):
    """Same vehicle pairs, two definitions (area swept by the bodies vs SUMO's conflict point): close."""
    from ncl_sumo.metrics.cli import load_run
    from ncl_sumo.metrics.crosscheck import pet_agreement, pet_side_by_side
    from ncl_sumo.metrics.pet import pet_pairs
    from ncl_sumo.metrics.sumo_outputs import read_ssm_pets

    run_dir, _ = runs[("xxjh", Method.FOLLOWER)]
    traj, veh, conflicts, _ = load_run(run_dir)
    both = pet_side_by_side(pet_pairs(traj, veh, conflicts), read_ssm_pets(run_dir / "ssm.xml"))
    agree = pet_agreement(both, "crossing")
    assert agree["pairs"] >= 5
    assert agree["median_abs_diff_s"] < 0.3

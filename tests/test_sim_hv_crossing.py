"""Two human drivers meeting at a crossing, through real SUMO: one passes first, the other yields, no contact."""
from __future__ import annotations

import pytest

from ncl_sumo.config import Method, RunConfig
from ncl_sumo.metrics.cli import load_run
from ncl_sumo.metrics.pet import area_crossings
from ncl_sumo.run import run

pytestmark = pytest.mark.sumo

ROUTES = """<routes>
    <route id="sn" edges="S2C C2N"/>
    <route id="ew" edges="E2C C2W"/>
    <vehicle id="v0000" type="normal" route="sn" depart="0.0" departLane="0" departPos="base" departSpeed="3.31"/>
    <vehicle id="v0001" type="normal" route="ew" depart="0.0" departLane="0" departPos="base" departSpeed="3.31"/>
</routes>
"""


def test_two_hvs_at_a_crossing(tmp_path, xxjh_net):
    routes = tmp_path / "cross.rou.xml"
    routes.write_text(ROUTES)
    cfg = RunConfig(xxjh_net, tmp_path / "run", Method.NCL, rop=0.0, duration_s=50.0, seed=0, route_file=routes)
    run_dir, m = run(cfg)
    assert m["vehicles_departed"] == 2 and m["vehicles_arrived"] == 2
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0 and m["deadlocks"] == 0
    traj, veh, conflicts, _ = load_run(run_dir)
    occ = area_crossings(traj, veh, conflicts)
    shared = occ.groupby("area_id").filter(lambda g: g.veh_id.nunique() == 2)
    assert not shared.empty  # they do meet at a conflict area
    g = shared.sort_values("entry_s")
    first, second = g.iloc[0], g.iloc[1]
    assert second.entry_s >= first.exit_s  # the second enters only after the first has left
    # the one that yields slows down below its initial speed before the area
    yielder = traj[traj.veh_id == second.veh_id]
    assert yielder[yielder.time_s < second.entry_s].speed_mps.min() < 3.31 - 0.5
    assert isinstance(m["pet_s"], list) and min(m["pet_s"]) >= 0

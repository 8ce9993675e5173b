"""tools/stops_by_delay.py on hand-made run tables (no SUMO)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

TOOL = Path(__file__).resolve().parent.parent / "tools" / "stops_by_delay.py"


def _run(root: Path, name: str, method: str, cars: list[tuple[str, float, list[float], list[int]]]) -> None:
    """One run: per car (id, travel time [s], speeds per frame, levels per frame); path 44.2 m at v* 4.42."""
    d = root / "case1" / "runs" / name
    d.mkdir(parents=True)
    (d / "metrics.json").write_text(json.dumps({"method": method, "volume_veh_h": 300.0, "rop": 1.0}))
    veh = [{"veh_id": v, "is_cav": True, "depart_s": 0.0, "arrived_s": tt, "path_length_m": 44.2, "vstar_mps": 4.42}
           for v, tt, _, _ in cars]
    veh.append({"veh_id": "hv", "is_cav": False, "depart_s": 0.0, "arrived_s": 99.0, "path_length_m": 44.2,
                "vstar_mps": 4.42})
    pd.DataFrame(veh).to_csv(d / "vehicles.csv", index=False)
    rows = [{"veh_id": v, "speed_mps": s, "level_k": k} for v, _, sp, lv in cars for s, k in zip(sp, lv)]
    rows.append({"veh_id": "hv", "speed_mps": 0.0, "level_k": -1})
    pd.DataFrame(rows).to_csv(d / "trajectories.csv", index=False)


def test_cavs_are_binned_by_delay_with_their_stops_and_level_changes(tmp_path):
    # delays 1 s (no stop), 12 s (stopped, levels 0 → 2 → 1: two changes), 25 s (stopped); the HV is not counted
    _run(tmp_path, "a", "ncl", [("c1", 11.0, [4.0, 3.0], [0, 0]), ("c2", 22.0, [4.0, 0.2, 1.0], [0, 2, 1])])
    _run(tmp_path, "b", "ncl", [("c3", 35.0, [0.1], [2])])
    out = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True, check=True).stdout
    cells = [c.strip() for c in out.splitlines()[-1].split("|")[1:-1]]
    assert cells[:2] == ["ncl", "2"]
    assert cells[2:] == ["1, 0, 0.0", "0, 0, -", "0, 0, -", "1, 1, 2.0", "1, 1, 0.0"]


def test_a_directory_without_runs_is_one_line_and_exit_2(tmp_path):
    p = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_a_car_through_two_junctions_counts_once(tmp_path):
    _run(tmp_path, "a", "ncl", [("c1", 11.0, [4.0, 3.0], [0, 0])])
    veh_csv = tmp_path / "case1" / "runs" / "a" / "vehicles.csv"
    veh = pd.read_csv(veh_csv)
    pd.concat([veh, veh[veh.veh_id == "c1"]]).to_csv(veh_csv, index=False)  # one row per (vehicle, stream)
    out = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True, check=True).stdout
    assert [c.strip() for c in out.splitlines()[-1].split("|")[1:-1]][2] == "1, 0, 0.0"

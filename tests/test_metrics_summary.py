"""compute_metrics: the data-derived keys of metrics.json, as plain JSON."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.metrics.summary import compute_metrics, to_plain
from ncl_sumo.world import ConflictArea

TRAJ_COLUMNS = ["time_s", "veh_id", "vtype", "stream", "x_m", "y_m", "s_m", "d_m", "speed_mps", "accel_mps2",
                "heading_rad", "level_k"]
VEH_COLUMNS = ["veh_id", "stream", "s_offset_m", "length_m", "width_m", "path_length_m", "vstar_mps", "depart_s",
               "arrived_s"]
KEYS = {"vehicles_departed", "vehicles_arrived", "avg_travel_speed_mps", "total_delay_s", "sumo_timeloss_total_s",
        "delay_vs_timeloss_rel_diff", "pet_s", "pet_classes", "min_pet_s", "pet_not_comparable", "ssm_pet_s", "ssm_pet_classes",
        "ssm_min_pet_s", "low_speed_share", "avg_travel_speed_by_vtype_mps", "collisions", "collision_pairs",
        "sumo_collisions", "deadlocks", "deadlock_ids", "gridlocks", "gridlock_ids"}


def straight(veh_id: str, vtype: str, stream: str, depart_k: int, speed: float, y_m: float,
             path_m: float = 100.0) -> tuple[pd.DataFrame, dict]:
    n = int(np.ceil(path_m / (speed * 0.1))) + 1
    t = np.round((depart_k + np.arange(n)) * 0.1, 10)
    s = speed * (t - t[0])
    traj = pd.DataFrame({"time_s": t, "veh_id": veh_id, "vtype": vtype, "stream": stream, "x_m": s, "y_m": y_m,
                         "s_m": s, "d_m": 0.0, "speed_mps": speed, "accel_mps2": 0.0, "heading_rad": 0.0,
                         "level_k": 0 if vtype == "cav" else -1})
    row = {"veh_id": veh_id, "stream": stream, "s_offset_m": 0.0, "length_m": 4.5, "width_m": 1.8,
           "path_length_m": float(s[-1]), "vstar_mps": 4.42, "depart_s": float(t[0]), "arrived_s": float(t[-1])}
    return traj, row


def test_metrics_of_a_two_vehicle_run(tmp_path: Path) -> None:
    a_traj, a_row = straight("a", "cav", "A", 0, 5.0, 0.0)
    b_traj, b_row = straight("b", "normal", "B", 30, 2.0, 20.0)
    traj = pd.concat([a_traj, b_traj], ignore_index=True)
    vehicles = pd.DataFrame([a_row, b_row])
    area = ConflictArea(0, "A", "B", "crossing", 50.0, 53.0, 20.0, 23.0)
    (tmp_path / "tripinfo.xml").write_text(
        '<tripinfos><tripinfo id="a" depart="0" arrival="20" timeLoss="2.0" routeLength="100" duration="20" '
        'vType="cav"/><tripinfo id="b" depart="3" arrival="53" timeLoss="27.0" routeLength="100" duration="50" '
        'vType="normal"/><tripinfo id="c" depart="90" arrival="-1" timeLoss="5.0" routeLength="9" '
        'duration="30" vType="normal"/></tripinfos>')
    (tmp_path / "ssm.xml").write_text(
        '<SSMLog><conflict begin="1" end="9" ego="a" foe="b"><PET time="13" position="1,2" type="17" '
        'value="1.5"/></conflict></SSMLog>')
    (tmp_path / "collisions.xml").write_text('<collisions><collision time="3" collider="a" victim="b"/></collisions>')

    m = compute_metrics(traj, vehicles, [area], tmp_path / "tripinfo.xml", tmp_path / "ssm.xml",
                        tmp_path / "collisions.xml", junction_spans={"A": (45.0, 60.0), "B": (15.0, 30.0)})
    assert set(m) == KEYS
    json.dumps(m, allow_nan=False)  # plain JSON, no NaN
    assert m["vehicles_departed"] == 2 and m["vehicles_arrived"] == 2
    assert m["avg_travel_speed_mps"] == pytest.approx((5.0 + 2.0) / 2)
    assert m["avg_travel_speed_by_vtype_mps"] == pytest.approx({"cav": 5.0, "normal": 2.0})
    delay = (20.0 - 100.0 / 4.42) + (50.0 - 100.0 / 4.42)
    assert m["total_delay_s"] == pytest.approx(delay)
    assert m["sumo_timeloss_total_s"] == pytest.approx(29.0)  # unfinished trip "c" left out
    assert m["delay_vs_timeloss_rel_diff"] == pytest.approx((delay - 29.0) / 29.0)
    # a exits at (53 + 4.5)/5 = 11.5 s; b enters at 3 + 20/2 = 13 s.
    assert m["pet_s"] == pytest.approx([1.5]) and m["min_pet_s"] == pytest.approx(1.5)
    assert m["pet_classes"] == {"serious": 0, "general": 0, "slight": 1, "potential": 0}
    assert m["ssm_pet_s"] == [1.5] and m["ssm_pet_classes"]["slight"] == 1
    assert m["low_speed_share"] == 0.5
    assert (m["collisions"], m["collision_pairs"], m["sumo_collisions"]) == (0, [], 1)
    assert (m["deadlocks"], m["deadlock_ids"]) == (0, [])


def test_metrics_of_an_empty_run_are_none_or_zero() -> None:
    m = compute_metrics(pd.DataFrame(columns=TRAJ_COLUMNS), pd.DataFrame(columns=VEH_COLUMNS), [], None, None, None)
    assert set(m) == KEYS
    json.dumps(m, allow_nan=False)
    assert m["vehicles_departed"] == 0 and m["vehicles_arrived"] == 0
    assert m["avg_travel_speed_mps"] is None and m["min_pet_s"] is None and m["low_speed_share"] is None
    assert m["sumo_timeloss_total_s"] is None and m["delay_vs_timeloss_rel_diff"] is None
    assert m["pet_s"] == [] and m["total_delay_s"] == 0.0 and m["collisions"] == 0 and m["deadlocks"] == 0


def test_to_plain_converts_numpy_and_nan() -> None:
    out = to_plain({"a": np.float64(1.5), "b": np.int64(3), "c": [np.nan, np.inf, 2], "d": (np.bool_(True),),
                    1: None})
    assert out == {"a": 1.5, "b": 3, "c": [None, None, 2], "d": [True], "1": None}
    assert type(out["a"]) is float and type(out["b"]) is int and type(out["d"][0]) is bool

"""Travel speed, delay, low-speed share and the speed time series against analytic values."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.metrics.efficiency import average_travel_speed, completed_trips, low_speed_share, speed_time_series, total_delay


def vehicle_rows(veh_id: str, path_m: float, vstar: float, depart: float, arrived: float,
                 streams: tuple[str, ...] = ("J:a->b",)) -> list[dict]:
    """Vehicle-table rows: one per stream on the path, per-vehicle columns repeated."""
    return [{"veh_id": veh_id, "stream": st, "s_offset_m": 0.0, "length_m": 4.5, "width_m": 1.8,
             "path_length_m": path_m, "vstar_mps": vstar, "depart_s": depart, "arrived_s": arrived}
            for st in streams]


def test_constant_speed_vehicle_has_analytic_speed_and_delay() -> None:
    # 100 m at 4 m/s: 25 s; delay against v* = 4.42 m/s is 25 − 100/4.42.
    veh = pd.DataFrame(vehicle_rows("v", 100.0, 4.42, 1.0, 26.0, streams=("J1:x", "J2:y")))
    trips = completed_trips(veh)
    assert len(trips) == 1  # two stream rows, one trip
    assert trips["travel_speed_mps"].iloc[0] == pytest.approx(4.0)
    assert average_travel_speed(veh) == pytest.approx(4.0)
    assert total_delay(veh) == pytest.approx(25.0 - 100.0 / 4.42)


def test_vehicle_at_target_speed_has_no_delay() -> None:
    veh = pd.DataFrame(vehicle_rows("v", 88.4, 4.42, 0.0, 20.0))
    assert total_delay(veh) == pytest.approx(0.0, abs=1e-12)


def test_unfinished_trips_are_left_out() -> None:
    veh = pd.DataFrame(vehicle_rows("done", 100.0, 4.42, 0.0, 50.0) + vehicle_rows("open", 100.0, 4.42, 10.0, math.nan))
    assert average_travel_speed(veh) == pytest.approx(2.0)
    assert total_delay(veh) == pytest.approx(50.0 - 100.0 / 4.42)
    assert low_speed_share(veh) == 1.0  # 2.0 < 2.4 m/s


def test_low_speed_share_and_its_threshold() -> None:
    veh = pd.DataFrame(vehicle_rows("slow", 100.0, 1.6, 0.0, 100.0) + vehicle_rows("fast", 100.0, 6.98, 0.0, 20.0)
                       + vehicle_rows("mid", 100.0, 4.42, 0.0, 40.0))  # 1.0, 5.0, 2.5 m/s
    assert low_speed_share(veh) == pytest.approx(1 / 3)
    assert low_speed_share(veh, threshold_mps=3.0) == pytest.approx(2 / 3)
    assert average_travel_speed(veh) == pytest.approx((1.0 + 5.0 + 2.5) / 3)


def test_no_completed_trip_gives_none_and_zero_delay() -> None:
    veh = pd.DataFrame(vehicle_rows("open", 100.0, 4.42, 10.0, math.nan))
    assert average_travel_speed(veh) is None and low_speed_share(veh) is None
    assert total_delay(veh) == 0.0
    assert total_delay(veh.iloc[:0]) == 0.0


def test_speed_time_series_averages_vehicles_present_per_bin() -> None:
    t = np.round(np.arange(30) * 0.1, 10)  # 0.0 .. 2.9 s
    a = pd.DataFrame({"time_s": t, "veh_id": "a", "speed_mps": 4.0})
    b = pd.DataFrame({"time_s": t[10:], "veh_id": "b", "speed_mps": 2.0})  # from 1.0 s on
    series = speed_time_series(pd.concat([a, b], ignore_index=True))
    assert series["t_s"].tolist() == [0.0, 1.0, 2.0]
    assert series["mean_speed_mps"].tolist() == pytest.approx([4.0, 3.0, 3.0])
    assert series["n_vehicles"].tolist() == [1, 2, 2]
    assert len(speed_time_series(pd.concat([a, b]), bin_s=0.5)) == 6
    with pytest.raises(ValueError):
        speed_time_series(a, bin_s=0.0)

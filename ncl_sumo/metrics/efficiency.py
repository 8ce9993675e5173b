"""Efficiency metrics (SPEC §7): travel speed, total delay, low-speed share, speed time series.

Per-vehicle quantities use the vehicle table (one row per (vehicle, stream); the per-vehicle
columns ``path_length_m, vstar_mps, depart_s, arrived_s`` repeat on each row). Only completed
trips count (``arrived_s`` not NaN): a vehicle still on its path at the end of the run has no
defined travel speed, and including its partial time would bias the average towards whatever
is left in the queue when the clock stops.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

LOW_SPEED_MPS = 2.4  # SPEC §7 / paper Fig. 12: "low speed" below 2.4 m/s
TRIP_COLUMNS = ["veh_id", "path_length_m", "vstar_mps", "time_spent_s", "travel_speed_mps", "delay_s"]


def completed_trips(vehicles: pd.DataFrame) -> pd.DataFrame:
    """One row per completed trip.

    Returns:
        DataFrame ``veh_id, path_length_m, vstar_mps, time_spent_s, travel_speed_mps, delay_s``
        with ``time_spent_s = arrived_s - depart_s``, ``travel_speed_mps = path_length_m /
        time_spent_s`` and ``delay_s = time_spent_s - path_length_m / vstar_mps`` (SPEC §7;
        the same reference speed v* as SUMO's timeLoss, so the two can be compared).
    """
    if vehicles.empty:
        return pd.DataFrame(columns=TRIP_COLUMNS)
    v = vehicles.drop_duplicates("veh_id")
    v = v[v["arrived_s"].notna() & v["depart_s"].notna()]
    time_spent = (v["arrived_s"] - v["depart_s"]).to_numpy(float)
    v = v[time_spent > 0.0]
    time_spent = time_spent[time_spent > 0.0]
    length = v["path_length_m"].to_numpy(float)
    return pd.DataFrame({
        "veh_id": v["veh_id"].astype(str).to_numpy(),
        "path_length_m": length,
        "vstar_mps": v["vstar_mps"].to_numpy(float),
        "time_spent_s": time_spent,
        "travel_speed_mps": length / time_spent,
        "delay_s": time_spent - length / v["vstar_mps"].to_numpy(float),
    })


def average_travel_speed(vehicles: pd.DataFrame) -> float | None:
    """Mean over completed trips of distance / time [m/s]; None when no trip completed."""
    trips = completed_trips(vehicles)
    return float(trips["travel_speed_mps"].mean()) if len(trips) else None


def total_delay(vehicles: pd.DataFrame) -> float:
    """Σ over completed trips of (time spent − path length / v*) [s]; 0 when none completed."""
    return float(completed_trips(vehicles)["delay_s"].sum())


def low_speed_share(vehicles: pd.DataFrame, threshold_mps: float = LOW_SPEED_MPS) -> float | None:
    """Share of completed trips with travel speed below ``threshold_mps``; None when none completed."""
    trips = completed_trips(vehicles)
    if not len(trips):
        return None
    return float(np.mean(trips["travel_speed_mps"].to_numpy() < threshold_mps))


def speed_time_series(traj: pd.DataFrame, bin_s: float = 1.0) -> pd.DataFrame:
    """Mean instantaneous speed of the vehicles present, per time bin (Fig. 7d/14d).

    Returns:
        DataFrame ``t_s`` (bin start), ``mean_speed_mps`` (mean over every vehicle-frame in
        the bin, so each vehicle weighs by the time it was present), ``n_vehicles`` (distinct
        vehicles seen in the bin). Bins with no vehicle are absent.
    """
    if bin_s <= 0:
        raise ValueError(f"bin_s must be > 0, got {bin_s}")
    if traj.empty:
        return pd.DataFrame(columns=["t_s", "mean_speed_mps", "n_vehicles"])
    # Frame times are multiples of 0.1 s in floating point: nudge so 1.0 is not read as 0.999...
    b = np.floor(traj["time_s"].to_numpy(float) / bin_s + 1e-9).astype(np.int64)
    g = traj.assign(_bin=b).groupby("_bin", sort=True)
    out = pd.DataFrame({
        "t_s": g.size().index.to_numpy() * bin_s,
        "mean_speed_mps": g["speed_mps"].mean().to_numpy(float),
        "n_vehicles": g["veh_id"].nunique().to_numpy(np.int64),
    })
    return out

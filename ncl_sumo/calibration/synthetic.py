"""Synthetic INTERACTION-layout data: a four-arm junction driven by the three Table-1 types.

For tests and demos of the calibration pipeline (``calibrate`` on data with a known answer).
Each vehicle follows the centre line of its movement (entry arm → exit arm, right-hand
traffic) with the speed profile ``v(t) = v* − (v* − v0)(1 − cos(2πt/T))`` over its trip time
``T = L / v0``: it starts and ends at v*, slows to ``2 v0 − v*`` halfway, and its mean speed
is exactly v0 and its max exactly v* (Table 1: v0 = cluster mean, v* = cluster max).
There is no interaction model: vehicles do not react to each other.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo.calibration.layouts import CANONICAL_COLUMNS
from ncl_sumo.config import AGGRESSIVE, CONSERVATIVE, NORMAL, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, DriverType
from ncl_sumo.geometry import Path

FRAME_MS = 100


@dataclass(frozen=True)
class Junction4:
    """Four arms at 0°, 90°, 180°, 270°; lanes ``lane_offset_m`` right of the arm axis."""

    arm_length_m: float = 40.0
    junction_radius_m: float = 8.0
    lane_offset_m: float = 1.6

    def movement_path(self, entry_arm: int, exit_arm: int) -> Path:
        """Centre line from the far end of arm ``entry_arm`` to the far end of arm ``exit_arm``."""
        if entry_arm == exit_arm:
            raise ValueError("U-turns are not generated")
        a_in, a_out = np.radians(90.0 * entry_arm), np.radians(90.0 * exit_arm)
        u_in, u_out = np.array([np.cos(a_in), np.sin(a_in)]), np.array([np.cos(a_out), np.sin(a_out)])
        # Right-hand traffic: each lane lies to the right of its direction of travel; the right
        # of a direction (dx, dy) is (dy, -dx). Inbound travel is along -u_in, outbound along u_out.
        right_in = np.array([-u_in[1], u_in[0]])
        right_out = np.array([u_out[1], -u_out[0]])
        r0, r1 = self.junction_radius_m, self.junction_radius_m + self.arm_length_m
        p_far_in = r1 * u_in + self.lane_offset_m * right_in
        p_edge_in = r0 * u_in + self.lane_offset_m * right_in
        p_edge_out = r0 * u_out + self.lane_offset_m * right_out
        p_far_out = r1 * u_out + self.lane_offset_m * right_out
        # Quadratic Bézier through the junction, control point where the two lane lines meet
        # (for a straight movement the lines are parallel: use the midpoint).
        d_in, d_out = -u_in, u_out
        cross = d_in[0] * d_out[1] - d_in[1] * d_out[0]
        if abs(cross) < 1e-9:
            ctrl = 0.5 * (p_edge_in + p_edge_out)
        else:
            lam = ((p_edge_out - p_edge_in)[0] * d_out[1] - (p_edge_out - p_edge_in)[1] * d_out[0]) / cross
            ctrl = p_edge_in + lam * d_in
        w = np.linspace(0.0, 1.0, 41)[:, None]
        curve = (1 - w) ** 2 * p_edge_in + 2 * (1 - w) * w * ctrl + w ** 2 * p_edge_out
        return Path.from_polyline(np.vstack([p_far_in, curve, p_far_out]))


def speed_profile(v0_mps: float, vstar_mps: float, t_s: np.ndarray, trip_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(speed [m/s], distance travelled [m]) at ``t_s`` (T,) for the profile in the module docstring."""
    w = 2.0 * np.pi / trip_s
    dv = vstar_mps - v0_mps
    speed = vstar_mps - dv * (1.0 - np.cos(w * t_s))
    dist = vstar_mps * t_s - dv * (t_s - np.sin(w * t_s) / w)
    return speed, dist


def synthetic_tracks(
    n_vehicles: int,
    rng: np.random.Generator,
    types: tuple[DriverType, ...] = (AGGRESSIVE, NORMAL, CONSERVATIVE),
    shares: tuple[float, ...] | None = None,
    mean_headway_s: float = 3.0,
    speed_jitter: float = 0.03,
    junction: Junction4 = Junction4(),
) -> tuple[pd.DataFrame, dict[int, str], dict[int, tuple[int, int]]]:
    """Generate ``n_vehicles`` cars in the INTERACTION layout.

    Departures are a Poisson process (mean headway ``mean_headway_s`` over the whole
    junction), each vehicle on a random movement with a type drawn by ``shares``; v0 and v*
    are scaled by one factor ``1 + N(0, speed_jitter)`` per vehicle.
    Returns (canonical table, track_id → type name, track_id → (entry arm, exit arm)); arm i
    points along 90°·i from the centre.
    """
    shares_arr = np.full(len(types), 1.0 / len(types)) if shares is None else np.asarray(shares, float) / np.sum(shares)
    paths = {(i, j): junction.movement_path(i, j) for i in range(4) for j in range(4) if i != j}
    depart_s = np.cumsum(rng.exponential(mean_headway_s, n_vehicles))
    rows: list[pd.DataFrame] = []
    truth: dict[int, str] = {}
    movement: dict[int, tuple[int, int]] = {}
    for k in range(n_vehicles):
        track_id = k + 1
        dtype = types[rng.choice(len(types), p=shares_arr)]
        truth[track_id] = dtype.name
        entry = int(rng.integers(4))
        exit_ = (entry + int(rng.integers(1, 4))) % 4
        movement[track_id] = (entry, exit_)
        path = paths[(entry, exit_)]
        scale = max(0.5, 1.0 + speed_jitter * rng.standard_normal())
        v0, vstar = dtype.v0_mps * scale, dtype.vstar_mps * scale
        travel_m = path.length_m - VEHICLE_LENGTH_M  # the front starts L into the path, ends at its end
        trip_s = travel_m / v0
        first = int(np.ceil(depart_s[k] * 1000.0 / FRAME_MS))
        frames = np.arange(first, int(np.floor((depart_s[k] + trip_s) * 1000.0 / FRAME_MS)) + 1)
        t_local = frames * FRAME_MS / 1000.0 - depart_s[k]
        speed, dist = speed_profile(v0, vstar, t_local, trip_s)
        s_centre = VEHICLE_LENGTH_M + dist - 0.5 * VEHICLE_LENGTH_M
        centre = path.point(s_centre)
        yaw = path.heading(s_centre)
        rows.append(pd.DataFrame({
            "track_id": track_id, "frame_id": frames, "timestamp_ms": frames * FRAME_MS, "agent_type": "car",
            "x": centre[:, 0], "y": centre[:, 1], "vx": speed * np.cos(yaw), "vy": speed * np.sin(yaw),
            "psi_rad": yaw, "length": VEHICLE_LENGTH_M, "width": VEHICLE_WIDTH_M}))
    return pd.concat(rows, ignore_index=True).loc[:, list(CANONICAL_COLUMNS)], truth, movement


def write_interaction_csv(df: pd.DataFrame, path: FsPath | str) -> FsPath:
    """Write a canonical table as an INTERACTION-layout CSV."""
    path = FsPath(path)
    df.loc[:, list(CANONICAL_COLUMNS)].to_csv(path, index=False, float_format="%.4f")
    return path

"""``python -m ncl_sumo export-tracks RUN_DIR --out tracks.csv``: a run's trajectories in the INTERACTION layout.

Reads only the run directory: ``trajectories.csv`` (time_s, veh_id, vtype, stream, x_m, y_m,
s_m, d_m, speed_mps, accel_mps2, heading_rad, level_k; positions are front-bumper centres) and
``vehicles.csv`` (veh_id, vtype, length_m, width_m). Writes

- ``--out``: the INTERACTION layout (:data:`ncl_sumo.calibration.layouts.CANONICAL_COLUMNS`):
  ``track_id`` = 1, 2, … in order of first appearance, ``frame_id = round(time_s / 0.1)``,
  ``timestamp_ms``, ``agent_type = car`` (CAVs too; they are cars), ``x, y`` = box centre
  (front − length/2 along the heading), ``vx, vy`` = speed along the heading, ``psi_rad``,
  ``length``, ``width``;
- ``<out stem>.vehicles.csv`` beside it: ``track_id, veh_id, vtype, is_cav, stream`` — the
  simulated truth (driver type of every track), which the INTERACTION layout has no column for.

The recorded rows cover each vehicle while the simulation controlled it (departure to the end
of its expected path). No Lanelet2 map is written (the calibration finds movements from the
tracks without one).
"""
from __future__ import annotations

import argparse
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo.calibration.layouts import CANONICAL_COLUMNS
from ncl_sumo.config import STEP_S, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.errors import UserError

TRAJ_COLUMNS = ("time_s", "veh_id", "vtype", "stream", "x_m", "y_m", "speed_mps", "heading_rad")
VEH_COLUMNS = ("veh_id", "vtype", "length_m")


def _read(path: FsPath, needed: tuple[str, ...], run_dir: FsPath) -> pd.DataFrame:
    if not path.is_file():
        raise UserError(f"{run_dir} is not an ncl_sumo run directory ({path.name} missing); "
                        "give the --out directory of a finished 'python -m ncl_sumo' run")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({str(exc).splitlines()[0]})") from None
    missing = [c for c in needed if c not in df.columns]
    if missing:
        raise UserError(f"{path}: missing column(s) {', '.join(missing)}; is {run_dir} a run of this version?")
    return df


def run_tracks(run_dir: FsPath | str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(INTERACTION-layout table, truth table track_id/veh_id/vtype/is_cav/stream) of a run directory."""
    run_dir = FsPath(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run directory {run_dir} not found; give the --out directory of a finished run")
    traj = _read(run_dir / "trajectories.csv", TRAJ_COLUMNS, run_dir)
    veh = _read(run_dir / "vehicles.csv", VEH_COLUMNS, run_dir).drop_duplicates("veh_id")
    if traj.empty:
        raise UserError(f"{run_dir}/trajectories.csv has no rows (no vehicle was simulated); nothing to export")
    bad = traj[list(TRAJ_COLUMNS[4:])].apply(pd.to_numeric, errors="coerce").isna().any(axis=1)
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise UserError(f"{run_dir}/trajectories.csv: empty or non-numeric value in data row {row + 1}")
    traj = traj.sort_values(["veh_id", "time_s"], kind="stable")
    traj = traj.drop_duplicates(["veh_id", "time_s"], keep="last")
    order = pd.unique(traj.sort_values("time_s", kind="stable")["veh_id"])
    track_of = {v: i + 1 for i, v in enumerate(order)}
    size = veh.set_index("veh_id")
    length = traj["veh_id"].map(size["length_m"]).fillna(VEHICLE_LENGTH_M).to_numpy(float)
    width = (traj["veh_id"].map(size["width_m"]) if "width_m" in size else pd.Series(np.nan, index=traj.index))
    width = width.fillna(VEHICLE_WIDTH_M).to_numpy(float)
    t = traj["time_s"].to_numpy(float)
    yaw = traj["heading_rad"].to_numpy(float)
    v = traj["speed_mps"].to_numpy(float)
    c, s = np.cos(yaw), np.sin(yaw)
    out = pd.DataFrame({
        "track_id": traj["veh_id"].map(track_of).to_numpy(int),
        "frame_id": np.round(t / STEP_S).astype(np.int64),
        "timestamp_ms": np.round(t * 1000.0).astype(np.int64),
        "agent_type": "car",
        "x": traj["x_m"].to_numpy(float) - 0.5 * length * c,
        "y": traj["y_m"].to_numpy(float) - 0.5 * length * s,
        "vx": v * c, "vy": v * s, "psi_rad": yaw, "length": length, "width": width,
    }).sort_values(["track_id", "timestamp_ms"], kind="stable").reset_index(drop=True)
    first = traj.drop_duplicates("veh_id").set_index("veh_id")
    truth = pd.DataFrame({"track_id": [track_of[v] for v in order], "veh_id": list(order),
                          "vtype": [first.at[v, "vtype"] for v in order],
                          "is_cav": [bool(size.at[v, "is_cav"]) if "is_cav" in size and v in size.index else False
                                     for v in order],
                          "stream": [first.at[v, "stream"] for v in order]})
    return out.loc[:, list(CANONICAL_COLUMNS)], truth


def truth_file(out: FsPath | str) -> FsPath:
    """Where :func:`export_tracks` puts the truth table for ``out`` (``tracks.csv`` → ``tracks.vehicles.csv``)."""
    out = FsPath(out)
    return out.with_name(f"{out.stem}.vehicles.csv")


def export_tracks(run_dir: FsPath | str, out: FsPath | str) -> tuple[FsPath, FsPath, int]:
    """Write ``out`` (INTERACTION layout) and its truth table; return (out, truth file, number of tracks)."""
    out = FsPath(out)
    if out.is_dir():
        raise UserError(f"--out {out} is a directory; give a file name such as {out / 'tracks.csv'}")
    table, truth = run_tracks(run_dir)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.partial")
        table.to_csv(tmp, index=False, float_format="%.4f")
        tmp.replace(out)
        truth.to_csv(truth_file(out), index=False)
    except OSError as exc:
        raise UserError(f"--out: cannot write {out} ({exc.strerror}); choose a writable path") from None
    return out, truth_file(out), len(truth)


def parser() -> argparse.ArgumentParser:
    from ncl_sumo.cli_args import OneLineParser
    p = OneLineParser(prog="python -m ncl_sumo export-tracks", description=(
        "Write a run's trajectories in the INTERACTION-dataset CSV layout (input of 'calibrate'), "
        "and the simulated driver type of every track beside it (<out stem>.vehicles.csv)."))
    p.add_argument("run_dir", type=FsPath, help="run directory of 'python -m ncl_sumo'")
    p.add_argument("--out", type=FsPath, required=True, help="output CSV, e.g. tracks.csv")
    return p


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    out, truth, n = export_tracks(args.run_dir, args.out)
    print(f"wrote {n} tracks to {out} (INTERACTION layout) and their driver types to {truth}")
    return 0

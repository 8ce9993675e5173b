"""``python -m ncl_sumo metrics RUN_DIR``: recompute a run's metrics from its files.

Reads only the run directory (trajectories.csv, vehicles.csv, scenario.json and SUMO's
outputs), so metrics can be recomputed, or computed with other parameters, without SUMO.
"""
from __future__ import annotations

import json
from pathlib import Path as FsPath

import pandas as pd

from ncl_sumo.errors import UserError
from ncl_sumo.metrics.crosscheck import pet_agreement, pet_side_by_side
from ncl_sumo.metrics.pet import PET_WINDOW_S, pet_pairs
from ncl_sumo.metrics.safety import blocking_spans
from ncl_sumo.metrics.summary import compute_metrics
from ncl_sumo.metrics.sumo_outputs import read_ssm_pets
from ncl_sumo.world import ConflictArea

TRAJ_COLUMNS = {"time_s", "veh_id", "vtype", "stream", "x_m", "y_m", "s_m", "speed_mps", "heading_rad"}
NUMERIC_COLUMNS = {"time_s", "x_m", "y_m", "s_m", "speed_mps", "heading_rad", "s_offset_m", "length_m", "path_length_m",
                   "depart_s"}  # arrived_s is empty for a vehicle that did not arrive


def _csv(path: FsPath, required: set[str]) -> pd.DataFrame:
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise UserError(f"{path}: no such file; is {path.parent} an ncl_sumo run directory?") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: unreadable ({type(exc).__name__}); rerun the simulation to rewrite it") from None
    missing = required - set(df.columns)
    if missing:
        raise UserError(f"{path}: missing columns {', '.join(sorted(missing))}; rerun the simulation to rewrite it")
    numeric = [c for c in sorted(required & NUMERIC_COLUMNS)]
    bad = [c for c in numeric if not pd.api.types.is_numeric_dtype(df[c]) or df[c].isna().any()]
    if bad:  # a NaN position or time would silently drop the vehicle from every metric
        raise UserError(f"{path}: missing or non-numeric values in {', '.join(bad)}; rerun the simulation to rewrite it")
    return df


def load_run(run_dir: FsPath) -> tuple[pd.DataFrame, pd.DataFrame, list[ConflictArea], dict]:
    traj = _csv(run_dir / "trajectories.csv", TRAJ_COLUMNS)
    veh = _csv(run_dir / "vehicles.csv", {"veh_id", "stream", "s_offset_m", "length_m", "path_length_m", "depart_s", "arrived_s"})
    try:
        sc = json.loads((run_dir / "scenario.json").read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"{run_dir / 'scenario.json'}: unreadable ({exc}); rerun the simulation") from None
    try:
        conflicts = [ConflictArea(c["area_id"], c["stream_a"], c["stream_b"], c["kind"], c["s_in_a_m"], c["s_out_a_m"],
                                  c["s_in_b_m"], c["s_out_b_m"], bool(c.get("touching", True)))
                     for j in sc["junctions"] for c in j["conflicts"]]
        spans = {s["stream_id"]: (s["junction_in_s_m"], s["junction_out_s_m"])
                 for j in sc["junctions"] for s in j["streams"]}
    except (KeyError, TypeError) as exc:
        raise UserError(f"{run_dir / 'scenario.json'}: not a scenario file (missing {exc}); rerun the simulation") from None
    return traj, veh, conflicts, blocking_spans(conflicts, spans)


def _run_dir(text: str) -> FsPath:
    import argparse
    p = FsPath(text)
    if not text.strip() or not p.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a directory; give a run directory")
    return p


def _pet_window(text: str) -> float:
    import argparse
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--pet-window takes a number of seconds, got {text!r}") from None
    if not 0.0 < value <= 3600.0:  # also nan and inf
        raise argparse.ArgumentTypeError(f"--pet-window must be in (0, 3600] s, got {text!r}")
    return value


def main(argv: list[str]) -> int:
    from ncl_sumo.cli_args import OneLineParser

    ap = OneLineParser(prog="python -m ncl_sumo metrics", description=__doc__)
    ap.add_argument("run_dir", type=_run_dir)
    ap.add_argument("--pet-window", type=_pet_window, default=PET_WINDOW_S,
                    help="longest PET counted as an interaction [s], in (0, 3600]")
    args = ap.parse_args(argv)
    traj, veh, conflicts, spans = load_run(args.run_dir)
    m = compute_metrics(traj, veh, conflicts, args.run_dir / "tripinfo.xml", args.run_dir / "ssm.xml",
                        args.run_dir / "collisions.xml", junction_spans=spans, pet_window_s=args.pet_window)
    both = pet_side_by_side(pet_pairs(traj, veh, conflicts, args.pet_window), read_ssm_pets(args.run_dir / "ssm.xml"))
    m["pet_vs_ssm"] = {k: pet_agreement(both, k) for k in ("crossing", "merge")}
    m.pop("pet_s", None)
    m.pop("ssm_pet_s", None)
    print(json.dumps(m, indent=1))
    return 0

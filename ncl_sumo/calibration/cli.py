"""``python -m ncl_sumo calibrate TRACKS.csv ... --out DIR``: driver types from trajectory data.

Writes the tables, the elbow plot and ``DIR/driver_types.json`` (see :mod:`.pipeline`); the
simulator reads the latter with ``--drivers DIR/driver_types.json``. ``--synthetic N`` runs
on N generated vehicles of the paper's three types instead (a demo that needs no data).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.calibration.demonstrations import DemoSettings
from ncl_sumo.calibration.irl import DEFAULT_L2
from ncl_sumo.calibration.layouts import LAYOUTS
from ncl_sumo.calibration.pipeline import CalibrationResult, CalibrationSettings, calibrate
from ncl_sumo.calibration.synthetic import synthetic_tracks, write_interaction_csv
from ncl_sumo.cli_args import OneLineParser
from ncl_sumo.errors import UserError


def _number(kind: type, name: str):
    def conv(text: str) -> float | int:
        try:
            return kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a{'n integer' if kind is int else ' number'}, got {text!r}") from None
    return conv


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m ncl_sumo calibrate", description=(
        "Calibrate HV driver types from vehicle trajectories (paper §III): interaction events (PET < 3 s), "
        "K-means clusters (Table 1), max-entropy IRL weights (Table 3), and a driver-types file for --drivers."))
    p.add_argument("tracks", nargs="*", type=FsPath, help="trajectory CSV(s) of one site")
    p.add_argument("--out", type=FsPath, required=True, help="output directory")
    p.add_argument("--map", type=FsPath, default=None, help="Lanelet2 .osm map of the site (expected paths from its lanes)")
    p.add_argument("--layout", choices=sorted(LAYOUTS), default="interaction",
                   help="CSV layout (default interaction: "
                        "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width)")
    p.add_argument("--agent-types", default="car", help="comma-separated agent types to keep, or 'all' (default car)")
    p.add_argument("--pet", type=_number(float, "--pet"), default=3.0,
                   help="PET threshold of an interaction event [s] (default 3)")
    p.add_argument("--k", type=_number(int, "--k"), default=None, help="number of clusters (default: elbow of the SSE curve)")
    p.add_argument("--k-max", type=_number(int, "--k-max"), default=8, help="largest k tried (default 8)")
    p.add_argument("--l2", type=_number(float, "--l2"), default=DEFAULT_L2,
                   help=f"L2 weight λ per decision point of the IRL objective, on θ in units of each feature's "
                        f"spread (default {DEFAULT_L2:g})")
    p.add_argument("--others", choices=("recorded", "constant", "game"), default="recorded",
                   help="the other vehicles in the candidates' safety feature: as recorded (default), keeping speed and "
                        "heading, or as the HV game sees them (its players at their best responses, its hard rules; "
                        "see ncl_sumo/calibration/game_view.py)")
    p.add_argument("--match", type=_number(float, "--match"), default=None, metavar="SECONDS",
                   help="judge which action the driver took on this first part of the horizon only (default: the "
                        "whole horizon); drivers that re-decide every frame, as the HV model does: --match 0.1 "
                        "--decision-every 0.1")
    p.add_argument("--irl-method", choices=("lbfgs", "gradient"), default="lbfgs",
                   help="lbfgs (scipy L-BFGS-B, default) or gradient (Algorithm 1)")
    p.add_argument("--horizon", type=_number(float, "--horizon"), default=1.0, help="IRL evaluation horizon H [s] (default 1)")
    p.add_argument("--decision-every", type=_number(float, "--decision-every"), default=None,
                   help="seconds between decision points (default: the horizon)")
    p.add_argument("--seed", type=_number(int, "--seed"), default=0, help="seed for K-means and Algorithm 1 (default 0)")
    p.add_argument("--synthetic", type=_number(int, "--synthetic"), default=None, metavar="N",
                   help="ignore TRACKS; generate N vehicles of the three Table-1 types at a four-arm junction")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _settings(args: argparse.Namespace) -> CalibrationSettings:
    agents = None if args.agent_types.strip().lower() == "all" else tuple(
        a.strip() for a in args.agent_types.split(",") if a.strip())
    try:
        demo = DemoSettings(horizon_s=args.horizon, decision_every_s=args.decision_every, others=args.others,
                            match_s=args.match)
    except ValueError as exc:
        raise UserError(f"--horizon/--decision-every/--match: {exc}") from None
    return CalibrationSettings(layout=args.layout, agent_types=agents, pet_threshold_s=args.pet, k_max=args.k_max,
                               k=args.k, l2=args.l2, irl_method=args.irl_method, demo=demo, seed=args.seed)


def summary_text(result: CalibrationResult) -> str:
    counts = np.bincount(result.clusters.labels, minlength=result.clusters.k)
    lines = [f"{result.n_tracks} tracks, {result.n_events} interaction events, {len(result.clusters.track_ids)} "
             f"vehicles in {result.clusters.k} clusters"]
    for t, n in zip(result.population.hv_types, counts):
        q = result.quality.get(t.name)
        theta = ", ".join(f"{x:.2f}" + ("" if q is None or q.identified[i] else "?") for i, x in enumerate(t.theta))
        lines.append(f"  {t.name:<13} {n:>4} veh  v0 {t.v0_mps:5.2f} m/s  v* {t.vstar_mps:5.2f} m/s  theta {theta}")
    if any(not q.identified.all() for q in result.quality.values()):
        lines.append("  (? = not identified by the data; see irl.md)")
    lines.append(f"  names: {result.naming}")
    if len(result.stability_ari):
        lines.append(f"  cluster stability: bootstrap ARI mean {np.mean(result.stability_ari):.2f}")
    mix = ",".join(f"{t.name}={n / counts.sum():.2f}" for t, n in zip(result.population.hv_types, counts))
    lines.append(f"wrote {result.out_dir}; simulate with: python -m ncl_sumo --drivers "
                 f"{result.out_dir / 'driver_types.json'} --hv-mix {mix} --rop 0")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    settings = _settings(args)
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    if args.synthetic is not None:
        if args.synthetic < 2:
            raise UserError("--synthetic needs at least 2 vehicles")
        with tempfile.TemporaryDirectory() as tmp:
            df, _, _ = synthetic_tracks(args.synthetic, np.random.default_rng(args.seed))
            csv = write_interaction_csv(df, FsPath(tmp) / "synthetic_tracks.csv")
            result = calibrate([csv], args.out, args.map, settings, log)
            shutil.copy(csv, args.out / "synthetic_tracks.csv")
    else:
        if not args.tracks:
            raise UserError("give at least one trajectory CSV (or --synthetic N for a demo)")
        result = calibrate(args.tracks, args.out, args.map, settings, log)
    print(summary_text(result))
    return 0

"""Ablation: the 8-vehicle case (Fig. 7) with the CAVs' reward weights θ replaced.

    python tools/cav_theta_ablation.py --theta 8.2 1.72 0.0          # no safety term against the leader
    python tools/cav_theta_ablation.py --theta 8.2 1.72 5.7 --seeds 0 1 2

The CAV type's θ (efficiency, comfort, safety; `config.CAV`, the paper's normal-driver weights) enters
the lattice cost; its safety term, θ_safety · min(1/TTC, 1/τ) · τ against the leader over 1 s (SPEC §2),
keeps a follower's closing speed low behind a slower leader, where Batch's follower rule checks only the
gap. This runs NCL with the given θ and Batch (which does not use θ) on the same eight-vehicle routes,
each run in this process (``ncl_sumo.experiments.interaction8.run_with_routes``), and prints per seed
both total delays and the ratio NCL / Batch with its 95 % t interval over seeds. Run directories go to
``--out`` (a fresh temporary directory by default). Not a setting of the tool: θ is the paper's.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.config import CAV, DriverPopulation, DriverType, Method, RunConfig  # noqa: E402
from ncl_sumo.errors import UserError  # noqa: E402
from ncl_sumo.experiments.interaction8 import run_with_routes  # noqa: E402
from ncl_sumo.experiments.stats import ratio  # noqa: E402


def total_delay_s(method: Method, seed: int, population: DriverPopulation, out: Path) -> float:
    cfg = RunConfig(net_file=ROOT / "networks" / "xxjh.net.xml", out_dir=out / f"{method.value}_s{seed}",
                    method=method, rop=1.0, seed=seed, population=population, overwrite=True)
    _, metrics = run_with_routes(cfg, "interaction8")
    return float(metrics["total_delay_s"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--theta", type=float, nargs=3, required=True, metavar=("EFF", "COMFORT", "SAFETY"),
                    help="the CAVs' reward weights, each >= 0")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    ap.add_argument("--out", type=Path, default=None, help="run directories (default: a temporary directory)")
    args = ap.parse_args()
    if len(args.seeds) < 2:
        ap.error("--seeds: give at least two seeds (the interval needs them)")
    try:
        cav = DriverType("cav", CAV.v0_mps, CAV.vstar_mps, tuple(args.theta), CAV.color)
    except UserError as exc:
        print(f"cav_theta_ablation.py: --theta: {exc}", file=sys.stderr)
        return 2
    population = dataclasses.replace(DriverPopulation(), cav=cav)
    out = args.out or Path(tempfile.mkdtemp(prefix="cav_theta_"))
    ncl = pd.Series({s: total_delay_s(Method.NCL, s, population, out) for s in args.seeds})
    batch = pd.Series({s: total_delay_s(Method.BATCH, s, population, out) for s in args.seeds})
    print(f"CAV theta {tuple(args.theta)}; runs in {out}")
    print("| seed | NCL total delay [s] | Batch total delay [s] | NCL / Batch |")
    print("|---|---|---|---|")
    for s in args.seeds:
        print(f"| {s} | {ncl[s]:.2f} | {batch[s]:.2f} | {ncl[s] / batch[s]:.3f} |")
    # the estimate REPORT.md's F6 uses: the per-seed ratio, its mean and 95 % t interval
    print(f"NCL / Batch {ratio(ncl, batch).fmt(3)} (NCL {ncl.mean():.2f} s, Batch {batch.mean():.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

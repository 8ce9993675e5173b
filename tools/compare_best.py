"""A method against the best baseline at each point of an experiment, paired by seed.

    python tools/compare_best.py docs/results/case1                       # NCL vs the best of FCFS and Batch
    python tools/compare_best.py /tmp/exp/case1 --method cl --baselines fcfs batch --metric total_delay_s
    python tools/compare_best.py docs/results/nets_current --by net rop   # a net_sweep.py table

Reads the case directory's ``results.csv`` (``python -m ncl_sumo experiment``). Per point: every
method's mean of ``--metric`` with its 95 % interval over seeds, the best baseline (highest mean
speed, or lowest mean for a delay metric), and ``method − best`` per seed with its mean and 95 %
interval (Student t over the paired seeds: runs with the same seed see the same arrivals).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.experiments.stats import by_seed, mean_ci, paired  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case_dir", type=Path)
    ap.add_argument("--method", default="ncl")
    ap.add_argument("--baselines", nargs="+", default=["fcfs", "batch"])
    ap.add_argument("--metric", default="avg_travel_speed_mps")
    ap.add_argument("--by", nargs="+", default=["point"], help="the columns that name a point (default: point)")
    args = ap.parse_args()
    path = args.case_dir / "results.csv"
    try:
        table = pd.read_csv(path)
        missing = [c for c in (args.metric, *args.by) if c not in table.columns]
        if missing:
            raise KeyError(", ".join(missing))
        table["point"] = table[args.by].astype(str).agg(" ".join, axis=1)
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {path} is not an experiment table with {args.metric} ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    higher_is_better = "delay" not in args.metric
    methods = [args.method, *args.baselines]
    print(f"| point | {' | '.join(methods)} | best baseline | {args.method} − best (95 % CI, paired) |")
    print("|---|" + "---|" * (len(methods) + 2))
    points = list(dict.fromkeys(table["point"]))
    for point in points:
        est = {m: mean_ci(by_seed(table, args.metric, point=point, method=m)) for m in methods}
        base = [m for m in args.baselines if est[m].n]
        if not est[args.method].n or not base:
            continue
        best = (max if higher_is_better else min)(base, key=lambda m: est[m].mean)
        diff = paired(by_seed(table, args.metric, point=point, method=args.method),
                      by_seed(table, args.metric, point=point, method=best))
        cells = [f"{est[m].mean:.3f} [{est[m].lo:.3f}, {est[m].hi:.3f}]" if est[m].n else "-" for m in methods]
        print(f"| {point} | {' | '.join(cells)} | {best} | {diff.mean:+.3f} [{diff.lo:+.3f}, {diff.hi:+.3f}] |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

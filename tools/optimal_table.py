"""Distance to the optimum: each method's total delay over the minimum-delay bound of its own run.

    python tools/optimal_table.py docs/results                # every case directory found there
    python tools/optimal_table.py /tmp/exp --cases case1 interaction8

For every finished 100 % CAV run under ``DIR/<case>/runs/*`` (or ``DIR/runs/*``) the bound is
:func:`ncl_sumo.models.optimal.bound_from_run`: the optimum of the relaxed minimum-delay programme
over that run's completed trips (their recorded entry times and speeds), at the separation the
run's controllers kept (``metrics.json`` ``settings.separation_s``, else ``config.SEPARATION_S``).
A run's own ``metrics.json`` ``optimal_delay_s`` (written by runs of this build, the same function) is used when
present; else it is computed and cached beside the run as ``optimal_bound.json``. One Markdown row per (case, point, method):
runs, mean total delay, mean bound, and delay / bound with its mean and 95 % interval over seeds
(Student t). A ratio of 1.25 means the method lost 25 % more time than any schedule must.
A run with ``separation_relaxed`` events kept less than the separation somewhere, so its bound is
not a strict bound (the column counts such runs).
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.config import SEPARATION_S  # noqa: E402
from ncl_sumo.experiments.stats import mean_ci  # noqa: E402

CACHE = "optimal_bound.json"


def bound(run_dir: Path, metrics: dict) -> float:
    """The run's bound [s], computed once and cached in the run directory."""
    from ncl_sumo.models.optimal import bound_from_run

    sep = (metrics.get("settings") or {}).get("separation_s") or SEPARATION_S
    if metrics.get("optimal_delay_s") is not None:  # the run computed it itself (run.py, same function, rounded)
        return float(metrics["optimal_delay_s"])
    cache = run_dir / CACHE
    if cache.is_file():
        data = json.loads(cache.read_text())
        if data.get("separation_s") == sep:
            return float(data["optimal_delay_s"])
    value = bound_from_run(run_dir, separation_s=sep)
    cache.write_text(json.dumps({"optimal_delay_s": value, "separation_s": sep}) + "\n")
    return value


def runs_of(root: Path, cases: list[str] | None) -> dict[tuple[str, str, str], list[tuple[dict, Path]]]:
    """(case, point label, method) -> [(metrics, run directory)] of the finished 100 % CAV runs."""
    out: dict[tuple[str, str, str], list[tuple[dict, Path]]] = defaultdict(list)
    case_dirs = [root] if (root / "runs").is_dir() else [p for p in sorted(root.iterdir()) if (p / "runs").is_dir()]
    for d in case_dirs:
        if cases and d.name not in cases:
            continue
        for mfile in sorted((d / "runs").glob("*/metrics.json")):
            m = json.loads(mfile.read_text())
            if m.get("rop") != 1:
                continue
            point = mfile.parent.name.split("__")[0]
            out[(d.name, point, m["method"])].append((m, mfile.parent))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiment_dir", type=Path)
    ap.add_argument("--cases", nargs="+", default=None)
    args = ap.parse_args()
    if not args.experiment_dir.is_dir():
        print(f"error: {args.experiment_dir} is not a directory; pass the --out of 'python -m ncl_sumo experiment'",
              file=sys.stderr)
        return 2
    try:
        groups = runs_of(args.experiment_dir, args.cases)
        rows = []
        for key in sorted(groups):
            delays, bounds, ratios, relaxed = [], [], [], 0
            for m, d in groups[key]:
                b = bound(d, m)
                delays.append(m["total_delay_s"])
                bounds.append(b)
                ratios.append(m["total_delay_s"] / b if b > 0 else float("nan"))
                relaxed += bool(m.get("events", {}).get("separation_relaxed"))
            est = mean_ci([r for r in ratios if r == r])
            rows.append(f"| {' | '.join(key)} | {len(delays)} | {sum(delays) / len(delays):.1f} | "
                        f"{sum(bounds) / len(bounds):.1f} | {est.mean:.2f} [{est.lo:.2f}, {est.hi:.2f}] | {relaxed} |")
    except (OSError, ValueError, KeyError) as e:
        print(f"error: a run under {args.experiment_dir} is unreadable ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    if not rows:
        print(f"error: no finished 100 % CAV runs under {args.experiment_dir}", file=sys.stderr)
        return 2
    print("| case | point | method | runs | total delay [s] | bound [s] | delay / bound (95 % CI) | "
          "runs with separation_relaxed |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())

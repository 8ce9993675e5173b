"""Distance to the optimum: each method's total delay over the minimum-delay bound of its own run.

    python tools/optimal_table.py docs/results                # every case directory found there
    python tools/optimal_table.py /tmp/exp --cases case1 interaction8

For every 100 % CAV run of ``DIR/<case>/results.csv`` (or, without one, every finished run under
``DIR/<case>/runs/*``; ``DIR`` itself may be a case directory) the bound is
:func:`ncl_sumo.models.optimal.bound_from_run`: the optimum of the relaxed minimum-delay programme
over that run's completed trips (their recorded entry times and speeds), at the separation the
run's controllers kept (``metrics.json`` ``settings.separation_s``, else ``config.SEPARATION_S``).
A run's own ``metrics.json`` ``optimal_delay_s`` (written by runs of this build, the same function) is used when
present; else it is computed and cached beside the run as ``optimal_bound.json``. One Markdown row per (case, point, method):
runs, mean total delay, mean bound, and delay / bound with its mean and 95 % interval over seeds
(Student t) — the table of REPORT.md's "Distance to the optimum" section, by the same function
(:func:`ncl_sumo.experiments.report.optimum_table`); this tool adds the bound for runs made before
metrics.json carried it. A ratio of 1.25 means the method lost 25 % more time than any schedule must.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from ncl_sumo.config import SEPARATION_S  # noqa: E402
from ncl_sumo.experiments import results  # noqa: E402
from ncl_sumo.experiments.report import optimum_table  # noqa: E402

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


def _from_runs(d: Path) -> pd.DataFrame:
    """A results-like table of the finished 100 % CAV runs under ``d/runs`` (no results.csv)."""
    rows = []
    for mfile in sorted((d / "runs").glob("*/metrics.json")):
        m = json.loads(mfile.read_text())
        if m.get("rop") != 1:
            continue
        rows.append({"point": mfile.parent.name.split("__")[0], "role": m["method"], "method": m["method"],
                     "rop": 1.0, "seed": m.get("seed"), "total_delay_s": m["total_delay_s"],
                     "optimal_delay_s": bound(mfile.parent, m),
                     "event_separation_relaxed": (m.get("events") or {}).get("separation_relaxed", 0)})
    return pd.DataFrame(rows)


def _from_results(d: Path) -> pd.DataFrame:
    """The case's results.csv; a missing ``optimal_delay_s`` computed from the run directory if it is there."""
    t = results.load(d / results.TABLE_NAME)
    if "optimal_delay_s" not in t.columns:
        t["optimal_delay_s"] = float("nan")
    for k in t.index[t["optimal_delay_s"].isna() & (pd.to_numeric(t["rop"], errors="coerce") == 1.0)]:
        run_dir = d / str(t.at[k, "run_dir"])
        if (run_dir / "metrics.json").is_file():
            t.at[k, "optimal_delay_s"] = bound(run_dir, json.loads((run_dir / "metrics.json").read_text()))
    return t


def table_of(root: Path, cases: list[str] | None) -> dict[str, pd.DataFrame]:
    """case -> its runs in the columns of results.csv that :func:`ncl_sumo.experiments.report.optimum_table`
    reads, from results.csv where there is one, else from the run directories."""
    def is_case(p: Path) -> bool:
        return (p / results.TABLE_NAME).is_file() or (p / "runs").is_dir()

    case_dirs = [root] if is_case(root) else [p for p in sorted(root.iterdir()) if p.is_dir() and is_case(p)]
    out = {}
    for d in case_dirs:
        if cases and d.name not in cases:
            continue
        t = _from_results(d) if (d / results.TABLE_NAME).is_file() else _from_runs(d)
        if not t.empty:  # sorted by point and method, as this tool always printed them
            out[d.name] = t.sort_values(["point", "method"], kind="stable")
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
        lines = optimum_table(table_of(args.experiment_dir, args.cases))
    except (OSError, ValueError, KeyError) as e:
        print(f"error: a run under {args.experiment_dir} is unreadable ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    if not lines:
        print(f"error: no finished 100 % CAV runs under {args.experiment_dir}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

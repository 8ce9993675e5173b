"""Which CAVs come to a stop, by how long they were delayed: from a finished experiment directory.

    python tools/stops_by_delay.py docs_or_out/ --case case1 --volume 300
    python tools/stops_by_delay.py OUT --case case1 --volume 300 --methods ncl batch

Per method (CAVs of every run of the point, pooled over seeds): the CAVs that completed the study
area, binned by their delay (time spent − path length / v*, SPEC §7), and per bin how many came to
a stop (slower than ``tools/safety_table.STOP_MPS`` at some frame) and their mean number of level
changes (the NCL/CL game's ``level_k`` column changing from one frame to the next; 0 for methods
that assign no level). A method that stops only its long-delayed cars is spending waits it could
have spread over the approach; one that stops cars with short delays is braking for allocations
that changed.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from safety_table import STOP_MPS  # noqa: E402

from ncl_sumo.metrics.efficiency import completed_trips  # noqa: E402

BINS_S = (-1e9, 2.0, 5.0, 10.0, 20.0, 1e9)


def run_table(run_dir: Path) -> pd.DataFrame:
    """One row per CAV that completed the study area: delay [s] (``completed_trips``, the
    metrics' own), stopped, level changes."""
    veh = pd.read_csv(run_dir / "vehicles.csv")  # one row per (vehicle, stream)
    cavs = set(veh.loc[veh["is_cav"].astype(bool), "veh_id"].astype(str))
    trips = completed_trips(veh)
    trips = trips[trips["veh_id"].isin(cavs)].set_index("veh_id")
    traj = pd.read_csv(run_dir / "trajectories.csv", usecols=["veh_id", "speed_mps", "level_k"])
    traj = traj[traj["veh_id"].astype(str).isin(trips.index)]
    slowest = traj.groupby("veh_id")["speed_mps"].min()
    levels = traj[traj["level_k"] >= 0].groupby("veh_id")["level_k"]
    changes = levels.apply(lambda k: int((k.diff().fillna(0) != 0).sum()))
    return pd.DataFrame({
        "delay_s": trips["delay_s"],
        "stopped": slowest.reindex(trips.index) < STOP_MPS,
        "level_changes": changes.reindex(trips.index).fillna(0),
    })


def table(experiment_dir: Path, case: str, volume: float, methods: list[str] | None) -> str:
    """The Markdown table of one experiment point."""
    runs: dict[str, list[pd.DataFrame]] = {}
    for mfile in sorted((experiment_dir / case / "runs").glob("*/metrics.json")):
        m = json.loads(mfile.read_text())
        if m["volume_veh_h"] != volume or (methods and m["method"] not in methods) or m["rop"] == 0:
            continue
        runs.setdefault(m["method"], []).append(run_table(mfile.parent))
    if not runs:
        raise ValueError(f"no run of {case} at {volume:g} veh/h under {experiment_dir}")
    labels = ["≤ 2 s", "2–5 s", "5–10 s", "10–20 s", "> 20 s"]
    out = ["| method | runs | " + " | ".join(f"delay {b}: CAVs, stopped, level changes" for b in labels) + " |",
           "|---|---|" + "---|" * len(labels)]
    for method in sorted(runs):
        x = pd.concat(runs[method])
        cut = pd.cut(x["delay_s"], list(BINS_S), labels=labels)
        cells = []
        for b in labels:
            g = x[cut == b]
            cells.append(f"{len(g)}, {int(g['stopped'].sum())}, {g['level_changes'].mean():.1f}" if len(g) else "0, 0, -")
        out.append(f"| {method} | {len(runs[method])} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiment_dir", type=Path)
    ap.add_argument("--case", default="case1")
    ap.add_argument("--volume", type=float, default=300.0, help="veh/h per incoming lane of the point")
    ap.add_argument("--methods", nargs="+", default=None)
    args = ap.parse_args()
    if not (args.experiment_dir / args.case / "runs").is_dir():
        print(f"error: {args.experiment_dir / args.case / 'runs'} is not a directory; pass the --out of "
              f"'python -m ncl_sumo experiment' (its runs are not kept in docs/results)", file=sys.stderr)
        return 2
    try:
        print(table(args.experiment_dir, args.case, args.volume, args.methods))
    except (OSError, ValueError, KeyError) as e:  # JSON and pandas parser errors are ValueErrors
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

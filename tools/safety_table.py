"""Safety and liveness per experiment point, from a finished ``python -m ncl_sumo experiment`` directory.

    python tools/safety_table.py runs/experiments                  # every case found there
    python tools/safety_table.py /work/expall3 --cases case1 case2 --methods ncl

One Markdown row per (case, method, ROP, volume, HV mix): runs, collisions (footprint overlaps,
ours / SUMO's), of ours those involving a CAV, deadlocks (of them gridlocks), fallbacks, the
smallest PET and the smallest CAV–CAV PET (both vehicles CAVs) with how many CAV–CAV PETs fall
below 1.31 s (the paper's "slight" threshold), and the share of CAVs that came to a stop (speed
below 0.5 m/s at some frame in the study area). Everything is read from each run's
``metrics.json``, ``vehicles.csv`` and ``trajectories.csv``; nothing is recomputed from SUMO.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.metrics.pet import PET_CLASS_BOUNDS_S  # noqa: E402

SLIGHT_S = PET_CLASS_BOUNDS_S[1]  # Qi et al.'s general/slight boundary, 1.31 s (SPEC §7)


def cav_ids(run_dir: Path) -> set[str]:
    """Ids of the run's CAVs (``vehicles.csv``)."""
    import pandas as pd
    veh = pd.read_csv(run_dir / "vehicles.csv")
    return set(veh.loc[veh["is_cav"].astype(bool), "veh_id"].astype(str))


def cav_cav_pets(run_dir: Path, cavs: set[str]) -> list[float]:
    """PETs of the run's conflict pairs in which both vehicles are CAVs (recomputed with the
    project's PET code from the run's own trajectory table and scenario)."""
    import pandas as pd

    from ncl_sumo.metrics.pet import pet_pairs
    from ncl_sumo.scenario import load_scenario

    scenario, _ = load_scenario(run_dir / "net.net.xml")
    conflicts = [c for j in scenario.junctions for c in j.conflicts]
    pairs = pet_pairs(pd.read_csv(run_dir / "trajectories.csv"), pd.read_csv(run_dir / "vehicles.csv"), conflicts)
    if pairs.empty:
        return []
    both = pairs["first_id"].astype(str).isin(cavs) & pairs["second_id"].astype(str).isin(cavs)
    return [float(x) for x in pairs.loc[both, "pet_s"]]


STOP_MPS = 0.5  # "comes to a stop": slower than this at some frame (the NCL game's waiting speed)


def cavs_that_stopped(run_dir: Path, cavs: set[str]) -> tuple[int, int]:
    """(CAVs slower than STOP_MPS at some recorded frame, CAVs recorded) of one run."""
    import pandas as pd
    traj = pd.read_csv(run_dir / "trajectories.csv", usecols=["veh_id", "speed_mps"])
    traj = traj[traj["veh_id"].astype(str).isin(cavs)]
    slowest = traj.groupby("veh_id")["speed_mps"].min()
    return int((slowest < STOP_MPS).sum()), int(slowest.size)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("experiment_dir", type=Path)
    ap.add_argument("--cases", nargs="+", default=None)
    ap.add_argument("--methods", nargs="+", default=None)
    args = ap.parse_args()
    if not args.experiment_dir.is_dir():
        print(f"error: {args.experiment_dir} is not a directory; pass the --out of 'python -m ncl_sumo experiment'",
              file=sys.stderr)
        return 2
    try:
        rows = points(args.experiment_dir, args.cases, args.methods)
        table = [row(key, rows[key]) for key in sorted(rows)]
    except (OSError, ValueError, KeyError) as e:  # JSON and pandas parser errors are ValueErrors
        print(f"error: a run under {args.experiment_dir} is unreadable ({type(e).__name__}: {e}); "
              "rerun that experiment point", file=sys.stderr)
        return 2
    if not rows:
        print(f"error: no finished runs under {args.experiment_dir}", file=sys.stderr)
        return 2
    print("| case | method | ROP | veh/h/lane | HV mix | runs | collisions (ours / SUMO) | of ours with a CAV | "
          "deadlocks (gridlocks) | fallbacks | min PET [s] | min CAV–CAV PET [s] | CAV–CAV PETs < 1.31 s | "
          "CAVs that stopped |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(table))
    return 0


def points(experiment_dir: Path, cases: list[str] | None, methods: list[str] | None) -> dict[tuple, list[tuple[dict, Path]]]:
    """(case, method, ROP, volume, HV mix) -> [(metrics, run directory)] of the finished runs."""
    rows: dict[tuple, list[tuple[dict, Path]]] = defaultdict(list)
    for case in cases or sorted(p.name for p in experiment_dir.iterdir() if (p / "runs").is_dir()):
        for mfile in sorted((experiment_dir / case / "runs").glob("*/metrics.json")):
            m = json.loads(mfile.read_text())
            if methods and m["method"] not in methods:
                continue
            mix = ",".join(f"{k}={v:g}" for k, v in sorted(m["hv_mix"].items())) if m["rop"] < 1 else "-"
            rows[(case, m["method"], m["rop"], m["volume_veh_h"], mix)].append((m, mfile.parent))
    return rows


def row(key: tuple, runs: list[tuple[dict, Path]]) -> str:
    """The Markdown row of one experiment point."""
    with_cav = stopped = recorded = 0
    cc: list[float] = []
    for m, d in runs:
        if m["rop"] == 0:
            continue
        cavs = cav_ids(d)
        with_cav += sum(1 for a, b, _ in m["collision_pairs"] if a in cavs or b in cavs)
        cc += cav_cav_pets(d, cavs)
        n_stop, n_cav = cavs_that_stopped(d, cavs)
        stopped, recorded = stopped + n_stop, recorded + n_cav
    pets = [m["min_pet_s"] for m, _ in runs if m.get("min_pet_s") is not None]
    case, method, rop, vol, mix = key
    return (f"| {case} | {method} | {rop:g} | {vol:g} | {mix} | {len(runs)} | "
            f"{sum(m['collisions'] for m, _ in runs)} / {sum(m['sumo_collisions'] for m, _ in runs)} | {with_cav} | "
            f"{sum(m['deadlocks'] for m, _ in runs)} ({sum(m.get('gridlocks', 0) for m, _ in runs)}) | "
            f"{sum(m['fallbacks'] for m, _ in runs)} | {(f'{min(pets):.2f}' if pets else '-')} | "
            f"{(f'{min(cc):.2f}' if cc else '-')} | {sum(p < SLIGHT_S for p in cc)} of {len(cc)} | "
            f"{(f'{stopped / recorded:.1%}' if recorded else '-')} |")


if __name__ == "__main__":
    sys.exit(main())

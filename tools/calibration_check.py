"""Closed-loop calibration check: simulate the three HV types, export, calibrate, compare with the truth.

    python tools/calibration_check.py --out /tmp/calcheck                     # seeds 1, 2; 180 s at 400 veh/h
    python tools/calibration_check.py --out /tmp/calcheck --seeds 1 --duration 120

For every seed: one all-HV run of the HV game (ROP 0, equal shares of aggressive, normal,
conservative) on networks/xxjh.net.xml, exported with ``export-tracks`` and calibrated on its
own: ARI against the simulated types, v* and θ_safety orderings, θ against the truth with its
interval. With two or more seeds it also calibrates the first two runs together ("doubling the
data": the same intersection, twice the vehicles) and prints how far each weight moved against
the one-run interval. At the end, the coverage over the seeds' own calibrations: how many of the
weights flagged identified have the truth inside their 95 % interval (all weights, and per
weight), and which miss. Runs already in --out are reused. Prints a report; exit 0.

    python tools/calibration_check.py --out /tmp/calcov --seeds $(seq 1 20)   # the coverage study
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.calibration.pipeline import calibrate  # noqa: E402
from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS, compare, doubling, export_runs, simulate  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    p.add_argument("--duration", type=float, default=180.0)
    p.add_argument("--volume", type=float, default=400.0)
    args = p.parse_args(argv)
    settings = RECOVERY_SETTINGS  # k = 3 (the truth has three types), a decision point every frame, lane keeping
    runs = []
    for s in args.seeds:
        rd = args.out / f"run_s{s}"
        if not (rd / "metrics.json").is_file():
            print(f"simulating seed {s} ({args.duration:g} s at {args.volume:g} veh/h/lane) ...", flush=True)
            simulate(args.net, rd, seed=s, duration_s=args.duration, volume_veh_h=args.volume)
        runs.append(rd)
    results = {}
    for s, rd in zip(args.seeds, runs):
        files, truth = export_runs([rd], args.out / f"tracks_s{s}")
        res = calibrate(files, args.out / f"calib_s{s}", settings=settings)
        results[s] = (res, truth)
        print(f"\n== seed {s}: {res.n_tracks} tracks, {len(res.clusters.track_ids)} clustered vehicles, "
              f"{res.n_events} events; names: {res.naming}")
        print(compare(res, truth).text())
    if len(runs) >= 2:
        files, truth2 = export_runs(runs[:2], args.out / "tracks_both")
        both = calibrate(files, args.out / "calib_both", settings=settings)
        print(f"\n== seeds {args.seeds[0]} + {args.seeds[1]} together: {both.n_tracks} tracks, "
              f"{len(both.clusters.track_ids)} clustered vehicles")
        print(compare(both, truth2).text())
        res1, truth1 = results[args.seeds[0]]
        table = doubling(res1, both, truth1, truth2)
        print(f"\n== doubling the data (seed {args.seeds[0]} alone vs seeds {args.seeds[0]} + {args.seeds[1]}):")
        print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
        ident = table[table["identified_both"]]
        print(f"identified in both: {len(ident)} weights; moved by more than the one-run interval half-width: "
              f"{int((~ident['within_interval']).sum())}")
    print(coverage_report({s: compare(res, truth) for s, (res, truth) in results.items()}))
    return 0


def coverage_report(recoveries: dict) -> str:
    """The coverage of the identified weights' intervals over the seeds' recoveries {seed: Recovery}."""
    import pandas as pd
    table = pd.concat([r.weights.assign(seed=s) for s, r in recoveries.items()], ignore_index=True)
    ident = table[table["identified"]]
    lines = [f"\n== coverage over {len(recoveries)} seed(s): {int(ident['inside'].sum())} of {len(ident)} identified "
             f"weights have the truth inside their 95 % interval ({ident['inside'].mean():.1%}); "
             f"{int((~table['identified']).sum())} of {len(table)} flagged not identified"]
    for w, g in ident.groupby("weight"):
        err = g["estimate"] - g["truth"]
        lines.append(f"  {w:<10} {int(g['inside'].sum())}/{len(g)} inside; estimate − truth: mean {err.mean():+.1f}, "
                     f"sd {err.std():.1f}; mean half-width {(0.5 * (g['hi'] - g['lo'])).mean():.1f}")
    for (w, t), g in table.groupby(["weight", "true_type"]):
        lines.append(f"  {w:<10} {t:<12} estimates: mean {g['estimate'].mean():.1f} (truth {g['truth'].iloc[0]:.1f}), "
                     f"sd {g['estimate'].std():.1f}, identified {int(g['identified'].sum())}/{len(g)}")
    miss = ident[~ident["inside"]]
    lines += [f"  miss: seed {r.seed} {r.true_type} {r.weight}: truth {r.truth:.1f}, {r.estimate:.1f} [{r.lo:.1f}, {r.hi:.1f}]"
              for r in miss.itertuples()]
    order = [(s, r.vstar_order, r.safety_order, r.safety_resolved, r.ari) for s, r in recoveries.items()]
    lines.append(f"  ARI ≥ 0.8 in {sum(o[4] >= 0.8 for o in order)}/{len(order)} seeds; v* order recovered in "
                 f"{sum(o[1] for o in order)}; θ_safety order (estimates) in {sum(o[2] for o in order)}, resolved by the "
                 f"intervals in {sum(o[3] for o in order)}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

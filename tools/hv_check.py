"""All-HV safety check of the human-driver model (issue: 120 s all-HV runs at 300 veh/h).

    python tools/hv_check.py                          # 4 mixes × seeds 0-4, ours and SUMO's drivers
    python tools/hv_check.py --volume 200 --seeds 0 1 --mixes conservative=1 --no-sumo

For each driver mix it runs every seed with every vehicle an HV driven by the non-cooperative
game (``--method ncl --rop 0``), and — unless ``--no-sumo`` — the same demand driven by SUMO's
own junction model (``--method sumo``), the reference for what the demand does to a junction.
It prints one Markdown row per (mix, driver model): deadlocks per seed, of them gridlocks
(nobody left the junction during the wait; the rest are queue heads of a junction that was
serving others), collisions (ours / SUMO's), the mean travel speed, and the demand (vehicles
generated) against the vehicles that crossed the junction, per minute: a junction that crosses
fewer than it is offered is oversaturated, and its queue heads wait ever longer. Runs go to ``--out``
(default: a temporary directory), two at a time in separate processes.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.cli_args import add_set_option  # noqa: E402
from ncl_sumo.config import Method, RunConfig, parse_hv_mix  # noqa: E402
from ncl_sumo.experiments.pool import ProcessPerCall  # noqa: E402

MIXES = {"normal": "normal=1", "aggressive": "aggressive=1", "conservative": "conservative=1",
         "xxjh": "aggressive=0.13,normal=0.41,conservative=0.46"}
KEYS = ("deadlocks", "gridlocks", "collisions", "sumo_collisions", "avg_travel_speed_mps", "vehicles_departed")


def one(cfg: RunConfig) -> dict:
    """One run's metrics, plus how many vehicles crossed the junction (its rear past the exit)."""
    import pandas as pd

    from ncl_sumo.metrics.safety import junction_exits, junction_spans_of
    from ncl_sumo.run import run
    from ncl_sumo.scenario import load_scenario
    run_dir, m = run(cfg)
    spans = junction_spans_of(load_scenario(cfg.net_file)[0])
    exits = junction_exits(pd.read_csv(run_dir / "trajectories.csv"), pd.read_csv(run_dir / "vehicles.csv"), spans)
    return {**{k: m.get(k) for k in KEYS}, "served": sum(len(t) for t in exits.values()),
            "generated": m.get("vehicles_generated")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    ap.add_argument("--volume", type=float, default=300.0, help="veh/h per incoming lane")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--mixes", nargs="+", default=list(MIXES), help="names of MIXES or NAME=SHARE,... mixes")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--no-sumo", action="store_true", help="skip the runs with SUMO's own drivers")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    add_set_option(ap)  # every run of our game (e.g. hv.right_of_way.move_on_penalty=0)
    args = ap.parse_args()
    from ncl_sumo.errors import UserError
    from ncl_sumo.settings import parse_settings
    try:
        settings = parse_settings(args.settings)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path(tempfile.mkdtemp(prefix="hv_check_"))
    methods = [Method.NCL] + ([] if args.no_sumo else [Method.SUMO])
    jobs = {}
    with ProcessPerCall(args.workers) as pool:
        for name in args.mixes:
            mix = parse_hv_mix(MIXES.get(name, name))
            for method in methods:
                for seed in args.seeds:
                    cfg = RunConfig(net_file=args.net, out_dir=out / f"{name}__{method.value}__s{seed}", method=method,
                                    rop=0.0, volume_veh_h=args.volume, hv_mix=mix, seed=seed,
                                    duration_s=args.duration, settings=settings)
                    jobs[(name, method, seed)] = pool.submit(one, cfg)
        res = {k: f.result() for k, f in jobs.items()}
    print(f"All HV, {args.volume:g} veh/h per lane, {args.duration:g} s, seeds {' '.join(map(str, args.seeds))}, "
          f"{args.net.name}{''.join(f' --set {x}' for x in args.settings)} (runs in {out})\n")
    per_min = 60.0 / args.duration
    print("| mix | drivers | deadlocks per seed | total | of them gridlocks | collisions (ours / SUMO) | speed [m/s] "
          "| demand / crossed [veh/min] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.mixes:
        for method in methods:
            rs = [res[(name, method, s)] for s in args.seeds]
            dl = [r["deadlocks"] for r in rs]
            speeds = [r["avg_travel_speed_mps"] for r in rs if r["avg_travel_speed_mps"] is not None]
            who = "HV game" if method is Method.NCL else "SUMO's own"
            print(f"| {name} | {who} | {' / '.join(map(str, dl))} | {sum(dl)} | {sum(r['gridlocks'] for r in rs)} | "
                  f"{sum(r['collisions'] for r in rs)} / {sum(r['sumo_collisions'] for r in rs)} | "
                  f"{sum(speeds) / max(len(speeds), 1):.2f} | "
                  f"{per_min * sum(r['generated'] for r in rs) / len(rs):.1f} / "
                  f"{per_min * sum(r['served'] for r in rs) / len(rs):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

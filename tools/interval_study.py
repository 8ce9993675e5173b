"""Capture each recovery seed's per-type decision points, so interval methods can be compared offline.

    python tools/interval_study.py --out DIR --seeds $(seq 1 20)               # DIR/capture_s<seed>.pkl
    python tools/interval_study.py --out DIR --seeds 1 2 3 --perturb 8         # + the others' θ perturbed

Simulates (or reuses, as tools/calibration_check.py does: the same DIR/run_s<seed>) and calibrates each
seed with RECOVERY_SETTINGS, and pickles, per cluster: its true type (majority), θ, the (P, M, 3)
decision points and their vehicles, and the interval the calibration reported. With ``--perturb K``,
the game view's features are rebuilt K times with every vehicle's θ (the predictions of the players)
drawn from N(θ̂, (half-width / 1.96)²) of its cluster's interval, and each cluster refitted: the spread
of those refits is variance that no resampling of one type's vehicles sees (game_view.py's three fits).
"""
from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path
from unittest import mock

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ncl_sumo.calibration import pipeline  # noqa: E402
from ncl_sumo.calibration.demonstrations import GameDemos  # noqa: E402
from ncl_sumo.calibration.irl import fit_theta  # noqa: E402
from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS, compare, export_runs, simulate  # noqa: E402


def capture(runs: list[Path], out: Path, tag: str, perturb: int) -> dict:
    seen: dict = {}
    orig_demos, orig_fit = GameDemos.demos, pipeline._fit_clusters

    def spy_demos(self, theta_of):
        seen.update(game=self, theta_of=theta_of)
        return orig_demos(self, theta_of)

    def spy_fit(result, demos, demo_ids, settings):
        seen.update(demos=demos, demo_ids=demo_ids)
        return orig_fit(result, demos, demo_ids, settings)
    files, truth = export_runs(runs, out / f"tracks_{tag}")
    with mock.patch.object(GameDemos, "demos", spy_demos), mock.patch.object(pipeline, "_fit_clusters", spy_fit):
        res = pipeline.calibrate(files, out / f"calib_{tag}", settings=RECOVERY_SETTINGS)
    rec = compare(res, truth)
    cl, demos, ids = res.clusters, seen["demos"], seen["demo_ids"]
    clusters = []
    for c, name in enumerate(cl.names):
        rows = np.isin(ids, cl.members(c))
        d, q = demos.subset(rows), res.quality[name]
        clusters.append(dict(name=name, true_type=rec.match.get(name, ""), theta=res.irl[name].theta,
                             features=d.features, expert=d.expert, valid=d.valid, count=d.count,
                             vehicle_of=ids[rows], lo=q.interval_lo, hi=q.interval_hi, se=q.se_observed,
                             identified=q.identified, why=q.why))
    data = dict(tag=tag, clusters=clusters, perturbed=[])
    rng = np.random.default_rng(12345)
    game, base = seen["game"], seen["theta_of"]
    track_cluster = dict(zip(cl.track_ids, (cl.names[lab] for lab in cl.labels)))
    for _ in range(perturb):
        draw = {}
        for name in cl.names:
            q = res.quality[name]
            sd = 0.5 * (q.interval_hi - q.interval_lo) / 1.96
            draw[name] = np.maximum(res.irl[name].theta + rng.normal(0.0, 1.0, 3) * np.where(np.isfinite(sd), sd, 0.0), 0.0)
        theta_of = {t: draw.get(track_cluster.get(t, ""), th) for t, th in base.items()}
        dm, di, _ = orig_demos(game, theta_of)
        refit = {}
        for c, name in enumerate(cl.names):
            rows = np.isin(di, cl.members(c))
            refit[name] = fit_theta(dm.subset(rows), RECOVERY_SETTINGS.l2, "lbfgs").theta
        data["perturbed"].append(refit)
    with open(out / f"capture_{tag}.pkl", "wb") as fh:
        pickle.dump(data, fh)
    return data


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    p.add_argument("--seeds", type=int, nargs="+", default=[1])
    p.add_argument("--duration", type=float, default=180.0)
    p.add_argument("--perturb", type=int, default=0)
    p.add_argument("--together", action="store_true", help="calibrate the seeds' runs as one data set")
    args = p.parse_args(argv)
    runs = []
    for s in args.seeds:
        rd = args.out / f"run_s{s}"
        if not (rd / "metrics.json").is_file():
            simulate(args.net, rd, seed=s, duration_s=args.duration, volume_veh_h=400.0)
        runs.append(rd)
    groups = ([("_".join(f"s{s}" for s in args.seeds), runs)] if args.together
              else [(f"s{s}", [r]) for s, r in zip(args.seeds, runs)])
    for tag, rs in groups:
        if (args.out / f"capture_{tag}.pkl").is_file() and not args.perturb:
            continue
        capture(rs, args.out, tag, args.perturb)
        print(f"captured {tag}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

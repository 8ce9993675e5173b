"""Capture each recovery seed's per-type decision points, so interval methods can be compared offline.

    python tools/interval_study.py --out DIR --seeds $(seq 1 20)               # DIR/capture_s<seed>.pkl
    python tools/interval_study.py --out DIR --seeds 1 2 3 --perturb 8         # + the others' θ perturbed
    python tools/interval_study.py --out DIR --seeds $(seq 1 20) --report       # coverage per interval method

Simulates (or reuses, as tools/calibration_check.py does: the same DIR/run_s<seed>) and calibrates each
seed with RECOVERY_SETTINGS, and pickles, per cluster: its true type (majority), θ, the (P, M, 3)
decision points and their vehicles, and the interval the calibration reported. With ``--perturb K``,
the game view's features are rebuilt K times with every vehicle's θ (the predictions of the players)
drawn from N(θ̂, (half-width / 1.96)²) of its cluster's interval (identified weights; the others
stay at θ̂), and each cluster refitted: the spread
of those refits is variance that no resampling of one type's vehicles sees (game_view.py's three fits).

``--report`` (no calibration): from the captures, per interval method, how many identified weights
have the truth inside (all, per weight, efficiency and safety per type), how many efficiency and
safety weights are then not identified, and the mean half-widths. Methods: the interval the
calibration reported ("reported"; what the capture's calibration computed), θ ± 1.96 se of the
observed information, of the sandwich by vehicle (irl.cluster_robust_se) with z or t(G − 1), of the
leave-one-vehicle-out jackknife with t(G − 1), and "reported ∪ sandwich t": the reported interval
widened to the sandwich's (what irl.bootstrap_interval does since it takes ``se_cluster``; on captures
made before that, the new interval). The identification is redone per method as irl.assess does.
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
from ncl_sumo.calibration.irl import (  # noqa: E402
    MAX_REL_HALF_WIDTH,
    Demonstrations,
    cluster_robust_se,
    feature_scale,
    fit_theta,
)
from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS, compare, export_runs, simulate, true_theta  # noqa: E402

WEIGHTS = ("efficiency", "comfort", "safety")


def _times(seen: dict, ids: np.ndarray, rows: np.ndarray) -> np.ndarray | None:
    """The decision time of each of a cluster's points: the final demos' points, in the last pass's order."""
    t = [k[1] for k in sorted(seen["times"], key=seen["times"].get)]
    return np.asarray(t, float)[rows] if len(t) == len(ids) else None


def capture(runs: list[Path], out: Path, tag: str, perturb: int) -> dict:
    seen: dict = {}
    orig_demos, orig_fit = GameDemos.demos, pipeline._fit_clusters

    def spy_demos(self, theta_of):
        out = orig_demos(self, theta_of)
        seen.update(game=self, theta_of=theta_of, times=dict(zip(zip(out[1], out[2]), range(len(out[1])))))
        return out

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
                             vehicle_of=ids[rows], time_s=_times(seen, ids, rows), lo=q.interval_lo, hi=q.interval_hi,
                             se=q.se_observed,
                             identified=q.identified, why=q.why))
    data = dict(tag=tag, clusters=clusters, perturbed=[])
    rng = np.random.default_rng(12345)
    game, base = seen["game"], seen["theta_of"]
    track_cluster = dict(zip(cl.track_ids, (cl.names[lab] for lab in cl.labels)))
    for _ in range(perturb):
        draw = {}
        for name in cl.names:
            q = res.quality[name]
            # the interval's own sd; a weight not identified stays put (its interval, e.g. [0, 415], is no sd)
            sd = np.where(q.identified, 0.5 * (q.interval_hi - q.interval_lo) / 1.96, 0.0)
            draw[name] = np.maximum(res.irl[name].theta + rng.normal(0.0, 1.0, 3) * sd, 0.0)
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


def jackknife_se(theta: np.ndarray, demos: Demonstrations, vehicle_of: np.ndarray) -> np.ndarray:
    """(3,) leave-one-vehicle-out jackknife se, √((G − 1)/G Σ_g (θ₋g − θ̄)²), refits from θ at the full data's scale."""
    scale, vehicles = feature_scale(demos), np.unique(vehicle_of)
    g = len(vehicles)
    if g < 2:
        return np.full(3, np.inf)
    loo = np.array([fit_theta(demos.subset(vehicle_of != v), RECOVERY_SETTINGS.l2, "lbfgs", theta0=theta,
                              scale=scale).theta for v in vehicles])
    return np.sqrt((g - 1) / g * ((loo - loo.mean(axis=0)) ** 2).sum(axis=0))


def _methods(c: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(lo, hi) of every interval method for one captured cluster."""
    from scipy.stats import t as student_t
    th, veh = c["theta"], c["vehicle_of"]
    d = Demonstrations(c["features"], c["expert"], c["valid"], c["count"])
    g = len(np.unique(veh))
    t_crit = student_t.ppf(0.975, g - 1) if g >= 2 else np.inf
    cr, jk = cluster_robust_se(th, d, veh, RECOVERY_SETTINGS.l2), jackknife_se(th, d, veh)
    sym = lambda half: (th - half, th + half)  # noqa: E731
    lo_cr, hi_cr = sym(t_crit * cr)
    return {"reported": (c["lo"], c["hi"]), "observed z": sym(1.96 * c["se"]), "sandwich z": sym(1.96 * cr),
            "sandwich t": (lo_cr, hi_cr), "jackknife t": sym(t_crit * jk),
            "reported ∪ sandwich t": (np.minimum(c["lo"], lo_cr), np.maximum(c["hi"], hi_cr))}


def report(out: Path, seeds: list[int]) -> str:
    import pandas as pd
    truth_of, rows = true_theta(), []
    for s in seeds:
        with open(out / f"capture_s{s}.pkl", "rb") as fh:
            data = pickle.load(fh)
        for c in (c for c in data["clusters"] if c["true_type"]):
            for m, (lo, hi) in _methods(c).items():
                for i, w in enumerate(WEIGHTS):
                    lo_i, hi_i, th, why = max(lo[i], 0.0), hi[i], c["theta"][i], c["why"][i]
                    if why not in ("uninformative", "set by λ"):  # these do not depend on the interval
                        why = "may be 0" if not lo_i > 0.0 else "too wide" if hi_i - lo_i > 2 * MAX_REL_HALF_WIDTH * th else "ok"
                    t = truth_of[c["true_type"]][i]
                    rows.append(dict(seed=s, type=c["true_type"], weight=w, method=m, identified=why == "ok",
                                     inside=lo_i <= t <= hi_i, half=0.5 * (hi_i - lo_i)))
    table = pd.DataFrame(rows)
    lines = [f"{len(seeds)} seeds; per method: identified weights with the truth inside; per weight; efficiency + safety "
             "per type; efficiency + safety not identified; mean half-width of the identified (efficiency, safety)"]
    for m, g in table.groupby("method", sort=False):
        i, es = g[g["identified"]], g[g["weight"] != "comfort"]
        count = lambda x: f"{int(x['inside'].sum())}/{len(x)}"  # noqa: E731
        lines.append(f"  {m:<22} {count(i)} ({i['inside'].mean():.1%}); "
                     + " ".join(f"{w} {count(x)}" for w, x in i.groupby("weight")) + "; "
                     + " ".join(f"{t} {count(x)}" for t, x in i[i["weight"] != "comfort"].groupby("type"))
                     + f"; not identified {int((~es['identified']).sum())}/{len(es)}; half-width "
                     + " / ".join(f"{i[i['weight'] == w]['half'].mean():.1f}" for w in ("efficiency", "safety")))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    p.add_argument("--seeds", type=int, nargs="+", default=[1])
    p.add_argument("--duration", type=float, default=180.0)
    p.add_argument("--perturb", type=int, default=0)
    p.add_argument("--together", action="store_true", help="calibrate the seeds' runs as one data set")
    p.add_argument("--report", action="store_true", help="coverage per interval method from the captures (docstring)")
    args = p.parse_args(argv)
    if args.report:
        print(report(args.out, args.seeds))
        return 0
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

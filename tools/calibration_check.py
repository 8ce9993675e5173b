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
    python tools/calibration_check.py --out /tmp/calcov --seeds 1 2 3 9 --trace  # calibration vs the game's records

``--trace`` (diagnosis; instead of the report above): every seed is simulated again with the
game's per-decision records (``ncl_sumo.controllers.hv.recording``; the trajectories must be
byte-identical with the run in --out) and calibrated; at the calibration's decision points of
its last pass, per true type and pooled over the seeds, it fits θ on calibration's features,
on the game's own features and choice sets, and on calibration's features with the game's
equilibrium actions for the ego's players inside the norm zone / outside it, and with the players
answering (one best response each) the actions their own players were seen to take (calibration
before its local equilibrium, ``GameView.predicted``), the egos' recorded equilibrium actions
(the others as seen), or everyone's recorded equilibrium action (outside the zone); both for the
points the calibration keeps and with the points ``game_view.GameView.zone_deviation`` leaves out
put back. And, over the ego-player pairs inside the norm zone where the player's action changes the
ego's risk: how often the game's equilibrium action, and the action calibration saw, equal
"maintain" in their effect; and, split by whether the ego drew its equilibrium action, how often
the chosen action's f_safe is above / below the one with the players outside the zone at the
game's equilibrium.
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ncl_sumo.calibration.pipeline import calibrate  # noqa: E402
from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS, compare, doubling, export_runs, simulate  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    p.add_argument("--duration", type=float, default=180.0)
    p.add_argument("--volume", type=float, default=400.0)
    p.add_argument("--trace", action="store_true", help="compare calibration with the game's records (docstring)")
    args = p.parse_args(argv)
    if args.trace:
        print(trace_report([trace_seed(args.net, args.out, s, args.duration, args.volume) for s in args.seeds]))
        return 0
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
        e = (g["estimate"] - g["truth"])[g["identified"]]
        lines.append(f"  {w:<10} {t:<12} estimates: mean {g['estimate'].mean():.1f} (truth {g['truth'].iloc[0]:.1f}), "
                     f"sd {g['estimate'].std():.1f}, identified {int(g['identified'].sum())}/{len(g)}"
                     + (f"; identified ones' error: mean {e.mean():+.1f}, median {e.median():+.1f}" if len(e) else ""))
    miss = ident[~ident["inside"]]
    lines += [f"  miss: seed {r.seed} {r.true_type} {r.weight}: truth {r.truth:.1f}, {r.estimate:.1f} [{r.lo:.1f}, {r.hi:.1f}]"
              for r in miss.itertuples()]
    order = [(s, r.vstar_order, r.safety_order, r.safety_resolved, r.ari) for s, r in recoveries.items()]
    lines.append(f"  ARI ≥ 0.8 in {sum(o[4] >= 0.8 for o in order)}/{len(order)} seeds; v* order recovered in "
                 f"{sum(o[1] for o in order)}; θ_safety order (estimates) in {sum(o[2] for o in order)}, resolved by the "
                 f"intervals in {sum(o[3] for o in order)}")
    return "\n".join(lines)


def trace_seed(net: Path, out: Path, seed: int, duration_s: float, volume: float) -> dict:
    """One seed's game records and calibration's view of its decision points (last pass)."""
    from unittest import mock

    import pandas as pd

    from ncl_sumo.calibration.demonstrations import GameDemos
    from ncl_sumo.controllers.hv import recording
    recs = {}
    sink = lambda r: recs.__setitem__((r.veh_id, round(r.time_s, 1)), r)  # noqa: E731
    run = out / f"run_s{seed}"
    shutil.rmtree(out / f"trace_run_s{seed}", ignore_errors=True)  # the records come only with a new run
    with recording(sink):
        rd = simulate(net, out / f"trace_run_s{seed}", seed=seed, duration_s=duration_s, volume_veh_h=volume)
    if (run / "trajectories.csv").is_file() and (run / "trajectories.csv").read_bytes() != (rd / "trajectories.csv").read_bytes():
        raise SystemExit(f"seed {seed}: the recorded run differs from {run}")
    seen = {}
    orig = GameDemos.demos

    def spy(self, theta_of):
        seen.update(game=self, theta_of=theta_of)
        return orig(self, theta_of)
    files, truth = export_runs([rd], out / f"trace_tracks_s{seed}")
    with mock.patch.object(GameDemos, "demos", spy):
        res = calibrate(files, out / f"trace_calib_s{seed}", settings=RECOVERY_SETTINGS)
    veh = pd.read_csv(str(files[0]).replace(".csv", ".vehicles.csv"))
    vid = dict(zip(veh.track_id.astype(str), veh.veh_id))
    g, bank = seen["game"], seen["game"].prep.bank
    by_index = {bank.index[t]: np.asarray(th, float) for t, th in seen["theta_of"].items() if t in bank.index}
    return dict(seed=seed, game=g, by_index=by_index, recs=recs, vid=vid, truth=truth, clusters=res.clusters,
                tid=np.array([t.track_id for t in bank.tracks]))


def _trace_points(d: dict, keep: np.ndarray) -> dict:
    """Per kept point of ``d`` (trace_seed) and per type: calibration's and the game's features, choice sets, choices."""
    from ncl_sumo.calibration.demonstrations import _match_gap
    from ncl_sumo.calibration.game_view import MAINTAIN
    from ncl_sumo.controllers.hv import off_path_penalty, skew_penalty
    g, v = d["game"], d["game"].view
    pred = v.predicted(d["by_index"])
    f_safe, contact = v.ego_terms(d["by_index"])
    p, st = g.prep, g.settings
    ok6 = (off_path_penalty(p.roll.d_m, p.d0, st.max_offset_m) + skew_penalty(p.table, p.pidx, p.roll, st.max_skew_rad)) <= 0.0
    expert = np.argmin(_match_gap(p.roll, p.own, st), axis=1)  # the action nearest the recording, as calibration's
    rec = [d["recs"].get((d["vid"][d["tid"][e]], round(t, 1))) for e, t in zip(p.ego_idx, p.t0)]
    q = v.q[v.player]
    risk_at = lambda b: v.risk[np.arange(len(v.point)), :, b]  # noqa: E731
    game_b = np.array([r.others_actions[r.others.index(d["vid"][d["tid"][v.track[j]]])]
                       if r is not None and d["vid"][d["tid"][v.track[j]]] in r.others else pred[j]
                       for r, j in zip((rec[i] for i in v.point), v.player)], int)
    zone = v.acts.zone[q]
    # every row of the view's actions at its recorded equilibrium action (its own game's), the zone's as seen
    eq_row = v.acts.matched.copy()
    for k, (j, t) in enumerate(v.rows):
        r = d["recs"].get((d["vid"][d["tid"][int(j)]], round(float(t), 1)))
        eq_row[k] = r.equilibrium if r is not None and not v.acts.zone[k] else eq_row[k]
    ego_eq = v.acts.matched.copy()
    ego_eq[v.ego_row[v.ego_row >= 0]] = eq_row[v.ego_row[v.ego_row >= 0]]
    rows = {}
    for name, b in (("zone at game eq", np.where(zone, game_b, pred[v.player])),
                    ("free at game eq", np.where(zone, pred[v.player], game_b)),
                    ("answering the seen actions", v.predicted(d["by_index"], rounds=1)[v.player]),
                    ("answering the egos' game eq", v.predicted(d["by_index"], rounds=1, start=ego_eq)[v.player]),
                    ("answering everyone's game eq", v.predicted(d["by_index"], rounds=1, start=eq_row)[v.player])):
        worst = np.zeros((v.n_points, 6))
        np.maximum.at(worst, v.point, risk_at(b))
        rows[name] = -worst
    drawn = _drawn_action_safety(d, v, rec, keep, game_b, pred, rows["answering the seen actions"])
    matters = zone & ((v.risk.max(axis=2) - v.risk.min(axis=2)).max(axis=1) > 1e-6) & np.isin(v.point, np.flatnonzero(keep))
    same = lambda a, b: (np.abs(risk_at(a) - risk_at(b)).max(axis=1) <= 1e-6)  # noqa: E731
    seen_b, m = v.acts.matched[q], np.full(len(q), MAINTAIN)
    pairs = dict(n=int(matters.sum()), eq_maintain=int((matters & same(game_b, m)).sum()),
                 seen_eq=int((matters & same(seen_b, game_b)).sum()), seen_not_maintain=int((matters & ~same(seen_b, m)).sum()),
                 seen_not_maintain_eq=int((matters & ~same(seen_b, m) & same(seen_b, game_b)).sum()))
    # the ego's players against the game's (its record's neighbours)
    sets = [({d["vid"][d["tid"][j]] for j in v.mates[i]}, set(rec[i].others)) for i in np.flatnonzero(keep)
            if rec[i] is not None]
    pairs.update(points=len(sets), same_players=sum(a == b for a, b in sets),
                 game_has_more=sum(bool(b - a) for a, b in sets), calibration_has_more=sum(bool(a - b) for a, b in sets))
    out = {}
    deviation = v.zone_deviation()
    cl = d["clusters"]
    for c in range(cl.k):
        ty = max(set(d["truth"].get(t) for t in cl.members(c)), key=[d["truth"].get(t) for t in cl.members(c)].count)
        sel = np.flatnonzero(keep & np.isin(d["tid"][p.ego_idx], cl.members(c)) & np.array([r is not None for r in rec]))
        own = g.own_features[sel]
        gf = np.stack([np.stack([rec[i].f_eff, rec[i].f_comf, rec[i].f_safe], 1) for i in sel]).reshape(-1, 6, 3)
        gok = np.stack([(rec[i].rules <= 0) & (rec[i].pair_penalty <= 0) for i in sel]).reshape(-1, 6)
        cat = lambda fs: np.concatenate([own, fs[sel][..., None]], axis=2)  # noqa: E731
        cok = ok6[sel] & ~contact[sel]
        out[ty] = dict(cal=(cat(f_safe), cok, expert[sel]), game=(gf, gok, np.array([rec[i].action for i in sel], int)),
                       **{k: (cat(fs), cok, expert[sel]) for k, fs in rows.items()},
                       who=(np.array([f"s{d['seed']}:{d['vid'][t]}" for t in d["tid"][p.ego_idx[sel]]]), deviation[sel]),
                       when=p.t0[sel])
    return dict(types=out, pairs=pairs, drawn=drawn)


def _drawn_action_safety(d: dict, v, rec: list, keep: np.ndarray, game_b: np.ndarray, pred: np.ndarray,
                         seen_safe: np.ndarray) -> dict:
    """At the kept points with a record, split by whether the ego drew its equilibrium action (same
    rollout) or another: how often calibration's f_safe of the chosen action is above / below the
    one with the players outside the zone at the game's equilibrium, and the sum of the differences;
    for the players answering the seen actions (``seen_safe``, (P, 6)) and at the local equilibrium."""
    from ncl_sumo.calibration.demonstrations import _match_gap
    g = d["game"]
    p = g.prep
    n = np.arange(v.n_points)
    chosen = np.argmin(_match_gap(p.roll, p.own, g.settings), axis=1)
    eq = np.array([r.equilibrium if r is not None else 0 for r in rec])
    drew_eq = np.abs(p.roll.xy_m[n, chosen] - p.roll.xy_m[n, eq]).max(axis=(1, 2)) < 1e-3
    has = keep & np.array([r is not None for r in rec])
    free = np.where(v.acts.zone[v.q[v.player]], pred[v.player], np.where(game_b >= 0, game_b, pred[v.player]))
    game = _per_point(v, free)
    out = {}
    for label, fs in (("answering the seen actions", seen_safe), ("local equilibrium", _per_point(v, pred[v.player]))):
        diff = fs[n, chosen] - game[n, chosen]
        for drew, m in (("drew its eq", has & drew_eq), ("drew another", has & ~drew_eq)):
            out[(label, drew)] = np.array([m.sum(), (m & (diff > 1e-6)).sum(), (m & (diff < -1e-6)).sum(), diff[m].sum()])
    return out


def _per_point(v, b: np.ndarray) -> np.ndarray:
    """(P, 6) the egos' f_safe with their players at ``b`` (one action per ego–player pair)."""
    worst = np.zeros((v.n_points, 6))
    np.maximum.at(worst, v.point, v.risk[np.arange(len(v.point)), :, b])
    return -worst


def trace_report(traced: list[dict]) -> str:
    """Pooled fits of :func:`_trace_points` per type and kept set, and the zone pairs' counts."""
    from ncl_sumo.calibration.irl import DEFAULT_L2, Demonstrations, fit_theta
    from ncl_sumo.calibration.recovery import TRUE_ORDER, true_theta
    lines = [f"== trace, seeds {', '.join(str(d['seed']) for d in traced)} (θ / T = efficiency, comfort, safety; truth "
             + "; ".join(f"{t} {np.round(true_theta()[t], 1).tolist()}" for t in TRUE_ORDER) + ")"]
    for label, put_back in (("kept points", False), ("with the zone-deviation points put back", True)):
        parts = [_trace_points(d, ~d["game"].view.zone_ego if put_back else d["game"].kept) for d in traced]
        pairs = {k: sum(x["pairs"][k] for x in parts) for k in parts[0]["pairs"]}
        lines.append(f"-- {label}; zone pairs where the player's action matters, and the egos' player sets against "
                     f"the game's: {pairs}")
        drawn = {k: sum(x["drawn"][k] for x in parts) for k in parts[0]["drawn"]}
        lines += [f"  f_safe of the chosen action, players {a}, where the ego {b}: {int(c[0])} points, above the game's "
                  f"(players outside the zone at its eq) at {int(c[1])}, below at {int(c[2])}, sum of differences {c[3]:+.2f}"
                  for (a, b), c in drawn.items()]
        for ty in TRUE_ORDER:
            fits = {}
            for variant in ("cal", "game", "zone at game eq", "free at game eq", "answering the seen actions",
                            "answering the egos' game eq", "answering everyone's game eq"):
                f, ok, e = (np.concatenate(x) for x in zip(*(x["types"][ty][variant] for x in parts if ty in x["types"])))
                good = ok[np.arange(len(e)), e]
                fits[variant] = (f, ok, e, good, fit_theta(Demonstrations.make(f[good], e[good], ok[good]), DEFAULT_L2).theta)
            text = "; ".join(f"{k} {np.round(v[4], 1).tolist()}" for k, v in fits.items())
            lines.append(f"  {ty:<12} {len(e)} points: {text}")
            if put_back:
                who = [np.concatenate(x) for x in zip(*(x["types"][ty]["who"] for x in parts if ty in x["types"]))]
                lines.append("    " + _safety_scores(*fits["cal"][:4], fits["zone at game eq"][4], *who))
            else:
                when = np.concatenate([x["types"][ty]["when"] for x in parts if ty in x["types"]])
                who = np.concatenate([x["types"][ty]["who"][0] for x in parts if ty in x["types"]])
                lines.append("    " + _score_shift(fits["cal"], fits["answering everyone's game eq"], who, when))
    return "\n".join(lines)


def _score_shift(cal: tuple, ref: tuple, who: np.ndarray, when: np.ndarray) -> str:
    """θ_safety score (summed log-likelihood gradient) of calibration's features ``cal`` against the
    reference ``ref`` (features, valid, expert, good, θ), both at the reference's θ: where they
    differ, and the points that pull most."""
    from ncl_sumo.calibration.irl import Demonstrations, choice_probabilities
    good = cal[3] & ref[3]

    def score(f: np.ndarray, ok: np.ndarray, e: np.ndarray) -> np.ndarray:
        d = Demonstrations.make(f[good], e[good], ok[good])
        prob = choice_probabilities(ref[4], d)
        return d.features[np.arange(d.n_points), d.expert, 2] - np.einsum("pm,pm->p", prob,
                                                                          np.where(d.valid, d.features[..., 2], 0.0))
    shift = score(*cal[:3]) - score(*ref[:3])
    differ = np.abs(cal[0][good][..., 2] - ref[0][good][..., 2]).max(axis=1) > 1e-9
    top = np.argsort(shift)[:3]
    return (f"θ_safety score at θ = {np.round(ref[4], 1).tolist()} (answering everyone's game eq), calibration minus it: "
            f"{shift.sum():+.3f}, at the {int(differ.sum())} points whose f_safe differs; most negative: "
            + ", ".join(f"{who[good][k]} t = {when[good][k]:.1f} s {shift[k]:+.3f}" for k in top))


def _safety_scores(f: np.ndarray, ok: np.ndarray, e: np.ndarray, good: np.ndarray, theta: np.ndarray,
                   who: np.ndarray, deviation: np.ndarray) -> str:
    """Where the θ_safety score (gradient of the summed log-likelihood) of calibration's features
    ``f`` comes from at ``theta``: in all, at the zone-deviation points, and the vehicles with the largest."""
    from ncl_sumo.calibration.irl import Demonstrations, choice_probabilities
    d = Demonstrations.make(f[good], e[good], ok[good])
    prob = choice_probabilities(theta, d)
    mean = np.einsum("pm,pm->p", prob, np.where(d.valid, d.features[..., 2], 0.0))
    score = d.features[np.arange(d.n_points), d.expert, 2] - mean
    who, dev = who[good], deviation[good]
    per = {w: float(score[who == w].sum()) for w in np.unique(who)}
    top = sorted(per.items(), key=lambda kv: kv[1])[:3]
    return (f"θ_safety score of calibration's features at θ = {np.round(theta, 1).tolist()} (zone players at the game's "
            f"equilibrium): {score.sum():+.3f} in all, {score[dev].sum():+.3f} at the {int(dev.sum())} zone-deviation "
            "points; most negative vehicles: " + ", ".join(f"{w} {x:+.3f} ({score[(who == w) & dev].sum():+.3f} at "
                                                          f"{int(((who == w) & dev).sum())} deviation points)" for w, x in top))


if __name__ == "__main__":
    sys.exit(main())

"""Closed-loop recovery check: simulate a known mix of the three HV types, export, calibrate, compare.

:func:`simulate` runs the HV game (``Method.NCL`` at ROP 0: every vehicle is an HV of the
paper's Table 1/3 types) on a bundled net; :mod:`.export` writes the run in the INTERACTION
layout with the simulated type of every track beside it; :func:`ncl_sumo.calibration.pipeline.calibrate`
fits it; :func:`compare` scores the result against the truth:

- ``ari``: adjusted Rand index of the clusters against the simulated types (clustered vehicles);
- each cluster is matched to the true type most of its members have; ``vstar_order`` /
  ``safety_order``: the matched types, in order of falling v* / rising θ_safety, are
  aggressive, normal, conservative (each type matched once); ``safety_resolved``: and the
  calibration's own 95 % intervals resolve each rise of θ_safety in v* order
  (:func:`.clustering.safety_steps`; the pipeline names the types only then);
- per matched type and weight: truth, estimate, interval, identified, truth inside the interval.

Used by tests/test_calibration_recovery.py (small) and tools/calibration_check.py (the numbers
of the calibration docs, and the doubling-the-data check).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
import pandas as pd
from sklearn.metrics import adjusted_rand_score

from ncl_sumo.calibration.clustering import safety_steps
from ncl_sumo.calibration.demonstrations import DemoSettings
from ncl_sumo.calibration.export import export_tracks, truth_file
from ncl_sumo.calibration.pipeline import WEIGHTS, CalibrationResult, CalibrationSettings
from ncl_sumo.config import DEFAULT_HV_TYPES

TRUE_ORDER = tuple(t.name for t in DEFAULT_HV_TYPES)  # aggressive, normal, conservative
TRUE_THETA = {t.name: t.theta for t in DEFAULT_HV_TYPES}
EQUAL_MIX = tuple((name, 1.0 / 3.0) for name in TRUE_ORDER)
CHOICE_TEMPERATURE = 0.1  # hv.choice_temperature of the simulated drivers; IRL then measures θ / T
# How the recovery calibrates: k = the three simulated types; a decision point every frame with the
# expert's action matched on that frame (the HVs re-decide every 0.1 s); turns that leave the lane are no
# option (the HV model forbids them: 77 % of its turn actions were penalised in a 60 s run, seed 1); the
# others as the HV game sees them (.game_view: its players at their predicted best responses, the
# no-contact rule, no decision point where the junction norm may bind).
RECOVERY_SETTINGS = CalibrationSettings(k=3, demo=DemoSettings(decision_every_s=0.1, match_s=0.1, lane_keeping=True,
                                                                others="game"))


def simulate(net_file: FsPath, out_dir: FsPath, seed: int = 0, duration_s: float = 120.0,
             volume_veh_h: float = 400.0, hv_mix: tuple[tuple[str, float], ...] = EQUAL_MIX,
             temperature: float = CHOICE_TEMPERATURE) -> FsPath:
    """One all-HV run of the HV game, HVs choosing by logit response at ``temperature``
    (``hv.choice_temperature``; 0 = the paper's pure best response); returns its run directory."""
    from ncl_sumo.config import Method, RunConfig
    from ncl_sumo.run import run
    from ncl_sumo.settings import parse_settings
    settings = parse_settings([f"hv.choice_temperature={temperature!r}", f"hv.choice_seed={seed}"])
    run_dir, _ = run(RunConfig(net_file=FsPath(net_file), out_dir=FsPath(out_dir), method=Method.NCL, rop=0.0,
                               volume_veh_h=volume_veh_h, hv_mix=hv_mix, duration_s=duration_s, seed=seed,
                               settings=settings))
    return run_dir


def export_runs(run_dirs: Sequence[FsPath], out_dir: FsPath) -> tuple[list[FsPath], dict[str, str]]:
    """Export each run to ``out_dir/tracks_<i>.csv``; (files, calibration track id → true type).

    Track ids are as :func:`.pipeline.calibrate` names them (``"<file index>:<id>"`` with several
    files, in its canonical file order).
    """
    from ncl_sumo.calibration.pipeline import canonical_order
    out_dir = FsPath(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [export_tracks(r, out_dir / f"tracks_{i}.csv")[0] for i, r in enumerate(run_dirs)]
    truth: dict[str, str] = {}
    ordered = canonical_order(files)
    for i, f in enumerate(ordered):
        table = pd.read_csv(truth_file(f))
        prefix = f"{i}:" if len(ordered) > 1 else ""
        truth.update({f"{prefix}{tid}": vt for tid, vt in zip(table["track_id"], table["vtype"])})
    return ordered, truth


@dataclass(frozen=True)
class Recovery:
    ari: float
    match: dict[str, str]  # cluster name → true type (majority of its members)
    vstar_order: bool
    safety_order: bool
    safety_resolved: bool
    weights: pd.DataFrame  # one row per (cluster, weight): truth, estimate, lo, hi, identified, inside, why
    confusion: pd.DataFrame

    @property
    def thetas_ok(self) -> bool:
        """Every true θ inside its interval or flagged as not identified."""
        return bool((self.weights["inside"] | ~self.weights["identified"]).all())

    def text(self) -> str:
        lines = [f"ARI vs simulated types: {self.ari:.3f}",
                 f"v* order recovered: {self.vstar_order}; θ_safety order recovered: {self.safety_order} "
                 f"(resolved by the intervals: {self.safety_resolved})",
                 "clusters x simulated types:", self.confusion.to_string(), "θ vs truth (95 % bootstrap interval):"]
        for r in self.weights.itertuples():
            lines.append(f"  {r.cluster:<13} ({r.true_type:<12}) {r.weight:<10} truth {r.truth:6.2f}  est {r.estimate:7.2f} "
                         f"[{r.lo:7.2f}, {r.hi:7.2f}]  {'identified' if r.identified else 'NOT identified (' + r.why + ')'}"
                         f"{'  inside' if r.inside else '  outside'}")
        return "\n".join(lines)


def true_theta(temperature: float = CHOICE_TEMPERATURE) -> dict[str, tuple[float, ...]]:
    """What max-entropy IRL should measure on drivers of ``hv.choice_temperature`` T: θ / T."""
    return {n: tuple(x / temperature for x in th) for n, th in TRUE_THETA.items()}


def compare(result: CalibrationResult, truth: dict[str, str], temperature: float = CHOICE_TEMPERATURE) -> Recovery:
    """Score a calibration against the simulated types (module docstring); θ against θ / T."""
    cl = result.clusters
    ids = [t for t in cl.track_ids if t in truth]
    labels = [cl.names[lab] for t, lab in zip(cl.track_ids, cl.labels) if t in truth]
    true = [truth[t] for t in ids]
    confusion = pd.crosstab(pd.Series(labels, name="cluster"), pd.Series(true, name="simulated"))
    match = {c: str(confusion.loc[c].idxmax()) for c in confusion.index}
    in_v_order = [match.get(n) for n in cl.names]
    vstar_order = in_v_order == list(TRUE_ORDER)
    safety = sorted(cl.names, key=lambda n: result.irl[n].theta[2])
    safety_order = [match.get(n) for n in safety] == list(TRUE_ORDER)
    q = [result.quality[n] for n in cl.names]
    steps = safety_steps([result.irl[n].theta[2] for n in cl.names], [x.interval_lo[2] for x in q],
                         [x.interval_hi[2] for x in q], [bool(x.identified[2]) for x in q])
    safety_resolved = vstar_order and steps == ["rises"] * (len(cl.names) - 1)
    rows = []
    for n in cl.names:
        q, th = result.quality[n], result.irl[n].theta
        true_type = match.get(n, "")
        for i, w in enumerate(WEIGHTS):
            t = true_theta(temperature).get(true_type, (np.nan,) * 3)[i]
            rows.append({"cluster": n, "true_type": true_type, "weight": w, "truth": t, "estimate": th[i],
                         "lo": q.interval_lo[i], "hi": q.interval_hi[i], "identified": bool(q.identified[i]),
                         "why": q.why[i], "inside": bool(q.interval_lo[i] <= t <= q.interval_hi[i])})
    return Recovery(float(adjusted_rand_score(true, labels)), match, vstar_order, safety_order, safety_resolved,
                    pd.DataFrame(rows), confusion)


def doubling(one: CalibrationResult, two: CalibrationResult, truth_one: dict[str, str],
             truth_two: dict[str, str]) -> pd.DataFrame:
    """θ on one run vs two runs, per true type and weight: both estimates, intervals, identification, and
    whether an identified weight moved by more than its (single-run) interval half-width."""
    m1, m2 = compare(one, truth_one).match, compare(two, truth_two).match
    by_type1 = {t: c for c, t in m1.items()}
    by_type2 = {t: c for c, t in m2.items()}
    rows = []
    for t in TRUE_ORDER:
        if t not in by_type1 or t not in by_type2:
            continue
        c1, c2 = by_type1[t], by_type2[t]
        q1, q2 = one.quality[c1], two.quality[c2]
        for i, w in enumerate(WEIGHTS):
            a, b = one.irl[c1].theta[i], two.irl[c2].theta[i]
            half = 0.5 * (q1.interval_hi[i] - q1.interval_lo[i])
            ident = bool(q1.identified[i] and q2.identified[i])
            rows.append({"type": t, "weight": w, "one_run": a, "one_lo": q1.interval_lo[i], "one_hi": q1.interval_hi[i],
                         "two_runs": b, "two_lo": q2.interval_lo[i], "two_hi": q2.interval_hi[i],
                         "identified_both": ident, "change": b - a, "half_width_one": half,
                         "within_interval": bool(abs(b - a) <= half)})
    return pd.DataFrame(rows)

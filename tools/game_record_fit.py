"""IRL on the HV game's own records: is the simulated choice the logit the recovery test assumes?

    python tools/game_record_fit.py --out /tmp/gamefit --seeds $(seq 1 12)

Per seed: one recovery run (``calibration.recovery.simulate``: 180 s, 400 veh/h, equal shares
of the three types, logit response at ``hv.choice_temperature`` T = 0.1) with the game's
per-decision records (``controllers.hv.recording``). Per seed and type, θ / T (≥ 0) is fitted
with ``irl.fit_theta`` (no penalty) by maximum likelihood on every decision of every HV of that type: the six actions' features as
the game computed them and the drawn action, with the game's own rules and no-contact penalty
(``rules + pair_penalty``, divided by T) as a fixed offset — the exactly specified model, no
tracks, no rebuilding. Printed: estimate, observed-information se and the sandwich by vehicle
per weight, z against the truth, and over the seeds the coverage of the truth by θ ± 1.96 se
and θ ± t(G − 1)·se_sandwich, the rms of z and each type's error spread against its median se.
If these are honest, calibration's extra run-to-run spread comes from what it rebuilds from
the tracks, not from the simulated choices (docs/calibration_recovery.md).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.stats import t as student_t  # noqa: E402

from ncl_sumo.calibration import irl  # noqa: E402
from ncl_sumo.calibration.recovery import CHOICE_TEMPERATURE, simulate  # noqa: E402
from ncl_sumo.controllers.hv import DecisionRecord, recording  # noqa: E402

TYPES = ("aggressive", "normal", "conservative")
START = np.array([80.0, 15.0, 50.0])  # θ / T: the scale of the truths
_NEVER = 700.0  # logit units


def records(net: Path, out: Path, seed: int) -> tuple[list[DecisionRecord], dict[str, str]]:
    """One seed's decisions and every vehicle's type."""
    import pandas as pd
    recs: list[DecisionRecord] = []
    with recording(recs.append):
        rd = simulate(net, out / f"run_s{seed}", seed=seed, duration_s=180.0, volume_veh_h=400.0)
    return recs, pd.read_csv(rd / "vehicles.csv").set_index("veh_id")["vtype"].to_dict()


def fit(f: np.ndarray, offset: np.ndarray, chosen: np.ndarray, vehicle: np.ndarray
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """θ maximising Σ log softmax(f·θ − offset)[chosen] over (P, A, 3) features (``irl.fit_theta``,
    no penalty); its observed-information se, its sandwich se clustered by ``vehicle`` and the
    number of vehicles G. The offset enters as the candidates' ``count`` (logit + log count),
    shifted per point so that every count is ≥ 1; an action whose offset is more than
    ``_NEVER`` above the point's least (a hard rule's penalty: probability < e⁻⁷⁰⁰, zero in
    double precision) is left out, which keeps the counts finite."""
    rel = offset - offset.min(1, keepdims=True)
    valid = rel < _NEVER
    count = np.exp(np.where(valid, rel.max(1, keepdims=True, where=valid, initial=0.0) - rel, 0.0))
    demos = irl.Demonstrations.make(np.where(valid[..., None], f, 0.0), chosen, valid, count)
    th = irl.fit_theta(demos, 0.0, "lbfgs", theta0=START).theta
    info = irl.information(th, demos, 0.0, np.ones(irl.N_FEATURES))
    se = np.sqrt(np.diag(np.linalg.inv(info)))
    return th, se, irl.cluster_robust_se(th, demos, vehicle, 0.0, info=info), len(np.unique(vehicle))


def seed_rows(recs: list[DecisionRecord], vtype: dict[str, str], temperature: float) -> list[dict]:
    out = []
    for name in TYPES:
        mine = [r for r in recs if vtype.get(r.veh_id) == name]
        if not mine:
            continue
        f = np.nan_to_num(np.stack([np.stack([r.f_eff, r.f_comf, r.f_safe], 1) for r in mine]))
        off = np.stack([np.asarray(r.rules) + np.asarray(r.pair_penalty) for r in mine]) / temperature
        th, se, se_sw, g = fit(f, off, np.array([r.action for r in mine]), np.array([r.veh_id for r in mine]))
        out.append(dict(type=name, n=len(mine), g=g, truth=np.asarray(mine[0].theta) / temperature, theta=th,
                        se=se, se_sandwich=se_sw))
    return out


def report(by_seed: dict[int, list[dict]]) -> str:
    lines, z_all, inside, inside_sw, n = [], [], 0, 0, 0
    for seed, rows in by_seed.items():
        for r in rows:
            cells = []
            for k, w in ((0, "efficiency"), (2, "safety")):
                z = (r["theta"][k] - r["truth"][k]) / r["se"][k]
                z_all.append(z)
                inside += abs(z) <= 1.96
                inside_sw += abs(r["theta"][k] - r["truth"][k]) <= student_t.ppf(0.975, r["g"] - 1) * r["se_sandwich"][k]
                n += 1
                cells.append(f"{w} {r['theta'][k]:6.1f} (truth {r['truth'][k]:5.1f}) se {r['se'][k]:4.1f} "
                             f"sandwich {r['se_sandwich'][k]:4.1f} z {z:+5.2f}")
            lines.append(f"seed {seed:3d} {r['type']:12s} G={r['g']:2d} points {r['n']:5d}  " + "  ".join(cells))
    z = np.array(z_all)
    lines.append(f"coverage of θ_efficiency and θ_safety: θ ± 1.96 se {inside}/{n}, θ ± t(G−1)·se_sandwich "
                 f"{inside_sw}/{n}; z: rms {np.sqrt(np.mean(z**2)):.2f}, mean {z.mean():+.2f}")
    for name in TYPES:
        rows = [r for rs in by_seed.values() for r in rs if r["type"] == name]
        if len(rows) > 1:
            err = np.array([r["theta"] - r["truth"] for r in rows])
            se = np.median([r["se"] for r in rows], axis=0)
            lines.append(f"{name:12s} error mean {np.round(err.mean(0), 1)}, sd {np.round(err.std(0, ddof=1), 1)}, "
                         f"median se {np.round(se, 1)} (efficiency, comfort, safety)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = p.parse_args(argv)
    by_seed = {}
    for seed in args.seeds:
        recs, vtype = records(args.net, args.out, seed)
        by_seed[seed] = seed_rows(recs, vtype, CHOICE_TEMPERATURE)
    print(report(by_seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())

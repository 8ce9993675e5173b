"""The tidy results table: one row per run = the run's parameters + every scalar metric.

Nested metrics are flattened (``pet_classes.serious`` → ``pet_serious``, per-type speeds →
``speed_<type>_mps``, events → ``event_<name>``); the PET list is summarised per run
(``pet_n, pet_mean_s, pet_median_s, pet_iqr_s, pet_std_s``, our PET) because box plots and the
spread findings (F9, F17) need more than the minimum. Lists themselves stay in each run's
``metrics.json``, which ``run_dir`` (relative to the case directory) points to.
"""
from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo.experiments.cases import RunSpec, mix_text
from ncl_sumo.settings import Settings

TABLE_NAME = "results.csv"
PARAM_COLUMNS = ["case", "point", "role", "method", "rop", "volume_veh_h", "hv_mix", "seed", "duration_s", "run_dir"]
# wall-clock columns: they differ between two runs of the same simulation
TIMING_COLUMNS = ["wall_time_s", "loop_wall_time_s", "decision_ms_p50", "decision_ms_p99"]
_DESCRIPTORS = {"method", "rop", "volume_veh_h", "seed", "duration_s", "hv_mix"}


def pet_summary(pets: Iterable[float]) -> dict[str, float | int | None]:
    x = np.asarray([p for p in pets if p is not None], dtype=float)
    if x.size == 0:
        return {"pet_n": 0, "pet_mean_s": None, "pet_median_s": None, "pet_iqr_s": None, "pet_std_s": None}
    q1, q3 = np.percentile(x, [25, 75])
    return {"pet_n": int(x.size), "pet_mean_s": float(x.mean()), "pet_median_s": float(np.median(x)),
            "pet_iqr_s": float(q3 - q1), "pet_std_s": float(x.std(ddof=1)) if x.size > 1 else 0.0}


def row(spec: RunSpec, metrics: dict, case_dir: FsPath) -> dict:
    """The table row of one finished run."""
    out: dict = {"case": spec.case, "point": spec.point, "role": spec.role, "method": spec.method.value,
                 "rop": spec.rop, "volume_veh_h": spec.volume_veh_h, "hv_mix": mix_text(spec.hv_mix),
                 "seed": spec.seed, "duration_s": spec.duration_s,
                 "run_dir": os.path.relpath(spec.run_dir, FsPath(case_dir).resolve())}
    for key, value in metrics.items():
        if key in _DESCRIPTORS:
            continue
        if key in ("pet_classes", "ssm_pet_classes") and isinstance(value, dict):
            prefix = "pet" if key == "pet_classes" else "ssm_pet"
            out.update({f"{prefix}_{k}": v for k, v in value.items()})
        elif key == "avg_travel_speed_by_vtype_mps" and isinstance(value, dict):
            out.update({f"speed_{k}_mps": v for k, v in value.items()})
        elif key == "events" and isinstance(value, dict):
            out.update({f"event_{k}": v for k, v in value.items()})
        elif isinstance(value, (int, float, str, bool)) or value is None:
            out[key] = value
    out.update(pet_summary(metrics.get("pet_s") or []))
    return out


def matches(spec: RunSpec, metrics: dict) -> str | None:
    """None if a finished run's metrics.json belongs to ``spec``, else what differs."""
    want = {"method": spec.method.value, "rop": spec.rop, "volume_veh_h": spec.volume_veh_h, "seed": spec.seed,
            "duration_s": spec.duration_s}
    for k, v in want.items():
        got = metrics.get(k)
        if isinstance(v, float) and isinstance(got, (int, float)):
            if not np.isclose(got, v):
                return f"{k}={got} (this sweep: {v})"
        elif got != v:
            return f"{k}={got} (this sweep: {v})"
    recorded = metrics.get("settings") or {}
    got_fp = recorded.get("fingerprint", Settings().fingerprint()) if isinstance(recorded, dict) else None
    if got_fp != spec.settings.fingerprint():
        return f"other --set settings (separation_s={recorded.get('separation_s') if isinstance(recorded, dict) else '?'}, " \
               f"changed {recorded.get('changed') if isinstance(recorded, dict) else '?'})"
    if spec.rop < 1.0:
        mix = metrics.get("hv_mix") or {}
        if set(mix) != {n for n, _ in spec.hv_mix} or any(not np.isclose(mix[n], s) for n, s in spec.hv_mix):
            return f"hv_mix={mix} (this sweep: {mix_text(spec.hv_mix)})"
    return None


def read_metrics(run_dir: FsPath) -> dict | None:
    """The run's metrics.json, or None when the run has not finished."""
    path = FsPath(run_dir) / "metrics.json"
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError:
        return None


def table(rows: list[dict]) -> pd.DataFrame:
    """Rows → DataFrame, parameters first, the other columns in order of first appearance."""
    cols: list[str] = list(PARAM_COLUMNS)
    for r in rows:
        cols.extend(k for k in r if k not in cols)
    return pd.DataFrame(rows, columns=cols)


def write_atomic(df: pd.DataFrame, path: FsPath) -> None:
    """Write CSV to a temporary sibling, then rename: a reader never sees half a table."""
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    df.to_csv(tmp, index=False)
    os.replace(tmp, path)


def load(path: FsPath) -> pd.DataFrame:
    return pd.read_csv(path, keep_default_na=True)

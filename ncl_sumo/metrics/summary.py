"""All data-derived metrics of one run, as the plain-JSON dict of ``metrics.json`` (SPEC §9).

Run descriptors (``method, rop, volume_veh_h, seed, duration_s``) and loop statistics
(``fallbacks, wall_time_s, decision_ms_p50/p99``) are added by the caller; everything here
comes from the recorded tables and SUMO's output files.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from ncl_sumo.metrics.efficiency import LOW_SPEED_MPS, completed_trips, low_speed_share
from ncl_sumo.metrics.pet import PET_WINDOW_S, pairs_from_crossings, pet_class_counts
from ncl_sumo.metrics.stream import TrajectoryMetrics
from ncl_sumo.metrics.sumo_outputs import count_collisions, read_ssm_pets, read_tripinfo
from ncl_sumo.world import ConflictArea


def to_plain(value: Any) -> Any:
    """Recursively turn numpy scalars/arrays, tuples and NaN/inf into JSON-safe Python values."""
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray, pd.Series)):
        return [to_plain(v) for v in list(value)]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(float(value)) else None
    if value is None or isinstance(value, str):
        return value
    if pd.isna(value):
        return None
    return str(value)


def _min_or_none(values: Sequence[float]) -> float | None:
    return float(min(values)) if len(values) else None


def compute_metrics(traj: pd.DataFrame | TrajectoryMetrics, vehicles: pd.DataFrame, conflicts: Sequence[ConflictArea],
                    tripinfo_path: str | FsPath | None, ssm_path: str | FsPath | None,
                    collisions_path: str | FsPath | None,
                    junction_spans: dict[str, tuple[float, float]] | None = None, *,
                    pet_window_s: float = PET_WINDOW_S, low_speed_mps: float = LOW_SPEED_MPS,
                    end_time_s: float | None = None) -> dict[str, Any]:
    """The data-derived metrics of SPEC §9 for one run.

    Args:
        traj: trajectory table (one row per vehicle per frame), or a :class:`TrajectoryMetrics`
            the loop fed chunk by chunk (a long run's table is never held whole).
        vehicles: vehicle table (one row per (vehicle, stream on its path)).
        conflicts: the scenario's conflict areas.
        tripinfo_path, ssm_path, collisions_path: SUMO outputs (None or missing → empty).
        junction_spans: stream id -> (junction_in_s, junction_out_s), for end-of-run deadlocks.
        pet_window_s: largest PET kept as an interaction [s].
        low_speed_mps: threshold of the low-speed share [m/s].
        end_time_s: time of the run's last frame (default: last time in ``traj``).

    Returns:
        dict of plain Python values (no numpy scalars, no NaN): ``vehicles_departed,
        vehicles_arrived, avg_travel_speed_mps, total_delay_s, sumo_timeloss_total_s,
        delay_vs_timeloss_rel_diff, pet_s, pet_classes, min_pet_s, pet_not_comparable (pairs
        left out of ``pet_s`` because a vehicle was off its path, see :mod:`ncl_sumo.metrics.pet`), ssm_pet_s, ssm_pet_classes,
        ssm_min_pet_s, low_speed_share, avg_travel_speed_by_vtype_mps, collisions,
        collision_pairs, sumo_collisions, deadlocks, deadlock_ids, gridlocks, gridlock_ids``.
    """
    if isinstance(traj, TrajectoryMetrics):
        acc = traj
    else:
        acc = TrajectoryMetrics(conflicts, junction_spans)
        acc.frames(traj, vehicles)
    acc.finish(vehicles, end_time_s)
    trips = completed_trips(vehicles)
    departed = acc.departed
    tripinfo = read_tripinfo(tripinfo_path)
    done = tripinfo[tripinfo["arrival_s"].notna()]
    timeloss = float(done["time_loss_s"].sum()) if len(done) else None
    delay = float(trips["delay_s"].sum())
    rel_diff = (delay - timeloss) / timeloss if timeloss else None

    all_pets = pairs_from_crossings(acc.crossings, pet_window_s, include_not_comparable=True)
    pets = all_pets[all_pets["comparable"].astype(bool)]
    pet_list = [float(p) for p in pets["pet_s"]]
    ssm = read_ssm_pets(ssm_path)
    ssm_list = [float(p) for p in ssm["pet_s"]]

    by_vtype: dict[str, float] = {}
    if len(trips) and acc.vtype:
        vtype = pd.Series(acc.vtype)
        speeds = trips.assign(vtype=trips["veh_id"].map(vtype).astype(str))
        by_vtype = {str(k): float(v) for k, v in speeds.groupby("vtype")["travel_speed_mps"].mean().items()}

    coll = acc.collisions
    dl = acc.deadlocks
    sumo_coll = count_collisions(collisions_path)

    return to_plain({
        "vehicles_departed": len(departed),
        "vehicles_arrived": int(len(trips)),
        "avg_travel_speed_mps": float(trips["travel_speed_mps"].mean()) if len(trips) else None,
        "total_delay_s": delay,
        "sumo_timeloss_total_s": timeloss,
        "delay_vs_timeloss_rel_diff": rel_diff,
        "pet_s": pet_list,
        "pet_classes": pet_class_counts(pet_list),
        "min_pet_s": _min_or_none(pet_list),
        "pet_not_comparable": int(len(all_pets) - len(pets)),
        "ssm_pet_s": ssm_list,
        "ssm_pet_classes": pet_class_counts(ssm_list),
        "ssm_min_pet_s": _min_or_none(ssm_list),
        "low_speed_share": low_speed_share(vehicles, low_speed_mps),
        "avg_travel_speed_by_vtype_mps": by_vtype,
        "collisions": int(len(coll)),
        "collision_pairs": [[r.veh_a, r.veh_b, r.first_time_s] for r in coll.itertuples(index=False)],
        "sumo_collisions": sumo_coll,
        "deadlocks": dl.count,
        "deadlock_ids": list(dl.ids),
        "gridlocks": len(dl.gridlock_ids),
        "gridlock_ids": list(dl.gridlock_ids),
    })

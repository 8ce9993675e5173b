"""Our PETs beside SUMO's SSM-device PETs for the same vehicle pairs.

The two definitions differ: SUMO takes the crossing point of the two centre lines (widened by
half the other vehicle's width) and, for merges, the start of the shared lane; ours takes the
area where the grounds swept by the two streams' vehicle bodies overlap (SPEC §7), entered when
the body first touches it and left when the body has cleared it. On straight crossings the two
nearly coincide; on turns the body's off-tracking makes our area larger, so the signed
difference depends on the mix of movements. ``python -m ncl_sumo metrics RUN_DIR`` prints both.
"""
from __future__ import annotations

import numpy as np
import pandas as pd


def pet_side_by_side(ours: pd.DataFrame, ssm: pd.DataFrame) -> pd.DataFrame:
    """Pairs found by both: ``first_id, second_id, kind, pet_s, ssm_pet_s`` (unordered pair match)."""
    if ours.empty or ssm.empty:
        return pd.DataFrame(columns=["first_id", "second_id", "kind", "pet_s", "ssm_pet_s"])
    o = ours.assign(key=[tuple(sorted(p)) for p in zip(ours.first_id, ours.second_id)])
    s = ssm.assign(key=[tuple(sorted(p)) for p in zip(ssm.ego_id, ssm.foe_id)])
    s = s.groupby("key", as_index=False).pet_s.min().rename(columns={"pet_s": "ssm_pet_s"})
    both = o.merge(s, on="key")
    return both[["first_id", "second_id", "kind", "pet_s", "ssm_pet_s"]].reset_index(drop=True)


def pet_agreement(both: pd.DataFrame, kind: str = "crossing") -> dict:
    """Median absolute and median signed (ours − SSM) difference over matched pairs of ``kind``."""
    sel = both[both.kind == kind]
    if sel.empty:
        return {"pairs": 0, "median_abs_diff_s": None, "median_diff_s": None}
    diff = (sel.pet_s - sel.ssm_pet_s).to_numpy()
    return {"pairs": int(len(sel)), "median_abs_diff_s": round(float(np.median(np.abs(diff))), 3),
            "median_diff_s": round(float(np.median(diff)), 3)}

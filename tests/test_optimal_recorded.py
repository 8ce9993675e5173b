"""Issue 13: no method's recorded total delay is below its run's minimum-delay bound, over the
recorded 100 % CAV results in docs/results (Case 1, 200 runs; the 8-vehicle case, 20 runs)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from ncl_sumo.experiments.report import optimum_table

RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"
# one frame (0.1 s): the bound's earliest arrivals are continuous, the recorded trips end on frames;
# the largest shortfall in these runs is 0.005 s
TOLERANCE_S = 0.1


@pytest.mark.parametrize("case", ["case1", "interaction8"])
def test_every_recorded_delay_is_at_least_its_bound(case):
    t = pd.read_csv(RESULTS / case / "results.csv")
    t = t[t["rop"] == 1.0]
    assert len(t) >= 20 and t["optimal_delay_s"].notna().all()
    short = t["optimal_delay_s"] - t["total_delay_s"]
    assert short.max() <= TOLERANCE_S, t.loc[short.idxmax(), ["point", "role", "seed"]].to_dict()
    # the report's table reads the same columns: every ratio at least 1 - tolerance
    rows = optimum_table({case: t})[2:]
    assert len(rows) == t.groupby(["point", "role"]).ngroups
    assert all(float(r.split("|")[7].split()[0]) >= 0.95 for r in rows)

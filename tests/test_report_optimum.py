"""REPORT.md's "distance to the optimum" table (issue 13 item 4), from results.csv's optimal_delay_s."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from ncl_sumo.experiments.report import ReportContext, optimum_table, render


def _table() -> pd.DataFrame:
    rows = []
    for seed, (d_b, d_n, bound) in enumerate([(12.0, 15.0, 10.0), (22.0, 20.0, 20.0), (9.0, 9.0, 6.0)]):
        rows.append(dict(case="case1", point="v300", role="batch", method="batch", rop=1.0, seed=seed,
                         total_delay_s=d_b, optimal_delay_s=bound, event_separation_relaxed=0))
        rows.append(dict(case="case1", point="v300", role="ncl", method="follower", rop=1.0, seed=seed,
                         total_delay_s=d_n, optimal_delay_s=bound, event_separation_relaxed=seed == 1))
    # mixed traffic: no bound, no row
    rows.append(dict(case="case1", point="rop06", role="ncl", method="ncl", rop=0.6, seed=0, total_delay_s=30.0,
                     optimal_delay_s=None, event_separation_relaxed=0))
    return pd.DataFrame(rows)


def test_ratio_per_run_then_mean_over_seeds():
    lines = optimum_table({"case1": _table()})
    assert lines[0].startswith("| case | point | method |")
    body = [[c.strip() for c in r.split("|")[1:-1]] for r in lines[2:]]
    assert [r[:4] for r in body] == [["case1", "v300", "batch", "3"], ["case1", "v300", "ncl (follower)", "3"]]
    # batch ratios 1.2, 1.1, 1.5 -> mean 1.27; the mean delay and bound are plain means
    assert body[0][4:6] == ["14.3", "12.0"] and body[0][6].startswith("1.27 [")
    assert body[1][6].startswith(f"{(1.5 + 1.0 + 1.5) / 3:.2f} [") and body[1][7] == "1"
    lo, hi = (float(x) for x in body[0][6].split("[")[1].rstrip("]").split(","))
    assert lo < 1.27 < hi


@pytest.mark.parametrize("cols", [dict(optimal_delay_s=None), dict(rop=0.6)])
def test_no_rows_without_a_bound_and_the_report_then_has_no_section(cols):
    t = _table().assign(**cols)
    assert optimum_table({"case1": t}) == []
    ctx = ReportContext(command="x", seeds=3, duration_s=120.0, net_name="n")
    assert "Distance to the optimum" not in render([], {"case1": t}, ctx, Path("."))
    assert "Distance to the optimum" in render([], {"case1": _table()}, ctx, Path("."))

"""tools/compare_best.py on a hand-made results table (no SUMO)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

TOOL = Path(__file__).resolve().parent.parent / "tools" / "compare_best.py"


def test_the_method_is_compared_with_the_best_baseline_paired_by_seed(tmp_path):
    rows = []
    for seed, (ncl, fcfs, batch) in enumerate([(4.0, 3.9, 3.8), (3.0, 3.2, 2.9), (5.0, 5.1, 4.6)]):
        rows += [{"point": "v300", "method": m, "seed": seed, "avg_travel_speed_mps": v}
                 for m, v in (("ncl", ncl), ("fcfs", fcfs), ("batch", batch))]
    pd.DataFrame(rows).to_csv(tmp_path / "results.csv", index=False)
    out = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True, check=True).stdout
    row = [c.strip() for c in out.splitlines()[-1].split("|")]
    assert row[1] == "v300" and row[5] == "fcfs"  # FCFS has the higher mean (4.07 vs 3.77)
    assert row[6].startswith("-0.067 [")  # mean of +0.1, -0.2, -0.1


def test_a_directory_without_a_table_is_one_line_and_exit_2(tmp_path):
    p = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr

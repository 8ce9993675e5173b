"""The quick preset with the paper's real methods (no substitutes), end to end through the CLI."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from ncl_sumo.cli import main as cli_main

pytestmark = pytest.mark.sumo


def test_interaction8_with_ncl_and_batch(tmp_path, xxjh_net):
    out = tmp_path / "interaction8"
    rc = cli_main(["experiment", "interaction8", "--seeds", "1", "--duration", "40", "--workers", "2", "--quiet",
                   "--net", str(xxjh_net), "--out", str(out)])
    assert rc == 0
    table = pd.read_csv(out / "results.csv")
    assert sorted(table.method) == ["batch", "ncl", "optimal"]
    assert (table.vehicles_departed == 8).all()
    assert (table.collisions == 0).all() and (table.deadlocks == 0).all()
    report = (out / "REPORT.md").read_text()
    assert "F6" in report and "## Distance to the optimum" in report  # every method over its bound
    assert list((out / "figures").glob("*.png"))

    # tools/safety_table.py reads the same runs back: one row per method, no collision.
    tool = Path(__file__).resolve().parent.parent / "tools" / "safety_table.py"
    res = subprocess.run([sys.executable, str(tool), str(tmp_path)], capture_output=True, text=True, check=True)
    rows = [r for r in res.stdout.splitlines() if r.startswith("| interaction8 |")]
    assert [r.split("|")[2].strip() for r in rows] == ["batch", "ncl", "optimal"]
    for r in rows:
        cells = [c.strip() for c in r.split("|")]
        assert cells[6] == "1" and cells[7] == "0 / 0" and cells[8] == "0"
        assert cells[11] == cells[12]  # 100 % CAV: every PET is a CAV–CAV PET
        assert int(cells[13].split()[-1]) >= 1
        assert cells[14].endswith("%") and 0.0 <= float(cells[14][:-1]) <= 100.0  # CAVs that came to a stop
    # tools/optimal_table.py: no method's recorded delay is below its run's minimum-delay bound
    # (tolerance: the bound's 0.1 s discretisation of arrival times over 8 vehicles)
    tool = tool.parent / "optimal_table.py"
    res = subprocess.run([sys.executable, str(tool), str(tmp_path)], capture_output=True, text=True, check=True)
    opt = [[c.strip() for c in r.split("|")] for r in res.stdout.splitlines() if r.startswith("| interaction8 |")]
    assert [r[3] for r in opt] == ["batch", "ncl", "optimal"]
    for r in opt:
        delay, lower = float(r[5]), float(r[6])
        assert lower > 0 and delay >= lower - 8 * 0.1
    ncl = [c.strip() for c in rows[1].split("|")]
    assert float(ncl[12]) >= 1.31 and ncl[13].startswith("0 of")  # the shared separation, 1.4 s


def test_safety_table_reports_an_unreadable_run_in_one_line(tmp_path):
    run_dir = tmp_path / "case1" / "runs" / "ncl_rop1_v300_s0"
    run_dir.mkdir(parents=True)
    (run_dir / "metrics.json").write_text("{not json")
    tool = Path(__file__).resolve().parent.parent / "tools" / "safety_table.py"
    res = subprocess.run([sys.executable, str(tool), str(tmp_path)], capture_output=True, text=True)
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.count("\n") == 1 and "unreadable" in res.stderr and "Traceback" not in res.stderr

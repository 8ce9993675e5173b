"""The quick preset with the paper's real methods (no substitutes), end to end through the CLI."""
from __future__ import annotations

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
    assert sorted(table.method) == ["batch", "ncl"]
    assert (table.vehicles_departed == 8).all()
    assert (table.collisions == 0).all() and (table.deadlocks == 0).all()
    report = (out / "REPORT.md").read_text()
    assert "F6" in report
    assert list((out / "figures").glob("*.png"))

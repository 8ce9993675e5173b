"""calibrate(): every output on generated junction data, atomic publishing, clear errors."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.calibration import clustering, pipeline
from ncl_sumo.calibration.pipeline import CalibrationSettings, calibrate
from ncl_sumo.calibration.synthetic import synthetic_tracks, write_interaction_csv
from ncl_sumo.config import AGGRESSIVE, CONSERVATIVE, NORMAL, DriverPopulation
from ncl_sumo.errors import UserError

FAST = CalibrationSettings(k_max=3)  # small runs: fewer K-means fits
OUTPUTS = {"clusters.csv", "clusters.md", "elbow.png", "irl.csv", "irl.md", "driver_types.json", "events.csv",
           "vehicles.csv", "summary.json"}


def _csv(tmp_path: Path, n: int, seed: int = 0) -> Path:
    df, _, _ = synthetic_tracks(n, np.random.default_rng(seed))
    return write_interaction_csv(df, tmp_path / f"tracks_{n}_{seed}.csv")


def test_calibrate_100_vehicles_writes_everything(tmp_path: Path) -> None:
    csv = _csv(tmp_path, 100)
    start = time.perf_counter()
    result = calibrate([csv], tmp_path / "out")
    wall_s = time.perf_counter() - start
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} == OUTPUTS
    assert [p.name for p in tmp_path.iterdir() if "partial" in p.name] == []

    # The driver-types file is what the simulator reads: the three Table-1 types, in v* order. Their
    # θ_safety rises (0.3, 1.4, 2.6) but the intervals do not resolve it (the first is not identified):
    # named neutrally, and the report says why.
    population = DriverPopulation.load(out / "driver_types.json")
    assert [t.name for t in population.hv_types] == ["type_1", "type_2", "type_3"]
    assert "θ_safety order not resolved" in result.naming
    for t, paper in zip(population.hv_types, (AGGRESSIVE, NORMAL, CONSERVATIVE)):
        assert t.v0_mps == pytest.approx(paper.v0_mps, rel=0.1) and t.vstar_mps == pytest.approx(paper.vstar_mps, rel=0.1)
        assert all(np.isfinite(t.theta)) and min(t.theta) >= 0.0
    assert population.hv_types == result.population.hv_types

    table1 = pd.read_csv(out / "clusters.csv")
    assert list(table1.columns) == ["cluster", "vehicles", *clustering.FEATURE_NAMES, *clustering.STYLE_NAMES]
    np.testing.assert_allclose(table1["speed_mean_mps"], [t.v0_mps for t in population.hv_types], rtol=1e-3)
    table3 = pd.read_csv(out / "irl.csv")
    np.testing.assert_allclose(table3[["efficiency", "comfort", "safety"]].to_numpy(),
                               [t.theta for t in population.hv_types], rtol=1e-3)
    assert (table3["decision_points"] > 0).all() and set(table3["theta_source"]) == {"cluster"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tracks"] == 100 and summary["k"] == 3 and summary["events"] == result.n_events > 0
    assert summary["clustered_vehicles"] == table1["vehicles"].sum() == len(pd.read_csv(out / "vehicles.csv"))
    events = pd.read_csv(out / "events.csv")
    assert len(events) == result.n_events and (events["pet_s"] < 3.0).all()
    types = json.loads((out / "driver_types.json").read_text())["hv_types"]
    assert all(len(t["theta_interval"]) == 3 and set(t["theta_identified"]) == {"efficiency", "comfort", "safety"}
               for t in types)
    irl_md = (out / "irl.md").read_text()
    assert "Fit quality" in irl_md and "held-out" in irl_md
    assert "Stability: adjusted Rand index" in (out / "clusters.md").read_text()
    assert {"mean_log_likelihood", "uniform_log_likelihood", "top1_rate", "chance_rate",
            "heldout_log_likelihood"} <= set(table3.columns)
    print(f"\ncalibrate on 100 vehicles: {wall_s:.1f} s, stages {result.timings_s}")


def test_a_failed_run_leaves_nothing_that_looks_complete(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    csv = _csv(tmp_path, 25, seed=1)

    def broken(*_args: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(clustering, "plot_elbow", broken)
    with pytest.raises(RuntimeError):
        calibrate([csv], tmp_path / "out", settings=FAST)
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name != csv.name] == []


def test_rerun_replaces_outputs_and_a_failed_rerun_keeps_the_old_ones(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    csv = _csv(tmp_path, 25, seed=2)
    out = tmp_path / "out"
    calibrate([csv], out, settings=CalibrationSettings(k_max=3, k=2))
    assert json.loads((out / "summary.json").read_text())["k"] == 2
    (out / "notes.txt").write_text("mine")
    calibrate([csv], out, settings=CalibrationSettings(k_max=3, k=3))
    assert json.loads((out / "summary.json").read_text())["k"] == 3
    assert (out / "notes.txt").read_text() == "mine"  # files that are not ours are left alone
    monkeypatch.setattr(pipeline, "irl_table", lambda *a: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError):
        calibrate([csv], out, settings=CalibrationSettings(k_max=3, k=1))
    assert json.loads((out / "summary.json").read_text())["k"] == 3
    assert len(DriverPopulation.load(out / "driver_types.json").hv_types) == 3


def test_forced_k_names_types_by_speed_rank(tmp_path: Path) -> None:
    result = calibrate([_csv(tmp_path, 25, seed=3)], tmp_path / "out", settings=CalibrationSettings(k_max=2, k=2))
    assert [t.name for t in result.population.hv_types] == ["type_1", "type_2"]
    assert result.population.hv_types[0].v0_mps > result.population.hv_types[1].v0_mps


def test_data_without_interactions_is_a_user_error(tmp_path: Path) -> None:
    df, _, _ = synthetic_tracks(3, np.random.default_rng(4), mean_headway_s=200.0)  # far apart in time
    csv = write_interaction_csv(df, tmp_path / "lonely.csv")
    with pytest.raises(UserError, match="no interaction events"):
        calibrate([csv], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_bad_settings_and_output_path(tmp_path: Path) -> None:
    with pytest.raises(UserError):
        CalibrationSettings(irl_method="newton")
    with pytest.raises(UserError):
        CalibrationSettings(k=9)
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match="not a directory"):
        calibrate([_csv(tmp_path, 3)], tmp_path / "file")


def test_results_do_not_depend_on_the_order_of_the_input_files(tmp_path: Path) -> None:
    a, b = _csv(tmp_path, 30, seed=5), _csv(tmp_path, 30, seed=6)
    one = calibrate([a, b], tmp_path / "ab", settings=FAST)
    two = calibrate([b, a], tmp_path / "ba", settings=FAST)
    assert one.clusters.name_of() == two.clusters.name_of()
    assert one.population == two.population

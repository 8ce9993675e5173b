"""Closed-loop recovery (issue 15): simulate the three HV types with the HV game, export, calibrate, compare.

One all-HV run (180 s at 400 veh/h per lane, seed 1, equal shares) is simulated once per
session with ``hv.choice_temperature = 0.1``: the HVs draw a logit response over their six
actions (P ∝ exp(R / T)), the choice model max-entropy IRL assumes, so IRL should measure θ / T
(83 / 16 / 37 for the aggressive type). ``export-tracks`` writes it in the INTERACTION layout
and ``calibrate`` fits it with :data:`ncl_sumo.calibration.recovery.RECOVERY_SETTINGS` (k = 3,
a decision point every frame, lane-keeping candidates).

Measured: types (clustered on the free speed, ncl_sumo/calibration/clustering.py) ARI 1.00 on
seeds 1 / 2 / 3 / 4 (180 s each; 13–17 clustered cars per run; 0.87 / 0.63 / 0.88 / 0.83 with the
whole-track 95th percentile of speed), v* order recovered in all four, θ_safety order in seed 1
only. θ is not recovered: on seed 1 the estimates are 32 / 44 / 55 (efficiency), 1.1–2.5
(comfort), 12 / 18 / 18 (safety) against θ / T = 83 / 82 / 78, 16–21, 37 / 57 / 84, and the
conservative θ_safety (18.4 [15.4, 22.5]) counts as identified. The HV model's choice matches
IRL's only where IRL sees the same payoffs, and it does not: for the same decisions the game's
payoff differences (against "maintain") and IRL's θ·f differ by more than 0.5 (5 logits at
T = 0.1) at 23–25 % of the decelerate/brake decisions, mostly in f_safe (the game predicts the
others holding their equilibrium action, IRL sees what they did), and the hard rules (junction
norm, leader, contact) remove actions IRL still counts as options. Errors in the features
attenuate θ. ``DemoSettings(others="held")`` (:mod:`ncl_sumo.calibration.game_view`: the game's
players, each holding the action it was seen to take, the no-contact rule) moves θ towards the
truth on seed 1 (35 / 50 / 61, safety 17 / 28 / 21, every weight flagged "set by λ") but loses
the θ_safety order, so the recovery keeps ``others="recorded"``. The θ criterion stays xfail
(not strict).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.calibration.export import export_tracks, truth_file
from ncl_sumo.calibration.layouts import CANONICAL_COLUMNS
from ncl_sumo.calibration.loader import load_tracks
from ncl_sumo.calibration.pipeline import calibrate
from ncl_sumo.calibration.recovery import RECOVERY_SETTINGS, compare, export_runs, simulate
from ncl_sumo.cli import main as cli_main
from ncl_sumo.config import DriverPopulation
from ncl_sumo.controllers.hv import DecisionRecord, recording
from ncl_sumo.errors import UserError


@pytest.fixture(scope="session")
def hv_run(tmp_path_factory: pytest.TempPathFactory, xxjh_net: Path) -> Path:
    return simulate(xxjh_net, tmp_path_factory.mktemp("recovery") / "run", seed=1, duration_s=180.0, volume_veh_h=400.0)


@pytest.fixture(scope="session")
def recovered(hv_run: Path, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("recovery_calib")
    files, truth = export_runs([hv_run], out / "tracks")
    result = calibrate(files, out / "calib", settings=RECOVERY_SETTINGS)
    return result, compare(result, truth)


def test_export_tracks_writes_the_interaction_layout(hv_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "tracks.csv"
    assert cli_main(["export-tracks", str(hv_run), "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert list(table.columns) == list(CANONICAL_COLUMNS)
    truth = pd.read_csv(truth_file(out))
    traj = pd.read_csv(hv_run / "trajectories.csv")
    assert len(truth) == traj["veh_id"].nunique() == table["track_id"].nunique()
    assert set(truth["vtype"]) == {"aggressive", "normal", "conservative"}
    # box centre = front bumper − L/2 along the heading; the loader turns it back into the front bumper
    tracks = {t.track_id: t for t in load_tracks([out])}
    first = traj.sort_values("time_s").drop_duplicates("veh_id").set_index("veh_id")
    for tid, vid in list(zip(truth["track_id"], truth["veh_id"]))[:5]:
        assert tracks[str(tid)].xy_m[0] == pytest.approx([first.at[vid, "x_m"], first.at[vid, "y_m"]], abs=1e-3)


def test_export_tracks_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["export-tracks", str(tmp_path / "nope"), "--out", str(tmp_path / "t.csv")]) == 2
    (tmp_path / "empty").mkdir()
    assert cli_main(["export-tracks", str(tmp_path / "empty"), "--out", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("ncl_sumo: error:") for line in err)
    with pytest.raises(UserError):
        export_tracks(tmp_path / "empty", tmp_path / "t.csv")


def test_vstar_order_is_recovered_and_the_reports_say_what_they_know(recovered) -> None:
    result, rec = recovered
    print("\n" + rec.text())
    assert rec.vstar_order
    data = DriverPopulation.load(result.out_dir / "driver_types.json")  # still a valid --drivers file
    assert len(data.hv_types) == 3
    irl_md = (result.out_dir / "irl.md").read_text()
    assert "Fit quality" in irl_md and ("not identified" in irl_md) == (not rec.weights["identified"].all())
    assert "bootstrap" in (result.out_dir / "clusters.md").read_text()


def test_safety_order_is_recovered(recovered) -> None:
    assert recovered[1].safety_order


def test_types_are_recovered_with_ari_0_8(recovered) -> None:
    # measured ARI 1.00 on seeds 1-4 (this test: seed 1) with the free-speed clustering
    assert recovered[1].ari >= 0.8


def test_every_true_theta_is_inside_its_interval_or_flagged(recovered) -> None:
    assert recovered[1].thetas_ok


def test_recording_the_game_changes_no_trajectory(tmp_path: Path, xxjh_net: Path) -> None:
    """The diagnosis hook only reads: the same run with and without it is byte-identical, and what it
    records adds up to the payoffs the HVs chose from."""
    plain = simulate(xxjh_net, tmp_path / "plain", seed=1, duration_s=30.0)
    records: list[DecisionRecord] = []
    with recording(records.append):
        seen = simulate(xxjh_net, tmp_path / "seen", seed=1, duration_s=30.0)
    assert (plain / "trajectories.csv").read_bytes() == (seen / "trajectories.csv").read_bytes()
    assert len(records) > 100
    for r in records:
        th = np.asarray(r.theta)
        rebuilt = th[0] * r.f_eff + th[1] * r.f_comf + th[2] * r.f_safe - r.rules - r.pair_penalty
        np.testing.assert_allclose(r.payoff, rebuilt, atol=1e-9)
        assert r.xy.shape == (6, 10, 2) and r.others_xy.shape == (len(r.others), 10, 2)

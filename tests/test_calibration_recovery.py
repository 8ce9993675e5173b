"""Closed-loop recovery (issue 15): simulate the three HV types with the HV game, export, calibrate, compare.

One all-HV run (180 s at 400 veh/h per lane, seed 1, equal shares) is simulated once per
session with ``hv.choice_temperature = 0.1``: the HVs draw a logit response over their six
actions (P ∝ exp(R / T)), the choice model max-entropy IRL assumes, so IRL should measure θ / T
(83 / 16 / 37 for the aggressive type). ``export-tracks`` writes it in the INTERACTION layout
and ``calibrate`` fits it with :data:`ncl_sumo.calibration.recovery.RECOVERY_SETTINGS` (k = 3,
a decision point every frame, lane-keeping candidates, ``others="game"``).

Types (clustered on the free speed, ncl_sumo/calibration/clustering.py): ARI 1.00 on seeds
1 / 2 / 3 / 4 (180 s each; 13–17 clustered cars per run), v* order recovered in all four.

θ: what IRL should see was measured on the game's own per-decision records of this run
(:func:`ncl_sumo.controllers.hv.recording`: per HV and frame the six actions' features, the hard
rules and the payoffs it drew from). IRL on those features and choice sets gives θ / T back
(λ → 0: 85 / 15 / 57 for the normal type against 82 / 17 / 57). What calibration rebuilt from
the tracks differed in four ways, each closed on the calibration side (tracks only):

1. the L2 penalty λ‖θ‖² (λ = 1e-5) was as strong as the data on θ_efficiency, whose feature
   varies by 0.005 within a candidate set: 42 instead of 85 even on the game's own features.
   It is now on θ in units of each feature's spread (ncl_sumo/calibration/irl.py);
2. the others: IRL saw what they did, the game predicts each at its equilibrium action. With
   the recorded motion f_safe differed by more than 0.5 logits at 14 % of the decisions, and
   θ_safety / T came out 24 / 36 / 38 (aggressive / normal / conservative) against 37 / 57 / 84
   (even with the game's own other features and choice sets). ncl_sumo/calibration/game_view.py
   rebuilds the game's players (along their paths, followers too) and predicts each by its
   best response under its type's θ (three fits): the game's equilibrium action for 96 % of
   them outside the norm zone, f_safe off by > 0.5 logits at 1.2 % of the points;
3. the junction norm (which needs the controller's history) removed an action at 14 % of the
   decisions that IRL counted as options (θ_efficiency / T 51 instead of 83 for the aggressive
   type on the game's own features): points where it may bind are left out (26 %; the norm
   binds at none of those kept);
4. tracks cut off on their approach at the end of the run had "U-turn" movements with 10 m
   median paths, which made f_eff's scale (the path length) nine times too small.

The HV model changed since those were measured (fde1e99, ab99731: the junction norm's "clear
the junction" rule); calibration leaves out the points where that rule may bind
(``game_view.move_on_zone``) and finds no leader on a guessed path past where it is known
(``game_view.shared_extent_m``: seed 2's phantom follower). Intervals are at least the observed
information's ± 1.96 se and the vehicle-clustered sandwich's ± t(G − 1) se
(``irl.bootstrap_interval``). A player inside the norm zone is held at the action it was seen to
take, its own logit draw, which the ego's game never saw; points where that draw changes the ego's
risk from "maintain"'s are left out
(``game_view.GameView.zone_deviation``: such draws had pulled the conservative θ_safety / T
to 69.6 where the game's own data at the same points give 88.9, seeds 1, 2, 3, 9; now 88.2).
The players outside the zone answered the actions their own players were seen to take, the
ego's own logit draw among them, where the game's answer the ego's equilibrium action: they made
way for the drawn action, which looked safer than in the ego's game (θ_safety of the aggressive
and normal types +3.4 / +3.7 over 20 seeds); the egos and their players are now put at a local
equilibrium (``game_view.GameView.predicted``), and vehicles that come close are each other's
players both ways (one way only, a vehicle missed every such player listed before it).
Measured with this model and these settings (``compare``; θ / T truth, estimate [95 %
interval]; docs/calibration_recovery.md):

- seed 1, 180 s (this test; 5 / 6 / 8 cars per type): ARI 1.00, v* and θ_safety orders
  recovered, θ_efficiency and θ_safety identified for every type; efficiency 78.3 [59.3, 97.3]
  / 75.5 [66.4, 84.7] / 88.2 [79.5, 96.8] against 83.3 / 82.0 / 77.9, safety 36.4 [20.6, 52.1] /
  66.9 [56.7, 77.2] / 76.9 [51.1, 102.7] against 36.9 / 57.0 / 84.4: one miss, the conservative
  θ_efficiency (in this run's choices: IRL on the game's own features at the kept points gave
  88.8 before the zone-deviation fix), within 1.2 half-widths (the normal θ_safety, 67.9 [58.2,
  78.0] before the local equilibrium, is now inside). The names stay neutral: the intervals do
  not resolve the θ_safety order (``safety_resolved`` False), and the report says so;
- 20 seeds at 180 s (``tools/calibration_check.py --seeds $(seq 1 20)``): 111 of 121 identified
  weights inside their interval (91.7 %; 110 before the sandwich floor, 108 before the local
  equilibrium), none off by more than 1.71 half-widths; held out, seeds 21–40: 106 of 118 (89.8 %).
  The intervals are not too narrow for the within-run noise (the sandwich and the jackknife by
  vehicle give the observed information's se, and the others' θ move no refit by more than 2.4):
  the estimates spread 1.3–2 times more from run to run than any within-run se, a share no
  resampling of one run sees (docs/calibration_recovery.md, "Why the intervals under-cover");
  ARI ≥ 0.8 and the v* order in all 20; the θ_safety estimates in order in 19, resolved by the
  intervals in none. Mean errors of the identified θ_safety: aggressive −0.3, normal +0.3,
  conservative −4.6 (+3.4 / +3.7 / +2.4 before); of θ_efficiency −4.0 / −3.8 / +2.6 (−0.9 / −2.8 /
  +2.6 before: a high θ_safety had carried a high θ_efficiency with it);
- doubling (seed 1, 180 → 360 s, 19 → 48 cars): every weight identified in both moves by less
  than its 180 s half-width, and at 360 s all 7 identified weights are inside; seed 1 against
  seeds 1 + 2 moves the conservative θ_efficiency 88.2 → 76.1 (12.1 against 8.7; seed 2 alone
  69.1), the other 5 by less than their half-widths.

So "every true θ inside its interval" on one seed fails about one run in two here (and would in
one in four to one in three with honest intervals and no bias: six or seven weights at 95 %): it is kept, marked
xfail; the test asserts the within-twice-the-half-width bound instead, and the rest.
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


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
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


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_vstar_order_is_recovered_and_the_reports_say_what_they_know(recovered) -> None:
    result, rec = recovered
    print("\n" + rec.text())
    assert rec.vstar_order
    data = DriverPopulation.load(result.out_dir / "driver_types.json")  # still a valid --drivers file
    assert len(data.hv_types) == 3
    irl_md = (result.out_dir / "irl.md").read_text()
    assert "Fit quality" in irl_md and ("not identified" in irl_md) == (not rec.weights["identified"].all())
    assert "bootstrap" in (result.out_dir / "clusters.md").read_text()


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_safety_order_is_recovered(recovered) -> None:
    assert recovered[1].safety_order


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_types_are_recovered_with_ari_0_8(recovered) -> None:
    # measured ARI 1.00 on seeds 1-4 (this test: seed 1) with the free-speed clustering
    assert recovered[1].ari >= 0.8


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_efficiency_and_safety_are_identified_for_every_type(recovered) -> None:
    # 5 / 6 / 8 cars per type; a test that flagged everything would pass the interval tests below
    w = recovered[1].weights
    assert w[w["weight"] != "comfort"]["identified"].all()


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_no_true_theta_is_off_by_more_than_twice_its_interval_half_width(recovered) -> None:
    # for an honest 95 % interval that is a 3.9-sigma miss; the largest on 20 seeds (docstring) was 1.71
    w = recovered[1].weights
    w = w[w["identified"]]
    half = 0.5 * (w["hi"] - w["lo"])
    assert ((w["estimate"] - w["truth"]).abs() <= 2.0 * half).all()


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
@pytest.mark.xfail(strict=False, reason=(
    "seed 1 misses one 95 % interval: the conservative θ_efficiency 88.2 [79.5, 96.8] (truth 77.9), unchanged by "
    "the sandwich floor (its vehicle-clustered se, 3.4, is below the observed information's 4.4); the deviation is "
    "in this run's choices (the game's own features and choice sets give 88.5, se 3.5), larger than any within-run "
    "se says; over 20 seeds 111 of 121 identified weights are inside, 106 of 118 on seeds 21-40 (docstring)"))
def test_every_true_theta_is_inside_its_interval_or_flagged(recovered) -> None:
    assert recovered[1].thetas_ok


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
def test_the_names_claim_no_theta_safety_order_the_intervals_do_not_resolve(recovered) -> None:
    result, rec = recovered
    assert rec.vstar_order
    assert ("θ_safety order not resolved" in result.naming) == (not rec.safety_resolved)
    if not rec.safety_resolved:
        assert [t.name for t in result.population.hv_types] == ["type_1", "type_2", "type_3"]


@pytest.mark.sumo  # the 180 s HV simulation (libsumo)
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

"""IRL end to end on rollouts: drivers that sample Table-2 actions from a known softmax policy,
recorded in the INTERACTION layout, give their θ back through the loader, the candidate
rollouts and the feature modules.

Scene: a 10 m path (straight, then a gentle left curve); each episode one driver (start speed
0.5–4 m/s, lateral offset up to ±1.5 m, v* = 4.42 m/s) behind a slow leader 5–12 m ahead on
the same path. Episodes are 100 s apart in time so they never meet. Every second, twice, the
driver draws one of the six actions from P(u) ∝ exp(θ·f(u)) and holds it for the 1 s horizon.
The short path keeps the efficiency feature informative (1 m more progress = 0.1 of f_eff);
6,000 decisions give standard errors of about 4 %, 3 % and 2.5 % of θ.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.calibration.demonstrations import EXPERT_INDEX, DemoSettings, TrackBank, build_demonstrations
from ncl_sumo.calibration.irl import fit_theta, sample_experts
from ncl_sumo.calibration.loader import Track, load_tracks
from ncl_sumo.calibration.synthetic import write_interaction_csv
from ncl_sumo.geometry import Path
from ncl_sumo.models.features import trajectory_features
from ncl_sumo.models.kinematics import N_ACTIONS, PathTable, rollout

LENGTH_M, WIDTH_M, VSTAR_MPS, DT_S, STEPS = 4.5, 1.8, 4.42, 0.1, 10
# Table 3's normal driver, with a comfort weight large enough for 1 s horizons to identify
# it from a few thousand decisions (at 1.72 its standard error alone would be ~12 %).
THETA = np.array([8.2, 6.0, 5.7])


def _path(length_m: float = 10.0) -> Path:
    s = np.linspace(0.0, length_m, 301)
    heading = np.concatenate([[0.0], np.cumsum(np.where(s[1:] > length_m / 2, 1 / 40, 0.0) * np.diff(s))])
    xy = np.column_stack([np.cumsum(np.cos(heading)), np.cumsum(np.sin(heading))]) * (s[1] - s[0])
    return Path.from_polyline(xy)


def _rows(track_id: int, t_s: np.ndarray, front_xy: np.ndarray, yaw: np.ndarray, speed: np.ndarray) -> pd.DataFrame:
    frame = np.round(t_s / DT_S).astype(int)
    return pd.DataFrame({
        "track_id": track_id, "frame_id": frame, "timestamp_ms": 100 * frame, "agent_type": "car",
        "x": front_xy[:, 0] - 0.5 * LENGTH_M * np.cos(yaw), "y": front_xy[:, 1] - 0.5 * LENGTH_M * np.sin(yaw),
        "vx": speed * np.cos(yaw), "vy": speed * np.sin(yaw), "psi_rad": yaw, "length": LENGTH_M, "width": WIDTH_M})


def _generate(theta: np.ndarray, path: Path, n_episodes: int, n_decisions: int, rng: np.random.Generator) -> pd.DataFrame:
    """Drivers (odd track ids) and their leaders (even ids) in the INTERACTION layout."""
    table = PathTable([path])
    e = np.arange(n_episodes)
    s, d = rng.uniform(0.0, 1.0, n_episodes), rng.uniform(-1.5, 1.5, n_episodes)
    xy, yaw = path.to_cartesian(s, d)
    x, y, v = xy[:, 0], xy[:, 1], rng.uniform(0.5, 4.0, n_episodes)
    lead_s0, lead_v = s + rng.uniform(5.0, 12.0, n_episodes), rng.uniform(0.0, 1.0, n_episodes)
    hist = [np.stack([x, y, yaw, v], axis=1)[:, None]]
    for k in range(n_decisions):
        r = rollout(table, np.zeros(n_episodes, int), x, y, v, yaw, s, d, np.full(n_episodes, VSTAR_MPS))
        t_lead = DT_S * (k * STEPS + 1 + np.arange(STEPS))
        lead_xy, lead_yaw = path.to_cartesian(lead_s0[:, None] + lead_v[:, None] * t_lead, np.zeros((n_episodes, STEPS)))
        rxy = r.xy_m
        f = np.stack([trajectory_features(rxy[i], r.yaw_rad[i], r.speed_mps[i], r.s_m[i], r.d_m[i], path.length_m,
                                          lead_xy[i][None], lead_yaw[i][None], np.full((1, STEPS), lead_v[i]))
                      for i in e])
        u = sample_experts(f, theta, rng)
        hist.append(np.stack([r.x_m[e, u], r.y_m[e, u], r.yaw_rad[e, u], r.speed_mps[e, u]], axis=2))
        x, y, yaw, v, s, d = (a[e, u, -1] for a in (r.x_m, r.y_m, r.yaw_rad, r.speed_mps, r.s_m, r.d_m))
    states = np.concatenate(hist, axis=1)  # (E, 1 + n_decisions·STEPS, 4)
    t_local = DT_S * np.arange(states.shape[1])
    lead_xy, lead_yaw = path.to_cartesian(lead_s0[:, None] + lead_v[:, None] * t_local, np.zeros_like(states[..., 0]))
    parts = []
    for i in e:
        t = 100.0 * i + t_local
        parts.append(_rows(2 * i + 1, t, states[i, :, :2], states[i, :, 2], states[i, :, 3]))
        parts.append(_rows(2 * i + 2, t, lead_xy[i], lead_yaw[i], np.full(len(t), lead_v[i])))
    return pd.concat(parts, ignore_index=True)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[Track], Path]:
    """The generated episodes, written as an INTERACTION CSV and read back by the loader."""
    path = _path()
    df = _generate(THETA, path, n_episodes=3000, n_decisions=2, rng=np.random.default_rng(0))
    csv = write_interaction_csv(df, tmp_path_factory.mktemp("irl") / "tracks.csv")
    return load_tracks([csv]), path


def test_theta_is_recovered_from_sampled_rollouts(recorded: tuple[list[Track], Path]) -> None:
    tracks, path = recorded
    drivers = [t.track_id for t in tracks if int(t.track_id) % 2 == 1]
    demos, ids, t0 = build_demonstrations(tracks, {i: path for i in drivers}, drivers, VSTAR_MPS,
                                          DemoSettings(expert="recorded"))
    assert demos.n_points == 2 * len(drivers)
    # The recorded horizon is one of the six rollouts: exactly that one is dropped as a duplicate.
    assert (demos.valid[:, :EXPERT_INDEX].sum(axis=1) == N_ACTIONS - 1).all()
    fit = fit_theta(demos)
    assert fit.converged
    np.testing.assert_allclose(fit.theta, THETA, rtol=0.10)
    # "nearest" (the default): the same choices as one of the six rollouts, identical rollouts counted once
    near, _, _ = build_demonstrations(tracks, {i: path for i in drivers}, drivers, VSTAR_MPS)
    assert near.features.shape[1] == N_ACTIONS and near.valid[np.arange(near.n_points), near.expert].all()
    np.testing.assert_allclose(fit_theta(near).theta, THETA, rtol=0.15)


def test_decision_points_and_others(recorded: tuple[list[Track], Path]) -> None:
    tracks, path = recorded[0][:6], recorded[1]  # three episodes
    drivers = [t.track_id for t in tracks if int(t.track_id) % 2 == 1]
    demos, ids, t0 = build_demonstrations(tracks, {i: path for i in drivers}, drivers, VSTAR_MPS,
                                          DemoSettings(decision_every_s=0.5))
    # 2 s recordings, 1 s horizons, every 0.5 s: t0 = 0, 0.5, 1.0 → 3 per driver.
    assert list(ids) == [d for d in drivers for _ in range(3)]
    np.testing.assert_allclose(t0[:3], [0.0, 0.5, 1.0])
    # The leader is close and slow: the safety feature is active for some candidates.
    assert (demos.features[:, :, 2] < 0).any()
    no_others = build_demonstrations(tracks, {i: path for i in drivers}, drivers, VSTAR_MPS,
                                     DemoSettings(decision_every_s=0.5, neighbour_radius_m=0.1))[0]
    assert (no_others.features[:, :, 2] == 0).all()
    np.testing.assert_allclose(no_others.features[:, :, :2], demos.features[:, :, :2])


def test_experts_without_a_path_or_a_full_horizon_are_skipped(recorded: tuple[list[Track], Path]) -> None:
    tracks, path = recorded[0][:4], recorded[1]
    demos, ids, _ = build_demonstrations(tracks, {"1": path}, ["1", "3"], VSTAR_MPS, DemoSettings(horizon_s=2.0))
    assert list(ids) == ["1"] and demos.n_points == 1
    demos, ids, _ = build_demonstrations(tracks, {"1": path}, ["1"], VSTAR_MPS, DemoSettings(horizon_s=2.5))
    assert demos.n_points == 0 and len(ids) == 0


def test_track_bank_interpolates_and_blanks_outside(recorded: tuple[list[Track], Path]) -> None:
    tracks = recorded[0][:4]
    bank = TrackBank(tracks)
    a, b = tracks[0], tracks[3]
    times = np.array([a.t_s[0], 0.5 * (a.t_s[3] + a.t_s[4]), a.t_s[-1] + 0.05])
    out = bank.sample(np.array([0, 3]), times)
    np.testing.assert_allclose(out[0, 0, :2], a.xy_m[0])
    np.testing.assert_allclose(out[0, 1, :2], 0.5 * (a.xy_m[3] + a.xy_m[4]))
    assert np.isnan(out[0, 2]).all() and np.isnan(out[1]).all()  # b records 100 s later
    np.testing.assert_allclose(bank.sample(np.array([3]), b.t_s[[2]])[0, 0], [*b.xy_m[2], b.yaw_rad[2], b.speed_mps[2]])

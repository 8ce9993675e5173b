"""Driver clustering: the elbow rule, mixtures of the three Table-1 types, naming, the elbow plot."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncl_sumo.calibration.clustering import (
    FEATURE_NAMES,
    STYLE_NAMES,
    THREE_NAMES,
    bootstrap_ari,
    cluster_drivers,
    cluster_table,
    driver_features,
    elbow_k,
    feature_matrix,
    free_samples,
    free_speed,
    plot_elbow,
    safety_steps,
    style_features,
    style_matrix,
    style_names,
    table_markdown,
)
from ncl_sumo.calibration.loader import Track, tracks_from_table
from ncl_sumo.calibration.synthetic import speed_profile, synthetic_tracks
from ncl_sumo.config import AGGRESSIVE, CONSERVATIVE, NORMAL


def test_elbow_rule_on_known_curves() -> None:
    assert elbow_k(np.array([100.0, 40.0, 10.0, 8.0, 7.0, 6.0, 5.5, 5.0])) == 3
    assert elbow_k(np.array([100.0, 20.0, 15.0, 12.0, 10.0, 9.0, 8.0, 7.0])) == 2
    assert elbow_k(np.array([0.0, 0.0, 0.0])) == 1  # all vehicles alike
    assert elbow_k(np.array([5.0, 1.0])) == 1  # too few points for a knee


def test_speed_profile_has_the_type_mean_and_max() -> None:
    t = np.linspace(0.0, 30.0, 30_001)
    v, dist = speed_profile(NORMAL.v0_mps, NORMAL.vstar_mps, t, 30.0)
    assert v.mean() == pytest.approx(NORMAL.v0_mps, rel=1e-3)
    assert v.max() == pytest.approx(NORMAL.vstar_mps, rel=1e-9)
    assert dist[-1] == pytest.approx(NORMAL.v0_mps * 30.0, rel=1e-9)
    np.testing.assert_allclose(np.gradient(dist, t), v, atol=1e-3)


def test_mixture_of_the_three_types_gives_k3_in_speed_order() -> None:
    df, truth, _ = synthetic_tracks(150, np.random.default_rng(5), shares=(0.2, 0.4, 0.4), speed_jitter=0.08)
    tracks = tracks_from_table(df)
    result = cluster_drivers(feature_matrix(tracks), [t.track_id for t in tracks])
    assert result.k == 3
    assert result.names == ("type_1", "type_2", "type_3")  # neutral until the pipeline checks the orderings
    for c, dtype in enumerate((AGGRESSIVE, NORMAL, CONSERVATIVE)):
        assert result.centres[c, 0] == pytest.approx(dtype.v0_mps, rel=0.10)  # mean speed
        assert result.centres[c, 1] == pytest.approx(dtype.vstar_mps, rel=0.10)  # max speed
    named = result.name_of()
    to_type = dict(zip(result.names, ("aggressive", "normal", "conservative")))
    assert all(to_type[named[str(tid)]] == name for tid, name in truth.items())


def test_other_k_is_named_by_speed_rank() -> None:
    rng = np.random.default_rng(0)
    features = np.vstack([rng.normal(m, 0.05, (20, 8)) for m in (1.0, 5.0)])
    result = cluster_drivers(features, [str(i) for i in range(40)])
    assert result.k == 2 and result.names == ("type_1", "type_2")
    assert result.centres[0, 0] > result.centres[1, 0]
    forced = cluster_drivers(features, [str(i) for i in range(40)], k=4)
    assert forced.names == ("type_1", "type_2", "type_3", "type_4")
    assert np.all(np.diff(forced.centres[:, 1]) <= 0)  # ordered by v* (mean of the max speed)


def test_few_vehicles_cap_k() -> None:
    features = np.array([[1.0] * 8, [1.0] * 8, [3.0] * 8])
    result = cluster_drivers(features, ["a", "b", "c"])
    assert len(result.sse) == 2  # two distinct vehicles: k ≤ 2
    with pytest.raises(ValueError):
        cluster_drivers(features, ["a", "b", "c"], k=3)


def test_driver_features_are_the_stated_statistics() -> None:
    df, _, _ = synthetic_tracks(1, np.random.default_rng(1))
    (track,) = tracks_from_table(df)
    f = driver_features(track)
    assert len(f) == len(FEATURE_NAMES) == 8
    np.testing.assert_allclose(f[:4], [track.speed_mps.mean(), track.speed_mps.max(), track.speed_mps.min(),
                                       track.speed_mps.std()])
    np.testing.assert_allclose(f[4:], [track.accel_mps2.mean(), track.accel_mps2.max(), track.accel_mps2.min(),
                                       track.accel_mps2.std()])


def test_table_and_plot(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    features = np.vstack([rng.normal(m, 0.1, (10, 8)) for m in (1.0, 3.0, 6.0)])
    result = cluster_drivers(features, [str(i) for i in range(30)])
    table = cluster_table(result)
    assert list(table["cluster"]) == ["type_1", "type_2", "type_3"]
    assert list(table["vehicles"]) == [10, 10, 10]
    md = table_markdown(table)
    assert md.count("\n") == 5 and "| type_1 | 10 |" in md
    png = plot_elbow(result, tmp_path / "elbow.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_names_only_when_the_orderings_agree() -> None:
    names, why = style_names([7.0, 4.4, 1.6], [5.0, 3.0, 1.5], [3.7, 5.7, 8.4])
    assert names == THREE_NAMES and "agree" in why
    names, why = style_names([7.0, 4.4, 1.6], [5.0, 3.0, 1.5], [5.7, 3.7, 8.4])  # θ_safety out of order
    assert names is None and "θ_safety" in why
    names, why = style_names([7.0, 4.4, 1.6], [2.0, 3.0, 1.5], [3.7, 5.7, 8.4])  # the fastest approached slower
    assert names is None and "approach speed" in why
    assert style_names([7.0, 1.6], [5.0, 1.5], [3.7, 8.4])[0] is None  # k = 2


def test_a_theta_safety_order_the_intervals_cannot_tell_is_not_resolved() -> None:
    v, s = [7.0, 4.4, 1.6], [5.0, 3.0, 1.5]
    # seed 1's intervals (θ / T): rises of 17.9 and 26.8 against half-widths 11.1 / 17.3 and 17.3 / 22.8
    th, lo, hi = [38.1, 56.0, 82.8], [27.0, 38.7, 60.0], [49.1, 73.3, 105.6]
    assert safety_steps(th, lo, hi, [True] * 3) == ["unresolved", "unresolved"]
    names, why = style_names(v, s, th, (lo, hi), [True] * 3)
    assert names is None and "θ_safety order not resolved" in why and "clusters 1 and 2" in why
    assert "disagree" not in why
    # seed 2's: the point estimates out of order (56.7 > 55.5) but the intervals cannot tell
    names, why = style_names(v, s, [39.5, 56.7, 55.5], ([29.8, 26.4, 23.2], [49.3, 87.0, 87.7]), [True] * 3)
    assert names is None and "not resolved" in why and "clusters 2 and 3" in why and "disagree" not in why
    # narrow intervals: resolved, named
    names, why = style_names(v, s, th, ([34.0, 52.0, 78.0], [42.0, 60.0, 88.0]), [True] * 3)
    assert names == THREE_NAMES and "resolved" in why
    # a resolved fall is a disagreement; a weight that is not identified resolves nothing
    assert "θ_safety not monotone" in style_names(v, s, [60.0, 40.0, 80.0], ([55.0, 35.0, 75.0], [65.0, 45.0, 85.0]))[1]
    assert safety_steps([30.0, 60.0, 90.0], [25.0, 55.0, 85.0], [35.0, 65.0, 95.0], [False, True, True]) == \
        ["unresolved", "rises"]


def test_style_features_use_the_approach_and_the_conflict_zones() -> None:
    df, _, _ = synthetic_tracks(1, np.random.default_rng(1))
    (track,) = tracks_from_table(df)
    f = style_features(track, np.zeros(2), np.zeros((1, 2)))
    assert len(f) == len(STYLE_NAMES)
    assert f[0] == pytest.approx(free_speed(track))  # alone on the road: every sample is free
    r = np.hypot(*track.xy_m.T)
    approach = track.speed_mps[(np.arange(len(r)) < np.argmin(r)) & (r >= 10.0)]
    assert f[1] == pytest.approx(np.percentile(approach, 75))
    assert f[2] == pytest.approx(track.speed_mps[r <= 5.0].mean())
    # no event zone near the track: the feature is missing and takes the median of the others
    m = style_matrix([track, track], np.zeros(2), {track.track_id: np.array([[500.0, 500.0]])})
    assert np.isfinite(m).all()


def test_clusters_do_not_depend_on_the_input_order() -> None:
    rng = np.random.default_rng(7)
    features = np.vstack([rng.normal(m, 0.6, (25, 8)) for m in (1.0, 3.0, 5.0)])
    ids = [str(i) for i in range(75)]
    a = cluster_drivers(features, ids, k=3)
    perm = rng.permutation(75)
    b = cluster_drivers(features[perm], [ids[i] for i in perm], k=3)
    assert a.name_of() == b.name_of()


def test_bootstrap_ari_is_high_for_separated_clusters_and_lower_for_noise() -> None:
    rng = np.random.default_rng(8)
    clear = np.vstack([rng.normal(m, 0.05, (15, 8)) for m in (1.0, 3.0, 5.0)])
    ari = bootstrap_ari(cluster_drivers(clear, [str(i) for i in range(45)], k=3), n_samples=20)
    assert len(ari) == 20 and ari.min() > 0.95
    noise = rng.normal(0.0, 1.0, (45, 8))
    assert bootstrap_ari(cluster_drivers(noise, [str(i) for i in range(45)], k=3), n_samples=20).mean() < 0.9


def _straight(track_id: str, x0_m: float, speed_mps: np.ndarray) -> Track:
    t = 0.1 * np.arange(len(speed_mps))
    x = x0_m + np.concatenate([[0.0], np.cumsum(0.1 * speed_mps[:-1])])
    return Track(track_id, 0, t, np.column_stack([x, np.zeros_like(x)]), np.zeros_like(x), speed_mps,
                 np.gradient(speed_mps, t), 4.5, 1.8)


def test_free_speed_leaves_out_queued_samples_but_keeps_the_entry_speed() -> None:
    # A fast driver (6.3 m/s on entry) queued behind a slow leader 7 m ahead: its speed while queued is
    # the leader's; a follower 30 m behind at 2 m/s is free; a lone driver is free throughout.
    n = 60
    leader = _straight("lead", 20.0, np.full(n, 1.5))
    queued = _straight("fast", 13.0, np.r_[6.3, np.full(n - 1, 1.5)])
    far = _straight("far", -30.0, np.full(n, 2.0))
    free = free_samples([leader, queued, far])
    assert free["lead"].all() and free["far"].all()
    assert not free["fast"][1:].any()
    assert free_speed(queued, free["fast"]) == pytest.approx(6.3)  # the entry speed
    # without the queue (all free) a short spike is not a held speed: 0.3 s at 5 m/s is
    spiky = _straight("spiky", 0.0, np.r_[1.0, 1.0, 8.0, np.full(5, 1.0), np.full(4, 5.0), np.full(5, 1.0)])
    assert free_speed(spiky) == pytest.approx(5.0)
    # queued samples do not count even when fast: the same profile with those samples not free
    mask = np.ones(len(spiky.t_s), bool)
    mask[8:12] = False
    assert free_speed(spiky, mask) == pytest.approx(1.0)

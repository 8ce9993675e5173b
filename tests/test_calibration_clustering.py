"""Driver clustering: the elbow rule, mixtures of the three Table-1 types, naming, the elbow plot."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncl_sumo.calibration.clustering import (
    FEATURE_NAMES, cluster_drivers, cluster_table, driver_features, elbow_k, feature_matrix, plot_elbow, table_markdown)
from ncl_sumo.calibration.loader import tracks_from_table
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
    assert result.names == ("aggressive", "normal", "conservative")
    for c, dtype in enumerate((AGGRESSIVE, NORMAL, CONSERVATIVE)):
        assert result.centres[c, 0] == pytest.approx(dtype.v0_mps, rel=0.10)  # mean speed
        assert result.centres[c, 1] == pytest.approx(dtype.vstar_mps, rel=0.10)  # max speed
    named = result.name_of()
    assert all(named[str(tid)] == name for tid, name in truth.items())


def test_other_k_is_named_by_speed_rank() -> None:
    rng = np.random.default_rng(0)
    features = np.vstack([rng.normal(m, 0.05, (20, 8)) for m in (1.0, 5.0)])
    result = cluster_drivers(features, [str(i) for i in range(40)])
    assert result.k == 2 and result.names == ("type_1", "type_2")
    assert result.centres[0, 0] > result.centres[1, 0]
    forced = cluster_drivers(features, [str(i) for i in range(40)], k=4)
    assert forced.names == ("type_1", "type_2", "type_3", "type_4")
    assert np.all(np.diff(forced.centres[:, 0]) <= 0)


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
    assert list(table["cluster"]) == ["aggressive", "normal", "conservative"]
    assert list(table["vehicles"]) == [10, 10, 10]
    md = table_markdown(table)
    assert md.count("\n") == 5 and "| aggressive | 10 |" in md
    png = plot_elbow(result, tmp_path / "elbow.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

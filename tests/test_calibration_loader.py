"""Trajectory loading: the INTERACTION layout, adapters, and one-line errors for bad files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.calibration.layouts import CANONICAL_COLUMNS, LAYOUTS, Layout, register_layout
from ncl_sumo.calibration.loader import load_tracks, read_table
from ncl_sumo.errors import UserError


def _rows(track_id: int, n: int = 5, t0_ms: int = 0, speed: float = 2.0, agent: str = "car") -> pd.DataFrame:
    t = t0_ms + 100 * np.arange(n)
    return pd.DataFrame({
        "track_id": track_id, "frame_id": t // 100, "timestamp_ms": t, "agent_type": agent,
        "x": speed * t / 1000.0, "y": 0.0, "vx": speed, "vy": 0.0, "psi_rad": 0.0, "length": 4.0, "width": 2.0})


def _write(tmp_path: Path, df: pd.DataFrame, name: str = "tracks.csv") -> Path:
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


def _error(path: Path, **kwargs: object) -> str:
    with pytest.raises(UserError) as info:
        load_tracks([path], **kwargs)  # type: ignore[arg-type]
    message = str(info.value)
    assert "\n" not in message
    return message


def test_interaction_file_gives_front_bumper_tracks(tmp_path: Path) -> None:
    df = pd.concat([_rows(1), _rows(2, t0_ms=200, speed=3.0), _rows(3, agent="pedestrian/bicycle")])
    tracks = load_tracks([_write(tmp_path, df)])
    assert [t.track_id for t in tracks] == ["1", "2"]  # pedestrians dropped by default
    t2 = tracks[1]
    np.testing.assert_allclose(t2.t_s, [0.2, 0.3, 0.4, 0.5, 0.6])
    # Box centre x = 3 t; the front bumper is half a length (2 m) ahead along ψ = 0.
    np.testing.assert_allclose(t2.xy_m[:, 0], 3.0 * t2.t_s + 2.0)
    np.testing.assert_allclose(t2.speed_mps, 3.0)
    np.testing.assert_allclose(t2.accel_mps2, 0.0, atol=1e-12)
    assert (t2.length_m, t2.width_m) == (4.0, 2.0)


def test_agent_types_none_keeps_everything_and_several_files_are_prefixed(tmp_path: Path) -> None:
    a = _write(tmp_path, pd.concat([_rows(1), _rows(3, agent="pedestrian/bicycle")]), "a.csv")
    b = _write(tmp_path, _rows(1), "b.csv")
    tracks = load_tracks([a, b], agent_types=None)
    assert [(t.track_id, t.source) for t in tracks] == [("0:1", 0), ("0:3", 0), ("1:1", 1)]


def test_missing_file(tmp_path: Path) -> None:
    msg = _error(tmp_path / "nope.csv")
    assert "not found" in msg and "nope.csv" in msg


def test_missing_columns_names_them_and_the_other_layouts(tmp_path: Path) -> None:
    msg = _error(_write(tmp_path, _rows(1).drop(columns=["vx", "psi_rad"])))
    assert "vx, psi_rad" in msg and "id_t_xy" in msg


def test_nan_value(tmp_path: Path) -> None:
    df = _rows(1)
    df.loc[2, "y"] = np.nan
    msg = _error(_write(tmp_path, df))
    assert "'y'" in msg and "track 1" in msg


def test_non_numeric_value(tmp_path: Path) -> None:
    df = _rows(1).astype({"x": object})
    df.loc[1, "x"] = "abc"
    assert "'x'" in _error(_write(tmp_path, df))


def test_nan_in_dropped_agent_types_is_fine(tmp_path: Path) -> None:
    ped = _rows(9, agent="pedestrian/bicycle")
    ped["psi_rad"] = np.nan  # INTERACTION leaves these empty for pedestrians
    assert len(load_tracks([_write(tmp_path, pd.concat([_rows(1), ped]))])) == 1


def test_time_going_backwards_within_a_track(tmp_path: Path) -> None:
    df = _rows(1)
    df.loc[3, "timestamp_ms"] = 100
    msg = _error(_write(tmp_path, df))
    assert "goes backwards" in msg and "track 1" in msg


def test_repeated_time_within_a_track(tmp_path: Path) -> None:
    df = _rows(1)
    df.loc[3, "timestamp_ms"] = df.loc[2, "timestamp_ms"]
    assert "repeats" in _error(_write(tmp_path, df))


def test_interleaved_tracks_are_not_backwards(tmp_path: Path) -> None:
    df = pd.concat([_rows(1), _rows(2)]).sort_values(["timestamp_ms", "track_id"])  # sorted by frame
    assert len(load_tracks([_write(tmp_path, df)])) == 2


def test_single_frame_overall(tmp_path: Path) -> None:
    df = pd.concat([_rows(1, n=1), _rows(2, n=1)])
    assert "one frame" in _error(_write(tmp_path, df))


def test_no_cars(tmp_path: Path) -> None:
    msg = _error(_write(tmp_path, _rows(1, agent="truck")))
    assert "no rows with agent_type" in msg and "truck" in msg


def test_non_positive_size(tmp_path: Path) -> None:
    df = _rows(1)
    df["width"] = 0.0
    assert "width" in _error(_write(tmp_path, df))


def test_unknown_layout_and_no_files(tmp_path: Path) -> None:
    assert "known layouts" in _error(_write(tmp_path, _rows(1)), layout="bogus")
    with pytest.raises(UserError):
        load_tracks([])


def test_unreadable_csv(tmp_path: Path) -> None:
    path = tmp_path / "empty.csv"
    path.write_text("")
    assert "not a readable CSV" in _error(path)


def test_id_t_xy_adapter_derives_speed_and_heading(tmp_path: Path) -> None:
    t = np.arange(0.0, 2.0, 0.1)
    df = pd.DataFrame({"id": "a", "t": t, "x": 1.0, "y": 5.0 + 4.0 * t})  # north at 4 m/s
    table = read_table(_write(tmp_path, df), layout="id_t_xy")
    assert tuple(table.columns) == CANONICAL_COLUMNS
    np.testing.assert_allclose(table["vy"], 4.0, atol=1e-9)
    np.testing.assert_allclose(table["psi_rad"], np.pi / 2, atol=1e-9)
    track = load_tracks([_write(tmp_path, df)], layout="id_t_xy")[0]
    np.testing.assert_allclose(track.xy_m[:, 1], 5.0 + 4.0 * t + 4.5 / 2, atol=1e-6)  # front bumper, default length


def test_id_t_xy_adapter_reports_its_own_errors(tmp_path: Path) -> None:
    df = pd.DataFrame({"id": [1, 1, 1], "t": [0.0, 0.2, 0.1], "x": 0.0, "y": [0.0, 1.0, 2.0]})
    msg = _error(_write(tmp_path, df), layout="id_t_xy")
    assert "goes backwards" in msg and "tracks.csv" in msg


def test_a_registered_adapter_is_used_by_name(tmp_path: Path) -> None:
    def convert(raw: pd.DataFrame) -> pd.DataFrame:
        out = raw.rename(columns={"veh": "track_id", "ms": "timestamp_ms"})
        out["frame_id"] = out["timestamp_ms"] // 100
        out["agent_type"] = "car"
        for col, value in (("y", 0.0), ("vx", 1.0), ("vy", 0.0), ("psi_rad", 0.0), ("length", 4.0), ("width", 2.0)):
            out[col] = value
        return out.loc[:, list(CANONICAL_COLUMNS)]

    register_layout(Layout("test_veh_ms_x", ("veh", "ms", "x"), convert))
    try:
        df = pd.DataFrame({"veh": 7, "ms": [0, 100, 200], "x": [0.0, 0.1, 0.2]})
        (track,) = load_tracks([_write(tmp_path, df)], layout="test_veh_ms_x")
        assert track.track_id == "7" and np.allclose(track.xy_m[:, 0], [2.0, 2.1, 2.2])
    finally:
        LAYOUTS.pop("test_veh_ms_x")

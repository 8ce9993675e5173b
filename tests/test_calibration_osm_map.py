"""The minimal Lanelet2 OSM reader: projection, centre lines, lane sequences, paths from a map."""
from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np
import pytest
from scipy.integrate import quad

from ncl_sumo.calibration.loader import tracks_from_table
from ncl_sumo.calibration.osm_map import lane_paths, lanelet_centre_lines, utm_xy
from ncl_sumo.calibration.paths import expected_paths
from ncl_sumo.calibration.pipeline import CalibrationSettings, calibrate
from ncl_sumo.calibration.synthetic import Junction4, synthetic_tracks, write_interaction_csv
from ncl_sumo.errors import UserError

HALF_LANE_M = 1.6


def _bounds(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right bounds of a lane along ``centre`` (n, 2)."""
    tangent = np.gradient(centre, axis=0)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) / np.hypot(*tangent.T)[:, None]
    return centre + HALF_LANE_M * normal, centre - HALF_LANE_M * normal


def _write_osm(path: FsPath, lanes: list[tuple[np.ndarray, np.ndarray]], latlon: bool = False) -> FsPath:
    """An OSM file with one lanelet per (left, right) pair; coordinates as local_x/local_y tags or lat/lon."""
    nodes, ways, rels = [], [], []
    nid = 0
    for k, bounds in enumerate(lanes):
        refs = []
        for pts in bounds:
            ids = []
            for x, y in pts:
                nid += 1
                if latlon:  # ~1e-5 deg per metre near (0, 0): exact values do not matter, only the projection
                    nodes.append(f'<node id="{nid}" lat="{y * 9.0e-6:.12f}" lon="{x * 9.0e-6:.12f}"/>')
                else:
                    nodes.append(f'<node id="{nid}" lat="0" lon="0"><tag k="local_x" v="{x:.4f}"/>'
                                 f'<tag k="local_y" v="{y:.4f}"/></node>')
                ids.append(nid)
            wid = 100000 + len(ways)
            ways.append(f'<way id="{wid}">' + "".join(f'<nd ref="{i}"/>' for i in ids) + "</way>")
            refs.append(wid)
        rels.append(f'<relation id="{k + 1}"><member type="way" role="left" ref="{refs[0]}"/>'
                    f'<member type="way" role="right" ref="{refs[1]}"/><tag k="type" v="lanelet"/></relation>')
    path.write_text('<?xml version="1.0"?>\n<osm version="0.6">\n' + "\n".join(nodes + ways + rels) + "\n</osm>\n")
    return path


def _line(a: tuple[float, float], b: tuple[float, float], n: int = 20) -> np.ndarray:
    return np.linspace(a, b, n)


def test_utm_projection_known_values() -> None:
    x, y = utm_xy(np.array(0.0), np.array(0.0), 31)  # the INTERACTION maps' origin
    assert (float(x), float(y)) == pytest.approx((166021.4431, 0.0), abs=1e-3)
    # On the central meridian the northing is k0 times the meridian arc.
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    arc, _ = quad(lambda p: a * (1 - e2) / (1 - e2 * np.sin(p) ** 2) ** 1.5, 0.0, np.radians(40.0))
    x, y = utm_xy(np.array(40.0), np.array(3.0), 31)
    assert float(x) == pytest.approx(500000.0, abs=1e-6) and float(y) == pytest.approx(0.9996 * arc, abs=1e-3)


def test_centre_lines_follow_the_driving_direction(tmp_path: FsPath) -> None:
    east = _bounds(_line((-40.0, 0.0), (-5.0, 0.0)))
    flipped_right = (east[0], east[1][::-1])  # right bound stored against the left one
    west_centre = _line((40.0, 3.2), (-40.0, 3.2))
    west_left, west_right = _bounds(west_centre)
    west_stored_backwards = (west_left[::-1], west_right[::-1])  # both ways run west → east
    lanes = lanelet_centre_lines(_write_osm(tmp_path / "m.osm", [flipped_right, west_stored_backwards]))
    np.testing.assert_allclose(lanes["1"][[0, -1]], [[-40.0, 0.0], [-5.0, 0.0]], atol=1e-3)
    np.testing.assert_allclose(lanes["2"][[0, -1]], [[40.0, 3.2], [-40.0, 3.2]], atol=1e-3)


def test_lane_sequences_branch_at_a_junction(tmp_path: FsPath) -> None:
    approach = _line((-40.0, 0.0), (-5.0, 0.0))
    straight = _line((-5.0, 0.0), (40.0, 0.0))
    ang = np.linspace(np.pi / 2, 0.0, 20)
    right_turn = np.column_stack([-5.0 + 5.0 * np.cos(ang), -5.0 + 5.0 * np.sin(ang)])  # to (0, -5), heading south
    osm = _write_osm(tmp_path / "m.osm", [_bounds(c) for c in (approach, straight, right_turn)])
    paths = lane_paths(osm)
    ends = sorted(tuple(np.round(p.xy_m[-1], 1)) for p in paths)
    assert len(paths) == 2 and ends == [(0.0, -5.0), (40.0, 0.0)]
    assert all(tuple(np.round(p.xy_m[0], 1)) == (-40.0, 0.0) for p in paths)


def _junction_map(tmp_path: FsPath, latlon: bool = False) -> FsPath:
    """Junction4 as lanelets: approach, connector (one per movement) and exit lanes."""
    j = Junction4()
    lanes = []
    for arm in range(4):
        other = (arm + 2) % 4
        p = j.movement_path(arm, other)
        r0 = j.arm_length_m  # the straight path's first 40 m are the approach lane, its last 40 m the exit lane
        lanes.append(_bounds(p.point(np.linspace(0.0, r0, 30))))
        lanes.append(_bounds(p.point(np.linspace(p.length_m - r0, p.length_m, 30))))
        for turn in (1, 2, 3):
            q = j.movement_path(arm, (arm + turn) % 4)
            lanes.append(_bounds(q.point(np.linspace(r0, q.length_m - r0, 30))))
    return _write_osm(tmp_path / ("junction_latlon.osm" if latlon else "junction.osm"), lanes, latlon)


def test_tracks_take_their_movement_from_the_map(tmp_path: FsPath) -> None:
    paths = lane_paths(_junction_map(tmp_path))
    assert len(paths) == 12
    df, _, truth = synthetic_tracks(40, np.random.default_rng(0))
    tracks = tracks_from_table(df)
    chosen = expected_paths(tracks, paths)
    assert set(chosen) == {t.track_id for t in tracks}
    j = Junction4()
    for tid, path in chosen.items():
        true_path = j.movement_path(*truth[int(tid)])
        assert np.abs(true_path.to_frenet(path.xy_m)[1]).max() < 0.05


def test_latlon_nodes_are_projected(tmp_path: FsPath) -> None:
    local = lanelet_centre_lines(_junction_map(tmp_path))
    projected = lanelet_centre_lines(_junction_map(tmp_path, latlon=True))
    x0, _ = utm_xy(np.array(0.0), np.array(0.0), 31)
    for key, line in local.items():
        lat, lon = line[:, 1] * 9.0e-6, line[:, 0] * 9.0e-6
        x, y = utm_xy(lat, lon, 31)
        np.testing.assert_allclose(projected[key], np.column_stack([x - x0, y]), atol=0.05)


def test_map_errors(tmp_path: FsPath) -> None:
    with pytest.raises(UserError, match="not found"):
        lane_paths(tmp_path / "none.osm")
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><node")
    with pytest.raises(UserError, match="not OSM XML"):
        lane_paths(bad)
    empty = tmp_path / "empty.osm"
    empty.write_text('<osm><node id="1" lat="0" lon="0"/></osm>')
    with pytest.raises(UserError, match="no lanelets"):
        lane_paths(empty)


def test_calibrate_with_a_map(tmp_path: FsPath) -> None:
    df, _, _ = synthetic_tracks(25, np.random.default_rng(1))
    csv = write_interaction_csv(df, tmp_path / "tracks.csv")
    result = calibrate([csv], tmp_path / "out", map_file=_junction_map(tmp_path), settings=CalibrationSettings(k_max=3))
    assert (tmp_path / "out" / "driver_types.json").is_file()
    assert '"map": ' in (tmp_path / "out" / "summary.json").read_text()
    assert all(min(t.theta) >= 0 for t in result.population.hv_types)

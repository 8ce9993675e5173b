import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.geometry import Path, heading_from_sumo_deg, sumo_angle_deg, wrap_angle


def quarter_turn(radius_m: float = 12.0) -> Path:
    th = np.linspace(-np.pi / 2, 0.0, 40)
    arc = np.c_[radius_m * np.cos(th), radius_m * np.sin(th) + radius_m]
    return Path.from_polyline(np.vstack([[-30.0, 0.0], arc[0] - [1e-3, 0], arc, [radius_m, radius_m + 30.0]]))


def test_straight_path_is_exact():
    p = Path.from_polyline(np.array([[0.0, 0.0], [50.0, 0.0]]))
    xy, h = p.to_cartesian(np.array([10.0, 25.0]), np.array([1.0, -0.5]))
    np.testing.assert_allclose(xy, [[10.0, 1.0], [25.0, -0.5]], atol=1e-12)
    np.testing.assert_allclose(h, 0.0, atol=1e-12)
    assert p.length_m == 50.0


def test_curvature_of_arc_is_one_over_radius():
    p = quarter_turn(12.0)
    s_mid = 30.0 + 0.25 * np.pi * 12.0
    assert abs(float(p.curvature(s_mid)) - 1 / 12.0) < 0.005


def test_extension_beyond_the_end_follows_the_end_tangent():
    p = Path.from_polyline(np.array([[0.0, 0.0], [10.0, 0.0]]))
    xy, _ = p.to_cartesian(13.0, 0.0)
    np.testing.assert_allclose(xy, [13.0, 0.0], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(s=st.floats(0.5, 67.0), d=st.floats(-1.6, 1.6))
def test_frenet_round_trip(s, d):
    p = quarter_turn(12.0)
    xy, _ = p.to_cartesian(s, d)
    s2, d2 = p.to_frenet(xy)
    assert abs(float(s2) - s) < 2e-3
    assert abs(float(d2) - d) < 2e-3


@settings(max_examples=200, deadline=None)
@given(s=st.floats(-10.0, 80.0), d=st.floats(-1.6, 1.6))
def test_one_point_converts_bit_for_bit_as_in_an_array(s, d):
    """The scalar shortcut of to_cartesian must not change a trajectory by one bit."""
    p = quarter_turn(12.0)
    xy, h = p.to_cartesian(s, d)
    xy_arr, h_arr = p.to_cartesian(np.array([s, 0.0]), np.array([d, 0.0]))
    assert xy.tolist() == xy_arr[0].tolist() and float(h) == float(h_arr[0])


@given(st.floats(-720, 720))
def test_sumo_angle_round_trip(angle_deg):
    back = sumo_angle_deg(heading_from_sumo_deg(angle_deg))
    assert abs(float(wrap_angle(np.radians(back - angle_deg)))) < 1e-9


def test_sumo_angle_convention():
    assert float(sumo_angle_deg(np.pi / 2)) == 0.0  # math +y is north
    assert float(sumo_angle_deg(0.0)) == 90.0  # math +x is east


def test_sumo_style_corners_are_rounded_within_the_kinematic_limit():
    # netconvert's default left turn: four chords meeting at 0.39 rad corners (R = 9.2 m).
    th = np.linspace(0.0, np.pi / 2, 5)
    arc = np.c_[9.2 * np.sin(th), 9.2 * (1.0 - np.cos(th))]
    pts = np.vstack([[-40.0, 0.0], arc, [9.2, 49.2]])
    raw_len = 40.0 + float(np.sum(np.hypot(*np.diff(arc, axis=0).T))) + 40.0
    raw = Path.from_polyline(pts)
    p = Path.from_polyline(pts, ("in", "via", "out"), np.array([0.0, 40.0, raw_len - 40.0]), np.ones(3),
                           smoothing_m=1.0)
    assert np.abs(raw.curvature_1pm).max() > 0.3
    assert np.abs(p.curvature_1pm).max() < 0.25  # below the HV tracking's 1 / 4 m
    # Straight ends are untouched; the turn's centre line moves by about a decimetre.
    np.testing.assert_allclose(p.point(np.array([0.0, 30.0])), [[-40.0, 0.0], [-10.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(p.xy_m[-1], [9.2, 49.2], atol=1e-9)
    assert np.abs(raw.to_frenet(p.xy_m)[1]).max() < 0.2
    # Lane starts follow the smoothed path; the SUMO length is kept.
    assert abs(p.lane_start_s_m[1] - 40.0) < 0.05
    assert abs(p.sumo_length_m - raw_len) < 1e-3 and p.length_m < raw_len - 0.1

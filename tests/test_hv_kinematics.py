"""Unicycle step (Eq. 1), action set (Table 2), path table and tracked rollouts [D3]."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scenes import curved_path, straight_path

from ncl_sumo.models.kinematics import (
    ACCELERATE,
    ACTIONS,
    BRAKE,
    CAUTION_RANK,
    DECELERATE,
    MAINTAIN,
    TURN_LEFT,
    TURN_RIGHT,
    PathTable,
    TrackingParams,
    rollout,
    unicycle_step,
)

CURVE = curved_path(radius_m=12.0)
LINE = straight_path(80.0, (5.0, -3.0), 0.3)


def test_action_set_is_table_2() -> None:
    expected = {MAINTAIN: (0, 0), ACCELERATE: (2, 0), DECELERATE: (-2, 0), BRAKE: (-4, 0),
                TURN_LEFT: (0, np.pi / 4), TURN_RIGHT: (0, -np.pi / 4)}
    for k, (a, w) in expected.items():
        assert ACTIONS[k] == pytest.approx((a, w))


def test_caution_order_brake_decelerate_maintain_turn_accelerate() -> None:
    r = CAUTION_RANK
    assert r[BRAKE] < r[DECELERATE] < r[MAINTAIN] < min(r[TURN_LEFT], r[TURN_RIGHT])
    assert max(r[TURN_LEFT], r[TURN_RIGHT]) < r[ACCELERATE]
    assert sorted(r.tolist()) == list(range(6))


@given(x=st.floats(-100, 100), y=st.floats(-100, 100), v=st.floats(0, 10), g=st.floats(-4, 4),
       a=st.floats(-4, 2), w=st.floats(-1, 1))
def test_unicycle_step_is_eq_1_with_speed_clamp(x: float, y: float, v: float, g: float, a: float, w: float) -> None:
    out = unicycle_step(np.array([x, y, v, g]), np.array([a, w]), 0.1, vstar_mps=6.0)
    assert out[0] == pytest.approx(x + v * np.cos(g) * 0.1)
    assert out[1] == pytest.approx(y + v * np.sin(g) * 0.1)
    assert out[2] == pytest.approx(min(max(v + a * 0.1, 0.0), 6.0))
    assert out[3] == pytest.approx(g + w * 0.1)


def test_unicycle_step_broadcasts_states_against_actions() -> None:
    states = np.array([[0.0, 0.0, 1.0, 0.0], [1.0, 1.0, 2.0, np.pi / 2]])
    out = unicycle_step(states[:, None, :], ACTIONS[None], 0.1)
    assert out.shape == (2, 6, 4)
    assert out[1, BRAKE, 2] == pytest.approx(1.6)
    assert out[0, TURN_LEFT, 3] == pytest.approx(np.pi / 40)


@settings(max_examples=50, deadline=None)
@given(s=st.floats(-10.0, 100.0), d=st.floats(-2.0, 2.0))
def test_path_table_matches_path(s: float, d: float) -> None:
    table = PathTable([LINE, CURVE])
    x, y, h = table.to_cartesian(np.array([1]), np.array([s]), np.array([d]))
    xy, heading = CURVE.to_cartesian(s, d)
    assert (x[0], y[0]) == pytest.approx(tuple(xy), abs=1e-9)
    assert h[0] == pytest.approx(float(heading), abs=1e-12)
    assert table.frame(np.array([1]), np.array([s]))[3][0] == pytest.approx(float(CURVE.curvature(s)), abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(s=st.floats(0.0, 78.0), d=st.floats(-1.5, 1.5), ds=st.floats(-0.5, 0.5))
def test_path_table_projection_inverts_frenet(s: float, d: float, ds: float) -> None:
    table = PathTable([CURVE])
    idx = np.array([0])
    x, y, _ = table.to_cartesian(idx, np.array([s]), np.array([d]))
    s2, d2 = table.project(idx, x, y, np.array([s + ds]), iterations=2)
    assert s2[0] == pytest.approx(s, abs=1e-3)
    assert d2[0] == pytest.approx(d, abs=1e-3)


def _roll(path, s: float, v: float, vstar: float, d: float = 0.0, horizon_s: float = 1.0):
    table = PathTable([path])
    xy, h = path.to_cartesian(s, d)
    return rollout(table, np.array([0]), np.array([xy[0]]), np.array([xy[1]]), np.array([v]), np.array([float(h)]),
                   np.array([s]), np.array([d]), np.array([vstar]), horizon_s=horizon_s)


def test_rollout_shapes_and_longitudinal_motion_on_a_straight() -> None:
    r = _roll(LINE, 10.0, 3.0, 4.42)
    assert r.states.shape == (1, 6, 10, 4)
    assert r.s_m.shape == r.d_m.shape == (1, 6, 10)
    t = 0.1 * np.arange(1, 11)
    assert r.s_m[0, MAINTAIN] == pytest.approx(10.0 + 3.0 * t)
    assert r.speed_mps[0, ACCELERATE, -1] == pytest.approx(4.42)        # clamped at v* [D2]
    assert r.speed_mps[0, BRAKE].min() == 0.0                            # never below 0
    assert np.all(np.diff(r.s_m[0, BRAKE]) >= -1e-9)
    assert r.accel_mps2[0, BRAKE, 0] == pytest.approx(-4.0)
    assert r.accel_mps2[0, BRAKE, -1] == 0.0                             # stopped: nothing applied
    assert np.abs(r.d_m[0, :TURN_LEFT]).max() < 1e-9


def test_turn_actions_deviate_to_their_side_and_maintain_does_not() -> None:
    r = _roll(CURVE, 25.0, 4.0, 4.42)
    assert r.d_m[0, TURN_LEFT, -1] > 0.5
    assert r.d_m[0, TURN_RIGHT, -1] < -0.5
    assert np.abs(r.d_m[0, MAINTAIN]).max() < 0.05


def test_maintain_follows_a_curve_and_frenet_stays_consistent_with_xy() -> None:
    r = _roll(CURVE, 28.0, 4.42, 4.42, horizon_s=4.0)         # through the arc start at s = 30
    assert np.abs(r.d_m[0, MAINTAIN]).max() < 0.1
    for a in range(6):  # turn actions end > 2 m off the path: the one-step projection is cm-exact there
        s_ref, d_ref = CURVE.to_frenet(r.xy_m[0, a])
        tol = 1e-2 if a in (TURN_LEFT, TURN_RIGHT) else 1e-4
        assert np.abs(s_ref - r.s_m[0, a]).max() < tol
        assert np.abs(d_ref - r.d_m[0, a]).max() < tol


def test_tracking_pulls_an_offset_vehicle_back_to_its_path() -> None:
    r = _roll(LINE, 5.0, 4.0, 4.42, d=1.0, horizon_s=5.0)
    assert abs(r.d_m[0, MAINTAIN, -1]) < 0.1
    assert np.all(np.abs(r.d_m[0, MAINTAIN]) <= 1.0 + 1e-9)   # critically damped: no overshoot past start


def test_rollout_of_several_vehicles_equals_separate_rollouts() -> None:
    table = PathTable([LINE, CURVE])
    starts = [(LINE, 0, 12.0, 0.3, 2.0), (CURVE, 1, 31.0, -0.4, 4.0)]
    rows = []
    for path, k, s, d, v in starts:
        xy, h = path.to_cartesian(s, d)
        rows.append((k, xy[0], xy[1], v, float(h), s, d))
    cols = [np.array(c) for c in zip(*rows)]
    both = rollout(table, cols[0].astype(int), *cols[1:], np.array([4.42, 4.42]))
    for m, (path, _, s, d, v) in enumerate(starts):
        alone = _roll(path, s, v, 4.42, d=d)
        assert both.states[m] == pytest.approx(alone.states[0], abs=1e-9)


def test_tracking_params_are_checked() -> None:
    with pytest.raises(ValueError):
        TrackingParams(settle_length_m=0.0)
    with pytest.raises(ValueError):
        rollout(PathTable([LINE]), np.array([0]), *([np.zeros(1)] * 6), np.ones(1), horizon_s=0.15)


def test_a_stopped_vehicle_cannot_turn_on_the_spot() -> None:
    r = _roll(CURVE, 31.0, 0.0, 4.42)
    yaw0 = float(CURVE.heading(31.0))
    assert r.yaw_rad[0, TURN_LEFT] == pytest.approx(np.full(10, yaw0))
    moving = _roll(CURVE, 31.0, 1.0, 4.42)
    rate = np.diff(moving.yaw_rad[0, TURN_LEFT]) / 0.1
    assert np.abs(rate).max() <= moving.speed_mps[0, TURN_LEFT].max() * TrackingParams().max_curvature_1pm + 1e-9

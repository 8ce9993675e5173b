"""Reward features f = [f_eff, f_comf, f_safe] (SPEC §2, [D5]) on plain trajectories."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.config import NORMAL, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.models.features import (
    COMFORT,
    EFFICIENCY,
    SAFETY,
    FeatureParams,
    Footprints,
    box_contact_depth,
    disc_radius_m,
    inverse_ttc,
    max_risk,
    reward,
    trajectory_features,
)

R2 = 2.0 * float(disc_radius_m(VEHICLE_LENGTH_M, VEHICLE_WIDTH_M))  # contact distance of two disc centres
T = 10


def _fp(x: float, y: float, yaw: float, v: float) -> Footprints:
    return Footprints(np.array([x]), np.array([y]), np.array([yaw]), np.array([v]))


def _series(fp: Footprints) -> Footprints:
    """One-sample time series (time on a new last axis)."""
    return Footprints(*(np.asarray(v)[:, None] for v in (fp.x_m, fp.y_m, fp.yaw_rad, fp.speed_mps)))


def _line(x0: float, y0: float, yaw: float, v: float, n: int = T, dt: float = 0.1):
    """A constant-velocity trajectory sampled at t = dt..n·dt: (T, 2) xy, (T,) yaw, (T,) speed."""
    t = dt * np.arange(1, n + 1)
    xy = np.column_stack([x0 + v * np.cos(yaw) * t, y0 + v * np.sin(yaw) * t])
    return xy, np.full(n, yaw), np.full(n, v)


def _features(ego, others, s_end: float = 50.0, d=None, length: float = 100.0, **kw) -> np.ndarray:
    xy, yaw, v = ego
    s = np.linspace(s_end - 1.0, s_end, T)[None]
    d = np.zeros((1, T)) if d is None else np.asarray(d, dtype=float)[None]
    oxy = np.array([o[0] for o in others]).reshape(len(others), T, 2)
    oyaw = np.array([o[1] for o in others]).reshape(len(others), T)
    ov = np.array([o[2] for o in others]).reshape(len(others), T)
    return trajectory_features(xy[None], yaw[None], v[None], s, d, length, oxy, oyaw, ov, **kw)


def test_efficiency_and_comfort_follow_their_definitions() -> None:
    ego = _line(0.0, 0.0, 0.0, 4.0)
    d = np.linspace(-0.8, 0.8, T)
    f = _features(ego, [], s_end=30.0, d=d, length=120.0)
    assert f.shape == (1, 3)
    assert f[0, EFFICIENCY] == pytest.approx(-(120.0 - 30.0) / 120.0)
    assert f[0, COMFORT] == pytest.approx(-np.abs(d).mean() / 1.6)
    assert f[0, SAFETY] == 0.0                                           # nobody else
    assert _features(ego, [], s_end=130.0, length=120.0)[0, EFFICIENCY] == 0.0   # past the destination


@pytest.mark.parametrize("gap, va, vb", [(10.0, 4.0, 3.0), (20.0, 6.0, 1.0), (3.5, 1.0, 0.5)])
def test_head_on_ttc_is_analytic(gap: float, va: float, vb: float) -> None:
    a, b = _fp(0.0, 0.0, 0.0, va), _fp(gap, 0.0, np.pi, vb)      # front bumpers `gap` apart
    assert inverse_ttc(a, b)[0] == pytest.approx((va + vb) / gap)                  # boxes
    # Discs: the front discs' centres are gap + L/2 apart and touch at R2.
    disc_ttc = (gap + VEHICLE_LENGTH_M / 2 - R2) / (va + vb)
    assert inverse_ttc(a, b, footprint="discs")[0] == pytest.approx(1.0 / disc_ttc)


def test_follower_ttc_uses_the_closing_speed_and_rear_of_the_leader() -> None:
    gap = 8.0  # follower front to leader rear
    a, b = _fp(0.0, 0.0, 0.0, 5.0), _fp(gap + VEHICLE_LENGTH_M, 0.0, 0.0, 2.0)
    assert inverse_ttc(a, b)[0] == pytest.approx(3.0 / gap)
    assert inverse_ttc(a, b, footprint="discs")[0] == pytest.approx(3.0 / (gap + VEHICLE_LENGTH_M / 2 - R2))


def test_crossing_ttc_of_boxes_is_when_the_corner_arrives() -> None:
    # b drives north towards a's lane; a is stopped across b's path with its rear at x = 0.
    a = _fp(VEHICLE_LENGTH_M, 0.0, 0.0, 0.0)
    b = _fp(1.0, -10.0, np.pi / 2, 2.0)                          # its front reaches y = −0.9 at t = 4.55 s
    assert inverse_ttc(a, b)[0] == pytest.approx(2.0 / (10.0 - VEHICLE_WIDTH_M / 2))
    passed = _fp(-1.0, -10.0, np.pi / 2, 2.0)                    # 0.1 m behind a's rear: misses it
    assert inverse_ttc(a, passed)[0] == 0.0


def test_adjacent_lanes_collide_only_as_discs() -> None:
    # Side by side in opposite lanes 3.2 m apart, one 0.4 m off its lane centre.
    a, b = _fp(0.0, 0.0, 0.0, 4.0), _fp(30.0, 2.8, np.pi, 4.0)
    assert inverse_ttc(a, b)[0] == 0.0
    assert inverse_ttc(a, b, footprint="discs")[0] > 0.0


@pytest.mark.parametrize("b", [
    _fp(10.0, 0.0, 0.0, 4.0),            # ahead, same speed
    _fp(10.0, 0.0, 0.0, 6.0),            # ahead, faster: moving away
    _fp(0.0, 3.2, 0.0, 4.0),             # the next lane, side by side
    _fp(-20.0, 0.0, np.pi, 4.0),         # behind, driving away
    _fp(200.0, 0.0, np.pi, 5.0),         # head-on but beyond 10 s
])
def test_no_collision_course_means_zero(b: Footprints) -> None:
    assert inverse_ttc(_fp(0.0, 0.0, 0.0, 4.0), b)[0] == 0.0


@pytest.mark.parametrize("footprint", ["boxes", "discs"])
def test_touching_footprints_saturate_safety(footprint: str) -> None:
    a = _fp(0.0, 0.0, 0.0, 0.0)
    b = _fp(0.5, 1.0, np.pi / 2, 0.0)   # nose across a's front corner
    assert np.isinf(inverse_ttc(a, b, footprint=footprint)[0])
    assert max_risk(_series(a), _series(b), FeatureParams(footprint=footprint))[0] == 1.0
    assert max_risk(_series(a), _series(_fp(0.5, 7.0, np.pi / 2, 0.0)), FeatureParams(footprint=footprint))[0] == 0.0


def test_box_contact_depth_is_the_overlap_with_a_margin() -> None:
    a = _fp(0.0, 0.0, 0.0, 0.0)
    behind = lambda gap: _fp(-VEHICLE_LENGTH_M - gap, 0.0, 0.0, 0.0)  # noqa: E731  same lane, `gap` behind
    assert box_contact_depth(a, behind(1.0))[0] == 0.0
    assert box_contact_depth(a, behind(-0.3))[0] == pytest.approx(0.3)
    assert box_contact_depth(a, behind(0.2), margin_m=0.5)[0] == pytest.approx(0.3)
    side = _fp(0.0, 3.2, 0.0, 0.0)                                   # the next lane
    assert box_contact_depth(a, side, margin_m=0.25)[0] == 0.0


def test_safety_feature_is_minus_min_of_inverse_ttc_and_inverse_tau() -> None:
    # Head-on with TTC = 1 s at every sample → f_safe = −τ_min / 1 s = −0.5.
    closing = 10.0
    gap0 = closing * 1.0                     # boxes: bumper to bumper
    ego = (np.zeros((T, 2)), np.zeros(T), np.full(T, 5.0))
    other = (np.column_stack([np.full(T, gap0), np.zeros(T)]), np.full(T, np.pi), np.full(T, 5.0))
    assert _features(ego, [other])[0, SAFETY] == pytest.approx(-0.5)
    near = (other[0] - [8.0, 0.0], other[1], other[2])   # TTC 0.2 s < τ_min: saturated
    assert _features(ego, [near])[0, SAFETY] == -1.0


def test_the_worst_other_vehicle_and_the_worst_sample_count() -> None:
    ego = _line(0.0, 0.0, 0.0, 4.0)
    far = _line(60.0, 0.0, np.pi, 2.0)
    near = _line(30.0, 0.0, np.pi, 2.0)
    f_far, f_near, f_both = (_features(ego, o)[0, SAFETY] for o in ([far], [near], [far, near]))
    assert f_near < f_far < 0.0
    assert f_both == f_near
    # The closing trajectories get riskier over the horizon: the last sample is the worst.
    per_sample = inverse_ttc(Footprints(ego[0][:, 0], ego[0][:, 1], ego[1], ego[2]),
                             Footprints(near[0][:, 0], near[0][:, 1], near[1], near[2]))
    assert f_near == pytest.approx(-0.5 * per_sample.max())
    assert per_sample.argmax() == T - 1


def test_candidates_are_scored_independently_and_absent_others_are_ignored() -> None:
    braking = _line(0.0, 0.0, 0.0, 1.0)
    going = _line(0.0, 0.0, 0.0, 6.0)
    other = _line(25.0, 0.0, np.pi, 3.0)
    absent = (np.full((T, 2), np.nan), np.zeros(T), np.zeros(T))
    K = np.stack([braking[0], going[0]])
    f = trajectory_features(K, np.zeros((2, T)), np.stack([braking[2], going[2]]), np.ones((2, T)),
                            np.zeros((2, T)), 100.0, np.stack([other[0], absent[0]]),
                            np.stack([other[1], absent[1]]), np.stack([other[2], absent[2]]))
    assert f.shape == (2, 3)
    alone = [_features(c, [other])[0, SAFETY] for c in (braking, going)]
    assert f[:, SAFETY] == pytest.approx(alone)
    assert f[0, SAFETY] > f[1, SAFETY]


def test_vehicle_sizes_are_respected() -> None:
    ego = _line(0.0, 0.0, 0.0, 4.0)
    crossing = _line(20.0, -18.0, np.pi / 2, 3.0)
    normal = _features(ego, [crossing])[0, SAFETY]
    wide = _features(ego, [crossing], ego_size_m=(4.5, 3.0), others_size_m=np.array([[4.5, 3.0]]))[0, SAFETY]
    assert wide < normal < 0.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-30, 30), min_size=4, max_size=4), st.lists(st.floats(-np.pi, np.pi), min_size=2, max_size=2),
       st.lists(st.floats(0, 8), min_size=2, max_size=2), st.sampled_from(["boxes", "discs"]))
def test_ttc_is_symmetric_and_risk_bounded(pos: list[float], yaw: list[float], v: list[float], fp: str) -> None:
    a, b = _fp(pos[0], pos[1], yaw[0], v[0]), _fp(pos[2], pos[3], yaw[1], v[1])
    assert inverse_ttc(a, b, footprint=fp)[0] == pytest.approx(inverse_ttc(b, a, footprint=fp)[0])
    risk = max_risk(_series(a), _series(b), FeatureParams(footprint=fp))
    assert 0.0 <= risk[0] <= 1.0
    # The disc cover contains the box: it never sees a collision later than the boxes do.
    boxes, discs = inverse_ttc(a, b)[0], inverse_ttc(a, b, footprint="discs")[0]
    assert discs >= boxes or boxes * 10.0 < 1.0 + 1e-9


def test_reward_is_theta_dot_f() -> None:
    f = np.array([[-0.5, -0.1, -0.2], [0.0, 0.0, -1.0]])
    assert reward(NORMAL.theta, f) == pytest.approx(f @ np.array(NORMAL.theta))


def test_feature_params_are_checked() -> None:
    with pytest.raises(ValueError):
        FeatureParams(tau_min_s=0.0)
    with pytest.raises(ValueError):
        FeatureParams(footprint="ellipse")
    with pytest.raises(ValueError):
        FeatureParams(efficiency_scale_m=0.0)

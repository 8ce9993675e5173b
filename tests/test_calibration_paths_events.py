"""Movements, median expected paths [D7] and PET interaction events on recorded tracks."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncl_sumo.calibration.events import event_vehicles, find_events
from ncl_sumo.calibration.loader import Track, tracks_from_table
from ncl_sumo.calibration.paths import _circular_clusters, best_path, expected_paths, find_movements, movement_paths
from ncl_sumo.calibration.synthetic import Junction4, synthetic_tracks


def _track(track_id: str, xy: np.ndarray, t_s: np.ndarray, source: int = 0) -> Track:
    """A track through front-bumper positions ``xy`` (T, 2) at ``t_s``; heading and speed from the motion."""
    vel = np.gradient(xy, t_s, axis=0)
    return Track(track_id, source, t_s, xy, np.unwrap(np.arctan2(vel[:, 1], vel[:, 0])), np.hypot(*vel.T),
                 np.zeros(len(t_s)), 4.5, 1.8)


def _straight(track_id: str, start: tuple[float, float], direction: tuple[float, float], depart_s: float,
              speed: float = 5.0, length_m: float = 60.0, source: int = 0) -> Track:
    t = np.arange(0.0, length_m / speed, 0.1)
    xy = np.asarray(start) + np.outer(speed * t, direction)
    return _track(track_id, xy, t + depart_s, source)


@settings(max_examples=50, deadline=None)
@given(rotation=st.floats(0.0, 2 * np.pi), n_arms=st.integers(1, 5), seed=st.integers(0, 1000))
def test_circular_clusters_find_arms_at_any_rotation(rotation: float, n_arms: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    centres = rotation + 2 * np.pi * np.arange(n_arms) / n_arms
    truth = rng.integers(n_arms, size=60)
    angles = centres[truth] + rng.uniform(-0.08, 0.08, 60)
    labels, means = _circular_clusters(angles, np.radians(20.0))
    assert len(means) == len(np.unique(truth))
    # Same partition as the truth (labels are a renaming of the arms).
    assert len({(a, b) for a, b in zip(truth, labels)}) == len(means)


def test_movements_and_median_paths_of_a_synthetic_junction() -> None:
    df, _, truth = synthetic_tracks(80, np.random.default_rng(3))
    tracks = tracks_from_table(df)
    movements = find_movements(tracks)
    # Arm labels are arbitrary: name each found arm by the true arm nearest to it.
    true_arm = np.round(np.degrees(movements.arm_angle_rad) / 90.0).astype(int) % 4
    assert sorted(true_arm) == [0, 1, 2, 3]
    off = np.angle(np.exp(1j * (movements.arm_angle_rad - np.radians(90.0 * true_arm))))
    assert np.abs(np.degrees(off)).max() < 6.0
    found = {k: movements.movement_of[str(k)] for k in truth}
    assert all((true_arm[a], true_arm[b]) == truth[k] for k, (a, b) in found.items())
    junction = Junction4()
    for (entry, exit_), path in movement_paths(tracks, movements).items():
        true_path = junction.movement_path(true_arm[entry], true_arm[exit_])
        _, d = true_path.to_frenet(path.xy_m)
        # The front bumper (half a length ahead of the centre, which is on the line) cuts a
        # curve of curvature κ by about (L/2)²κ/2 = 0.56 m on the tightest turn.
        assert np.abs(d).max() < 0.6


def test_a_partial_track_takes_the_path_it_fits() -> None:
    df, _, truth = synthetic_tracks(40, np.random.default_rng(4))
    tracks = tracks_from_table(df)
    victim = max(tracks, key=lambda t: len(t.t_s))
    half = len(victim.t_s) // 2  # the recording starts inside the junction
    cut = Track(victim.track_id, 0, victim.t_s[half:], victim.xy_m[half:], victim.yaw_rad[half:],
                victim.speed_mps[half:], victim.accel_mps2[half:], victim.length_m, victim.width_m)
    tracks = [cut if t is victim else t for t in tracks]
    assert find_movements(tracks).movement_of[cut.track_id] is None
    paths = expected_paths(tracks)
    assert set(paths) == {t.track_id for t in tracks}
    true_path = Junction4().movement_path(*truth[int(cut.track_id)])
    assert np.abs(true_path.to_frenet(paths[cut.track_id].xy_m)[1]).max() < 0.6


def test_best_path_rejects_paths_that_do_not_fit() -> None:
    j = Junction4()
    track = _straight("a", (48.0, 1.6), (-1.0, 0.0), 0.0, length_m=90.0)  # east → west, straight
    candidates = [j.movement_path(0, 1), j.movement_path(2, 0), j.movement_path(0, 2)]  # right turn, reverse, straight
    assert best_path(track, candidates) == 2
    assert best_path(track, candidates[:2]) is None


def _crossing(delay_s: float) -> list[Track]:
    a = _straight("a", (-30.0, 0.0), (1.0, 0.0), 0.0)
    b = _straight("b", (0.0, -30.0), (0.0, 1.0), delay_s)
    return [a, b]


@pytest.mark.parametrize("with_movements", [False, True])
def test_pet_of_a_right_angle_crossing(with_movements: bool) -> None:
    # Zone = the 1.8 m square at the origin. a's front touches it (within w/2) from x = -1.8
    # and its rear leaves at front x = 1.8 + 4.5: a exits at (30 + 6.3)/5 = 7.26 s; b's
    # front arrives at y = -1.8 at delay + 28.2/5 = delay + 5.64 s.
    tracks = _crossing(3.0)
    movement_of = {"a": (0, 1), "b": (2, 3)} if with_movements else None
    (event,) = find_events(tracks, movement_of)
    assert (event.first, event.second, event.kind) == ("a", "b", "crossing")
    assert event.first_exit_s == pytest.approx(7.26, abs=0.01)
    assert event.second_enter_s == pytest.approx(8.64, abs=0.01)
    assert event.pet_s == pytest.approx(3.0 - 1.62, abs=0.02)
    assert (event.zone_x_m, event.zone_y_m) == pytest.approx((0.0, 0.0), abs=0.05)


def test_no_event_when_pet_is_above_the_threshold_or_files_differ() -> None:
    assert find_events(_crossing(4.7)) == []  # PET 3.08 s
    a, b = _crossing(3.0)
    b_other_file = Track(b.track_id, 1, b.t_s, b.xy_m, b.yaw_rad, b.speed_mps, b.accel_mps2, 4.5, 1.8)
    assert find_events([a, b_other_file]) == []


def test_following_on_one_lane_is_not_an_interaction() -> None:
    lead = _straight("lead", (0.0, 0.0), (1.0, 0.0), 0.0)
    follower = _straight("follow", (0.0, 0.0), (1.0, 0.0), 1.5)
    assert find_events([lead, follower]) == []
    assert find_events([lead, follower], {"lead": (0, 1), "follow": (0, 2)}) == []  # diverging


def test_merge_is_classified() -> None:
    main = _straight("main", (-40.0, 0.0), (1.0, 0.0), 0.0, length_m=80.0)
    # North along x = -10, a right turn (quarter circle of radius 10 m about (0, -10)) onto
    # main's lane at the origin, then east along it.
    approach = np.column_stack([np.full(20, -10.0), np.linspace(-40.0, -10.5, 20)])
    ang = np.linspace(np.pi, np.pi / 2, 40)
    arc = np.column_stack([10.0 * np.cos(ang), -10.0 + 10.0 * np.sin(ang)])
    exit_ = np.column_stack([np.linspace(0.5, 40.0, 40), np.zeros(40)])
    pts = np.vstack([approach, arc, exit_])
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s_t = np.arange(0.0, s[-1], 0.5)  # 5 m/s at 0.1 s
    xy = np.column_stack([np.interp(s_t, s, pts[:, 0]), np.interp(s_t, s, pts[:, 1])])
    merger = _track("merger", xy, 0.1 * np.arange(len(s_t)) + 1.0)
    events = find_events([main, merger])
    assert [e.kind for e in events] == ["merge"]
    assert sorted(event_vehicles(events)) == ["main", "merger"]


def test_synthetic_junction_has_both_kinds_of_event() -> None:
    df, _, _ = synthetic_tracks(60, np.random.default_rng(7))
    tracks = tracks_from_table(df)
    events = find_events(tracks, find_movements(tracks).movement_of)
    assert {e.kind for e in events} == {"crossing", "merge"}
    assert all(e.pet_s < 3.0 for e in events)
    assert all(e.first != e.second for e in events)


def _drive(tid: int, start: tuple[float, float], heading: float, speed: float, t0: float, n: int,
              bend_after_m: float | None = None, bend_to: float | None = None) -> pd.DataFrame:
    """A car at constant speed from ``start`` along ``heading`` (optionally turning to ``bend_to`` after some metres)."""
    t = t0 + 0.1 * np.arange(n)
    dist = speed * (t - t0)
    h = np.full(n, heading)
    if bend_after_m is not None:
        h = np.where(dist > bend_after_m, bend_to, heading)
    step = np.diff(np.concatenate([[0.0], dist]))
    x = start[0] + np.cumsum(step * np.cos(h))
    y = start[1] + np.cumsum(step * np.sin(h))
    return pd.DataFrame({"track_id": tid, "frame_id": np.round(t * 10).astype(int), "timestamp_ms": np.round(t * 1000),
                         "agent_type": "car", "x": x, "y": y, "vx": speed * np.cos(h), "vy": speed * np.sin(h),
                         "psi_rad": h, "length": 4.5, "width": 1.8})


def test_same_direction_neighbours_are_no_event_and_a_merge_is_a_merge() -> None:
    import pandas as pd

    from ncl_sumo.calibration.events import find_events
    from ncl_sumo.calibration.loader import tracks_from_table
    # two cars side by side in adjacent lanes 1.5 m apart (bodies could touch), same way: never a crossing
    side = tracks_from_table(pd.concat([_drive(1, (0.0, 0.0), 0.0, 5.0, 0.0, 80),
                                        _drive(2, (2.0, 1.5), 0.0, 5.0, 0.5, 80)]))
    assert find_events(side) == []
    # a car coming from the south turns east into the lane of a car that passed 1 s earlier: a merge
    merge = tracks_from_table(pd.concat([_drive(1, (-20.0, 0.0), 0.0, 5.0, 0.0, 100),
                                         _drive(2, (10.0, -20.0), np.pi / 2, 5.0, 4.5, 100,
                                                   bend_after_m=20.0, bend_to=0.0)]))
    events = find_events(merge)
    assert len(events) == 1 and events[0].kind == "merge" and events[0].first == "1"


def test_no_pet_from_beyond_the_end_of_a_track() -> None:
    import pandas as pd

    from ncl_sumo.calibration.events import find_events
    from ncl_sumo.calibration.loader import tracks_from_table
    # the east-bound car's recording ends while its body is still in the crossing: its exit is unknown
    full = _drive(1, (-20.0, 0.0), 0.0, 5.0, 0.0, 100)
    cut = full[full["x"] <= 1.0]
    north = _drive(2, (0.0, -20.0), np.pi / 2, 5.0, 3.0, 100)
    assert find_events(tracks_from_table(pd.concat([full, north])))  # with the whole track: an event
    assert find_events(tracks_from_table(pd.concat([cut, north]))) == []


def test_frame_gaps_split_tracks_and_are_reported() -> None:
    from ncl_sumo.calibration.loader import Gap, tracks_from_table
    df = _drive(7, (0.0, 0.0), 0.0, 5.0, 0.0, 60)
    df = df[(df["timestamp_ms"] < 2000) | (df["timestamp_ms"] >= 4000)]  # 2 s without samples
    gaps: list[Gap] = []
    tracks = tracks_from_table(df, gaps=gaps)
    assert [t.track_id for t in tracks] == ["7", "7~2"]
    assert len(gaps) == 1 and gaps[0].track_id == "7" and gaps[0].to_s - gaps[0].from_s == pytest.approx(2.1)

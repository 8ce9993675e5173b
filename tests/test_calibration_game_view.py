"""The decision as the HV game sees it, rebuilt from tracks (ncl_sumo/calibration/game_view.py),
and the IRL penalty's feature scale."""
from __future__ import annotations

import numpy as np

from ncl_sumo.calibration.demonstrations import DemoSettings, TrackBank, game_demonstrations
from ncl_sumo.calibration.game_view import (
    CONFLICT_WIDTH_M,
    Players,
    best_response,
    entry_radius,
    norm_zone,
    shared_extent_m,
)
from ncl_sumo.calibration.irl import Demonstrations, feature_scale, fit_theta, sample_experts
from ncl_sumo.calibration.loader import Track
from ncl_sumo.calibration.paths import find_movements
from ncl_sumo.geometry import Path
from ncl_sumo.models.kinematics import ACCELERATE, BRAKE, DECELERATE, MAINTAIN


def _track(tid: str, t_s: np.ndarray, xy: np.ndarray, yaw: float, speed: float) -> Track:
    n = len(t_s)
    return Track(tid, 0, np.asarray(t_s, float), np.asarray(xy, float), np.full(n, yaw), np.full(n, speed),
                 np.zeros(n), 4.5, 1.8)


def _straight(x0: float, y0: float, yaw: float, speed: float, tid: str, duration_s: float = 3.0) -> Track:
    t = np.round(np.arange(0.0, duration_s + 1e-9, 0.1), 1)
    xy = np.column_stack([x0 + speed * t * np.cos(yaw), y0 + speed * t * np.sin(yaw)])
    return _track(tid, t, xy, yaw, speed)


def test_best_response_takes_the_most_cautious_of_tied_actions_among_the_valid_ones() -> None:
    f = np.zeros((2, 6, 3))
    f[0, ACCELERATE, 0] = 1.0  # only accelerate is better ...
    valid = np.ones((2, 6), bool)
    valid[0, ACCELERATE] = False  # ... and it is no option: five actions tie
    theta = np.ones((2, 3))
    assert list(best_response(f, valid, theta)) == [BRAKE, BRAKE]
    f[1, [MAINTAIN, DECELERATE], 0] = 0.5
    assert best_response(f, valid, theta)[1] == DECELERATE


def test_norm_zone_is_ahead_of_the_first_conflict_within_reach() -> None:
    centre = np.array([0.0, 0.0])
    radius = np.full(3, 5.0)
    # standing 12 m out heading in (within 5 m + reach + margin); 12 m out heading away; 40 m out heading in
    state = np.array([[-12.0, 0.0, 0.0, 0.0], [12.0, 0.0, 0.0, 0.0], [-40.0, 0.0, 0.0, 0.0]])
    assert list(norm_zone(state, radius, centre, 1.0)) == [True, False, False]
    fast = np.array([[-25.0, 0.0, 0.0, 8.0]])  # 8 m/s: accelerate then brake reaches 21.5 m
    assert norm_zone(fast, radius[:1], centre, 1.0)[0]


def test_entry_radius_of_two_crossing_paths() -> None:
    ew = Path.from_polyline(np.array([[-30.0, 0.0], [30.0, 0.0]]))
    sn = Path.from_polyline(np.array([[0.0, -30.0], [0.0, 30.0]]))
    twin = Path.from_polyline(np.array([[-30.0, 0.5], [30.0, 0.5]]))  # out of the same lane as ew: no conflict
    r = entry_radius([ew, sn, twin], np.zeros(2))
    assert abs(r[id(ew)] - CONFLICT_WIDTH_M) < 0.6 and abs(r[id(sn)] - CONFLICT_WIDTH_M) < 0.6
    assert r[id(twin)] < 3.0  # twin meets sn, not ew


def test_players_go_both_ways_between_leader_and_follower() -> None:
    path = Path.from_polyline(np.array([[-50.0, 0.0], [50.0, 0.0]]))
    tracks = [_straight(-20.0, 0.0, 0.0, 2.0, "follower"), _straight(-5.0, 0.0, 0.0, 2.0, "leader"),
              _straight(-20.0, 30.0, 0.0, 2.0, "far")]
    bank = TrackBank(tracks)
    players = Players(bank, [path, path, None], np.full(3, 10.0))
    assert list(players.of(0, 1.0)) == [1] and list(players.of(1, 1.0)) == [0]  # 15 m apart: only as leader
    assert len(players.of(2, 1.0)) == 0


def test_players_go_both_ways_between_vehicles_that_come_close() -> None:
    """Two crossing cars (no leader): each is the other's player. interacting_pairs lists a pair
    once (i < j); one way only, a vehicle missed every player listed before it (68 % of seed 1's
    kept points had the game's set; both ways 99.2 % on seeds 1, 2, 3, 9; docs/calibration_recovery.md)."""
    ew = Path.from_polyline(np.array([[-50.0, 0.0], [50.0, 0.0]]))
    sn = Path.from_polyline(np.array([[0.0, -50.0], [0.0, 50.0]]))
    tracks = [_straight(-8.0, 0.0, 0.0, 2.0, "east"), _straight(0.0, -8.0, np.pi / 2, 2.0, "north")]
    players = Players(TrackBank(tracks), [ew, sn], np.full(2, 10.0))
    assert list(players.of(0, 1.0)) == [1] and list(players.of(1, 1.0)) == [0]


def test_a_guessed_path_finds_no_leader_past_where_it_is_known() -> None:
    """Seed 2's follower: queued on its approach at the end of the recording, movement unknown, given
    the straight path; the car ahead stands in the junction where the turns have already left it."""
    straight = Path.from_polyline(np.array([[-50.0, 0.0], [50.0, 0.0]]))
    arc = np.linspace(0.0, np.pi / 2, 20)
    turn = Path.from_polyline(np.vstack([np.column_stack([np.linspace(-50.0, -10.0, 20), np.zeros(20)]),
                                         np.column_stack([-10.0 + 10.0 * np.sin(arc), 10.0 - 10.0 * np.cos(arc)])[1:],
                                         np.column_stack([np.zeros(10), np.linspace(10.0, 40.0, 10)])[1:]]))
    shared = shared_extent_m([straight, turn])
    assert 40.0 < shared[id(straight)] < 47.0 and np.isinf(shared_extent_m([straight])[id(straight)])
    tracks = [_straight(-20.0, 0.0, 0.0, 0.0, "queued"), _straight(5.0, 0.0, 0.0, 0.0, "in the junction")]
    bank = TrackBank(tracks)
    assert list(Players(bank, [straight, straight], np.full(2, 10.0)).of(0, 1.0)) == [1]  # 25 m ahead: its leader
    known = np.array([shared[id(straight)], np.inf])  # the queued car's path is a guess past the fork
    assert len(Players(bank, [straight, straight], np.full(2, 10.0), known).of(0, 1.0)) == 0
    ahead = [_straight(-20.0, 0.0, 0.0, 0.0, "queued"), _straight(-12.0, 0.0, 0.0, 0.0, "before the fork")]
    assert list(Players(TrackBank(ahead), [straight, straight], np.full(2, 10.0), known).of(0, 1.0)) == [1]


def test_game_demonstrations_predict_players_by_theta() -> None:
    path = Path.from_polyline(np.array([[-60.0, 0.0], [60.0, 0.0]]))
    tracks = [_straight(-40.0, 0.0, 0.0, 3.0, "1", 4.0), _straight(-30.0, 0.0, 0.0, 1.5, "2", 4.0)]
    paths = {"1": path, "2": path}
    settings = DemoSettings(decision_every_s=0.5, match_s=0.1, lane_keeping=True, others="game")
    game = game_demonstrations(tracks, paths, ["1"], {"1": 4.0, "2": 4.0}, settings, centre_xy_m=np.array([500.0, 0.0]))
    held, ids, _ = game.demos(None)
    assert held.n_points == len(ids) > 0 and held.valid[np.arange(held.n_points), held.expert].all()
    # the leader ("2") now plays its best response under a θ that only values progress: it accelerates,
    # so the follower's risk of its own actions falls
    fast, _, _ = game.demos({"2": np.array([1.0, 0.0, 0.0])})
    assert (fast.features[:, :, 2] >= held.features[:, :, 2] - 1e-12).all()
    assert (fast.features[:, :, 2] > held.features[:, :, 2] + 1e-9).any()
    np.testing.assert_allclose(fast.features[:, :, :2], held.features[:, :, :2])


def test_the_players_answer_the_egos_equilibrium_action_not_its_draw() -> None:
    """The ego's game has its players answer the ego's equilibrium action; the ego's own logit draw
    must not enter its features. Before, the follower answered the action the ego was seen to take:
    seen braking, the follower braked too and the ego's "brake" carried no risk (it looked safer
    than in the ego's game: the upward θ_safety bias, docs/calibration_recovery.md)."""
    path = Path.from_polyline(np.array([[-60.0, 0.0], [60.0, 0.0]]))
    t = np.round(np.arange(0.0, 4.0 + 1e-9, 0.1), 1)
    settings = DemoSettings(decision_every_s=0.5, match_s=0.1, lane_keeping=True, others="game")
    theta = {"1": np.array([83.0, 16.0, 37.0]), "2": np.array([83.0, 16.0, 37.0])}
    f_safe = {}
    for name, brake_at in (("steady", 10.0), ("braking", 1.0)):  # the same up to t = 1 s, then "brake"
        v = np.where(t <= brake_at, 3.0, np.maximum(3.0 - 4.0 * (t - brake_at), 0.0))
        x = -10.0 + np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1)]
        ego = Track("1", 0, t, np.column_stack([x, np.zeros_like(x)]), np.zeros_like(x), v, np.gradient(v, t), 4.5, 1.8)
        game = game_demonstrations([ego, _straight(-18.0, 0.0, 0.0, 3.0, "2", 4.0)], {"1": path, "2": path}, ["1"],
                                   {"1": 4.0, "2": 4.0}, settings, centre_xy_m=np.array([500.0, 0.0]))
        at = int(np.flatnonzero(np.isclose(game.prep.t0, 1.0))[0])
        assert game.view.acts.matched[game.view.ego_row[at]] == (MAINTAIN if name == "steady" else BRAKE)
        f_safe[name] = game.view.ego_terms({game.prep.bank.index[k]: th for k, th in theta.items()})[0][at]
    np.testing.assert_allclose(f_safe["braking"], f_safe["steady"])
    assert f_safe["braking"][BRAKE] < -0.5  # the follower keeps coming: braking is risky


def test_a_player_in_the_norm_zone_seen_off_maintain_leaves_the_point_out() -> None:
    """A leader inside the norm zone is held at the action it was seen to take, its own logit draw
    (the ego's game had it at its equilibrium): where that action changes the ego's risk from
    what "maintain" gives, the decision point is left out (GameView.zone_deviation)."""
    path = Path.from_polyline(np.array([[-60.0, 0.0], [60.0, 0.0]]))
    t = np.round(np.arange(0.0, 4.0 + 1e-9, 0.1), 1)
    v = np.maximum(3.0 - 2.0 * t, 0.0)  # "decelerate" until it stands
    x = -10.0 + np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1)]
    slowing = Track("2", 0, t, np.column_stack([x, np.zeros_like(x)]), np.zeros_like(x), v, np.gradient(v, t), 4.5, 1.8)
    settings = DemoSettings(decision_every_s=0.5, match_s=0.1, lane_keeping=True, others="game")
    dropped = {}
    for name, lead in (("steady", _straight(-10.0, 0.0, 0.0, 3.0, "2", 4.0)), ("slowing", slowing)):
        game = game_demonstrations([_straight(-20.0, 0.0, 0.0, 3.0, "1", 4.0), lead], {"1": path, "2": path}, ["1"],
                                   {"1": 4.0, "2": 4.0}, settings, centre_xy_m=np.array([0.0, 0.0]))
        assert game.view.acts.zone[game.view.q].any()  # the leader is inside the zone, the ego not yet
        outside = ~game.view.zone_ego
        assert outside.any()
        dropped[name] = game.view.zone_deviation() & outside
        np.testing.assert_array_equal(game.kept, outside & ~dropped[name])
    assert not dropped["steady"].any() and dropped["slowing"].any()


def test_a_track_cut_off_on_its_approach_has_no_movement() -> None:
    cross = [_straight(-30.0, 0.0, 0.0, 10.0, "we", 6.0), _straight(30.0, 0.5, np.pi, 10.0, "ew", 6.0),
             _straight(0.0, -30.0, np.pi / 2, 10.0, "sn", 6.0), _straight(0.5, 30.0, -np.pi / 2, 10.0, "ns", 6.0)]
    cut = _straight(-30.0, 0.0, 0.0, 1.0, "cut", 6.0)  # 6 m along its arm when the recording ends
    mv = find_movements(cross + [cut], centre_xy_m=np.zeros(2))
    assert all(mv.movement_of[t.track_id] is not None for t in cross) and mv.movement_of["cut"] is None


def test_the_penalty_follows_the_features_scale() -> None:
    """λ is on s·θ: scaling a feature by c scales its weight by 1/c and leaves the fit otherwise the same."""
    rng = np.random.default_rng(5)
    f = -np.abs(rng.normal(0.0, 1.0, (3000, 6, 3))) * np.array([0.005, 0.0006, 0.03])
    theta = np.array([80.0, 20.0, 60.0])
    demos = Demonstrations.make(f, sample_experts(f, theta, rng))
    scaled = Demonstrations.make(f * np.array([10.0, 1.0, 1.0]), demos.expert)
    np.testing.assert_allclose(feature_scale(scaled), feature_scale(demos) * [10.0, 1.0, 1.0])
    a, b = fit_theta(demos, l2=1e-3).theta, fit_theta(scaled, l2=1e-3).theta
    np.testing.assert_allclose(b * [10.0, 1.0, 1.0], a, rtol=0.02)  # up to the solver's tolerance on a flat θ_comfort
    # the default λ leaves the data in charge (θ_comfort's spread is too small to say much from 3,000 points)
    np.testing.assert_allclose(fit_theta(demos).theta[[0, 2]], theta[[0, 2]], rtol=0.2)

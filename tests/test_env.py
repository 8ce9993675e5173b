"""Issue 17 item 2: the PettingZoo environment and the Gymnasium single-agent wrapper."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test  # noqa: E402
from scenes import crossing_paths, crossing_scenario, make_world, stream_offsets, vehicle  # noqa: E402

from ncl_sumo.config import CAV, NORMAL, STEP_S  # noqa: E402
from ncl_sumo.env import EnvConfig, IntersectionParallelEnv, ObservationParams, SingleCAVEnv  # noqa: E402
from ncl_sumo.env.observation import AREA_FEATURES, NEIGHBOUR_FEATURES, OWN_FEATURES, frame_reward, observe  # noqa: E402

P = ObservationParams()
AREAS_AT = len(OWN_FEATURES) + P.n_neighbours * len(NEIGHBOUR_FEATURES)


# --- no SUMO: the observation of a hand-built crossing ---------------------------------------------


def _crossing(s_a: float, s_b: float, v_b: float):
    a, b = crossing_paths()
    scenario = crossing_scenario(a, b)
    infos = [vehicle("a", a, CAV, stream_offsets(scenario, "a"), is_cav=True),
             vehicle("b", b, NORMAL, stream_offsets(scenario, "b"))]
    return scenario, make_world(infos, [s_a, s_b], [3.0, v_b])


def test_observation_lists_own_state_neighbour_and_predicted_occupancy():
    scenario, world = _crossing(20.0, 30.0, 2.0)
    obs = observe(world, 0, scenario, P)
    assert obs.shape == (P.size,) == (51,) and obs.dtype == np.float32
    st = scenario.junctions[0].streams[0]
    own = dict(zip(OWN_FEATURES, obs))
    assert own["speed_mps"] == 3.0 and own["to_junction_in_m"] == pytest.approx(st.junction_in_s_m - 20.0)
    assert own["to_go_m"] == pytest.approx(world.info[0].path.length_m - 20.0)
    # b is 10 m south of the crossing, a 20 m west of it: in a's frame (heading east) b is 20 m ahead, 10 m right
    nb = dict(zip(NEIGHBOUR_FEATURES, obs[len(OWN_FEATURES):len(OWN_FEATURES) + len(NEIGHBOUR_FEATURES)]))
    assert nb["present"] == 1 and nb["dx_m"] == pytest.approx(20.0, abs=1e-3) and nb["dy_m"] == pytest.approx(-10.0, abs=1e-3)
    assert nb["dyaw_rad"] == pytest.approx(np.pi / 2, abs=1e-3) and nb["is_cav"] == 0
    area = scenario.junctions[0].conflicts[0]
    first = dict(zip(AREA_FEATURES, obs[AREAS_AT:AREAS_AT + len(AREA_FEATURES)]))
    lo_b, hi_b = area.interval(area.other(st.stream_id))
    assert first["present"] == 1 and first["to_in_m"] == pytest.approx(area.interval(st.stream_id)[0] - 20.0, abs=1e-4)
    # b at constant 2 m/s: enters a's area when its front reaches lo_b, leaves when it passes hi_b
    assert first["occupied_from_s"] == pytest.approx((lo_b - 30.0) / 2.0, abs=1e-4)
    assert first["occupied_until_s"] == pytest.approx(min((hi_b - 30.0) / 2.0, P.horizon_s), abs=1e-4)
    assert not obs[AREAS_AT + len(AREA_FEATURES):].any()  # one area only: the other rows are empty


def test_occupancy_is_free_when_the_other_stream_is_standing_short_of_the_area():
    scenario, world = _crossing(20.0, 10.0, 0.0)
    obs = observe(world, 0, scenario, P)
    assert tuple(obs[AREAS_AT + 3:AREAS_AT + 5]) == (P.horizon_s, P.horizon_s)


def test_reward_is_theta_weighted_and_worse_on_a_collision_course():
    scenario, far = _crossing(5.0, 5.0, 3.0)
    _, close = _crossing(37.0, 37.0, 3.0)  # both 3 m from the crossing at 3 m/s: TTC ~ 0.5 s
    r_far, r_close = frame_reward(far, 0, CAV.theta), frame_reward(close, 0, CAV.theta)
    path = far.info[0].path.length_m
    assert r_far == pytest.approx(-CAV.theta[0] * (path - 5.0) / path, abs=1e-6)  # no risk, on the centre line
    assert r_close < -CAV.theta[0] * (path - 37.0) / path - 0.5 * CAV.theta[2]


# --- real SUMO ------------------------------------------------------------------------------------

SHORT = EnvConfig(rop=0.6, volume_veh_h=400.0, duration_s=20.0, seed=3)


@pytest.mark.sumo
# PettingZoo warns when an episode ends while some possible agents never entered: a time-limited
# episode does end so (CAVs departing late, or whose insertion the traffic ahead blocks).
@pytest.mark.filterwarnings("ignore:No agents present but not all possible_agents")
def test_parallel_env_passes_the_pettingzoo_api_test():
    env = IntersectionParallelEnv(SHORT)
    try:
        parallel_api_test(env, num_cycles=1000)
    finally:
        env.close()


@pytest.mark.sumo
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the planners' limits are [-4, 2] m/s²
def test_single_agent_env_passes_the_gymnasium_checker():
    env = SingleCAVEnv(SHORT, others="fcfs")
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.sumo
def test_random_agents_complete_a_60_s_episode():
    env = IntersectionParallelEnv(EnvConfig(rop=0.6, duration_s=60.0, seed=3))
    try:
        obs, _ = env.reset(seed=3)
        assert env.agents and set(obs) == set(env.agents)
        space = env.observation_space(env.agents[0])
        seen, finished, frames = set(env.agents), set(), 0
        while env.agents:
            obs, rew, term, trunc, info = env.step({a: env.action_space(a).sample() for a in env.agents})
            frames += 1
            assert all(o in space for o in obs.values()) and all(np.isfinite(r) for r in rew.values())
            done = {a for a in obs if term[a] or trunc[a]}
            assert not done & finished
            finished |= done
            seen |= set(obs)
        assert env.episode.world.time_s == pytest.approx(60.0 - STEP_S)  # ran to the end of the 60 s
        assert finished == seen and len(seen) >= 4
        assert any(trunc.values())  # those still driving at 60 s are truncated
        assert frames <= 600
    finally:
        env.close()


def _rollout(env: IntersectionParallelEnv, seed: int, frames: int) -> list[dict[str, np.ndarray]]:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(frames):
        if not env.agents:
            break
        obs, *_ = env.step({a: rng.uniform(-4.0, 2.0, 1) for a in sorted(env.agents)})
        out.append(obs)
    return out


@pytest.mark.sumo
def test_same_seed_same_observations():
    env = IntersectionParallelEnv(SHORT)
    try:
        first, again, other = _rollout(env, 5, 60), _rollout(env, 5, 60), _rollout(env, 6, 60)
    finally:
        env.close()
    assert len(first) == len(again) > 30
    for a, b in zip(first, again):
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    assert any(a.keys() != b.keys() or any(not np.array_equal(a[k], b[k]) for k in a) for a, b in zip(first, other))


@pytest.mark.sumo
def test_the_ego_follows_its_acceleration_and_the_others_their_method():
    env = SingleCAVEnv(SHORT, others="ncl")
    try:
        obs, info = env.reset(seed=3)
        assert info["ego"] == env.ego and env.ego in env.episode.cav_ids
        v = [float(obs[0])]
        for a in [2.0] * 5 + [-4.0] * 5:
            obs, r, term, trunc, _ = env.step(np.array([a], dtype=np.float32))
            v.append(float(obs[0]))
        assert not term and not trunc and np.isfinite(r)
        vstar = CAV.vstar_mps
        expected = [v[0]]
        for a in [2.0] * 5 + [-4.0] * 5:
            expected.append(float(np.clip(expected[-1] + a * STEP_S, 0.0, vstar)))
        np.testing.assert_allclose(v, expected, atol=1e-4)  # SUMO reports the speed the action set
    finally:
        env.close()

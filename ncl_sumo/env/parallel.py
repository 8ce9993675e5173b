"""PettingZoo ``ParallelEnv``: every CAV in the control zone is an agent (spaces: :mod:`ncl_sumo.env`)."""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ncl_sumo.config import MAX_SEED
from ncl_sumo.env.core import ACTION_HIGH_MPS2, ACTION_LOW_MPS2, EnvConfig, Episode
from ncl_sumo.env.observation import observation_bounds
from ncl_sumo.world import World


def observation_space(config: EnvConfig) -> spaces.Box:
    low, high = observation_bounds(config.observation)
    return spaces.Box(low, high, dtype=np.float32)


def action_space() -> spaces.Box:
    return spaces.Box(np.float32(ACTION_LOW_MPS2), np.float32(ACTION_HIGH_MPS2), shape=(1,), dtype=np.float32)


def next_seed(rng: np.random.Generator) -> int:
    """A demand seed drawn for a ``reset()`` without one."""
    return int(rng.integers(0, MAX_SEED + 1))


class IntersectionParallelEnv(ParallelEnv):
    """CAVs at unsignalized intersections, all acting at once every 0.1 s.

    ``reset(seed=N)`` runs demand seed N (routes and SUMO seed); ``reset()`` without a seed
    takes ``config.seed`` the first time, then seeds drawn from a generator seeded by the last
    explicit seed, so a sequence of episodes is reproducible too. ``possible_agents`` are the
    CAVs of the current episode's demand (set by each reset). Frames in which no CAV is in the
    control zone are simulated without asking the agents (HVs keep playing), so ``agents`` is
    empty only once the episode is over.
    """

    metadata = {"name": "ncl_sumo_intersection_v0", "render_modes": []}

    def __init__(self, config: EnvConfig = EnvConfig()):
        self.config = config
        self.episode = Episode(config)
        self.possible_agents: list[str] = self.episode.demand(config.seed)
        self.agents: list[str] = []
        self._obs_space = observation_space(config)
        self._act_spaces: dict[str, spaces.Box] = {}
        self._rng: np.random.Generator | None = None
        self._last_obs: dict[str, np.ndarray] = {}

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        if agent not in self._act_spaces:  # one object per agent, so that seeding it sticks
            self._act_spaces[agent] = action_space()
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            seed, self._rng = self.config.seed, np.random.default_rng(self.config.seed)
        else:
            seed = next_seed(self._rng)
        world = self.episode.start(int(seed))
        self.possible_agents = list(self.episode.cav_ids)
        self.agents = self.episode.agents(world)
        if not self.agents:
            world, _ = self._until_agents()
        self._last_obs = {a: self.episode.observation(world, a) for a in self.agents}
        return dict(self._last_obs), {a: self._info(world) for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        live = list(self.agents)
        world = self.episode.advance(actions)
        now = set(self.episode.agents(world))
        time_up = self.episode.time_up
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        present = world.index()
        for a in live:
            if a in present:
                obs[a], rew[a] = self.episode.observation(world, a), self.episode.reward(world, a)
            else:  # arrived and left SUMO within the step: its last observation, no reward
                obs[a], rew[a] = self._last_obs[a], 0.0
            term[a] = a not in now  # left the control zone
            trunc[a] = a in now and time_up
            info[a] = self._info(world)
        self.agents = [] if time_up else self.episode.agents(world)
        if not time_up and not self.agents:
            world, new = self._until_agents()
        else:
            new = [a for a in self.agents if a not in live]
        for a in new:
            obs[a], rew[a], term[a], trunc[a], info[a] = self.episode.observation(world, a), 0.0, False, False, self._info(world)
        self._last_obs = {a: obs[a] for a in self.agents}
        return obs, rew, term, trunc, info

    def _until_agents(self) -> tuple[World, list[str]]:
        """Simulate frames without agents until a CAV enters the control zone (or time is up)."""
        world = self.episode.world
        while not self.agents and not self.episode.time_up:
            world = self.episode.advance({})
            self.agents = [] if self.episode.time_up else self.episode.agents(world)
        self._last_obs = {a: self.episode.observation(world, a) for a in self.agents}
        return world, list(self.agents)

    def _info(self, world: World) -> dict:
        return {"time_s": round(world.time_s, 3)}

    def render(self) -> None:
        return None

    def close(self) -> None:
        self.episode.close()

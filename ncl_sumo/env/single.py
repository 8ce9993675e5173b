"""Gymnasium single-agent wrapper: one CAV is the agent, the other CAVs follow a chosen method."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ncl_sumo.config import AnyMethod, Method
from ncl_sumo.env.core import EnvConfig, Episode
from ncl_sumo.env.parallel import action_space, next_seed, observation_space
from ncl_sumo.world import World


class SingleCAVEnv(gym.Env):
    """One CAV among others driven by ``others`` (``"ncl"``, ``"fcfs"``, a :class:`~ncl_sumo.config.Method`
    or a user's controller class, as ``--method``); HVs play the game.

    The agent (the *ego*) is the CAV ``ego_id`` of the demand, or, without one, the first CAV to
    enter the control zone. ``reset`` simulates the frames before it enters (every CAV then follows
    ``others``) and returns its first observation; an episode is terminated when the ego leaves the
    control zone at its path's end, truncated after ``config.duration_s``. Seeding as in
    :class:`~ncl_sumo.env.parallel.IntersectionParallelEnv`: ``reset(seed=N)`` is demand seed N,
    ``reset()`` draws the next seed from ``np_random`` (``config.seed`` the first time).
    ``info`` carries ``ego`` and ``time_s``.
    """

    metadata = {"render_modes": []}

    def __init__(self, config: EnvConfig = EnvConfig(), others: AnyMethod | str = Method.NCL, ego_id: str | None = None):
        if isinstance(others, str):
            from ncl_sumo.controllers.loader import parse_method
            others = parse_method(others)
        if others in (Method.SUMO, Method.FOLLOWER):
            raise ValueError(f"others={others.value!r}: choose a CAV method (ncl, cl, fcfs, batch, optimal or a user class)")
        self.config, self.ego_id = config, ego_id
        self.episode = Episode(config, others)
        self.observation_space = observation_space(config)
        self.action_space = action_space()
        self.ego: str | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if seed is None and self._np_random is None:
            seed = self.config.seed
        super().reset(seed=seed)
        demand_seed = seed if seed is not None else next_seed(self.np_random)
        self.ego = None
        self.episode.is_agent = lambda vid: vid == self.ego
        world = self.episode.start(int(demand_seed))
        if self.ego_id is not None and self.ego_id not in self.episode.cav_ids:
            raise ValueError(f"ego_id {self.ego_id!r} is not a CAV of demand seed {demand_seed} "
                             f"(its CAVs: {', '.join(self.episode.cav_ids) or 'none'})")
        while True:
            entered = self._entered(world)
            if entered is not None:
                break
            if self.episode.time_up:
                raise RuntimeError(f"no {'CAV ' + self.ego_id if self.ego_id else 'CAV'} entered the control zone within "
                                   f"{self.config.duration_s:g} s of demand seed {demand_seed}")
            world = self.episode.advance({})
        self.ego = entered
        return self.episode.observation(world, self.ego), self._info(world)

    def _entered(self, world: World) -> str | None:
        """The ego, once it is in the control zone (the first CAV there if no ``ego_id``)."""
        mask = self.episode.sim.registry.controlled(world, is_cav=True)
        cavs = [vid for vid, m in zip(world.ids, mask) if m]
        if self.ego_id is not None:
            return self.ego_id if self.ego_id in cavs else None
        return cavs[0] if cavs else None

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.ego is None:
            raise RuntimeError("call reset() before step()")
        world = self.episode.advance({self.ego: action})
        inside = self.ego in self.episode.agents(world)
        present = self.ego in world.index()
        obs = self.episode.observation(world, self.ego) if present else self._last_obs
        reward = self.episode.reward(world, self.ego) if present else 0.0
        self._last_obs = obs
        terminated = not inside
        return obs.copy(), reward, terminated, (not terminated) and self.episode.time_up, self._info(world)

    def _info(self, world: World) -> dict:
        return {"ego": self.ego, "time_s": round(world.time_s, 3)}

    def render(self) -> None:
        return None

    def close(self) -> None:
        self.episode.close()

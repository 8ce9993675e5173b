"""What both environments share: the episode's SUMO files, the stepper, and agents' actions as commands.

An episode is one :class:`~ncl_sumo.simulation.Simulation` on demand generated from the
episode's seed (routes and SUMO seed, as ``python -m ncl_sumo --seed N`` would). The CAV
controller the stepper calls is an :class:`ActionController`: the agents' vehicles follow
their actions, the other CAVs (the single-agent case) a chosen method's controller; HVs always
play the non-cooperative game (:class:`~ncl_sumo.controllers.hv.HVController`).
"""
from __future__ import annotations

import shutil
import tempfile
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo import rundir
from ncl_sumo.cli_args import DEFAULT_NET
from ncl_sumo.config import ACCEL_MPS2, BRAKE_MPS2, STEP_S, AnyMethod, Method, RunConfig
from ncl_sumo.controllers.follower import advance
from ncl_sumo.controllers.hv import HVController
from ncl_sumo.controllers.registry import build_controllers
from ncl_sumo.demand import generate_routes, write_vtypes
from ncl_sumo.env.observation import ObservationParams, frame_reward, observe
from ncl_sumo.models.features import FeatureParams
from ncl_sumo.scenario import load_scenario
from ncl_sumo.settings import Settings, params_for
from ncl_sumo.simulation import Simulation, driver_types, read_routes
from ncl_sumo.world import Commands, Controller, World

# SUMO outputs an episode does not need (FCD, trip info, SSM): they cost more than the control itself
_SKIPPED_OUTPUTS = ("fcd-output", "fcd-output.acceleration", "tripinfo-output", "device.ssm.")


@dataclass(frozen=True)
class EnvConfig:
    """One environment: the net, the demand, the episode length and the observation's size.

    Attributes:
        net_file: a SUMO net with unsignalized junctions (as ``--net``).
        rop, volume_veh_h, hv_mix: the demand (as ``--rop``, ``--volume``, ``--hv-mix``).
        duration_s: simulated time of an episode [s]; then every agent is truncated.
        seed: the demand seed of the first ``reset()`` without a seed.
        settings: controller settings (``--set``), e.g. for the HV game or the other CAVs' method.
        observation, features: the observation's size and reach; the reward's feature scales.
        work_dir: where an episode's SUMO files go; None = a temporary directory, removed at close.
    """

    net_file: FsPath | str = DEFAULT_NET
    rop: float = 0.6
    volume_veh_h: float = 300.0
    hv_mix: tuple[tuple[str, float], ...] = (("normal", 1.0),)
    duration_s: float = 60.0
    seed: int = 0
    settings: Settings = field(default_factory=Settings)
    observation: ObservationParams = field(default_factory=ObservationParams)
    features: FeatureParams = field(default_factory=FeatureParams)
    work_dir: FsPath | str | None = None

    def run_config(self, seed: int, out_dir: FsPath) -> RunConfig:
        return RunConfig(FsPath(self.net_file), out_dir, Method.NCL, rop=self.rop, volume_veh_h=self.volume_veh_h,
                         hv_mix=self.hv_mix, duration_s=self.duration_s, seed=seed, settings=self.settings)


ACTION_LOW_MPS2, ACTION_HIGH_MPS2 = -BRAKE_MPS2, ACCEL_MPS2  # the planners' limits (Table 2)


def accelerate(world: World, idx: np.ndarray, accel_mps2: np.ndarray) -> Commands:
    """Commands for vehicles ``idx`` of ``world`` driving their path's centre line one step at
    these accelerations (clipped to the planners' limits; v stays in [0, v*])."""
    accel = np.clip(np.nan_to_num(np.asarray(accel_mps2, dtype=float)), ACTION_LOW_MPS2, ACTION_HIGH_MPS2)
    vstar = np.array([world.info[i].driver.vstar_mps for i in idx])
    s_new, v_new, a_applied = advance(world.s_m[idx], world.speed_mps[idx], accel, vstar)
    x, y, yaw = np.empty(idx.size), np.empty(idx.size), np.empty(idx.size)
    for k, i in enumerate(idx):
        xy, heading = world.info[i].path.to_cartesian(s_new[k], 0.0)
        x[k], y[k], yaw[k] = xy[0], xy[1], heading
    return Commands([world.ids[i] for i in idx], x, y, yaw, v_new, a_applied, s_new, np.zeros(idx.size),
                    np.full(idx.size, -1, dtype=int))


class ActionController:
    """The stepper's CAV controller: agents follow ``actions`` (acceleration [m/s²] per agent id;
    an agent without one keeps its speed), other CAVs the ``others`` controller (if any)."""

    def __init__(self, is_agent: Callable[[str], bool], others: Controller | None = None):
        self.is_agent, self.others = is_agent, others
        self.actions: Mapping[str, float] = {}

    def decide(self, world: World, mask: np.ndarray) -> Commands:
        agent = np.array([self.is_agent(v) for v in world.ids], dtype=bool) & mask
        idx = np.flatnonzero(agent)
        parts = [accelerate(world, idx, np.array([float(np.ravel(self.actions.get(world.ids[i], 0.0))[0]) for i in idx]))]
        rest = mask & ~agent
        if self.others is not None and rest.any():
            parts.append(self.others.decide(world, rest))
        return Commands.concat(parts)


class Episode:
    """The simulation side of an environment: :meth:`start` an episode, :meth:`advance` it a frame.

    ``others`` is the method driving the CAVs that are not agents (None: every CAV is an agent).
    """

    def __init__(self, config: EnvConfig, others: AnyMethod | None = None):
        self.config = config
        self.scenario, self.net = load_scenario(config.net_file)
        self.others = others
        self._tmp = config.work_dir is None
        self.dir = FsPath(tempfile.mkdtemp(prefix="ncl_sumo_env_")) if self._tmp else FsPath(config.work_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        if self._tmp:  # removed with the environment even if it is never closed
            weakref.finalize(self, shutil.rmtree, self.dir, True)
        self.sim: Simulation | None = None
        self.world: World | None = None
        self.frames = 0
        self.theta = (0.0, 0.0, 0.0)
        self.is_agent: Callable[[str], bool] = lambda vid: True
        self.cav_ids: list[str] = []

    @property
    def steps(self) -> int:
        return int(round(self.config.duration_s / STEP_S))

    @property
    def time_up(self) -> bool:
        return self.frames >= self.steps

    def demand(self, seed: int) -> list[str]:
        """Write this seed's demand into the episode directory; returns its CAVs (all depart within
        the episode), in departure order."""
        cfg = self.config.run_config(seed, self.dir)
        generate_routes(cfg, self.scenario, self.net, self.dir / "routes.rou.xml")
        _, vehicles = read_routes(self.dir / "routes.rou.xml")
        return [vid for vid, (vtype, _, _) in vehicles.items() if vtype == cfg.population.cav.name]

    def start(self, seed: int) -> World:
        """A new episode on this seed's demand (``cav_ids`` its CAVs); returns the first frame's World."""
        self.close_sim()
        cfg = self.config.run_config(seed, self.dir)
        self.cav_ids = self.demand(seed)
        write_vtypes(cfg, self.dir / "vtypes.add.xml")
        options = {k: v for k, v in rundir.sumo_options(cfg.duration_s, seed, STEP_S).items()
                   if not k.startswith(_SKIPPED_OUTPUTS)}
        rundir.write_config(self.dir / "run.sumocfg", options)
        shutil.copyfile(self.config.net_file, self.dir / "net.net.xml")
        self.theta = tuple(cfg.population.cav.theta)
        others = build_controllers(self.others, self.scenario, self.config.settings)[0] if self.others else None
        hv = HVController(self.scenario, params_for("hv", self.config.settings))
        cav = ActionController(lambda vid: self.is_agent(vid), others)  # the predicate may change mid-episode
        self.sim = Simulation(self.scenario, self.net, self.dir, driver_types(cfg), cav, hv, stream=False, record=False)
        self.sim.reset()
        self.frames = 0
        self.world = self.sim.observe()
        return self.world

    def advance(self, actions: Mapping[str, float]) -> World:
        """One frame: agents act, the others decide, SUMO steps; returns the new frame's World."""
        self.sim.cav_controller.actions = actions
        self.sim.apply(self.world, self.sim.decide(self.world))
        self.frames += 1
        self.world = self.sim.observe()
        return self.world

    def agents(self, world: World) -> list[str]:
        """The agents in the control zone: CAVs the loop still drives (departed, not yet released)."""
        mask = self.sim.registry.controlled(world, is_cav=True)
        return [vid for vid, m in zip(world.ids, mask) if m and self.is_agent(vid)]

    def observation(self, world: World, vid: str) -> np.ndarray:
        return observe(world, world.index()[vid], self.scenario, self.config.observation)

    def reward(self, world: World, vid: str) -> float:
        return frame_reward(world, world.index()[vid], self.theta, self.config.features)

    def close_sim(self) -> None:
        if self.sim is not None:
            self.sim.close()
            self.sim = None

    def close(self) -> None:
        self.close_sim()
        if self._tmp:
            shutil.rmtree(self.dir, ignore_errors=True)

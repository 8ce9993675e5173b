"""Learning environments on the co-simulation: a PettingZoo ``ParallelEnv`` and a Gymnasium wrapper.

Needs the ``rl`` extra (``pip install 'ncl_sumo[rl]'``: pettingzoo, gymnasium).

- :class:`IntersectionParallelEnv` (PettingZoo ``ParallelEnv``): the **agents** are the CAVs in
  the control zone — a CAV appears when SUMO inserts it and leaves (``terminated``) when it has
  used up its expected path and is released to SUMO; after ``EnvConfig.duration_s`` every agent
  still there is ``truncated``. HVs are driven by the non-cooperative game
  (:class:`~ncl_sumo.controllers.hv.HVController`). ``reset(seed=N)`` reproduces demand seed N
  (the routes and SUMO's seed of ``python -m ncl_sumo --seed N``).
- :class:`SingleCAVEnv` (``gymnasium.Env``): one CAV (``ego_id``, or the first to enter) is the
  agent; the other CAVs follow a chosen method (``others="ncl"``, ``"fcfs"``, ``"batch"``, …, or
  ``"file.py:Class"``) through the controller registry.

Spaces (the same per agent in both):

- **action**: ``Box(low=-BRAKE_MPS2, high=ACCEL_MPS2, shape=(1,), float32)`` = [−4, 2] m/s², the
  planners' limits (:mod:`ncl_sumo.config`): the longitudinal acceleration for the next 0.1 s.
  The CAV drives its path's centre line; its speed stays in [0, v*] (v* = 4.42 m/s for CAVs).
- **observation**: ``Box(shape=(7 + 6·n_neighbours + 5·n_areas,), float32)``, 51 values with the
  default :class:`ObservationParams` (4 neighbours within 50 m, 4 conflict areas, 10 s horizon):

  ========================  =====================================================================
  index (default)           value
  ========================  =====================================================================
  0–6   own                 speed [m/s], acceleration [m/s²], lateral offset d [m], distance to
                            the junction entry and to the junction exit of its current stream [m]
                            (negative once passed, 0 after its last junction), v* [m/s], path
                            still to drive [m]
  7–30  neighbours (4 × 6)  nearest first: present (0/1), x ahead and y to the left in the agent's
                            frame [m], relative heading [rad], speed [m/s], is a CAV (0/1)
  31–50 areas (4 × 5)       conflict areas of its stream not yet passed, in path order: present
                            (0/1), distance to the area's entry and exit [m], predicted occupancy
                            by the crossing stream's vehicles at constant speed: from, until [s
                            from now], ``[10, 10]`` if none within the horizon
  ========================  =====================================================================

  Bounds: :func:`~ncl_sumo.env.observation.observation_bounds` (values are clipped to them).
- **reward**: the paper's R = θ·f with the CAV's θ (Table 3) of the agent's state after the step:
  f_eff = −(path still to drive)/D, f_comf = −|d|/w, f_safe = −min(τ_min/TTC, 1) against every
  other vehicle (:mod:`ncl_sumo.models.features`); 0 for an agent that left SUMO within the step.
"""
from __future__ import annotations

try:
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError("ncl_sumo.env needs the 'rl' extra: pip install 'ncl_sumo[rl]' (pettingzoo, gymnasium)") from exc

from ncl_sumo.env.core import EnvConfig
from ncl_sumo.env.observation import ObservationParams
from ncl_sumo.env.parallel import IntersectionParallelEnv
from ncl_sumo.env.single import SingleCAVEnv

__all__ = ["EnvConfig", "IntersectionParallelEnv", "ObservationParams", "SingleCAVEnv"]

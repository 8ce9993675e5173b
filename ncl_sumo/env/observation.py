"""An agent's observation and reward, computed from one :class:`~ncl_sumo.world.World` (no SUMO here).

The observation of vehicle ``i`` is one flat float32 vector of three blocks (the layout the
environments' docstring documents):

- **own** (:data:`OWN_FEATURES`): speed, acceleration, lateral offset from its path, distance of
  the front bumper to the junction entry and to the junction exit of its current stream (negative
  once passed; both 0 after its last junction), its v*, and the path length still to drive.
- **neighbours** (``n_neighbours`` × :data:`NEIGHBOUR_FEATURES`): the nearest other vehicles
  within ``neighbour_range_m`` (front bumper to front bumper), nearest first: a presence flag, the
  position in the agent's frame (x ahead, y to the left), the heading relative to the agent's,
  the speed and whether it is a CAV. Missing rows are zeros.
- **areas** (``n_areas`` × :data:`AREA_FEATURES`): the conflict areas of its current stream that
  its front has not yet passed, in path order: a presence flag, the distance to the area's entry
  and exit (front bumper positions, :class:`~ncl_sumo.world.ConflictArea`), and the predicted
  occupancy by the other stream's vehicles — the earliest window ``[from, until]`` [s from now]
  in which one of them is in the area, each moving on at its present speed
  (:func:`~ncl_sumo.models.reservation.constant_speed_windows`); ``[H, H]`` (H = ``horizon_s``)
  when nobody is predicted there within H.

Every value is clipped to the bounds :func:`observation_bounds` gives, so the observation always
lies in its Box.

The reward is the paper's R = θ·f (Eq. 3 with the sign fix [D5], :mod:`ncl_sumo.models.features`)
of the vehicle's state in the frame: f_eff = −(path still to drive)/D, f_comf = −|d|/w and f_safe
= −min(τ_min/TTC, 1) against every other vehicle at constant velocity, weighted by the CAV's θ.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncl_sumo.geometry import wrap_angle
from ncl_sumo.models.features import FeatureParams, reward, trajectory_features
from ncl_sumo.models.reservation import constant_speed_windows
from ncl_sumo.world import Scenario, World

OWN_FEATURES = ("speed_mps", "accel_mps2", "d_m", "to_junction_in_m", "to_junction_out_m", "vstar_mps", "to_go_m")
NEIGHBOUR_FEATURES = ("present", "dx_m", "dy_m", "dyaw_rad", "speed_mps", "is_cav")
AREA_FEATURES = ("present", "to_in_m", "to_out_m", "occupied_from_s", "occupied_until_s")
MAX_SPEED_MPS = 20.0  # bound of every speed in the observation
MAX_ACCEL_MPS2 = 10.0
MAX_DISTANCE_M = 1000.0  # bound of path distances (longer than any bundled net's paths)


@dataclass(frozen=True)
class ObservationParams:
    """Size and reach of the observation.

    Attributes:
        n_neighbours: how many nearby vehicles are listed.
        neighbour_range_m: a vehicle farther than this (front to front) is not listed [m].
        n_areas: how many conflict areas ahead are listed.
        horizon_s: H, how far ahead the areas' occupancy is predicted [s].
    """

    n_neighbours: int = 4
    neighbour_range_m: float = 50.0
    n_areas: int = 4
    horizon_s: float = 10.0

    def __post_init__(self) -> None:
        if self.n_neighbours < 0 or self.n_areas < 0:
            raise ValueError("ObservationParams: n_neighbours and n_areas must be >= 0")
        if not (self.neighbour_range_m > 0.0 and self.horizon_s > 0.0):
            raise ValueError("ObservationParams: neighbour_range_m and horizon_s must be > 0")

    @property
    def size(self) -> int:
        return len(OWN_FEATURES) + self.n_neighbours * len(NEIGHBOUR_FEATURES) + self.n_areas * len(AREA_FEATURES)


def observation_bounds(p: ObservationParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation vector, float32."""
    d, r, h = MAX_DISTANCE_M, p.neighbour_range_m, p.horizon_s
    own = [(0.0, MAX_SPEED_MPS), (-MAX_ACCEL_MPS2, MAX_ACCEL_MPS2), (-10.0, 10.0), (-d, d), (-d, d), (0.0, MAX_SPEED_MPS),
           (0.0, d)]
    neighbour = [(0.0, 1.0), (-r, r), (-r, r), (-np.pi, np.pi), (0.0, MAX_SPEED_MPS), (0.0, 1.0)]
    area = [(0.0, 1.0), (-d, d), (-d, d), (0.0, h), (0.0, h)]
    rows = own + neighbour * p.n_neighbours + area * p.n_areas
    return np.array([lo for lo, _ in rows], dtype=np.float32), np.array([hi for _, hi in rows], dtype=np.float32)


def _own(world: World, i: int, scenario: Scenario) -> list[float]:
    info, s = world.info[i], float(world.s_m[i])
    cur = info.stream_at(s, scenario)
    to_in = to_out = 0.0
    if cur is not None:
        st = scenario.stream(cur[0])
        to_in, to_out = st.junction_in_s_m + cur[1] - s, st.junction_out_s_m + cur[1] - s
    return [float(world.speed_mps[i]), float(world.accel_mps2[i]), float(world.d_m[i]), to_in, to_out,
            info.driver.vstar_mps, max(info.path.length_m - s, 0.0)]


def _neighbours(world: World, i: int, p: ObservationParams) -> np.ndarray:
    out = np.zeros((p.n_neighbours, len(NEIGHBOUR_FEATURES)))
    dx, dy = world.x_m - world.x_m[i], world.y_m - world.y_m[i]
    dist = np.hypot(dx, dy)
    dist[i] = np.inf
    near = [j for j in np.argsort(dist, kind="stable") if dist[j] <= p.neighbour_range_m][:p.n_neighbours]
    c, s = np.cos(world.yaw_rad[i]), np.sin(world.yaw_rad[i])
    for row, j in enumerate(near):
        out[row] = (1.0, c * dx[j] + s * dy[j], -s * dx[j] + c * dy[j], wrap_angle(world.yaw_rad[j] - world.yaw_rad[i]),
                    world.speed_mps[j], float(world.info[j].is_cav))
    return out


def _occupancy(world: World, i: int, stream_id: str, area_in_m: float, area_out_m: float, p: ObservationParams
               ) -> tuple[float, float]:
    """Earliest predicted window [s from now] in which a vehicle of ``stream_id`` (not ``i``) is in
    its stretch ``[area_in_m, area_out_m]``, at constant speed; (H, H) if none within H."""
    best = (p.horizon_s, p.horizon_s)
    for j, info in enumerate(world.info):
        if j == i:
            continue
        for sid, offset in info.streams:
            if sid != stream_id:
                continue
            t_in, t_out = constant_speed_windows(float(world.s_m[j]) - offset, float(world.speed_mps[j]),
                                                 np.array([area_in_m]), np.array([area_out_m]), 0.0, 0.0)
            if np.isfinite(t_in[0]) and t_in[0] < best[0]:
                best = (float(t_in[0]), float(min(t_out[0], p.horizon_s)))
    return best


def _areas(world: World, i: int, scenario: Scenario, p: ObservationParams) -> np.ndarray:
    out = np.zeros((p.n_areas, len(AREA_FEATURES)))
    info, s = world.info[i], float(world.s_m[i])
    cur = info.stream_at(s, scenario)
    if cur is None or p.n_areas == 0:
        return out
    stream_id, offset = cur
    junction = scenario.junction(scenario.stream(stream_id).junction_id)
    ahead = []
    for area in junction.conflicts_of(stream_id):
        lo, hi = area.interval(stream_id)
        if s < hi + offset:
            ahead.append((lo + offset, hi + offset, area))
    ahead.sort(key=lambda a: (a[0], a[2].area_id))
    for row, (lo, hi, area) in enumerate(ahead[:p.n_areas]):
        other = area.other(stream_id)
        occ_from, occ_until = _occupancy(world, i, other, *area.interval(other), p)
        out[row] = (1.0, lo - s, hi - s, occ_from, occ_until)
    return out


def observe(world: World, i: int, scenario: Scenario, p: ObservationParams) -> np.ndarray:
    """The observation vector of vehicle ``i`` of ``world`` (float32, shape (p.size,)), clipped to its bounds."""
    obs = np.concatenate([_own(world, i, scenario), _neighbours(world, i, p).ravel(), _areas(world, i, scenario, p).ravel()])
    low, high = observation_bounds(p)
    return np.clip(obs.astype(np.float32), low, high)


def frame_reward(world: World, i: int, theta: tuple[float, float, float], params: FeatureParams = FeatureParams()) -> float:
    """R = θ·f of vehicle ``i``'s state in this frame (one sample, against every other vehicle)."""
    others = np.flatnonzero(np.arange(world.n) != i)
    info = world.info[i]
    f = trajectory_features(
        np.array([[[world.x_m[i], world.y_m[i]]]]), np.array([[world.yaw_rad[i]]]), np.array([[world.speed_mps[i]]]),
        np.array([[world.s_m[i]]]), np.array([[world.d_m[i]]]), info.path.length_m,
        np.stack([world.x_m[others], world.y_m[others]], axis=-1)[:, None, :], world.yaw_rad[others][:, None],
        world.speed_mps[others][:, None], params, ego_size_m=(info.length_m, info.width_m),
        others_size_m=np.array([[world.info[j].length_m, world.info[j].width_m] for j in others]).reshape(-1, 2))
    return float(reward(theta, f)[0])

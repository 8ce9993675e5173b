"""A plain path follower: the loop's scaffold, not a model of the paper.

Each vehicle tracks its expected path's centre line with the Intelligent Driver Model
(Treiber et al. 2000) towards its target speed v* and behind its same-lane leader. It ignores
crossing traffic on purpose: it exists to exercise the co-simulation loop (control, arrival,
delay and PET bookkeeping) against SUMO's own driving, not to resolve conflicts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncl_sumo.config import ACCEL_MPS2, BRAKE_MPS2, DECEL_MPS2, STEP_S
from ncl_sumo.world import Commands, World


@dataclass(frozen=True)
class IDMParams:
    accel_mps2: float = ACCEL_MPS2  # a: Table 2's "accelerate"
    decel_mps2: float = DECEL_MPS2  # b: comfortable braking, Table 2's "decelerate"
    max_brake_mps2: float = BRAKE_MPS2  # Table 2's "brake"
    min_gap_m: float = 2.0  # s0
    headway_s: float = 1.0  # T
    delta: float = 4.0


def idm_accel(v_mps: np.ndarray, vstar_mps: np.ndarray, gap_m: np.ndarray, dv_mps: np.ndarray, p: IDMParams) -> np.ndarray:
    """IDM: a = a_max [1 − (v/v*)^δ − (s*/gap)²], s* = s0 + vT + v·Δv / (2√(a b)); clipped to [−brake, a_max]."""
    s_star = p.min_gap_m + np.maximum(0.0, v_mps * p.headway_s + v_mps * dv_mps / (2.0 * np.sqrt(p.accel_mps2 * p.decel_mps2)))
    free = 1.0 - (v_mps / np.maximum(vstar_mps, 1e-6)) ** p.delta
    inter = np.where(np.isfinite(gap_m), (s_star / np.maximum(gap_m, 0.1)) ** 2, 0.0)
    return np.clip(p.accel_mps2 * (free - inter), -p.max_brake_mps2, p.accel_mps2)


def advance(s_m: np.ndarray, v_mps: np.ndarray, a_mps2: np.ndarray, vmax_mps: np.ndarray, dt_s: float = STEP_S):
    """One step of constant acceleration along the path with v clamped to [0, v*] [D2].

    Returns (s', v', a actually applied)."""
    v_new = np.clip(v_mps + a_mps2 * dt_s, 0.0, vmax_mps)
    a_applied = (v_new - v_mps) / dt_s
    return s_m + 0.5 * (v_mps + v_new) * dt_s, v_new, a_applied


class PathFollower:
    def __init__(self, params: IDMParams = IDMParams()):
        self.params = params

    def decide(self, world: World, mask: np.ndarray) -> Commands:
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return Commands.empty()
        v = world.speed_mps[idx]
        vstar = np.array([world.info[i].driver.vstar_mps for i in idx])
        lead = world.leader_idx[idx]
        gap = np.where(lead >= 0, world.leader_gap_m[idx], np.inf)
        dv = np.where(lead >= 0, v - world.speed_mps[np.maximum(lead, 0)], 0.0)
        a = idm_accel(v, vstar, gap, dv, self.params)
        s_new, v_new, a_applied = advance(world.s_m[idx], v, a, vstar)
        xs, ys, yaws = np.empty(idx.size), np.empty(idx.size), np.empty(idx.size)
        for k, i in enumerate(idx):
            xy, yaw = world.info[i].path.to_cartesian(s_new[k], 0.0)
            xs[k], ys[k], yaws[k] = xy[0], xy[1], yaw
        return Commands([world.ids[i] for i in idx], xs, ys, yaws, v_new, a_applied, s_new,
                        np.zeros(idx.size), np.full(idx.size, -1, dtype=int))

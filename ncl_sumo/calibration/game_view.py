"""The others as the HV game sees them at a decision point (``DemoSettings.others = "held"``).

The simulated HV (``controllers/hv.py``) chooses among its six actions with payoffs computed
against the *predicted* actions of the vehicles it interacts with, each held over the horizon,
and with actions that break a hard rule removed. IRL on the recorded horizon sees something
else: what the others really did over the next second (about ten re-decisions of theirs, and
reactions to the ego's own move), and every vehicle within 60 m. Here, per decision point:

- **who**: the vehicles the game would make players with the ego: footprints predicted at
  constant speed along the current heading for ``INTERACTION_TIME_S`` come within
  ``INTERACTION_DISTANCE_M`` (:func:`ncl_sumo.models.kinematics.interacting_pairs`, the HV
  model's test and values; straight lines instead of the others' paths), and the nearest
  vehicle ahead in its lane (the leader);
- **what they do**: each holds, over the horizon, the action it was seen to take at the
  decision time (its six rollouts on its own expected path matched to its recording over
  ``match_s``, as the expert's own action is): in the game the others play their equilibrium
  actions, and a driver re-deciding every frame shows that action in its first frame. A
  vehicle without an expected path keeps its speed and heading;
- **hard rules**: an ego action that brings the boxes (grown by the HV model's contact margin)
  into more contact with one of them than now is no option (the no-contact rule,
  :func:`ncl_sumo.models.features.box_contact_depth`). The junction norm and the leader rule
  need the controller's state (commitments, waiting times) and are not rebuilt.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ncl_sumo.geometry import Path
from ncl_sumo.models.features import Footprints, box_contact_depth
from ncl_sumo.models.kinematics import MAINTAIN, PathTable, interacting_pairs, rollout

INTERACTION_DISTANCE_M = 5.0  # HVParams.interaction_distance_m
INTERACTION_TIME_S = 3.0  # HVParams.interaction_time_s
INTERACTION_STEP_S = 0.5  # HVParams.interaction_step_s
CONTACT_MARGIN_M = 0.25  # HVParams.contact_margin_m
LEADER_LOOKAHEAD_M = 40.0  # HVParams.leader_lookahead_m is 60 m; within the pre-filter here
LEADER_LATERAL_M = 1.6  # HVParams.leader_lateral_m
PREFILTER_M = 40.0  # nobody farther than this now comes within 5 m in 3 s at junction speeds


def players_of(bank, ego: int, t0_s: float) -> np.ndarray:
    """Track indices of the vehicles interacting with track ``ego`` at ``t0_s`` (module docstring)."""
    cand = np.flatnonzero((bank.source == bank.source[ego]) & (bank.first_s <= t0_s + 1e-9)
                          & (bank.last_s >= t0_s - 1e-9))
    cand = cand[cand != ego]
    if len(cand) == 0:
        return cand
    st = bank.sample(np.r_[ego, cand], np.array([t0_s]))[:, 0]  # (1 + J, 4)
    near = np.hypot(st[1:, 0] - st[0, 0], st[1:, 1] - st[0, 1]) <= PREFILTER_M
    cand, st = cand[near], np.vstack([st[:1], st[1:][near]])
    if len(cand) == 0:
        return cand
    tau = np.arange(0.0, INTERACTION_TIME_S + 1e-9, INTERACTION_STEP_S)
    x = st[:, 0, None] + st[:, 3, None] * np.cos(st[:, 2, None]) * tau
    y = st[:, 1, None] + st[:, 3, None] * np.sin(st[:, 2, None]) * tau
    who = np.r_[ego, cand]
    pi, pj = interacting_pairs(x, y, np.repeat(st[:, 2, None], len(tau), axis=1), bank.size_m[who, 0],
                               bank.size_m[who, 1], INTERACTION_DISTANCE_M)
    mates = np.r_[pj[pi == 0], pi[pj == 0]] - 1
    # the leader: the nearest vehicle ahead in the ego's lane (the game adds it as a player)
    dx, dy = st[1:, 0] - st[0, 0], st[1:, 1] - st[0, 1]
    ahead = dx * np.cos(st[0, 2]) + dy * np.sin(st[0, 2])
    side = -dx * np.sin(st[0, 2]) + dy * np.cos(st[0, 2])
    lane = np.flatnonzero((ahead > 0.0) & (ahead <= LEADER_LOOKAHEAD_M) & (np.abs(side) < LEADER_LATERAL_M))
    if len(lane):
        mates = np.r_[mates, lane[np.argmin(ahead[lane])]]
    return cand[np.unique(mates)]


def held_actions(bank, paths_of: Sequence[Path | None], pairs: np.ndarray, match, settings) -> dict:
    """{(track, time key): (xy (T, 2), yaw (T,), speed (T,))} of each (track index, t0) in ``pairs``
    holding its matched action; ``match(roll, own)`` → (n, 6) gap (:func:`.demonstrations._match_gap`)."""
    dt = settings.tracking.dt_s
    steps = int(round(settings.horizon_s / dt))
    offsets = dt * np.arange(1, steps + 1)
    out: dict = {}
    with_path = [k for k, (j, _) in enumerate(pairs) if paths_of[int(j)] is not None]
    without = [k for k in range(len(pairs)) if paths_of[int(pairs[k][0])] is None]
    if without:
        j = pairs[without, 0].astype(int)
        t0 = pairs[without, 1]
        for jj, tt in zip(j, t0):
            s0 = bank.sample(np.array([jj]), np.array([tt]))[0, 0]
            xy = s0[:2] + s0[3] * np.column_stack([np.cos(s0[2]) * offsets, np.sin(s0[2]) * offsets])
            out[(int(jj), _key(tt))] = (xy, np.full(steps, s0[2]), np.full(steps, s0[3]))
    if not with_path:
        return out
    sel = np.array(with_path)
    j, t0 = pairs[sel, 0].astype(int), pairs[sel, 1]
    p_of = [paths_of[int(x)] for x in j]
    unique = list({id(p): p for p in p_of}.values())
    table = PathTable(unique)
    pidx = np.array([table.index_of(p) for p in p_of])
    start = np.stack([bank.sample(np.array([a]), np.array([b]))[0, 0] for a, b in zip(j, t0)])
    own = np.stack([bank.sample(np.array([a]), b + offsets)[0] for a, b in zip(j, t0)])
    s0, d0 = np.empty(len(j)), np.empty(len(j))
    for k, p in enumerate(unique):
        m = pidx == k
        s0[m], d0[m] = p.to_frenet(start[m, :2])
    vmax = np.array([float(np.nanmax(bank.tracks[x].speed_mps)) for x in j])
    roll = rollout(table, pidx, start[:, 0], start[:, 1], start[:, 3], start[:, 2], s0, d0,
                   np.maximum(vmax, start[:, 3]), horizon_s=settings.horizon_s, params=settings.tracking)
    gap = match(roll, own)  # NaN where the recording ends inside the match window
    action = np.where(np.isfinite(gap).all(axis=1), np.argmin(np.nan_to_num(gap, nan=np.inf), axis=1), MAINTAIN)
    r = np.arange(len(j))
    xy = roll.xy_m[r, action]
    for k in range(len(j)):
        out[(int(j[k]), _key(t0[k]))] = (xy[k], roll.yaw_rad[r[k], action[k]], roll.speed_mps[r[k], action[k]])
    return out


def contact_worse(ego_xy: np.ndarray, ego_yaw: np.ndarray, ego_size: tuple[float, float], start: np.ndarray,
                  oxy: np.ndarray, oyaw: np.ndarray, osize: np.ndarray, others_now: np.ndarray) -> np.ndarray:
    """(A,) True where ego action a brings its box into more contact with one of the others (holding
    their actions) than now; ego rollouts (A, T, 2) / (A, T), ``start`` its state now (x, y, yaw),
    ``others_now`` (N, 3) theirs."""
    if len(oxy) == 0:
        return np.zeros(len(ego_xy), bool)
    ol, ow = osize[None, :, 0, None], osize[None, :, 1, None]
    a = Footprints(ego_xy[:, None, :, 0], ego_xy[:, None, :, 1], ego_yaw[:, None], 0.0, ego_size[0], ego_size[1])
    b = Footprints(oxy[None, :, :, 0], oxy[None, :, :, 1], oyaw[None], 0.0, ol, ow)
    depth = box_contact_depth(a, b, CONTACT_MARGIN_M).max(axis=2)  # (A, N)
    now = box_contact_depth(Footprints(start[0], start[1], start[2], 0.0, ego_size[0], ego_size[1]),
                            Footprints(others_now[:, 0], others_now[:, 1], others_now[:, 2], 0.0, osize[:, 0],
                                       osize[:, 1]), CONTACT_MARGIN_M)
    return ((depth - now[None, :]) > 1e-9).any(axis=1)


def _key(t_s: float) -> int:
    return int(round(float(t_s) * 1000.0))


def lookup(held: Mapping, js: np.ndarray, t0_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The held trajectories of tracks ``js`` at ``t0_s``: xy (N, T, 2), yaw (N, T), speed (N, T)."""
    got = [held[(int(j), _key(t0_s))] for j in js]
    return (np.stack([g[0] for g in got]), np.stack([g[1] for g in got]), np.stack([g[2] for g in got]))

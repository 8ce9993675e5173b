"""The decision as the HV game sees it, rebuilt from tracks alone (``DemoSettings.others = "game"``).

The simulated HV (``controllers/hv.py``) chooses among its six actions with payoffs computed
against the *equilibrium* actions of the vehicles it plays with, each held over the horizon,
after removing actions that break a hard rule. Measured on the game's own per-decision records
(:func:`ncl_sumo.controllers.hv.recording`, 180 s all-HV run, seed 1, T = 0.1): IRL on the
game's features and choice sets recovers θ / T (λ → 0: 79 / 21 / 82 against 78 / 21 / 84 for
the conservative type), while the recorded motion of the others (what they did, not what the
game predicted) moved f_safe by more than 0.5 logits at 11 % of the decisions (14 % with everyone
within 60 m, as ``others="recorded"`` has it) and pulled
θ_safety to 24 / 36 / 38 (aggressive / normal / conservative; truth 37 / 57 / 84). Holding each
other vehicle at the action it was seen to take is not enough either (31 / 46 / 57): the others choose by logit too, and their
observed action is their equilibrium action only 71 % of the time. Here, per decision point:

- **who**: the vehicles the game would make players with the ego (:class:`Players`, as
  ``HVController._players``: footprints predicted along the expected paths at constant speed
  for ``INTERACTION_TIME_S`` come within ``INTERACTION_DISTANCE_M``, or one is the other's
  leader, both ways). Straight lines along the heading and no followers, as first written, gave
  the game's set at 48 % of the decision points; this gave it at 70 %, and 99.2 % since the
  pairs that come close go both ways too (kept points of seeds 1, 2, 3, 9; before, a vehicle
  missed every such player listed before it);
- **what they do**: each plays its *best response* to its own players (each vehicle's six
  rollouts on its expected path; the action it was seen to take matched to its recording over
  ``match_s``, as the expert's own action is), under the θ of its type (``theta_of``; without
  one, e.g. in the first pass, the action it was seen to take). Since the players answered the
  ego's seen action, its own logit draw, while the game's answer its equilibrium action
  (:meth:`GameView.predicted`), the egos and their players are at a local equilibrium, the
  players' other players at their seen actions. The figures that follow are from before that:
  each player answering the actions its players were seen to take. On the game's records
  (its own features, true θ) that best response is the game's equilibrium action at 99.2 % of
  the decisions outside the norm zone below (inside 58 %: the norm is not rebuilt; the observed
  action 84 %). Rebuilt from the tracks (true θ): 96.4 % outside the zone (the observed action
  67 %); inside the zone the observed action is used (84.7 %). f_safe then differs from the
  game's by more than 0.5 logits at 1.2 % of the decision points (13.8 % with the recorded
  motion);
- **hard rules**: an ego action that brings the boxes (grown by the HV model's contact margin)
  into more contact with one of them than now is no option (the no-contact rule,
  :func:`ncl_sumo.models.features.box_contact_depth`), nor is a turn that leaves the lane
  (``lane_keeping``). The junction norm (stop at the entry while a committed vehicle needs a
  shared area; the first committed goes first; patience) needs the controller's history and
  is not rebuilt: decision points where it may bind are left out instead (:func:`norm_zone`,
  a choice of points by their state, not by the choice made, so the likelihood stays that of
  the game). On the records the norm removed an action at 14 % of the decisions; ignoring it
  (its actions counted as options) gave θ / T 64 / 26 / 83 (conservative, truth 78 / 21 / 84)
  and 51 / 70 / 32 (aggressive, truth 83 / 16 / 37) on the game's own features, leaving out
  the points it binds at 79 / 22 / 82 and 87 / 12 / 36. The zone keeps 14,751 of the 20,001
  decision points and the norm binds at none of them; at 0.9 % of them calibration still
  counts an action the game's contact, leader or detour rule removed (the leader rule is not
  rebuilt: ignoring the contact and leader rules there left the fit on the game's own
  features as it was, 88.9 / 0 / 36.0 against 89.0 / 0 / 35.9 for the aggressive type).
- **features**: the game's: f_eff = −(D − s_H) / D without the clamp at the path end (the
  game drops it), f_safe over every third horizon sample (``HVParams.ttc_stride``).
- **since the norm's "clear the junction" rule** (hv_rules ``move_on_penalty``: standing inside
  the junction with the way free is penalised) the points where it may bind are left out too
  (:func:`move_on_zone`); on seed 1's records (180 s) the norm or that rule then binds at none
  of the points kept. **Guessed paths** (movement unknown, e.g. a car queued on its approach
  when the recording ends) find no leader past where they are known (:func:`shared_extent_m`):
  on seed 2 the straight path of a car that turned left had made it the follower of the ego
  standing in the junction (docs/calibration_recovery.md). **A player in the norm zone** is held
  at the action it was seen to take, its own logit draw, which the ego's game never saw: where
  that draw changes the ego's risk or contact from what "maintain" gives, the point is left out
  (:meth:`GameView.zone_deviation`; such draws had pulled the conservative θ_safety / T from
  the game's 88.9 down to 69.6 on seeds 1, 2, 3, 9).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ncl_sumo.geometry import Path
from ncl_sumo.models.features import FeatureParams, Footprints, box_contact_depth, comfort_feature, max_risk
from ncl_sumo.models.hv_rules import RightOfWayParams
from ncl_sumo.models.kinematics import (
    CAUTION_RANK,
    MAINTAIN,
    N_ACTIONS,
    PathTable,
    Rollout,
    find_leaders,
    interacting_pairs,
    rollout,
)

INTERACTION_DISTANCE_M = 5.0  # HVParams.interaction_distance_m
INTERACTION_TIME_S = 3.0  # HVParams.interaction_time_s
INTERACTION_STEP_S = 0.5  # HVParams.interaction_step_s
CONTACT_MARGIN_M = 0.25  # HVParams.contact_margin_m
LEADER_LOOKAHEAD_M = 40.0  # HVParams.leader_lookahead_m is 60 m; within the pre-filter here
LEADER_LATERAL_M = 1.6  # HVParams.leader_lateral_m
HV_LEADER_LOOKAHEAD_M = 60.0  # HVParams.leader_lookahead_m
PREFILTER_M = 40.0  # nobody farther than this now comes within 5 m in 3 s at junction speeds
TTC_STRIDE = 3  # HVParams.ttc_stride: f_safe on every third horizon sample (first and last always)
CONFLICT_WIDTH_M = 1.8  # centre lines of two paths closer than a car's width: their bodies overlap
ACCEL_MPS2 = 2.0  # Table 2's "accelerate"
BRAKE_MPS2 = 4.0  # Table 2's "brake" (HVParams.brake_mps2)
NORM_MARGIN_M = 8.0  # how far before its first conflict point a path's stop line may lie (measured: norm_zone)
WAITING_SPEED_MPS = RightOfWayParams().waiting_speed_mps  # "standing" for the clear-the-junction rule
PAIR_CHUNK = 2000  # risk tables computed this many pairs at a time (memory)
EQ_ROUNDS = 10  # rounds of the egos' and players' local equilibrium (GameView.predicted)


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


class Players:
    """Who plays with whom at a time, as the HV game decides it (once per time and file).

    As ``HVController._players``: every vehicle is predicted along its expected path at its
    current speed (capped at its v*) and offset for ``INTERACTION_TIME_S``; two vehicles whose
    footprints come within ``INTERACTION_DISTANCE_M`` play together, and so do a follower and
    its leader (the nearest vehicle ahead in its lane, :func:`~ncl_sumo.models.kinematics.find_leaders`),
    both ways. A vehicle without an expected path is predicted straight along its heading and
    has no leader.
    """

    def __init__(self, bank, paths_of: Sequence[Path | None], vmax_mps: np.ndarray,
                 known_s_m: np.ndarray | None = None) -> None:
        self.bank, self.paths_of, self.vmax = bank, paths_of, vmax_mps
        # how far each track's path is known (a guessed path only as far as the track was recorded)
        self.known_s = np.full(len(paths_of), np.inf) if known_s_m is None else np.asarray(known_s_m, float)
        unique = list({id(p): p for p in paths_of if p is not None}.values())
        self.table = PathTable(unique) if unique else None
        self.pidx = np.array([self.table.index_of(p) if p is not None else -1 for p in paths_of], int) \
            if unique else np.full(len(paths_of), -1)
        self._at: dict[tuple[int, int], dict[int, np.ndarray]] = {}

    def of(self, track: int, t0_s: float) -> np.ndarray:
        key = (int(self.bank.source[track]), _key(t0_s))
        table = self._at.get(key)
        if table is None:
            table = self._at[key] = self._frame(int(self.bank.source[track]), t0_s)
        return table.get(int(track), np.zeros(0, int))

    def _frame(self, source: int, t0_s: float) -> dict[int, np.ndarray]:
        bank = self.bank
        who = np.flatnonzero((bank.source == source) & (bank.first_s <= t0_s + 1e-9) & (bank.last_s >= t0_s - 1e-9))
        if len(who) < 2:
            return {}
        st = bank.sample(who, np.array([t0_s]))[:, 0]  # (J, 4)
        v = np.minimum(st[:, 3], self.vmax[who])
        tau = np.arange(0.0, INTERACTION_TIME_S + 1e-9, INTERACTION_STEP_S)
        px = st[:, 0, None] + v[:, None] * np.cos(st[:, 2, None]) * tau
        py = st[:, 1, None] + v[:, None] * np.sin(st[:, 2, None]) * tau
        pyaw = np.repeat(st[:, 2, None], len(tau), axis=1)
        on = np.flatnonzero(self.pidx[who] >= 0)
        s0 = np.zeros(len(who))
        if len(on):
            pid = self.pidx[who[on]]
            d0 = np.zeros(len(on))
            for k in np.unique(pid):
                m = pid == k
                s0[on[m]], d0[m] = self.table.paths[k].to_frenet(st[on[m], :2])
            px[on], py[on], pyaw[on] = self.table.to_cartesian(pid[:, None], s0[on, None] + v[on, None] * tau, d0[:, None])
        pi, pj = interacting_pairs(px, py, pyaw, bank.size_m[who, 0], bank.size_m[who, 1], INTERACTION_DISTANCE_M)
        leader = np.full(len(who), -1)
        if len(on) >= 1:
            found, lead_s = find_leaders(self.table, np.maximum(self.pidx[who], 0), st[:, 0], st[:, 1], st[:, 2], s0,
                                         HV_LEADER_LOOKAHEAD_M, LEADER_LATERAL_M)
            found[lead_s > self.known_s[who]] = -1  # a leader past where a guessed path is known is a guess
            leader[on] = found[on]
        f = np.flatnonzero(leader >= 0)
        # interacting_pairs lists each pair once (i < j); the game's edges go both ways
        ei, ej = np.r_[pi, pj, f, leader[f]], np.r_[pj, pi, leader[f], f]
        return {int(who[k]): who[np.unique(ej[ei == k])] for k in range(len(who))}


# --- the junction norm's zone --------------------------------------------------------------
def entry_radius(paths: Sequence[Path], centre_xy_m: np.ndarray) -> dict[int, float]:
    """{id(path): distance from the junction centre to the path's first conflict point} [m].

    A path's first conflict point is where its centre line first comes within
    ``CONFLICT_WIDTH_M`` of the centre line of a path from another approach (one not within that
    distance of it at its start: paths out of the same lane share their approach). A path that
    meets no other gets the largest radius of the others (or 0 when none meets any)."""
    pts = [p.xy_m for p in paths]
    out: dict[int, float] = {}
    for a, pa in zip(paths, pts):
        first, hit_xy = np.inf, None
        for b, pb in zip(paths, pts):
            if a is b or np.hypot(*(pa[0] - pb[0])) < CONFLICT_WIDTH_M:
                continue
            d = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1]).min(axis=1)
            close = np.flatnonzero(d < CONFLICT_WIDTH_M)
            if len(close) and close[0] < first:
                first, hit_xy = close[0], pa[close[0]]
        if hit_xy is not None:
            out[id(a)] = float(np.hypot(*(hit_xy - centre_xy_m)))
    widest = max(out.values(), default=0.0)
    return {id(p): out.get(id(p), widest) for p in paths}


def shared_extent_m(paths: Sequence[Path]) -> dict[int, float]:
    """{id(path): arc length up to which the path is that of every movement out of its lane} [m].

    Paths that start within ``CONFLICT_WIDTH_M`` of each other leave the same lane; a path's
    shared extent ends where its centre line first lies farther than ``LEADER_LATERAL_M`` (the
    leader test's lane half-width) from one of theirs. A path no other shares its start with
    keeps all of it (inf). A track whose movement is unknown knows its path only this far or as
    far as it was recorded (:class:`Players`)."""
    out: dict[int, float] = {}
    for a in paths:
        end = np.inf
        for b in paths:
            if a is b or np.hypot(*(a.xy_m[0] - b.xy_m[0])) >= CONFLICT_WIDTH_M:
                continue
            d = np.hypot(a.xy_m[:, None, 0] - b.xy_m[None, :, 0], a.xy_m[:, None, 1] - b.xy_m[None, :, 1]).min(axis=1)
            apart = np.flatnonzero(d > LEADER_LATERAL_M)
            if len(apart):
                end = min(end, float(a.s_m[apart[0]]))
        out[id(a)] = end
    return out


def norm_zone(state: np.ndarray, radius_m: np.ndarray, centre_xy_m: np.ndarray, horizon_s: float) -> np.ndarray:
    """(N,) True where the junction norm may remove actions: the vehicle (``state`` (N, 4) x, y,
    yaw, speed of the front bumper) heads towards the junction centre and its front is within
    its path's entry radius (:func:`entry_radius`) plus the distance "accelerate" then "brake"
    takes it, plus ``NORM_MARGIN_M``. The norm's stops lie at the stop line or inside the
    junction, and an action is removed only when braking after it would pass one (hv_rules).
    The stop line lies before the first conflict point by the junction's own size, which the
    tracks do not show: on the game's records (XXJH net) every decision the norm changed had
    its front within 9.2 m + that reach of the centre, its paths' first conflict points 2.5–5.1 m
    from it, hence the 8 m margin; the zone then holds 26 % of the decision points, and every
    one the norm changed."""
    dx, dy = centre_xy_m[0] - state[:, 0], centre_xy_m[1] - state[:, 1]
    towards = np.cos(np.arctan2(dy, dx) - state[:, 2]) > 0.0
    v = np.maximum(state[:, 3], 0.0)
    v_end = v + ACCEL_MPS2 * horizon_s
    reach = v * horizon_s + 0.5 * ACCEL_MPS2 * horizon_s ** 2 + v_end ** 2 / (2.0 * BRAKE_MPS2)
    return towards & (np.hypot(dx, dy) <= radius_m + reach + NORM_MARGIN_M)


def move_on_zone(state: np.ndarray, radius_m: np.ndarray, centre_xy_m: np.ndarray, length_m: np.ndarray,
                 end_speed_mps: np.ndarray) -> np.ndarray:
    """(N,) True where the norm's "clear the junction" rule may remove actions (hv_rules
    ``move_on_penalty``: a vehicle inside the junction whose way is free may not end the horizon
    slower than ``WAITING_SPEED_MPS`` while one of its actions keeps it moving): the front is
    within its path's entry radius plus its length plus ``NORM_MARGIN_M`` of the centre (the
    rear may still be in a conflict area), heading in or out, and of its actions' end speeds
    ``end_speed_mps`` (N, 6) some are below and some not below that speed. Like
    :func:`norm_zone` a choice of points by their state: whether the norm leaves the way free
    needs the controller's history and is not rebuilt."""
    near = np.hypot(centre_xy_m[0] - state[:, 0], centre_xy_m[1] - state[:, 1]) <= radius_m + length_m + NORM_MARGIN_M
    slow = end_speed_mps < WAITING_SPEED_MPS
    return near & slow.any(axis=1) & ~slow.all(axis=1)


# --- every player's six actions --------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Actions:
    """The six action rollouts of Q (track, time) pairs and what depends on the own action only.

    xy (Q, 6, T, 2), yaw / speed (Q, 6, T); own (Q, 6, 2) f_eff, f_comf; lane_ok (Q, 6) the
    turns the detour rule allows; matched (Q,) the action the vehicle was seen to take; now
    (Q, 4) its state; size (Q, 2); zone (Q,) in the norm zone; has_path (Q,)."""

    xy: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    own: np.ndarray
    lane_ok: np.ndarray
    matched: np.ndarray
    now: np.ndarray
    size: np.ndarray
    zone: np.ndarray
    has_path: np.ndarray


def action_rollouts(bank, paths_of: Sequence[Path | None], pairs: np.ndarray, vmax_mps: np.ndarray,
                    match: Callable[[Rollout, np.ndarray], np.ndarray], settings, radius_of: Mapping[int, float],
                    centre_xy_m: np.ndarray) -> Actions:
    """:class:`Actions` of ``pairs`` (Q, 2) [track index, time]; ``vmax_mps`` (tracks,) the
    speed cap of each track's "accelerate"; ``match(roll, own)`` → (Q, 6) gap to the recording.
    A track without an expected path keeps its speed and heading under every action."""
    from ncl_sumo.controllers.hv import off_path_penalty, skew_penalty
    dt = settings.tracking.dt_s
    steps = int(round(settings.horizon_s / dt))
    offsets = dt * np.arange(1, steps + 1)
    j, t0 = pairs[:, 0].astype(int), pairs[:, 1]
    q = len(j)
    start = states(bank, j, t0)  # (Q, 4)
    xy = np.repeat((start[:, None, :2] + start[:, None, 3:4] * offsets[:, None]
                    * np.stack([np.cos(start[:, 2]), np.sin(start[:, 2])], axis=1)[:, None, :])[:, None], N_ACTIONS, axis=1)
    yaw = np.repeat(np.repeat(start[:, None, 2:3], steps, axis=2), N_ACTIONS, axis=1)
    speed = np.repeat(np.repeat(start[:, None, 3:4], steps, axis=2), N_ACTIONS, axis=1)
    own = np.zeros((q, N_ACTIONS, 2))
    lane_ok = np.zeros((q, N_ACTIONS), bool)
    lane_ok[:, MAINTAIN] = True
    matched = np.full(q, MAINTAIN)
    has_path = np.array([paths_of[x] is not None for x in j], bool)
    radius = np.array([radius_of.get(id(paths_of[x]), max(radius_of.values(), default=0.0)) for x in j])
    sel = np.flatnonzero(has_path)
    if len(sel):
        p_of = [paths_of[int(x)] for x in j[sel]]
        unique = list({id(p): p for p in p_of}.values())
        table = PathTable(unique)
        pidx = np.array([table.index_of(p) for p in p_of])
        st = start[sel]
        s0, d0 = np.empty(len(sel)), np.empty(len(sel))
        for k, p in enumerate(unique):
            m = pidx == k
            s0[m], d0[m] = p.to_frenet(st[m, :2])
        roll = rollout(table, pidx, st[:, 0], st[:, 1], st[:, 3], st[:, 2], s0, d0,
                       np.maximum(vmax_mps[j[sel]], st[:, 3]), horizon_s=settings.horizon_s, params=settings.tracking)
        rec = bank.sample(j[sel], t0[sel, None] + offsets)  # (S, T, 4)
        gap = match(roll, rec)  # NaN where the recording ends inside the match window
        matched[sel] = np.where(np.isfinite(gap).all(axis=1), np.argmin(np.nan_to_num(gap, nan=np.inf), axis=1), MAINTAIN)
        xy[sel], yaw[sel], speed[sel] = roll.xy_m, roll.yaw_rad, roll.speed_mps
        length = table.length_m[pidx][:, None]
        own[sel, :, 0] = (roll.s_m[:, :, -1] - length) / length  # unclamped, as the game (module docstring)
        own[sel, :, 1] = comfort_feature(roll.d_m, settings.features)
        lane_ok[sel] = (off_path_penalty(roll.d_m, d0, settings.max_offset_m)
                        + skew_penalty(table, pidx, roll, settings.max_skew_rad)) <= 0.0
    zone = norm_zone(start, radius, centre_xy_m, settings.horizon_s) | move_on_zone(
        start, radius, centre_xy_m, bank.size_m[j, 0], speed[:, :, -1])
    return Actions(xy, yaw, speed, own, lane_ok, matched, start, bank.size_m[j], zone, has_path)


def pair_tables(a_xy: np.ndarray, a_yaw: np.ndarray, a_speed: np.ndarray, a_size: np.ndarray, a_now: np.ndarray,
                b_xy: np.ndarray, b_yaw: np.ndarray, b_speed: np.ndarray, b_size: np.ndarray, b_now: np.ndarray,
                features: FeatureParams) -> tuple[np.ndarray, np.ndarray]:
    """(E, A, B) risk min(τ_min/TTC, 1) maxed over every ``TTC_STRIDE``-th sample, and whether the
    boxes (grown by ``CONTACT_MARGIN_M``) come into more contact than now, for E pairs of rollouts
    a (E, A, T[, 2]) and b (E, B, T[, 2]); sizes (E, 2), states now (E, ≥3) x, y, yaw."""
    n, A, T = a_yaw.shape
    B = b_yaw.shape[1]
    ks = np.unique(np.r_[0:T:TTC_STRIDE, T - 1])
    risk, worse = np.zeros((n, A, B)), np.zeros((n, A, B), bool)
    a, b = (a_xy, a_yaw, a_speed, a_size), (b_xy, b_yaw, b_speed, b_size)
    for lo in range(0, n, PAIR_CHUNK):
        c = slice(lo, min(lo + PAIR_CHUNK, n))
        risk[c] = max_risk(_footprints(*a, c, ks, True), _footprints(*b, c, ks, False), features)
        every = np.arange(T)
        depth = box_contact_depth(_footprints(*a, c, every, True), _footprints(*b, c, every, False),
                                  CONTACT_MARGIN_M).max(axis=-1)
        now = box_contact_depth(Footprints(a_now[c, 0], a_now[c, 1], a_now[c, 2], 0.0, a_size[c, 0], a_size[c, 1]),
                                Footprints(b_now[c, 0], b_now[c, 1], b_now[c, 2], 0.0, b_size[c, 0], b_size[c, 1]),
                                CONTACT_MARGIN_M)
        worse[c] = (depth - now[:, None, None]) > 1e-9
    return risk, worse


def _footprints(xy: np.ndarray, yaw: np.ndarray, speed: np.ndarray, size: np.ndarray, rows: slice,
                samples: np.ndarray, own: bool) -> Footprints:
    """Footprints of rollouts (E, A, T[, 2]) at ``rows`` and ``samples``, shaped (E, A, 1, K) for
    the own side (``own``) and (E, 1, B, K) for the other, so that the two broadcast to (E, A, B, K)."""
    idx = (slice(None), slice(None), None) if own else (slice(None), None, slice(None))
    pick = lambda arr: arr[rows][:, :, samples][idx]  # noqa: E731
    length, width = size[rows, 0, None, None, None], size[rows, 1, None, None, None]
    return Footprints(pick(xy[..., 0]), pick(xy[..., 1]), pick(yaw), pick(speed), length, width)


def best_response(features: np.ndarray, valid: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(Q,) the action with the highest θ·f among the valid ones (Q, 6, 3) / (Q, 6), θ (Q, 3); near
    ties go to the most cautious action (the game's tie rule, ``CAUTION_RANK``)."""
    r = np.where(valid, np.einsum("qak,qk->qa", features, theta), -np.inf)
    top = r.max(axis=1, keepdims=True)
    tied = r >= top - 1e-9 * (1.0 + np.abs(top))
    return np.argmin(np.where(tied, CAUTION_RANK[None, :], N_ACTIONS + 1), axis=1)


class GameView:
    """Per decision point, the ego's players, their predicted actions and the ego's risk and
    contact tables against each of their actions (module docstring)."""

    def __init__(self, bank, paths_of: Sequence[Path | None], ego_idx: np.ndarray, t0: np.ndarray,
                 ego: tuple[np.ndarray, np.ndarray, np.ndarray], vmax_mps: np.ndarray,
                 match: Callable[[Rollout, np.ndarray], np.ndarray], settings, centre_xy_m: np.ndarray,
                 known_s_m: np.ndarray | None = None) -> None:
        radius_of = entry_radius(list({id(p): p for p in paths_of if p is not None}.values()), centre_xy_m)
        players = Players(bank, paths_of, vmax_mps, known_s_m)
        self.mates = [players.of(int(e), float(t)) for e, t in zip(ego_idx, t0)]
        pairs = _pairs([(m, t) for m, t in zip(self.mates, t0)])  # the ego's players at t0
        # and theirs; the game's edges go both ways, so the ego is a player of each of its players
        back: dict[tuple[int, int], list[int]] = {}
        for e, m, t in zip(ego_idx, self.mates, t0):
            for j in m:
                back.setdefault((int(j), _key(t)), []).append(int(e))
        mates2 = [np.union1d(players.of(int(j), float(t)), back.get((int(j), _key(t)), [])).astype(int)
                  for j, t in pairs]
        both = _pairs([(m, t) for m, (_, t) in zip(mates2, pairs)] + [(np.array([j]), t) for j, t in pairs])
        self.acts = action_rollouts(bank, paths_of, both, vmax_mps, match, settings, radius_of, centre_xy_m)
        self.rows = both  # (R, 2) [track index, time] of each row of acts
        row = {(int(j), _key(t)): k for k, (j, t) in enumerate(both)}
        self.q = np.array([row[(int(j), _key(t))] for j, t in pairs], int)  # the ego's players' rows
        self.track = pairs[:, 0].astype(int) if len(pairs) else np.zeros(0, int)
        self.time_s = pairs[:, 1] if len(pairs) else np.zeros(0)
        self._edge_tables(mates2, pairs, row, settings.features)
        self.f, self.valid = self.players_features(self.acts.matched)
        # each decision point's own row among the actions (-1: the ego has no player)
        self.ego_row = np.array([row.get((int(e), _key(t)), -1) for e, t in zip(ego_idx, t0)], int)
        ego_radius = np.array([radius_of.get(id(paths_of[int(e)]), max(radius_of.values(), default=0.0))
                               for e in ego_idx])
        now_ego = states(bank, ego_idx, t0)
        self.zone_ego = norm_zone(now_ego, ego_radius, centre_xy_m, settings.horizon_s) | move_on_zone(
            now_ego, ego_radius, centre_xy_m, bank.size_m[ego_idx, 0], ego[2][:, :, -1])
        # the ego's (6 x 6) tables against each of its players
        self.point = np.repeat(np.arange(len(ego_idx)), [len(m) for m in self.mates])
        pair_row = {(int(j), _key(t)): k for k, (j, t) in enumerate(pairs)}
        self.player = np.array([pair_row[(int(j), _key(t0[i]))] for i, m in enumerate(self.mates) for j in m], int)
        e_xy, e_yaw, e_v = ego
        a = self.acts
        qq = self.q[self.player] if len(self.player) else np.zeros(0, int)
        size_e = bank.size_m[ego_idx]
        now_e = states(bank, ego_idx, t0)
        self.risk, self.contact = pair_tables(e_xy[self.point], e_yaw[self.point], e_v[self.point], size_e[self.point],
                                              now_e[self.point], a.xy[qq], a.yaw[qq], a.speed[qq], a.size[qq], a.now[qq],
                                              settings.features)
        self.n_points = len(ego_idx)
        self.ego_idx = np.asarray(ego_idx, int)

    def _edge_tables(self, mates2: list[np.ndarray], pairs: np.ndarray, row: Mapping, features: FeatureParams) -> None:
        """The (E, 6, 6) risk and contact tables of every ego's player (``edge_owner``, a row of
        :attr:`q`) against each of its own players (``edge_other``, a row of :attr:`acts`), for
        every pair of actions: so the players' features can be rebuilt for any actions of theirs."""
        a = self.acts
        self.edge_owner = np.repeat(np.arange(len(pairs)), [len(m) for m in mates2]).astype(int)
        self.edge_other = np.array([row[(int(k), _key(t))] for m, (_, t) in zip(mates2, pairs) for k in m], int)
        if len(self.edge_owner) == 0:
            self.edge_risk = np.zeros((0, N_ACTIONS, N_ACTIONS))
            self.edge_worse = np.zeros((0, N_ACTIONS, N_ACTIONS), bool)
            return
        mine, other = self.q[self.edge_owner], self.edge_other
        self.edge_risk, self.edge_worse = pair_tables(a.xy[mine], a.yaw[mine], a.speed[mine], a.size[mine], a.now[mine],
                                                      a.xy[other], a.yaw[other], a.speed[other], a.size[other],
                                                      a.now[other], features)

    def players_features(self, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q1, 6, 3) features and (Q1, 6) valid actions of the ego's players, each against its own
        players holding the actions ``held`` (one per row of :attr:`acts`)."""
        a = self.acts
        f = np.concatenate([a.own[self.q], np.zeros((len(self.q), N_ACTIONS, 1))], axis=2)
        valid = a.lane_ok[self.q] & a.has_path[self.q, None]
        if len(self.edge_owner) == 0:
            return f, valid
        e = np.arange(len(self.edge_owner))
        b = np.asarray(held, int)[self.edge_other]
        worst = np.zeros((len(self.q), N_ACTIONS))
        np.maximum.at(worst, self.edge_owner, self.edge_risk[e, :, b])
        hit = np.zeros((len(self.q), N_ACTIONS), bool)
        np.logical_or.at(hit, self.edge_owner, self.edge_worse[e, :, b])
        f[:, :, 2] = -worst
        return f, valid & ~hit

    def zone_deviation(self) -> np.ndarray:
        """(P,) True where one of the ego's players inside the norm zone (whose action
        :meth:`predicted` does not predict: the norm is not rebuilt) was seen to take an action
        whose risk or contact against the ego's actions differs from "maintain"'s.

        There calibration's f_safe carries that player's own logit draw, which the ego's game
        never saw (its neighbours are at their equilibrium actions) and which is independent of
        the ego's own draw: added risk the ego could not have answered reads as an ego that
        ignores risk, and θ_safety is pulled down (errors in the variables). On the game's
        records (seeds 1, 2, 3, 9, 180 s) the equilibrium action of a zone player was
        maintain's equal (for the ego's risk) at 87 % of the pairs where its action matters; an
        observed action that was not was the equilibrium at only 59 %; with the game's
        equilibrium actions for the zone players the conservative θ_safety / T came out 90.7
        instead of 69.6 (truth 84.4; the game's own features and choice sets at the same
        points: 88.9; ``tools/calibration_check.py --trace``). Leaving such points out is a
        choice by the others' draws and the state, which the ego's draw does not depend on, so
        the likelihood stays that of the game (docs/calibration_recovery.md)."""
        out = np.zeros(self.n_points, bool)
        if len(self.point) == 0:
            return out
        a = self.acts
        q = self.q[self.player]
        seen = a.matched[q]
        e = np.arange(len(self.point))
        differs = (np.abs(self.risk[e, :, seen] - self.risk[e, :, MAINTAIN]).max(axis=1) > 1e-6) | \
            (self.contact[e, :, seen] != self.contact[e, :, MAINTAIN]).any(axis=1)
        np.logical_or.at(out, self.point, a.zone[q] & differs)
        return out

    def predicted(self, theta_of: Mapping[int, np.ndarray] | None, rounds: int = EQ_ROUNDS,
                  start: np.ndarray | None = None) -> np.ndarray:
        """(Q1,) each player's action: its best response under ``theta_of[track]`` where known,
        outside the norm zone, with a valid action; else the action it was seen to take.

        Best responses to what: the ego's game has its players answer the ego's *equilibrium*
        action, never its own logit draw. Held at the action each was seen to take, the ego
        among them, the players made way for the action the ego drew, which then looked safer
        than in the ego's game (θ_safety / T of the aggressive / normal types 40.8 / 63.1 where
        the game's own features at the same points give 37.4 / 59.3; answering the egos'
        recorded equilibrium actions 36.5 / 58.7; seeds 1, 2, 3, 9, docs/calibration_recovery.md).
        So the egos and their players are put at a local equilibrium: from the seen actions,
        ``rounds`` times every player answers the others' current actions and every ego (outside
        the norm zone, under its own θ) its players' answers; who is outside the table (the
        players' other players) keeps its seen action, a draw the ego's draw does not depend on.
        ``start`` (one action per row of :attr:`acts`; diagnosis) replaces the seen actions;
        ``rounds=1``: the players answer those actions, as before this equilibrium."""
        a = self.acts
        out = a.matched[self.q].copy()
        if not theta_of or len(self.q) == 0:
            return out
        known = np.array([t in theta_of for t in self.track], bool) & ~a.zone[self.q] & a.has_path[self.q]
        th = np.array([theta_of.get(int(t), np.zeros(3)) for t in self.track], float)
        ego_th = np.array([theta_of.get(int(t), np.zeros(3)) for t in self.ego_idx], float)
        egos = np.flatnonzero((self.ego_row >= 0) & ~self.zone_ego
                              & np.array([t in theta_of for t in self.ego_idx], bool))
        held = (a.matched if start is None else np.asarray(start, int)).copy()
        for _ in range(max(rounds, 1)):
            f, valid = self.players_features(held)
            use = known & valid.any(axis=1)
            out = held[self.q].copy()
            out[use] = best_response(f[use], valid[use], th[use])
            new = held.copy()
            new[self.q[use]] = out[use]
            new[self.ego_row[egos]] = self._ego_best(out, egos, ego_th[egos], held[self.ego_row[egos]])
            if (new == held).all():
                break
            held = new
        return out

    def _ego_best(self, players: np.ndarray, egos: np.ndarray, theta: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """(len(egos),) the best response of decision points ``egos`` under ``theta`` to their
        players at ``players`` (one per row of :attr:`q`); ``seen`` where no action is valid."""
        a = self.acts
        f_safe, contact = self._against(players)
        rows = self.ego_row[egos]
        f = np.concatenate([a.own[rows], f_safe[egos, :, None]], axis=2)
        valid = a.lane_ok[rows] & ~contact[egos]
        best = best_response(f, valid, theta)
        return np.where(valid.any(axis=1), best, seen)

    def _against(self, players: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P, 6) the egos' f_safe and no-contact rule with their players at ``players`` (per row of :attr:`q`)."""
        f_safe = np.zeros((self.n_points, N_ACTIONS))
        contact = np.zeros((self.n_points, N_ACTIONS), bool)
        if len(self.point) == 0:
            return f_safe, contact
        b = players[self.player]
        e = np.arange(len(self.point))
        worst = np.zeros((self.n_points, N_ACTIONS))
        np.maximum.at(worst, self.point, self.risk[e, :, b])
        np.logical_or.at(contact, self.point, self.contact[e, :, b])
        return -worst, contact

    def ego_terms(self, theta_of: Mapping[int, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
        """(P, 6) f_safe of the ego's actions and whether the no-contact rule removes them, its
        players at their predicted actions."""
        return self._against(self.predicted(theta_of))


def states(bank, track_idx: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """(N, 4) x, y, yaw, speed of track ``track_idx[n]`` at ``t_s[n]``."""
    return bank.sample(np.asarray(track_idx, int), np.asarray(t_s, float)[:, None])[:, 0]


def _key(t_s: float) -> int:
    return int(round(float(t_s) * 1000.0))


def _pairs(groups: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """(Q, 2) the distinct (track index, time) pairs of ``groups`` [(tracks, time)], sorted."""
    seen = {(int(j), _key(t)): (int(j), float(t)) for js, t in groups for j in np.atleast_1d(js)}
    return np.array([seen[k] for k in sorted(seen)], float).reshape(-1, 2)

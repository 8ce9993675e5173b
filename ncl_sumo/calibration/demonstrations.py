"""Expert demonstrations for IRL: candidate trajectories and their features at decision points.

SPEC §4: at each decision point of each expert vehicle the candidates are the six action
rollouts of Table 2 (each action held over the horizon H with path tracking [D3],
:func:`ncl_sumo.models.kinematics.rollout`); every other recorded vehicle moves as recorded.
Features are :func:`ncl_sumo.models.features.trajectory_features` (SPEC §2, [D4], [D5]).

**Which candidate is the expert's** (``DemoSettings.expert``):

- ``"nearest"`` (default): the driver chose the rollout closest to its recorded horizon (mean
  distance of the samples); the candidates are the six rollouts, rollouts with identical
  features (accelerate and maintain at v*) count once. All candidates then come from one
  motion model.
  With ``match_s`` set, "closest" is judged on the first ``match_s`` only, by speed and
  heading (each in units of Table 2's action spacing, 2 m/s² and π/4 rad/s, times the
  elapsed time): a driver who re-decides every frame (the HV model does, every 0.1 s) holds
  its chosen action only until the next frame, so the recorded horizon mixes several
  choices and the whole-horizon match would pick their average.
  Actions with the same outcome (at v* "accelerate" is "maintain"; at a standstill the
  brakes and turns are too) are one candidate with a count (:attr:`.irl.Demonstrations.count`):
  the driver chose among actions, and several lead there.
- ``"recorded"`` (SPEC §4 as first written): the recorded trajectory is a seventh candidate.
  It is not comparable with the rollouts: it follows its path exactly while a rollout's path
  tracking leaves a few centimetres of lateral error, and it reacts to the others within the
  horizon. On simulated traffic of the three types the recorded candidate beat "maintain" on
  comfort at 76 % of the decision points and on safety at 68 %, so the likelihood kept rising
  with the scale of θ (θ ≈ 50–150 as λ → 0, every weight set by the penalty).

**What the others do** (``DemoSettings.others``): ``"recorded"`` (default, SPEC §4): as
recorded, every vehicle within ``neighbour_radius_m``; ``"constant"``: each keeps its speed and
heading; ``"game"``: as the HV game sees them (:mod:`.game_view`, :func:`game_demonstrations`):
the game's players only, at their predicted actions (best responses under the θ of their type,
refitted over ``CalibrationSettings.game_passes``), the no-contact rule on the ego's actions, and
no decision point where the junction norm may bind. On an all-HV run of the HV game (180 s,
seed 1) ``"recorded"`` gave θ_safety / T 15 / 22 / 20 against the truth 37 / 57 / 84 (λ = 1e-8)
and ``"game"`` 38 / 56 / 83 (tests/test_calibration_recovery.py).

Decisions made here:

- Decision points every ``decision_every_s`` (default H, so successive horizons do not
  overlap) from the track's first sample, as long as the recording covers the whole horizon.
- The recording is interpolated linearly at the rollout's samples ``t0 + k·Δt``, k = 1..H/Δt
  (Δt = 0.1 s, whatever the recording's own rate). Other vehicles are NaN (absent) outside
  their recorded time span, and only vehicles within ``neighbour_radius_m`` of the expert at
  the decision time are considered.
- The rollouts clamp speed to ``max(v*, current speed)``: v* is the expert's cluster max
  speed; a driver recorded above it would otherwise be forced to slow down by every action.
- ``"recorded"``: the rollout closest to the expert's own trajectory, if every sample is within
  ``duplicate_tol_m`` of it, is the expert's choice itself, not a second option: it is
  dropped from the set. Only that one: two actions with the same outcome (accelerate and
  maintain at v*) are still two options of the driver, as in the HV model's game.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Mapping, Sequence, Set

import numpy as np

from ncl_sumo.calibration import game_view
from ncl_sumo.calibration.irl import Demonstrations
from ncl_sumo.calibration.loader import Track
from ncl_sumo.geometry import Path, wrap_angle
from ncl_sumo.models.features import FeatureParams, comfort_feature, trajectory_features
from ncl_sumo.models.kinematics import N_ACTIONS, PathTable, Rollout, TrackingParams, horizon_steps, rollout

EXPERT_INDEX = N_ACTIONS  # candidates 0..5 are the actions of Table 2, 6 the expert's own
NEIGHBOUR_RADIUS_M = 60.0
DUPLICATE_TOL_M = 0.01


@dataclass(frozen=True)
class DemoSettings:
    """How decision points and candidates are built (module docstring)."""

    horizon_s: float = 1.0
    decision_every_s: float | None = None  # None: = horizon_s
    expert: str = "nearest"  # or "recorded" (module docstring)
    neighbour_radius_m: float = NEIGHBOUR_RADIUS_M
    duplicate_tol_m: float = DUPLICATE_TOL_M
    match_s: float | None = None  # "nearest": match the expert's action over this first part of the horizon
    min_speed_mps: float = 0.0  # no decision point while the vehicle is slower than this
    lane_keeping: bool = False  # "nearest": turns that leave the lane are no option (module docstring)
    max_offset_m: float = 0.7  # the HV model's detour bound (HVParams.max_offset_m)
    max_skew_rad: float = 0.15  # and skew bound (HVParams.max_skew_rad)
    others: str = "recorded"  # "constant": they keep speed and heading; "game": as the HV game sees them (.game_view)
    features: FeatureParams = FeatureParams()
    tracking: TrackingParams = TrackingParams()

    def __post_init__(self) -> None:
        horizon_steps(self.horizon_s, self.tracking.dt_s)  # raises if not a multiple of Δt
        if self.decision_every_s is not None and not self.decision_every_s > 0.0:
            raise ValueError(f"decision_every_s must be > 0, got {self.decision_every_s}")
        if self.match_s is not None and not 0.0 < self.match_s <= self.horizon_s:
            raise ValueError(f"match_s must be in (0, horizon_s], got {self.match_s}")
        if not self.min_speed_mps >= 0.0:
            raise ValueError(f"min_speed_mps must be >= 0, got {self.min_speed_mps}")
        if self.others not in ("recorded", "constant", "game"):
            raise ValueError(f"others must be 'recorded', 'constant' or 'game', got {self.others!r}")
        if self.others == "game" and self.expert != "nearest":
            raise ValueError("others='game' needs expert='nearest' (the game's six actions are the candidates)")
        if self.expert not in ("nearest", "recorded"):
            raise ValueError(f"expert must be 'nearest' or 'recorded', got {self.expert!r}")

    @property
    def every_s(self) -> float:
        return self.horizon_s if self.decision_every_s is None else self.decision_every_s


class TrackBank:
    """All tracks' states in flat arrays, interpolated for many (track, time) pairs in one call.

    Rows are keyed by ``track index · stride + t`` (stride a power of two well above any |t|),
    globally sorted, so one ``searchsorted`` finds the bracketing samples of any mix of tracks
    and times.
    """

    def __init__(self, tracks: Sequence[Track]) -> None:
        self.tracks = tuple(tracks)
        max_t = max(float(np.abs(t.t_s).max()) for t in self.tracks)
        self.KEY_STRIDE = 2.0 ** np.ceil(np.log2(4.0 * (max_t + 10.0)))
        self.index = {t.track_id: j for j, t in enumerate(self.tracks)}
        self.first_s = np.array([t.t_s[0] for t in self.tracks])
        self.last_s = np.array([t.t_s[-1] for t in self.tracks])
        self.source = np.array([t.source for t in self.tracks])
        self.size_m = np.array([(t.length_m, t.width_m) for t in self.tracks]).reshape(-1, 2)
        self._key = np.concatenate([j * self.KEY_STRIDE + t.t_s for j, t in enumerate(self.tracks)])
        self._values = np.concatenate([np.column_stack([t.xy_m, t.yaw_rad, t.speed_mps]) for t in self.tracks])
        counts = np.array([len(t.t_s) for t in self.tracks])
        self._start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._count = counts

    def sample(self, track_idx: np.ndarray, times_s: np.ndarray) -> np.ndarray:
        """(J, n, 4) x, y, yaw, speed of tracks ``track_idx`` (J,) at ``times_s`` (n,) or (J, n); NaN outside each recording."""
        j = np.asarray(track_idx, int)[:, None]
        t = np.broadcast_to(np.asarray(times_s, float), (len(j), np.shape(times_s)[-1]))
        k = np.searchsorted(self._key, j * self.KEY_STRIDE + t) - 1
        k = np.clip(k, self._start[j], self._start[j] + self._count[j] - 2)
        t_lo = self._key[k] - j * self.KEY_STRIDE
        t_hi = self._key[k + 1] - j * self.KEY_STRIDE
        w = ((t - t_lo) / (t_hi - t_lo))[..., None]
        out = self._values[k] + w * (self._values[k + 1] - self._values[k])
        outside = (t < self.first_s[j] - 1e-9) | (t > self.last_s[j] + 1e-9)
        out[outside] = np.nan
        return out


def decision_times(track: Track, settings: DemoSettings) -> np.ndarray:
    """(n,) decision times t0 whose horizon [t0, t0 + H] the recording covers."""
    last = track.t_s[-1] - settings.horizon_s + 1e-9
    if last < track.t_s[0]:
        return np.zeros(0)
    return np.arange(track.t_s[0], last, settings.every_s)


def build_demonstrations(
    tracks: Sequence[Track],
    paths: Mapping[str, Path],
    expert_ids: Sequence[str],
    vstar_mps: Mapping[str, float] | float,
    settings: DemoSettings = DemoSettings(),
    centre_xy_m: np.ndarray | None = None,
) -> tuple[Demonstrations, np.ndarray, np.ndarray]:
    """Features of the candidates at every decision point of every expert that has a path.

    Args:
        tracks: all recorded vehicles (experts and the others around them).
        paths: expected path of each track id (experts without one are skipped).
        expert_ids: the vehicles whose decisions are demonstrations.
        vstar_mps: target speed v* per expert id, or one value for all.
        centre_xy_m: the junction centre (``others="game"``: the norm zone); default the median
            of all recorded positions.
    Returns:
        (demonstrations with P points × 6 candidates ("nearest") or 7 (expert = index 6, "recorded"),
        track id per point (P,), decision time per point (P,) [s]). ``others="game"``: the others
        hold the actions they were seen to take (:func:`game_demonstrations` predicts them by θ).
    """
    if settings.others == "game":
        return game_demonstrations(tracks, paths, expert_ids, vstar_mps, settings, centre_xy_m).demos(None)
    prep = _prepare(tracks, paths, expert_ids, vstar_mps, settings)
    if prep is None:
        return Demonstrations.make(np.zeros((0, EXPERT_INDEX + 1, 3)), np.zeros(0, int)), np.zeros(0, str), np.zeros(0)
    n, roll, own = len(prep.rows), prep.roll, prep.own
    roll_xy = roll.xy_m  # (P, 6, T, 2); the property stacks on every access
    features = np.empty((n, EXPERT_INDEX + 1, 3))
    valid = np.ones((n, EXPERT_INDEX + 1), bool)
    gap = np.hypot(*(roll_xy - own[:, None, :, :2]).transpose(3, 0, 1, 2)).max(axis=2)  # (P, 6)
    closest = np.argmin(gap, axis=1)
    rows_dup = np.flatnonzero(gap[np.arange(n), closest] <= settings.duplicate_tol_m)
    valid[rows_dup, closest[rows_dup]] = False
    bank, ego_idx, t0, start = prep.bank, prep.ego_idx, prep.t0, prep.start
    cat = lambda rolled, mine: np.concatenate([rolled, mine[None]], axis=0)  # noqa: E731  (6 actions + expert)
    for i in range(n):
        oxy, oyaw, ov, osize = _others(bank, ego_idx[i], start[i, :2], t0[i], prep.times[i], settings)
        features[i] = trajectory_features(
            cat(roll_xy[i], own[i, :, :2]), cat(roll.yaw_rad[i], own[i, :, 2]), cat(roll.speed_mps[i], own[i, :, 3]),
            cat(roll.s_m[i], prep.own_s[i]), cat(roll.d_m[i], prep.own_d[i]), prep.path_of_row[i].length_m, oxy, oyaw, ov,
            settings.features, ego_size_m=tuple(bank.size_m[ego_idx[i]]), others_size_m=osize)
    ids = np.array([e.track_id for e, _ in prep.rows])
    if settings.expert == "recorded":
        return Demonstrations.make(features, np.full(n, EXPERT_INDEX), valid), ids, t0
    demos = _nearest_demos(features[:, :EXPERT_INDEX], roll, own, prep.d0, prep.table, prep.pidx,
                           np.zeros((n, N_ACTIONS), bool), settings)
    return demos, ids, t0


@dataclass(frozen=True, eq=False)
class _Prepared:
    """The decision points and the experts' rollouts, shared by every ``others`` mode."""

    rows: list
    bank: TrackBank
    ego_idx: np.ndarray
    t0: np.ndarray
    start: np.ndarray  # (P, 4) x, y, yaw, speed at t0
    times: np.ndarray  # (P, T) the horizon's sample times
    own: np.ndarray  # (P, T, 4) the expert's recorded horizon
    own_s: np.ndarray
    own_d: np.ndarray
    d0: np.ndarray
    path_of_row: list
    table: PathTable
    pidx: np.ndarray
    roll: Rollout


def _prepare(tracks: Sequence[Track], paths: Mapping[str, Path], expert_ids: Sequence[str],
             vstar_mps: Mapping[str, float] | float, settings: DemoSettings) -> _Prepared | None:
    """Decision points of the experts that have a path, their states and six rollouts (None: no point)."""
    by_id = {t.track_id: t for t in tracks}
    dt = settings.tracking.dt_s
    steps = horizon_steps(settings.horizon_s, dt)
    offsets = dt * np.arange(1, steps + 1)
    experts = [by_id[i] for i in expert_ids if i in paths]
    rows = [(e, t0) for e in experts for t0 in decision_times(e, settings)]
    if not rows:
        return None
    bank = TrackBank(tracks)
    ego_idx = np.array([bank.index[e.track_id] for e, _ in rows])
    t0 = np.array([t for _, t in rows])
    start = bank.sample(ego_idx, t0[:, None])[:, 0]  # (P, 4)
    if settings.min_speed_mps > 0.0:
        moving = np.flatnonzero(start[:, 3] >= settings.min_speed_mps)
        rows, ego_idx, t0, start = [rows[i] for i in moving], ego_idx[moving], t0[moving], start[moving]
        if not rows:
            return None
    n = len(rows)
    times = t0[:, None] + offsets  # (P, T)
    own = bank.sample(ego_idx, times)  # (P, T, 4) the expert's recorded horizon
    s0, d0 = np.empty(n), np.empty(n)
    own_s, own_d = np.empty((n, steps)), np.empty((n, steps))
    path_of_row = [paths[e.track_id] for e, _ in rows]
    unique_paths = list({id(p): p for p in path_of_row}.values())
    table = PathTable(unique_paths)
    pidx = np.array([table.index_of(p) for p in path_of_row])
    for k, p in enumerate(unique_paths):  # Frenet projections batched per path
        sel = pidx == k
        s0[sel], d0[sel] = p.to_frenet(start[sel, :2])
        own_s[sel], own_d[sel] = p.to_frenet(own[sel, :, :2])
    vstar = np.array([vstar_mps if np.isscalar(vstar_mps) else vstar_mps[e.track_id] for e, _ in rows], float)
    roll = rollout(table, pidx, start[:, 0], start[:, 1], start[:, 3], start[:, 2], s0, d0,
                   np.maximum(vstar, start[:, 3]), horizon_s=settings.horizon_s, params=settings.tracking)
    return _Prepared(rows, bank, ego_idx, t0, start, times, own, own_s, own_d, d0, path_of_row, table, pidx, roll)


@dataclass(frozen=True, eq=False)
class GameDemos:
    """``others="game"``: the decision points outside the junction norm's zone, with the ego's
    f_safe and no-contact rule against its players' predicted actions (:mod:`.game_view`);
    :meth:`demos` rebuilds them for the θ of each player's type."""

    prep: _Prepared
    view: game_view.GameView
    own_features: np.ndarray  # (P, 6, 2) f_eff (unclamped, as the game), f_comf
    settings: DemoSettings

    @property
    def kept(self) -> np.ndarray:
        """(P,) the decision points outside the norm zone, and where no player inside it was seen
        to take an action that differs from "maintain" for the ego (:meth:`.game_view.GameView.zone_deviation`)."""
        return ~self.view.zone_ego & ~self.view.zone_deviation()

    def demos(self, theta_of: Mapping[str, np.ndarray] | None) -> tuple[Demonstrations, np.ndarray, np.ndarray]:
        """(demonstrations, track id per point, time per point); ``theta_of`` {track id: θ} of the
        players whose action is predicted by best response (None: all hold their observed action)."""
        p = self.prep
        by_index = None if theta_of is None else {p.bank.index[t]: np.asarray(th, float) for t, th in theta_of.items()
                                                  if t in p.bank.index}
        f_safe, contact = self.view.ego_terms(by_index)
        f6 = np.concatenate([self.own_features, f_safe[..., None]], axis=2)
        keep = np.flatnonzero(self.kept)
        # the detour bound is one of the game's hard rules: its turns never leave the lane
        rules = self.settings if self.settings.lane_keeping else replace(self.settings, lane_keeping=True)
        demos = _nearest_demos(f6[keep], _take(p.roll, keep), p.own[keep], p.d0[keep], p.table, p.pidx[keep],
                               contact[keep], rules)
        ids = np.array([e.track_id for e, _ in p.rows])
        return demos, ids[keep], p.t0[keep]


def game_demonstrations(tracks: Sequence[Track], paths: Mapping[str, Path], expert_ids: Sequence[str],
                        vstar_mps: Mapping[str, float] | float, settings: DemoSettings,
                        centre_xy_m: np.ndarray | None = None, guessed_ids: Set[str] | None = None) -> GameDemos:
    """The decision points as the HV game sees them (:class:`GameDemos`, :mod:`.game_view`).

    ``guessed_ids``: tracks whose path is a guess (movement unknown, e.g. cut off on the approach
    when the recording ends: the path they fit best). Such a path is known only as far as the
    track was recorded or as far as every movement out of its lane shares it
    (:func:`.game_view.shared_extent_m`); no leader is found on it beyond (:class:`.game_view.Players`). On the
    recovery run of seed 2 (180 s) a conservative car queued on its approach at the end of the
    run, given the straight path where it turned left, had the ego standing in the junction
    11 m past its stop line as its leader (on its real path the ego is 4.7 m to the side), so
    the follower's rear-end risk penalised the ego's braking at 153 decision points (the game's
    f_safe 0 there, calibration's down to −0.23): θ_safety / T of the conservative type 55.5
    with that ego's 714 points, 79.9 without them (truth 84.4).
    """
    prep = _prepare(tracks, paths, expert_ids, vstar_mps, settings)
    if prep is None:
        raise ValueError("no decision point: no expert has a path and a recording as long as the horizon")
    bank, roll = prep.bank, prep.roll
    if centre_xy_m is None:
        centre_xy_m = np.median(np.concatenate([t.xy_m for t in tracks]), axis=0)
    paths_of = [paths.get(t.track_id) for t in bank.tracks]
    vmax = np.array([float(np.nanmax(t.speed_mps)) for t in bank.tracks])
    own_v = {e.track_id: vstar_mps for e, _ in prep.rows} if np.isscalar(vstar_mps) else vstar_mps
    for tid, v in own_v.items():  # the experts' (and whoever has one) v*; the others' highest recorded speed
        if tid in bank.index:
            vmax[bank.index[tid]] = float(v)
    shared = game_view.shared_extent_m(list({id(p): p for p in paths_of if p is not None}.values()))
    known_s = np.array([max(_recorded_extent_m(t, p), shared[id(p)])
                        if p is not None and t.track_id in (guessed_ids or ()) else np.inf
                        for t, p in zip(bank.tracks, paths_of)])
    view = game_view.GameView(bank, paths_of, prep.ego_idx, prep.t0, (roll.xy_m, roll.yaw_rad, roll.speed_mps), vmax,
                              lambda r, own: _match_gap(r, own, settings), settings, np.asarray(centre_xy_m, float),
                              known_s)
    length = prep.table.length_m[prep.pidx][:, None]
    own = np.stack([(roll.s_m[:, :, -1] - length) / length, comfort_feature(roll.d_m, settings.features)], axis=2)
    return GameDemos(prep, view, own, settings)


def _recorded_extent_m(track: Track, path: Path) -> float:
    """How far along ``path`` the track was recorded (its largest arc length on it) [m]."""
    s_m, _ = path.to_frenet(np.asarray(track.xy_m, float))
    return float(np.max(s_m))


def _take(r: Rollout, idx: np.ndarray) -> Rollout:
    return Rollout(r.x_m[idx], r.y_m[idx], r.speed_mps[idx], r.yaw_rad[idx], r.s_m[idx], r.d_m[idx],
                   r.accel_mps2[idx], r.dt_s)


def _nearest_demos(f6: np.ndarray, roll: Rollout, own: np.ndarray, d0: np.ndarray, table: PathTable,
                   pidx: np.ndarray, contact: np.ndarray, settings: DemoSettings) -> Demonstrations:
    """``expert="nearest"``: the expert is the action whose rollout is nearest the recorded
    horizon; candidates the HV model never takes (lane keeping, no contact) are dropped, and
    candidates with the same features count once, with the number of actions leading there."""
    n = len(f6)
    expert = np.argmin(_match_gap(roll, own, settings), axis=1)
    valid6 = np.ones((n, EXPERT_INDEX), bool)
    if settings.lane_keeping:
        from ncl_sumo.controllers.hv import off_path_penalty, skew_penalty
        valid6 &= (off_path_penalty(roll.d_m, d0, settings.max_offset_m)
                   + skew_penalty(table, pidx, roll, settings.max_skew_rad)) <= 0.0
    valid6 &= ~contact
    feasible = valid6.copy()
    same = np.all(np.abs(f6[:, :, None, :] - f6[:, None, :, :]) <= 1e-9, axis=3)  # (P, 6, 6)
    for m in range(EXPERT_INDEX):
        # drop m if it equals an earlier kept candidate, or equals the expert's (the expert's copy stays)
        earlier = same[:, m, :m] & valid6[:, :m]
        dup = earlier.any(axis=1) | (same[np.arange(n), m, expert] & (expert != m))
        valid6[:, m] &= ~dup
    valid6[np.arange(n), expert] = True
    count = np.where(valid6, np.maximum((same & feasible[:, None, :]).sum(axis=2), 1), 1)  # actions leading there
    return Demonstrations.make(f6, expert, valid6, count)


ACTION_ACCEL_STEP_MPS2 = 2.0  # Table 2's spacing of accelerations
ACTION_YAW_STEP_RAD_S = np.pi / 4  # and of yaw rates


def _match_gap(roll: Rollout, own: np.ndarray, settings: DemoSettings) -> np.ndarray:
    """(P, 6) how far each action's rollout is from the recorded horizon ``own`` (P, T, 4).

    Default: the mean distance of the positions over the horizon. With ``match_s``: over its
    first samples, the speed and heading differences in units of the action spacing times the
    elapsed time (module docstring)."""
    if settings.match_s is None:
        return np.hypot(*(roll.xy_m - own[:, None, :, :2]).transpose(3, 0, 1, 2)).mean(axis=2)
    k = max(1, int(round(settings.match_s / settings.tracking.dt_s)))
    elapsed = settings.tracking.dt_s * np.arange(1, k + 1)
    dv = np.abs(roll.speed_mps[:, :, :k] - own[:, None, :k, 3]) / (ACTION_ACCEL_STEP_MPS2 * elapsed)
    dpsi = np.abs(wrap_angle(roll.yaw_rad[:, :, :k] - own[:, None, :k, 2])) / (ACTION_YAW_STEP_RAD_S * elapsed)
    return (dv + dpsi).sum(axis=2)


def _others(bank: TrackBank, ego: int, ego_xy: np.ndarray, t0_s: float, times: np.ndarray,
            settings: DemoSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Other vehicles of the ego's file near it over the horizon: xy (N, T, 2), yaw, speed (N, T), size (N, 2).

    ``others="constant"``: each keeps its speed and heading of ``t0_s`` (as the HV model's
    players are predicted holding "maintain"), instead of moving as recorded."""
    if settings.others == "constant":
        cand = np.flatnonzero((bank.source == bank.source[ego]) & (bank.first_s <= t0_s + 1e-9)
                              & (bank.last_s >= t0_s - 1e-9))
        cand = cand[cand != ego]
        s0 = bank.sample(cand, np.array([t0_s]))  # (J, 1, 4)
        dt = (times - t0_s)[None, :]
        st = np.stack([s0[..., 0] + s0[..., 3] * np.cos(s0[..., 2]) * dt, s0[..., 1] + s0[..., 3] * np.sin(s0[..., 2]) * dt,
                       s0[..., 2] + 0.0 * dt, s0[..., 3] + 0.0 * dt], axis=-1)
    else:
        cand = np.flatnonzero((bank.source == bank.source[ego]) & (bank.first_s <= times[-1]) & (bank.last_s >= times[0]))
        cand = cand[cand != ego]
        st = bank.sample(cand, times)  # (J, T, 4)
    dist = np.hypot(st[..., 0] - ego_xy[0], st[..., 1] - ego_xy[1])
    near = np.where(np.isfinite(dist), dist, np.inf).min(axis=1) <= settings.neighbour_radius_m
    st = st[near]
    return st[..., :2], st[..., 2], st[..., 3], bank.size_m[cand[near]]

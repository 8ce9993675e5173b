"""Driver clustering (paper §III-B, Table 1): K-means on driving style measured in comparable situations.

**Table 1 statistics** (:data:`FEATURE_NAMES`, per vehicle over its whole recorded track):
mean, max, min and standard deviation of speed and of acceleration. They describe each
cluster (clusters.md) and give the driver types' speeds (v0 = cluster mean of the mean speed,
v* = cluster mean of the max speed), but they are **not** what K-means sees: over a whole
track they mostly measure route and right of way (a car that never had to stop has a high
mean and min speed whatever its driver's style).

**Style features** (:data:`STYLE_NAMES`, measured in comparable situations; K-means clusters
the standardised :data:`CLUSTER_FEATURES` of them, the others are reported per cluster):

- ``free_speed_mps``: the highest speed the driver holds for ``HOLD_S`` while *free* (no vehicle
  ahead in its lane within ``FREE_BASE_M`` + ``FREE_HEADWAY_S`` · speed: queued samples are
  excluded, where the speed is the leader's, not the driver's), or its speed on entering the
  recording (the first sample: the speed it brings in from upstream, before the junction's queues
  act on it; in a saturated junction a car may brake from its first sample on);
- ``approach_speed_mps``: 75th percentile of speed on the approach, the samples before the
  track's closest point to the junction centre and at least ``APPROACH_MIN_R_M`` from it;
- ``zone_speed_mps``: mean speed within ``ZONE_NEAR_M`` of the conflict zones of its events
  (every clustered vehicle is in one: the same situation for all, whichever role it had);
- ``accel_p95_mps2`` / ``decel_p5_mps2``: how hard it speeds up and slows down.

Only the free speed is clustered by default. On simulated traffic of the three types at 400 veh/h
per lane (tests/test_calibration_recovery.py; the junction saturates and most cars queue right
after they enter) whole-track statistics mostly measure the queue: the 95th percentile of speed
over the whole track gave ARI 0.87 / 0.63 / 0.88 / 0.83 against the simulated types (seeds 1–4),
the approach and zone speeds less still (an aggressive car behind a conservative one approaches
at 1.6 m/s); the free speed above gives the numbers in the recovery test's docstring. A feature a
track has no samples for (a track that starts inside the junction has no approach) takes that
feature's median over the vehicles.

K-means (scikit-learn, ``n_init=10``) runs for k = 1..k_max (default 8) on the rows in a
canonical order (sorted by their features), so neither the order of the input files nor of
the tracks changes the result. **Elbow rule** (stated, SPEC §4): scale k and the SSE curve
to [0, 1] each, draw the chord from k = 1 to k = k_max, and choose the k whose point lies
farthest below it ("kneedle"). Ties go to the smaller k; if the SSE is zero at k = 1 (all
vehicles alike) k = 1.

**Order and names.** Clusters are ordered by v* (fastest first) and named ``type_1`` ..
``type_k``. The pipeline renames them *aggressive*, *normal*, *conservative* only when
k = 3 and three orderings agree (:func:`style_names`): v* falls, the approach speed falls and
θ_safety rises from the first to the third, each rise resolved by the two types' 95 %
intervals (:func:`safety_steps`; the pipeline passes them). Otherwise the names stay neutral
and the reports say why, "θ_safety order not resolved" where the intervals cannot tell.

**Stability** (:func:`bootstrap_ari`): K-means with the same k on bootstrap resamples of the
vehicles; the adjusted Rand index between each resample's clusters and the original ones,
on the resampled vehicles.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
import pandas as pd
from sklearn.cluster import KMeans
from sklearn.metrics import adjusted_rand_score

from ncl_sumo.calibration.loader import Track

FEATURE_NAMES: tuple[str, ...] = (
    "speed_mean_mps", "speed_max_mps", "speed_min_mps", "speed_std_mps",
    "accel_mean_mps2", "accel_max_mps2", "accel_min_mps2", "accel_std_mps2")
STYLE_NAMES: tuple[str, ...] = (
    "free_speed_mps", "approach_speed_mps", "zone_speed_mps", "accel_p95_mps2", "decel_p5_mps2")
CLUSTER_FEATURES: tuple[str, ...] = ("free_speed_mps",)
K_MAX = 8
THREE_NAMES = ("aggressive", "normal", "conservative")
APPROACH_MIN_R_M = 10.0
FREE_BASE_M = 8.0  # front-to-front distance of a queued pair at a standstill (a 5 m car, 3 m gap) ...
FREE_HEADWAY_S = 1.0  # ... plus this time gap at the follower's speed: closer than that, it follows
FREE_LATERAL_M = 1.6  # "in its lane": within a lane half-width of its heading line
HOLD_S = 0.3  # a free speed counts when held this long (one noisy sample does not make a free speed)
ZONE_NEAR_M = 5.0
BOOTSTRAP_SAMPLES = 50


def driver_features(track: Track) -> np.ndarray:
    """(8,) statistics of speed and acceleration over the track, in :data:`FEATURE_NAMES` order."""
    v, a = track.speed_mps, track.accel_mps2
    return np.array([v.mean(), v.max(), v.min(), v.std(), a.mean(), a.max(), a.min(), a.std()])


def feature_matrix(tracks: Sequence[Track]) -> np.ndarray:
    """(n, 8) :func:`driver_features` of every track."""
    return np.array([driver_features(t) for t in tracks]).reshape(len(tracks), len(FEATURE_NAMES))


def free_samples(tracks: Sequence[Track]) -> dict[str, np.ndarray]:
    """Per track, (T,) bool: no other vehicle of its file ahead in its lane within
    ``FREE_BASE_M + FREE_HEADWAY_S · speed`` at that sample (samples of one file are compared
    at the same time stamp, to 10 ms)."""
    rows = [(j, k, t.source, int(round(tk * 100.0))) for j, t in enumerate(tracks) for k, tk in enumerate(t.t_s)]
    if not rows:
        return {}
    a = np.array(rows, dtype=np.int64)
    xy = np.concatenate([t.xy_m for t in tracks])
    yaw = np.concatenate([t.yaw_rad for t in tracks])
    v = np.concatenate([t.speed_mps for t in tracks])
    free = np.ones(len(a), bool)
    order = np.lexsort((a[:, 3], a[:, 2]))
    key = a[order, 2] * (1 << 40) + a[order, 3]
    bounds = np.flatnonzero(np.r_[True, np.diff(key) != 0, True])
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if hi - lo < 2:
            continue
        i = order[lo:hi]
        dx = xy[i, 0][None, :] - xy[i, 0][:, None]
        dy = xy[i, 1][None, :] - xy[i, 1][:, None]
        c, s = np.cos(yaw[i])[:, None], np.sin(yaw[i])[:, None]
        ahead, side = dx * c + dy * s, -dx * s + dy * c
        free[i] = ~((ahead > 0.0) & (ahead < FREE_BASE_M + FREE_HEADWAY_S * v[i][:, None])
                    & (np.abs(side) < FREE_LATERAL_M)).any(axis=1)
    out = np.split(free, np.cumsum([len(t.t_s) for t in tracks])[:-1])
    return {t.track_id: f for t, f in zip(tracks, out)}


def free_speed(track: Track, free: np.ndarray | None = None) -> float:
    """The larger of the entry speed (first sample) and the highest speed held for ``HOLD_S`` on
    free samples (module docstring); ``free`` None = every sample free."""
    t, v = track.t_s, track.speed_mps
    ok = np.ones(len(v), bool) if free is None else np.asarray(free, bool)
    lo = np.searchsorted(t, t - HOLD_S - 1e-9)  # window [t_k − HOLD_S, t_k] of every sample k
    best = float(v[0])
    bad = np.r_[0, np.cumsum(~ok)]
    for k in np.flatnonzero((t - t[lo] >= HOLD_S - 1e-6) & (bad[np.arange(len(v)) + 1] == bad[lo])):
        best = max(best, float(v[lo[k]:k + 1].min()))
    return best


def style_features(track: Track, centre_xy_m: np.ndarray, zones_xy_m: np.ndarray,
                   free: np.ndarray | None = None) -> np.ndarray:
    """(5,) :data:`STYLE_NAMES` of one track (module docstring); NaN where it has no samples.

    ``zones_xy_m``: (n, 2) centres of the conflict zones of the track's events; ``free``: (T,)
    its free samples (:func:`free_samples`; None = all free).
    """
    v, a, xy = track.speed_mps, track.accel_mps2, track.xy_m
    r = np.hypot(*(xy - np.asarray(centre_xy_m, float)).T)
    before = np.arange(len(r)) < int(np.argmin(r))
    approach = v[before & (r >= APPROACH_MIN_R_M)]
    zones = np.asarray(zones_xy_m, float).reshape(-1, 2)
    near = (np.hypot(xy[:, None, 0] - zones[None, :, 0], xy[:, None, 1] - zones[None, :, 1]) <= ZONE_NEAR_M).any(axis=1) \
        if len(zones) else np.zeros(len(v), bool)
    return np.array([free_speed(track, free), np.percentile(approach, 75) if len(approach) else np.nan,
                     v[near].mean() if near.any() else np.nan, np.percentile(a, 95), np.percentile(a, 5)])


def style_matrix(tracks: Sequence[Track], centre_xy_m: np.ndarray, zones_of: dict[str, np.ndarray],
                 everyone: Sequence[Track] | None = None) -> np.ndarray:
    """(n, 5) :func:`style_features` of every track, a missing feature filled with its median over the tracks.

    ``everyone``: all recorded vehicles (the ones ahead that make a sample not free); default ``tracks``."""
    free = free_samples(list(everyone) if everyone is not None else list(tracks))
    f = np.array([style_features(t, centre_xy_m, zones_of.get(t.track_id, np.zeros((0, 2))), free.get(t.track_id))
                  for t in tracks])
    f = f.reshape(len(tracks), len(STYLE_NAMES))
    med = np.array([np.median(col[np.isfinite(col)]) if np.isfinite(col).any() else 0.0 for col in f.T])
    return np.where(np.isfinite(f), f, med)


def elbow_k(sse: np.ndarray) -> int:
    """k (1-based) by the maximum-distance-to-chord rule on ``sse`` (k_max,) for k = 1..k_max."""
    sse = np.asarray(sse, float)
    if len(sse) < 3 or sse[0] <= 0.0:
        return 1
    x = np.linspace(0.0, 1.0, len(sse))
    y = (sse - sse.min()) / max(sse.max() - sse.min(), 1e-12)
    # Distance below the chord from (0, y0) to (1, y_last), up to a constant factor.
    below = (y[0] + (y[-1] - y[0]) * x) - y
    return int(np.argmax(below)) + 1


@dataclass(frozen=True, eq=False)
class ClusterResult:
    """K-means result, clusters ordered by v* (mean of the members' max speed), fastest first.

    Attributes:
        track_ids: (n,) the clustered vehicles.
        features: (n, 8) Table-1 statistics (:data:`FEATURE_NAMES`), raw units.
        labels: (n,) cluster index of each vehicle (0 = fastest cluster).
        names: (k,) cluster names (module docstring).
        centres: (k, 8) Table-1 centres in raw units (mean of the members' statistics).
        sse: (k_max,) K-means SSE in standardised units for k = 1..k_max.
        k: the chosen number of clusters.
        style: (n, s) the features K-means clustered (raw units); style_names: their names.
        style_centres: (k, s) their cluster means.
    """

    track_ids: tuple[str, ...]
    features: np.ndarray
    labels: np.ndarray
    names: tuple[str, ...]
    centres: np.ndarray
    sse: np.ndarray
    k: int
    style: np.ndarray | None = None
    style_names: tuple[str, ...] = ()
    style_centres: np.ndarray | None = None

    def renamed(self, names: Sequence[str]) -> "ClusterResult":
        return ClusterResult(self.track_ids, self.features, self.labels, tuple(names), self.centres, self.sse, self.k,
                             self.style, self.style_names, self.style_centres)

    def members(self, cluster: int) -> list[str]:
        return [tid for tid, lab in zip(self.track_ids, self.labels) if lab == cluster]

    def name_of(self) -> dict[str, str]:
        return {tid: self.names[lab] for tid, lab in zip(self.track_ids, self.labels)}


def cluster_names(k: int) -> tuple[str, ...]:
    """Neutral names ``type_1`` (fastest v*) .. ``type_k``."""
    return tuple(f"type_{i + 1}" for i in range(k))


def safety_steps(theta: Sequence[float], lo: Sequence[float], hi: Sequence[float],
                 identified: Sequence[bool]) -> list[str]:
    """Per adjacent pair of clusters (in v* order): ``"rises"`` / ``"falls"`` where θ_safety's
    difference is resolved by the two 95 % intervals, else ``"unresolved"``.

    The clusters' vehicles are disjoint, so their estimates are independent: a difference is
    resolved when it exceeds the root sum of squares of the two half-widths that face each
    other (θ_b − θ_a > √((hi_a − θ_a)² + (θ_b − lo_b)²) for a rise) and both weights are
    identified. Disjoint intervals are not needed, overlapping ones are not enough."""
    th, lo, hi = (np.asarray(x, float) for x in (theta, lo, hi))
    ok = np.asarray(identified, bool)
    out = []
    for a in range(len(th) - 1):
        b = a + 1
        if not (ok[a] and ok[b]):
            out.append("unresolved")
        elif th[b] - th[a] > np.hypot(hi[a] - th[a], th[b] - lo[b]):
            out.append("rises")
        elif th[a] - th[b] > np.hypot(th[a] - lo[a], hi[b] - th[b]):
            out.append("falls")
        else:
            out.append("unresolved")
    return out


def style_names(vstar_mps: Sequence[float], approach_speed_mps: Sequence[float],
                theta_safety: Sequence[float], safety_interval: tuple[Sequence[float], Sequence[float]] | None = None,
                safety_identified: Sequence[bool] | None = None) -> tuple[tuple[str, ...] | None, str]:
    """(the three style names, or None; why) — named only if k = 3 and the three orderings agree.

    Agree: v* and approach speed fall and θ_safety rises strictly from cluster 1 to 3 (clusters
    are in v* order already). With ``safety_interval`` (lo, hi) the rise of θ_safety must be
    resolved by the intervals (:func:`safety_steps`; ``safety_identified`` default all): where
    it is not, the order is reported as not resolved and the types are named neutrally.
    """
    v, s, th = (np.asarray(x, float) for x in (vstar_mps, approach_speed_mps, theta_safety))
    if len(v) != 3:
        return None, f"k = {len(v)}: style names need three clusters"
    falls = lambda x: bool(np.all(np.diff(x) < 0))  # noqa: E731
    unresolved: list[str] = []
    if safety_interval is None:
        safety_ok = falls(-th)
    else:
        lo, hi = (np.asarray(x, float) for x in safety_interval)
        ident = np.ones(len(th), bool) if safety_identified is None else np.asarray(safety_identified, bool)
        steps = safety_steps(th, lo, hi, ident)
        safety_ok = "falls" not in steps  # a point order the intervals cannot tell is "not resolved" below
        unresolved = [f"clusters {a + 1} and {a + 2}: {th[a]:.1f} [{lo[a]:.1f}, {hi[a]:.1f}]"
                      f"{'' if ident[a] else ' (not identified)'} vs {th[a + 1]:.1f} [{lo[a + 1]:.1f}, {hi[a + 1]:.1f}]"
                      f"{'' if ident[a + 1] else ' (not identified)'}"
                      for a, step in enumerate(steps) if step == "unresolved"]
    problems = [what for what, ok in (("v*", falls(v)), ("approach speed", falls(s)), ("θ_safety", safety_ok)) if not ok]
    parts = []
    if problems:
        parts.append(f"orderings disagree ({', '.join(problems)} not monotone in v* order)")
    if unresolved:
        parts.append(f"θ_safety order not resolved by the 95 % intervals ({'; '.join(unresolved)})")
    if parts:
        return None, "; ".join(parts) + "; types named neutrally by v*"
    return THREE_NAMES, ("v*, approach speed and θ_safety orderings agree"
                         + ("" if safety_interval is None else " (θ_safety's rises resolved by the intervals)"))


def _kmeans(z: np.ndarray, k: int, seed: int) -> tuple[np.ndarray, float]:
    km = KMeans(n_clusters=k, n_init=10, random_state=seed).fit(z)
    return km.labels_, float(km.inertia_)


def _standardise(x: np.ndarray) -> np.ndarray:
    std = x.std(axis=0)
    return (x - x.mean(axis=0)) / np.where(std > 1e-12, std, 1.0)


def cluster_drivers(features: np.ndarray, track_ids: Sequence[str], k_max: int = K_MAX,
                    k: int | None = None, seed: int = 0, style: np.ndarray | None = None) -> ClusterResult:
    """K-means on the :data:`CLUSTER_FEATURES` of ``style`` (a :func:`style_matrix`; default: all of
    ``features``) for k = 1..k_max, pick k by :func:`elbow_k` (or ``k``).

    ``features`` are the (n, 8) Table-1 statistics (order by v* = their column 1). Rows are
    clustered in a canonical order (sorted by the clustered features), so the input order does
    not matter.
    """
    features = np.asarray(features, float)
    full_style = None if style is None else np.asarray(style, float)
    style = features if style is None else clustered_columns(full_style)
    n = len(features)
    if n == 0:
        raise ValueError("no vehicles to cluster")
    canon = np.lexsort(style.T[::-1])
    z = _standardise(style)[canon]
    distinct = len(np.unique(np.round(z, 9), axis=0))
    k_top = max(1, min(k_max, distinct))
    runs = [_kmeans(z, kk, seed) for kk in range(1, k_top + 1)]
    sse = np.array([r[1] for r in runs])
    chosen = elbow_k(sse) if k is None else int(k)
    if not 1 <= chosen <= k_top:
        raise ValueError(f"k={chosen} is not in 1..{k_top} (vehicles with distinct features: {distinct})")
    raw_labels = np.empty(n, int)
    raw_labels[canon] = runs[chosen - 1][0]
    centres = np.array([features[raw_labels == c].mean(axis=0) for c in range(chosen)])
    reported = style if full_style is None else full_style
    style_centres = np.array([reported[raw_labels == c].mean(axis=0) for c in range(chosen)])
    col = 1 if features.shape[1] > 1 else 0
    order = np.lexsort((-style_centres[:, 0], -centres[:, col]))  # fastest v* first
    rank = np.empty(chosen, dtype=int)
    rank[order] = np.arange(chosen)
    names_used = STYLE_NAMES if full_style is not None else ()
    return ClusterResult(tuple(track_ids), features, rank[raw_labels], cluster_names(chosen), centres[order], sse,
                         chosen, full_style, names_used, style_centres[order])


def clustered_columns(style: np.ndarray, names: Sequence[str] = CLUSTER_FEATURES) -> np.ndarray:
    """The :data:`CLUSTER_FEATURES` columns of a :func:`style_matrix`."""
    return np.asarray(style, float)[:, [STYLE_NAMES.index(n) for n in names]]


def bootstrap_ari(result: ClusterResult, n_samples: int = BOOTSTRAP_SAMPLES, seed: int = 0) -> np.ndarray:
    """(n_samples,) adjusted Rand index of K-means (same k) on vehicle resamples against ``result``'s labels."""
    style = clustered_columns(result.style) if result.style is not None else result.features
    n = len(style)
    if result.k < 2 or n < 3:
        return np.ones(0)
    rng = np.random.default_rng(seed)
    out = []
    for b in range(n_samples):
        pick = np.sort(rng.integers(n, size=n))
        if len(np.unique(np.round(style[pick], 9), axis=0)) < result.k:
            continue
        labels = KMeans(n_clusters=result.k, n_init=3, random_state=seed + b).fit(_standardise(style[pick])).labels_
        out.append(adjusted_rand_score(result.labels[pick], labels))
    return np.array(out)


def cluster_table(result: ClusterResult) -> pd.DataFrame:
    """Table 1: one row per cluster, the centre in raw units (statistics, then style features) and the member count."""
    df = pd.DataFrame(result.centres, columns=list(FEATURE_NAMES))
    if result.style_centres is not None and result.style_names:
        for j, name in enumerate(result.style_names):
            df[name] = result.style_centres[:, j]
    df.insert(0, "vehicles", np.bincount(result.labels, minlength=result.k))
    df.insert(0, "cluster", list(result.names))
    return df


def table_markdown(df: pd.DataFrame, digits: int = 2) -> str:
    """A small markdown table (no extra dependency): numbers rounded to ``digits``."""
    def cell(v: object) -> str:
        return f"{v:.{digits}f}" if isinstance(v, (float, np.floating)) else str(v)
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def plot_elbow(result: ClusterResult, path: FsPath | str) -> FsPath:
    """SSE against k with the chosen k marked, as a PNG (matplotlib Agg, no global pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 3.5), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ks = np.arange(1, len(result.sse) + 1)
    ax.plot(ks, result.sse, "o-", color="tab:blue")
    ax.plot([ks[0], ks[-1]], [result.sse[0], result.sse[-1]], ":", color="grey", label="chord")
    ax.plot([result.k], [result.sse[result.k - 1]], "o", ms=12, mfc="none", color="tab:red", label=f"elbow k = {result.k}")
    ax.set_xlabel("number of clusters k")
    ax.set_ylabel("SSE (standardised features)")
    ax.set_xticks(ks)
    ax.legend()
    fig.tight_layout()
    path = FsPath(path)
    fig.savefig(path, format="png")
    return path

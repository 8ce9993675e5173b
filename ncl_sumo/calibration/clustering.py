"""Driver clustering (paper §III-B, Table 1): K-means on speed and acceleration statistics.

Features per vehicle (over its whole recorded track): mean, max, min and standard deviation
of speed and of acceleration — 8 features, standardised (zero mean, unit variance) before
K-means. K-means (scikit-learn, ``n_init=10``) runs for k = 1..k_max (default 8).

**Elbow rule** (stated, SPEC §4): scale k and the SSE curve to [0, 1] each, draw the chord
from the first point (k = 1) to the last (k = k_max), and choose the k whose point lies
farthest below the chord (the "kneedle" / maximum-distance-to-chord rule). Ties go to the
smaller k; if the SSE is zero at k = 1 (all vehicles alike) k = 1.

**Names** by mean speed, as the paper does: with k = 3 the fastest cluster is *aggressive*,
the middle one *normal*, the slowest *conservative*; with any other k the clusters are
``type_1`` (fastest) .. ``type_k`` (slowest).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
import pandas as pd
from sklearn.cluster import KMeans

from ncl_sumo.calibration.loader import Track

FEATURE_NAMES: tuple[str, ...] = (
    "speed_mean_mps", "speed_max_mps", "speed_min_mps", "speed_std_mps",
    "accel_mean_mps2", "accel_max_mps2", "accel_min_mps2", "accel_std_mps2")
K_MAX = 8
THREE_NAMES = ("aggressive", "normal", "conservative")


def driver_features(track: Track) -> np.ndarray:
    """(8,) statistics of speed and acceleration over the track, in :data:`FEATURE_NAMES` order."""
    v, a = track.speed_mps, track.accel_mps2
    return np.array([v.mean(), v.max(), v.min(), v.std(), a.mean(), a.max(), a.min(), a.std()])


def feature_matrix(tracks: Sequence[Track]) -> np.ndarray:
    """(n, 8) :func:`driver_features` of every track."""
    return np.array([driver_features(t) for t in tracks]).reshape(len(tracks), len(FEATURE_NAMES))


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
    """K-means result, clusters ordered by mean speed, fastest first.

    Attributes:
        track_ids: (n,) the clustered vehicles.
        features: (n, 8) raw features.
        labels: (n,) cluster index of each vehicle (0 = fastest cluster).
        names: (k,) cluster names (module docstring).
        centres: (k, 8) cluster centres in raw units (mean of the members' features).
        sse: (k_max,) K-means SSE in standardised units for k = 1..k_max.
        k: the chosen number of clusters.
    """

    track_ids: tuple[str, ...]
    features: np.ndarray
    labels: np.ndarray
    names: tuple[str, ...]
    centres: np.ndarray
    sse: np.ndarray
    k: int

    def members(self, cluster: int) -> list[str]:
        return [tid for tid, lab in zip(self.track_ids, self.labels) if lab == cluster]

    def name_of(self) -> dict[str, str]:
        return {tid: self.names[lab] for tid, lab in zip(self.track_ids, self.labels)}


def cluster_names(k: int) -> tuple[str, ...]:
    return THREE_NAMES if k == 3 else tuple(f"type_{i + 1}" for i in range(k))


def _kmeans(z: np.ndarray, k: int, seed: int) -> tuple[np.ndarray, float]:
    km = KMeans(n_clusters=k, n_init=10, random_state=seed).fit(z)
    return km.labels_, float(km.inertia_)


def cluster_drivers(features: np.ndarray, track_ids: Sequence[str], k_max: int = K_MAX,
                    k: int | None = None, seed: int = 0) -> ClusterResult:
    """Standardise, run K-means for k = 1..k_max, pick k by :func:`elbow_k` (or use ``k``), name by speed."""
    features = np.asarray(features, float)
    n = len(features)
    if n == 0:
        raise ValueError("no vehicles to cluster")
    std = features.std(axis=0)
    z = (features - features.mean(axis=0)) / np.where(std > 1e-12, std, 1.0)
    distinct = len(np.unique(np.round(z, 9), axis=0))
    k_top = max(1, min(k_max, distinct))
    runs = [_kmeans(z, kk, seed) for kk in range(1, k_top + 1)]
    sse = np.array([r[1] for r in runs])
    chosen = elbow_k(sse) if k is None else int(k)
    if not 1 <= chosen <= k_top:
        raise ValueError(f"k={chosen} is not in 1..{k_top} (vehicles with distinct features: {distinct})")
    raw_labels = runs[chosen - 1][0]
    centres = np.array([features[raw_labels == c].mean(axis=0) for c in range(chosen)])
    order = np.argsort(-centres[:, 0], kind="stable")  # fastest mean speed first
    rank = np.empty(chosen, dtype=int)
    rank[order] = np.arange(chosen)
    return ClusterResult(tuple(track_ids), features, rank[raw_labels], cluster_names(chosen), centres[order], sse, chosen)


def cluster_table(result: ClusterResult) -> pd.DataFrame:
    """Table 1: one row per cluster, the centre in raw units and the member count."""
    df = pd.DataFrame(result.centres, columns=list(FEATURE_NAMES))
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

"""Safety events from the trajectory table (SPEC §7): footprint collisions and deadlocks.

Footprints are oriented rectangles, ``length × width``, whose front edge is centred on the
recorded front-bumper position and which point along the recorded heading (math radians).
Overlap is the separating-axis test on the four edge normals of the two rectangles, run on
every pair of vehicles of a frame that a KD-tree over (x, y, frame) finds within the sum of
their circumradii.

Deadlocks are counted per vehicle, once, for either of two reasons:

- *stalled*: it moved less than ``still_disp_m`` (0.5 m, straight-line displacement of the
  front bumper) over some ``still_s`` (30 s) stretch of its time in the simulation;
- *blocked at the end*: it is present at the last frame, its speed has been below
  ``stop_speed_mps`` (0.1 m/s) for at least the last ``end_stop_s`` (10 s), and its footprint
  ``[s - length, s]`` overlaps its current stream's span in ``junction_spans`` (in that
  stream's own s, shifted by the vehicle's ``s_offset_m``). The run passes
  :func:`blocking_spans`: from the stream's first conflict area to the junction exit, i.e. a
  car standing where it blocks crossing traffic. A car waiting for a gap before the conflict
  areas, or a queue on the approach, is traffic, not a deadlock (and is caught by the 30 s
  rule if it waits that long). Without ``junction_spans`` this second test is skipped.

Each deadlock is also classed (``DeadlockReport.gridlock_ids``): a *gridlock* if no vehicle
left the junction of the waiting vehicle's stream (rear past the junction exit) during its
wait (the first 30 s still window, or the last ``end_stop_s``); else the junction was serving
others and the vehicle is a queue head of an oversaturated junction (the SPEC counts both as
deadlocks; telling them apart says whether the control locked up or the demand exceeds what
it can serve). Without ``junction_spans`` nothing is classed a gridlock.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from ncl_sumo.config import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.world import Scenario

OVERLAP_TOL_M = 1e-3  # rectangles overlapping by less than 1 mm on some axis are "touching"
COLLISION_COLUMNS = ["veh_a", "veh_b", "first_time_s"]


def footprints_overlap(
    x_a: np.ndarray, y_a: np.ndarray, heading_a: np.ndarray, length_a: np.ndarray, width_a: np.ndarray,
    x_b: np.ndarray, y_b: np.ndarray, heading_b: np.ndarray, length_b: np.ndarray, width_b: np.ndarray,
    tol_m: float = OVERLAP_TOL_M,
) -> np.ndarray:
    """Separating-axis overlap test of pairs of oriented rectangles.

    All arguments broadcast to a common shape (p,); ``x, y`` are front-bumper centres [m],
    ``heading`` math radians, ``length``/``width`` [m].

    Returns:
        (p,) bool: True where the rectangles overlap by more than ``tol_m`` along every one of
        the four candidate separating axes (touching is not overlapping).
    """
    ua = np.stack([np.cos(heading_a), np.sin(heading_a)], axis=-1)
    ub = np.stack([np.cos(heading_b), np.sin(heading_b)], axis=-1)
    va = np.stack([-ua[..., 1], ua[..., 0]], axis=-1)
    vb = np.stack([-ub[..., 1], ub[..., 0]], axis=-1)
    hla, hwa = np.asarray(length_a) / 2.0, np.asarray(width_a) / 2.0
    hlb, hwb = np.asarray(length_b) / 2.0, np.asarray(width_b) / 2.0
    ca = np.stack([x_a, y_a], axis=-1) - hla[..., None] * ua  # centre = front bumper − L/2 · heading
    cb = np.stack([x_b, y_b], axis=-1) - hlb[..., None] * ub
    d = cb - ca
    overlap = np.ones(np.broadcast_shapes(d.shape[:-1], hla.shape, hlb.shape), dtype=bool)
    dot = lambda p, q: np.sum(p * q, axis=-1)  # noqa: E731
    for axis in (ua, va, ub, vb):
        ra = hla * np.abs(dot(ua, axis)) + hwa * np.abs(dot(va, axis))
        rb = hlb * np.abs(dot(ub, axis)) + hwb * np.abs(dot(vb, axis))
        overlap &= np.abs(dot(d, axis)) < ra + rb - tol_m
    return overlap


def _dimensions(traj: pd.DataFrame, vehicles: pd.DataFrame | None) -> tuple[np.ndarray, np.ndarray]:
    """(n,) length and width per trajectory row, defaults from config where unknown."""
    ids = traj["veh_id"].astype(str)
    if vehicles is None or vehicles.empty:
        n = len(traj)
        return np.full(n, VEHICLE_LENGTH_M), np.full(n, VEHICLE_WIDTH_M)
    v = vehicles.drop_duplicates("veh_id").assign(veh_id=lambda f: f["veh_id"].astype(str)).set_index("veh_id")
    length = ids.map(v["length_m"]).fillna(VEHICLE_LENGTH_M).to_numpy(float)
    width = ids.map(v["width_m"]).fillna(VEHICLE_WIDTH_M).to_numpy(float)
    return length, width


def footprint_collisions(traj: pd.DataFrame, vehicles: pd.DataFrame | None = None,
                         tol_m: float = OVERLAP_TOL_M) -> pd.DataFrame:
    """Distinct pairs of vehicles whose footprints overlap in at least one frame.

    Returns:
        DataFrame ``veh_a, veh_b, first_time_s`` (``veh_a < veh_b``), one row per pair however
        many frames it overlaps, sorted by ``first_time_s``.
    """
    if len(traj) < 2:
        return pd.DataFrame(columns=COLLISION_COLUMNS)
    length, width = _dimensions(traj, vehicles)
    x = traj["x_m"].to_numpy(float)
    y = traj["y_m"].to_numpy(float)
    h = traj["heading_rad"].to_numpy(float)
    t = traj["time_s"].to_numpy(float)
    frame = np.unique(np.round(t, 6), return_inverse=True)[1].astype(float)
    cx = x - 0.5 * length * np.cos(h)
    cy = y - 0.5 * length * np.sin(h)
    reach = float(np.hypot(length, width).max())  # ≥ sum of two circumradii
    # Frames stacked far apart on a third axis: one tree query finds same-frame neighbours only.
    sep = 10.0 * (np.ptp(cx) + np.ptp(cy) + reach) + 1.0
    pairs = cKDTree(np.column_stack([cx, cy, frame * sep])).query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return pd.DataFrame(columns=COLLISION_COLUMNS)
    i, j = pairs[:, 0], pairs[:, 1]
    hit = footprints_overlap(x[i], y[i], h[i], length[i], width[i], x[j], y[j], h[j], length[j], width[j], tol_m)
    ids = traj["veh_id"].astype(str).to_numpy()
    i, j = i[hit], j[hit]
    same = ids[i] == ids[j]  # a vehicle recorded twice in a frame is not a collision
    i, j = i[~same], j[~same]
    if len(i) == 0:
        return pd.DataFrame(columns=COLLISION_COLUMNS)
    a, b = ids[i], ids[j]
    found = pd.DataFrame({"veh_a": np.where(a < b, a, b), "veh_b": np.where(a < b, b, a), "first_time_s": t[i]})
    out = found.groupby(["veh_a", "veh_b"], as_index=False)["first_time_s"].min()
    return out.sort_values(["first_time_s", "veh_a", "veh_b"], kind="stable").reset_index(drop=True)


@dataclass(frozen=True)
class DeadlockReport:
    """Deadlocked vehicles (see the module docstring); ``count`` counts each vehicle once."""

    stalled_ids: tuple[str, ...]
    blocked_at_end_ids: tuple[str, ...]
    gridlock_ids: tuple[str, ...] = ()  # of those, the ones during whose wait nobody left their junction

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(sorted(set(self.stalled_ids) | set(self.blocked_at_end_ids)))

    @property
    def count(self) -> int:
        return len(self.ids)


def blocking_spans(conflicts, junction_spans: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    """Per stream: (s_in of its first conflict area, junction exit) — where a standing car blocks others.

    Streams without a conflict area keep their junction span.
    """
    first: dict[str, float] = {}
    for c in conflicts:
        for sid in (c.stream_a, c.stream_b):
            s_in = c.interval(sid)[0]
            first[sid] = min(first.get(sid, np.inf), s_in)
    return {sid: (min(first.get(sid, span[0]), span[1]), span[1]) for sid, span in junction_spans.items()}


def junction_spans_of(scenario: Scenario) -> dict[str, tuple[float, float]]:
    """``stream_id -> (junction_in_s_m, junction_out_s_m)`` of every stream, for :func:`deadlocks`."""
    return {st.stream_id: (st.junction_in_s_m, st.junction_out_s_m) for j in scenario.junctions for st in j.streams}


def _stalled(traj: pd.DataFrame, still_s: float, still_disp_m: float) -> dict[str, tuple[float, float]]:
    """Stalled vehicle → its first still window (start, end) [s]."""
    df = traj[["veh_id", "time_s", "x_m", "y_m"]].assign(veh_id=lambda f: f["veh_id"].astype(str))
    df = df.sort_values(["veh_id", "time_s"], kind="stable")
    codes = pd.factorize(df["veh_id"], sort=True)[0]
    t = df["time_s"].to_numpy(float)
    span = 2.0 * (np.abs(t).max() + still_s) + 1.0
    key = codes * span + t
    # For each frame, the first frame of the same vehicle at least still_s later.
    j = np.searchsorted(key, key + still_s - 1e-6, side="left")
    end = np.searchsorted(codes, codes, side="right")
    ok = j < end
    i = np.nonzero(ok)[0]
    j = j[ok]
    x, y = df["x_m"].to_numpy(float), df["y_m"].to_numpy(float)
    still = np.hypot(x[j] - x[i], y[j] - y[i]) < still_disp_m
    out: dict[str, tuple[float, float]] = {}
    for vid, a, b in zip(df["veh_id"].to_numpy()[i[still]], t[i[still]], t[j[still]]):
        out.setdefault(str(vid), (float(a), float(b)))  # frames are sorted: the first window
    return out


def junction_exits(traj: pd.DataFrame, vehicles: pd.DataFrame | None,
                    spans: dict[str, tuple[float, float]]) -> dict[str, np.ndarray]:
    """Junction id (the stream id's prefix before ':') → sorted times at which some vehicle's
    rear passed that junction's exit on its stream (``vehicles`` gives each vehicle's streams
    and their offsets on its path)."""
    if vehicles is None or vehicles.empty or traj.empty:
        return {}
    v = vehicles.assign(veh_id=vehicles["veh_id"].astype(str), stream=vehicles["stream"].astype(str))
    v = v[v["stream"].isin(list(spans))]
    v = v.assign(j_out=v["stream"].map(lambda st: spans[st][1]) + v["s_offset_m"].astype(float),
                 junction=v["stream"].str.split(":", n=1).str[0])
    t = traj[["veh_id", "time_s", "s_m"]].assign(veh_id=traj["veh_id"].astype(str))
    m = t.merge(v[["veh_id", "j_out", "junction", "length_m"]], on="veh_id")
    m = m[m["s_m"] - m["length_m"] >= m["j_out"]]
    first = m.groupby(["veh_id", "junction", "j_out"])["time_s"].min().reset_index()
    return {str(j): np.sort(g["time_s"].to_numpy(float)) for j, g in first.groupby("junction")}


def _gridlocked(windows: dict[str, tuple[float, float]], junction_of: dict[str, str],
                exits: dict[str, np.ndarray]) -> list[str]:
    out = []
    for vid, (a, b) in windows.items():
        times = exits.get(junction_of.get(vid, ""), np.zeros(0))
        if not ((times >= a) & (times <= b)).any():
            out.append(vid)
    return sorted(out)


def _blocked_at_end(traj: pd.DataFrame, vehicles: pd.DataFrame | None, spans: dict[str, tuple[float, float]],
                    end_time_s: float, end_stop_s: float, stop_speed_mps: float) -> list[str]:
    ids = traj["veh_id"].astype(str)
    last = traj[np.abs(traj["time_s"].to_numpy(float) - end_time_s) < 1e-6].assign(veh_id=ids)
    if last.empty:
        return []
    window = traj["time_s"].to_numpy(float) >= end_time_s - end_stop_s - 1e-6
    vmax = traj["speed_mps"][window].groupby(ids[window]).max()
    first_seen = traj["time_s"].groupby(ids).min()
    last = last[(last["veh_id"].map(vmax) < stop_speed_mps).to_numpy()
                & (last["veh_id"].map(first_seen) <= end_time_s - end_stop_s + 1e-6).to_numpy()]
    if last.empty:
        return []
    length, _ = _dimensions(last, vehicles)
    stream = last["stream"].astype(str)
    offset = np.zeros(len(last))
    if vehicles is not None and not vehicles.empty:
        off = vehicles.assign(veh_id=vehicles["veh_id"].astype(str), stream=vehicles["stream"].astype(str))
        off = off.set_index(["veh_id", "stream"])["s_offset_m"]
        offset = pd.Series(list(zip(last["veh_id"], stream))).map(off).fillna(0.0).to_numpy(float)
    j_in = stream.map(lambda st: spans.get(st, (np.nan, np.nan))[0]).to_numpy(float) + offset
    j_out = stream.map(lambda st: spans.get(st, (np.nan, np.nan))[1]).to_numpy(float) + offset
    s = last["s_m"].to_numpy(float)
    inside = (s > j_in) & (s - length < j_out)  # NaN spans (unknown stream) compare False
    return sorted(set(last["veh_id"].to_numpy()[inside]))


def deadlocks(traj: pd.DataFrame, vehicles: pd.DataFrame | None = None,
              junction_spans: dict[str, tuple[float, float]] | None = None, end_time_s: float | None = None,
              still_s: float = 30.0, still_disp_m: float = 0.5, end_stop_s: float = 10.0,
              stop_speed_mps: float = 0.1) -> DeadlockReport:
    """Stalled vehicles and vehicles blocked inside a junction at the end of the run.

    ``end_time_s`` is the time of the last frame (default: the last time in ``traj``);
    ``junction_spans`` maps stream id -> (junction_in_s, junction_out_s) in the stream's own s
    (:func:`junction_spans_of` builds it from a Scenario).
    """
    if traj.empty:
        return DeadlockReport((), ())
    stalled = _stalled(traj, still_s, still_disp_m)
    blocked: list[str] = []
    gridlock: list[str] = []
    if junction_spans:
        t_end = float(traj["time_s"].max()) if end_time_s is None else float(end_time_s)
        blocked = _blocked_at_end(traj, vehicles, junction_spans, t_end, end_stop_s, stop_speed_mps)
        windows = dict(stalled)
        for vid in blocked:
            windows.setdefault(vid, (t_end - end_stop_s, t_end))
        # The junction a vehicle waits at: that of its stream label when the wait began.
        ids = traj["veh_id"].astype(str).to_numpy()
        t = traj["time_s"].to_numpy(float)
        label = traj["stream"].astype(str).to_numpy()
        junction_of = {}
        for vid, (a, _) in windows.items():
            k = np.flatnonzero((ids == vid) & (np.abs(t - a) < 1e-6))
            if k.size:
                junction_of[vid] = label[k[0]].split(":", 1)[0]
        gridlock = _gridlocked(windows, junction_of, junction_exits(traj, vehicles, junction_spans))
    return DeadlockReport(tuple(sorted(stalled)), tuple(blocked), tuple(gridlock))

"""Post-encroachment time (PET) at conflict areas, from the recorded trajectory table (SPEC §7).

A vehicle *enters* a conflict area when its front bumper reaches the area's ``s_in`` on its
own path and *exits* when its rear (``s_front - length``) passes ``s_out``; both times are
interpolated linearly between frames. For every vehicle ``b`` and every area it uses, the
partner ``a`` is the vehicle of the area's *other* stream that entered most recently at or
before ``b`` entered, and ``PET = max(0, entry_b - exit_a)``.

Pairs with PET above ``pet_window_s`` (default 5 s) are dropped: a vehicle that arrives more
than 5 s after the other one left has not interacted with it, and counting such "pairs" would
make the PET distribution depend on traffic volume rather than on behaviour. 5 s is above
every class boundary of Qi et al. (the "potential" class starts at 2.25 s), so no class loses
members it should have.

Areas are keyed by (junction, area id): SUMO's conflict-area ids restart at 0 at every junction,
so on a net with several junctions area 0 of one junction and area 0 of the next are different
places, and only vehicles of the same area's two streams are ever paired. The ``junction``
column is the junction id, the prefix of the stream ids (``"<junction>:<from>-><to>"``).

Off the path (``--method sumo`` on multi-lane roads): SUMO may change a vehicle's lane, and its
``s_m`` is then its position projected on its *original* path, ``d_m`` its lateral offset from
it (about one lane width, 3.2 m). The areas of that path are not where the vehicle drove, so a
crossing during which the vehicle was more than ``OFF_PATH_M`` (half a lane, 1.6 m) off its path
is marked ``on_path = False``; it still takes part in partner selection (it did pass there in
time, roughly), but every pair it is in is *not comparable* (``comparable = False``): such pairs
are dropped from ``pet_pairs`` unless asked for, and counted as ``pet_not_comparable`` in
metrics.json. We chose this over re-deriving the vehicle's streams from the lanes it drove: a
SUMO lane change is a jump between two parallel paths, and no single path of ours describes the
trip; the count says how many pairs this leaves out. Controlled vehicles stay within 0.7 m of
their paths (the HV norm), so this affects only vehicles SUMO drives.

Tables used (pandas):
    traj: one row per vehicle per frame, columns ``time_s, veh_id, vtype, s_m`` (at least;
        with ``d_m`` the off-path test is made, without it every crossing is on the path).
    vehicles: one row per (vehicle, stream on its path), columns ``veh_id, stream,
        s_offset_m, length_m`` (vehicle path s = stream path s + s_offset_m).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from ncl_sumo.world import ConflictArea

PET_WINDOW_S = 5.0
OFF_PATH_M = 1.6  # half a lane width: beyond it the vehicle's centre is in another lane
# Qi et al. PET classes: serious < 0.7 <= general < 1.31 <= slight < 2.25 <= potential.
PET_CLASS_BOUNDS_S: tuple[float, float, float] = (0.7, 1.31, 2.25)
PET_CLASSES: tuple[str, str, str, str] = ("serious", "general", "slight", "potential")

CROSSING_COLUMNS = ["area_id", "kind", "stream", "veh_id", "vtype", "entry_s", "exit_s", "junction", "on_path"]
PET_COLUMNS = ["area_id", "kind", "first_id", "second_id", "first_vtype", "second_vtype", "pet_s", "pet_class",
               "first_exit_s", "second_entry_s", "junction", "comparable"]


def junction_of(stream_id: str) -> str:
    """The junction id of a stream id ``"<junction>:<from>-><to>"`` ("" when there is no prefix)."""
    return stream_id.split(":", 1)[0] if ":" in stream_id else ""


def threshold_crossing_times(traj: pd.DataFrame, veh_ids: np.ndarray, thresholds_m: np.ndarray) -> np.ndarray:
    """Time at which each queried vehicle's path position ``s_m`` first reaches a threshold.

    Args:
        traj: trajectory table (``veh_id, time_s, s_m``).
        veh_ids: (q,) vehicle of each query.
        thresholds_m: (q,) threshold on that vehicle's own path s [m].

    Returns:
        (q,) time [s], linearly interpolated between the two frames around the crossing; NaN
        when the vehicle never reaches the threshold while recorded, is not in ``traj``, or is
        already past it at its first recorded frame (crossing time unknown).

    ``s_m`` is made monotone per vehicle (running maximum) so that a small backwards jitter of
    the recorded position cannot produce a second crossing; the first crossing is the one kept.
    """
    q = len(thresholds_m)
    out = np.full(q, np.nan)
    if q == 0 or traj.empty:
        return out
    df = traj[["veh_id", "time_s", "s_m"]].copy()
    df["veh_id"] = df["veh_id"].astype(str)
    df = df.sort_values(["veh_id", "time_s"], kind="stable")
    codes, uniques = pd.factorize(df["veh_id"], sort=True)  # rows sorted by id → codes non-decreasing
    t = df["time_s"].to_numpy(float)
    s = df.groupby("veh_id", sort=False)["s_m"].cummax().to_numpy(float)
    qcodes = pd.Index(uniques).get_indexer(np.asarray(veh_ids).astype(str))
    thr = np.asarray(thresholds_m, dtype=float)
    known = qcodes >= 0
    # One sorted key over all vehicles: code * span + s, so that a single searchsorted finds the
    # first frame with s >= threshold inside each vehicle's block.
    span = 2.0 * (np.abs(s).max() + np.abs(thr[known]).max(initial=0.0)) + 1.0
    key = codes * span + s
    qk = qcodes[known] * span + thr[known]
    j = np.searchsorted(key, qk, side="left")
    start = np.searchsorted(codes, qcodes[known], side="left")
    end = np.searchsorted(codes, qcodes[known], side="right")
    ok = (j > start) & (j < end)
    j1 = j[ok]
    j0 = j1 - 1
    frac = (thr[known][ok] - s[j0]) / (s[j1] - s[j0])  # s[j0] < thr <= s[j1], so no division by 0
    res = np.full(known.sum(), np.nan)
    res[ok] = t[j0] + frac * (t[j1] - t[j0])
    out[known] = res
    return out


def area_crossings(traj: pd.DataFrame, vehicles: pd.DataFrame, conflicts: Sequence[ConflictArea]) -> pd.DataFrame:
    """Entry and exit time of every vehicle at every conflict area on its path.

    Returns:
        DataFrame with columns ``area_id, kind, stream, veh_id, vtype, entry_s, exit_s,
        junction, on_path``, one row per (area, vehicle) whose front reached ``s_in``. ``exit_s`` is the rear passing
        ``s_out``; a vehicle that entered but left the recording before its rear cleared the
        area (still inside at the end of the run, or removed) gets its last recorded time, so a
        vehicle that entered while it was still inside gets PET 0. ``on_path`` is False when
        the vehicle was more than ``OFF_PATH_M`` off its path between entry and exit. Rows are
        sorted by (junction, area_id, entry_s, exit_s).
    """
    return _crossings(traj, vehicles, conflicts).drop(columns="_area")


def _crossings(traj: pd.DataFrame, vehicles: pd.DataFrame, conflicts: Sequence[ConflictArea]) -> pd.DataFrame:
    """:func:`area_crossings` plus ``_area``: the index of the area in ``conflicts`` (one per
    (junction, area id), whatever the ids)."""
    if not conflicts or traj.empty or vehicles.empty:
        return pd.DataFrame(columns=[*CROSSING_COLUMNS, "_area"])
    # Areas where the bodies never touch (``touching`` False: only within the HVs' contact
    # margin) order the vehicles but are no conflict: no PET there.
    sides = pd.DataFrame(
        [(k, c.area_id, c.kind, c.stream_a, c.s_in_a_m, c.s_out_a_m) for k, c in enumerate(conflicts) if c.touching]
        + [(k, c.area_id, c.kind, c.stream_b, c.s_in_b_m, c.s_out_b_m) for k, c in enumerate(conflicts) if c.touching],
        columns=["_area", "area_id", "kind", "stream", "s_in_m", "s_out_m"])
    sides["junction"] = sides["stream"].astype(str).map(junction_of)
    veh = vehicles[["veh_id", "stream", "s_offset_m", "length_m"]].copy()
    veh["veh_id"] = veh["veh_id"].astype(str)
    q = sides.merge(veh, on="stream", how="inner")
    if q.empty:
        return pd.DataFrame(columns=[*CROSSING_COLUMNS, "_area"])
    ids = q["veh_id"].to_numpy()
    q["entry_s"] = threshold_crossing_times(traj, ids, (q["s_in_m"] + q["s_offset_m"]).to_numpy(float))
    q["exit_s"] = threshold_crossing_times(
        traj, ids, (q["s_out_m"] + q["s_offset_m"] + q["length_m"]).to_numpy(float))
    q = q[q["entry_s"].notna()].copy()
    ids_str = traj["veh_id"].astype(str)
    last_seen = traj["time_s"].groupby(ids_str).max()
    vtype = traj["vtype"].groupby(ids_str).first()
    q["exit_s"] = q["exit_s"].fillna(q["veh_id"].map(last_seen))
    q["exit_s"] = np.maximum(q["exit_s"], q["entry_s"])
    q["vtype"] = q["veh_id"].map(vtype).astype(str)
    q["on_path"] = _on_path(traj, q)
    # Sorted by exit within equal entries, so that a tie picks the later-exiting partner
    # (the smaller, more cautious PET).
    return (q[[*CROSSING_COLUMNS, "_area"]]
            .sort_values(["junction", "area_id", "_area", "entry_s", "exit_s", "veh_id"], kind="stable")
            .reset_index(drop=True))


def _on_path(traj: pd.DataFrame, q: pd.DataFrame) -> np.ndarray:
    """(len(q),) bool: no frame of the crossing's vehicle within [entry_s, exit_s] is more than
    ``OFF_PATH_M`` off its path (only the few off-path frames are looked at)."""
    ok = np.ones(len(q), dtype=bool)
    if "d_m" not in traj.columns or q.empty:
        return ok
    off = traj.loc[np.abs(traj["d_m"].to_numpy(float)) > OFF_PATH_M, ["veh_id", "time_s"]]
    if off.empty:
        return ok
    off = off.assign(veh_id=off["veh_id"].astype(str))
    m = q[["veh_id", "entry_s", "exit_s"]].reset_index(drop=True).reset_index().merge(off, on="veh_id")
    hit = m.loc[(m["time_s"] >= m["entry_s"] - 1e-9) & (m["time_s"] <= m["exit_s"] + 1e-9), "index"].unique()
    ok[hit] = False
    return ok


def classify_pet(pet_s: np.ndarray | Sequence[float]) -> np.ndarray:
    """Qi et al. class name of each PET value (array of str, same shape)."""
    idx = np.searchsorted(np.asarray(PET_CLASS_BOUNDS_S), np.asarray(pet_s, dtype=float), side="right")
    return np.asarray(PET_CLASSES, dtype=object)[idx]


def pet_class_counts(pet_s: Iterable[float]) -> dict[str, int]:
    """``{serious, general, slight, potential}`` counts of a collection of PET values [s]."""
    values = np.asarray(list(pet_s), dtype=float)
    values = values[np.isfinite(values)]
    names = classify_pet(values)
    return {c: int(np.count_nonzero(names == c)) for c in PET_CLASSES}


def _partners(entry_other: np.ndarray, entry_self: np.ndarray) -> np.ndarray:
    """Index into sorted ``entry_other`` of the last entry at or before each ``entry_self`` (-1: none)."""
    return np.searchsorted(entry_other, entry_self, side="right") - 1


def pet_pairs(traj: pd.DataFrame, vehicles: pd.DataFrame, conflicts: Sequence[ConflictArea],
              pet_window_s: float = PET_WINDOW_S, include_not_comparable: bool = False) -> pd.DataFrame:
    """PET of every interacting pair at every conflict area (crossings and merges).

    Returns:
        DataFrame with columns ``area_id, kind, first_id, second_id, first_vtype,
        second_vtype, pet_s, pet_class, first_exit_s, second_entry_s, junction, comparable``,
        one row per unordered pair per (junction, area) (two vehicles entering at the same
        instant are one pair, PET 0), sorted by ``second_entry_s``. Only pairs with
        ``pet_s <= pet_window_s`` are kept; pairs with a vehicle off its path (``comparable``
        False, see the module docstring) only with ``include_not_comparable``.
    """
    return pairs_from_crossings(_crossings(traj, vehicles, conflicts), pet_window_s, include_not_comparable)


def pairs_from_crossings(cross: pd.DataFrame, pet_window_s: float = PET_WINDOW_S,
                         include_not_comparable: bool = False) -> pd.DataFrame:
    """:func:`pet_pairs` from the crossings table (``_crossings``, sorted by junction, area,
    entry, exit, vehicle), e.g. as accumulated by :class:`ncl_sumo.metrics.stream.TrajectoryMetrics`."""
    if not pet_window_s >= 0:  # also refuses NaN
        raise ValueError(f"pet_window_s must be >= 0, got {pet_window_s}")
    parts: list[pd.DataFrame] = []
    # A loop over areas (tens per junction), each vectorised over its vehicles.
    for _, grp in cross.groupby("_area", sort=True):
        area_id = grp["area_id"].iloc[0]
        streams = grp["stream"].unique()
        if len(streams) != 2:
            continue
        sides = [grp[grp["stream"] == st] for st in streams]  # each sorted by entry_s
        for me, other in ((sides[0], sides[1]), (sides[1], sides[0])):
            idx = _partners(other["entry_s"].to_numpy(), me["entry_s"].to_numpy())
            has = idx >= 0
            a = other.iloc[idx[has]]
            b = me[has]
            parts.append(pd.DataFrame({
                "area_id": area_id,
                "kind": b["kind"].to_numpy(),
                "first_id": a["veh_id"].to_numpy(),
                "second_id": b["veh_id"].to_numpy(),
                "first_vtype": a["vtype"].to_numpy(),
                "second_vtype": b["vtype"].to_numpy(),
                "pet_s": np.maximum(0.0, b["entry_s"].to_numpy() - a["exit_s"].to_numpy()),
                "first_exit_s": a["exit_s"].to_numpy(),
                "second_entry_s": b["entry_s"].to_numpy(),
                "junction": b["junction"].to_numpy(),
                "comparable": a["on_path"].to_numpy(bool) & b["on_path"].to_numpy(bool),
                "_area": b["_area"].to_numpy(),
            }))
    if not parts:
        return pd.DataFrame(columns=PET_COLUMNS)
    out = pd.concat(parts, ignore_index=True)
    # Equal entry times make each vehicle the other's partner: keep the pair once.
    first = out["first_id"].to_numpy(dtype=str)
    second = out["second_id"].to_numpy(dtype=str)
    lo, hi = np.where(first < second, first, second), np.where(first < second, second, first)
    out = out.assign(_lo=lo, _hi=hi).drop_duplicates(["_area", "_lo", "_hi"]).drop(columns=["_lo", "_hi"])
    keep = out["pet_s"] <= pet_window_s
    if not include_not_comparable:
        keep &= out["comparable"]
    out = out[keep].copy()
    out["pet_class"] = classify_pet(out["pet_s"].to_numpy())
    out = out.sort_values(["second_entry_s", "junction", "area_id"], kind="stable").reset_index(drop=True)
    return out[PET_COLUMNS]

"""The trajectory-derived metrics of a run, fed frame chunk by frame chunk (flat memory on long runs).

The loop streams its recorded frames to ``trajectories.csv`` every few hundred frames and hands
each chunk (full precision) to a :class:`TrajectoryMetrics`. What a metric needs is kept in
small per-vehicle form:

- footprint collisions are per frame, so each chunk (whole frames only) is checked on its own
  and only the colliding pairs are kept;
- PET crossings, stalled windows and junction exits are per vehicle: a vehicle's rows are kept
  only until it has left the simulation (:meth:`TrajectoryMetrics.vehicles_done`), then reduced
  to its crossings (one row per conflict area), its first 30 s still window and the times its
  rear left a junction;
- the end-of-run deadlock test needs the last frames of the vehicles still present, which are
  exactly the rows still held at :meth:`TrajectoryMetrics.finish`.

Resident memory is thus bounded by the vehicles in the network at one time (their rows since
departure) plus one chunk, not by the run's duration. Every function applied is the one the
whole-table metrics use (:mod:`pet`, :mod:`safety`), on a subset of vehicles or frames that
contains all the rows it looks at, so the results equal those of the whole table (the tests
check this against :func:`ncl_sumo.metrics.safety.deadlocks` and a one-shot
:func:`ncl_sumo.metrics.pet.pet_pairs`).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import pandas as pd

from ncl_sumo.metrics.pet import CROSSING_COLUMNS, _crossings
from ncl_sumo.metrics.safety import (
    COLLISION_COLUMNS,
    DeadlockReport,
    _blocked_at_end,
    _gridlocked,
    _stalled,
    footprint_collisions,
    junction_exits,
)
from ncl_sumo.world import ConflictArea


class TrajectoryMetrics:
    """Accumulates collisions, PET crossings and deadlock evidence over chunks of frames."""

    def __init__(self, conflicts: Sequence[ConflictArea], junction_spans: dict[str, tuple[float, float]] | None = None,
                 still_s: float = 30.0, still_disp_m: float = 0.5, end_stop_s: float = 10.0,
                 stop_speed_mps: float = 0.1):
        self.conflicts = list(conflicts)
        self.junction_spans = junction_spans
        self.still_s, self.still_disp_m = still_s, still_disp_m
        self.end_stop_s, self.stop_speed_mps = end_stop_s, stop_speed_mps
        self._open: list[pd.DataFrame] = []  # rows of vehicles that may still appear
        self._collisions: list[pd.DataFrame] = []
        self._crossings: list[pd.DataFrame] = []
        self._stalled: dict[str, tuple[float, float]] = {}
        self._junction_of: dict[str, str] = {}
        self._exits: dict[str, list[np.ndarray]] = {}
        self.vtype: dict[str, str] = {}
        self.departed: set[str] = set()
        self.end_time_s: float | None = None
        self.rows = 0
        self._finished: tuple | None = None

    # -- feeding ----------------------------------------------------------------------------------
    def frames(self, chunk: pd.DataFrame, vehicles: pd.DataFrame | None = None) -> None:
        """Whole frames (every vehicle of each of their time stamps), in time order."""
        if chunk.empty:
            return
        self.rows += len(chunk)
        self._collisions.append(footprint_collisions(chunk, vehicles))
        ids = chunk["veh_id"].astype(str)
        self.departed.update(ids.unique())
        for vid, vt in chunk["vtype"].groupby(ids, sort=False).first().items():
            self.vtype.setdefault(str(vid), str(vt))
        t = float(chunk["time_s"].max())
        self.end_time_s = t if self.end_time_s is None else max(self.end_time_s, t)
        self._open.append(chunk)

    def vehicles_done(self, veh_ids: Iterable[str], vehicles: pd.DataFrame) -> None:
        """These vehicles will not appear in later frames: reduce their rows and drop them.

        ``vehicles`` is the vehicle table (``veh_id, stream, s_offset_m, length_m, width_m``)
        of at least these vehicles.
        """
        done = {str(v) for v in veh_ids}
        if not done or not self._open:
            return
        held = pd.concat(self._open, ignore_index=True) if len(self._open) > 1 else self._open[0]
        mask = held["veh_id"].astype(str).isin(done).to_numpy()
        self._open = [held[~mask].reset_index(drop=True)] if (~mask).any() else []
        if mask.any():
            self._reduce(held[mask].reset_index(drop=True), vehicles)

    def _reduce(self, rows: pd.DataFrame, vehicles: pd.DataFrame) -> None:
        ids = set(rows["veh_id"].astype(str).unique())
        veh = vehicles[vehicles["veh_id"].astype(str).isin(ids)]
        self._crossings.append(_crossings(rows, veh, self.conflicts))
        stalled = _stalled(rows, self.still_s, self.still_disp_m)
        self._stalled.update(stalled)
        if self.junction_spans:
            self._junction_of.update(_labels_at(rows, stalled))
            for j, times in junction_exits(rows, veh, self.junction_spans).items():
                self._exits.setdefault(j, []).append(times)

    # -- results ----------------------------------------------------------------------------------
    def finish(self, vehicles: pd.DataFrame, end_time_s: float | None = None) -> None:
        """Reduce the vehicles still held (those present at the end) and close the books."""
        if self._finished is not None:
            return
        rest = pd.concat(self._open, ignore_index=True) if self._open else None
        self._open = []
        t_end = self.end_time_s if end_time_s is None else float(end_time_s)
        blocked: list[str] = []
        if rest is not None and not rest.empty:
            self._reduce(rest, vehicles)
            if self.junction_spans:
                blocked = _blocked_at_end(rest, vehicles, self.junction_spans, t_end, self.end_stop_s,
                                          self.stop_speed_mps)
        gridlock: list[str] = []
        if self.junction_spans and self.rows:
            windows = dict(self._stalled)
            for vid in blocked:
                windows.setdefault(vid, (t_end - self.end_stop_s, t_end))
            junction_of = dict(self._junction_of)
            if rest is not None:
                extra = {v: w for v, w in windows.items() if v in blocked and v not in self._stalled}
                junction_of.update(_labels_at(rest, extra))
            exits = {j: np.sort(np.concatenate(ts)) for j, ts in self._exits.items()}
            gridlock = _gridlocked(windows, junction_of, exits)
        report = DeadlockReport(tuple(sorted(self._stalled)), tuple(blocked), tuple(gridlock))
        coll = [c for c in self._collisions if len(c)]
        if coll:
            found = pd.concat(coll, ignore_index=True)
            out = found.groupby(["veh_a", "veh_b"], as_index=False)["first_time_s"].min()
            coll_df = out.sort_values(["first_time_s", "veh_a", "veh_b"], kind="stable").reset_index(drop=True)
        else:
            coll_df = pd.DataFrame(columns=COLLISION_COLUMNS)
        parts = [c for c in self._crossings if len(c)]
        cross = (pd.concat(parts, ignore_index=True) if parts else self._crossings[0] if self._crossings
                 else pd.DataFrame(columns=[*CROSSING_COLUMNS, "_area"]))
        self._finished = (report, coll_df, cross)

    @property
    def deadlocks(self) -> DeadlockReport:
        return self._result(0)

    @property
    def collisions(self) -> pd.DataFrame:
        return self._result(1)

    @property
    def crossings(self) -> pd.DataFrame:
        """Every vehicle's crossings (``pet._crossings`` rows), sorted as ``pet_pairs`` needs."""
        cross = self._result(2)
        return cross.sort_values(["junction", "area_id", "_area", "entry_s", "exit_s", "veh_id"],
                                 kind="stable").reset_index(drop=True)

    def _result(self, k: int):
        if self._finished is None:
            raise RuntimeError("TrajectoryMetrics.finish() first")
        return self._finished[k]


def _labels_at(rows: pd.DataFrame, windows: dict[str, tuple[float, float]]) -> dict[str, str]:
    """Junction (stream label prefix) of each vehicle at the start of its window, as deadlocks() does."""
    if not windows:
        return {}
    ids = rows["veh_id"].astype(str).to_numpy()
    t = rows["time_s"].to_numpy(float)
    label = rows["stream"].astype(str).to_numpy()
    out = {}
    for vid, (a, _) in windows.items():
        k = np.flatnonzero((ids == vid) & (np.abs(t - a) < 1e-6))
        if k.size:
            out[vid] = label[k[0]].split(":", 1)[0]
    return out

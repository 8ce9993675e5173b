"""Read trajectory CSVs into checked per-vehicle tracks.

:func:`read_table` reads one file in any registered layout (:mod:`.layouts`) and checks it;
:func:`load_tracks` turns one or more files into :class:`Track` objects. Every problem with the
input is a :class:`UserError` whose one line says what is wrong and how to fix it.

Frame gaps: a track whose samples are more than ``MAX_GAP_S`` apart (a tracking loss) is split
there into ``<id>``, ``<id>~2``, … rather than interpolated across the gap; every split is
reported (:class:`Gap`, in the pipeline's summary.json and log).

Positions: the INTERACTION layout gives the centre of the bounding box; this package works
with front-bumper centres (ncl_sumo convention), so ``Track.xy_m = centre + length/2 · (cos ψ, sin ψ)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from ncl_sumo.calibration.layouts import CANONICAL_COLUMNS, LAYOUTS, NUMERIC_COLUMNS, check_time_increasing, get_layout
from ncl_sumo.errors import UserError

DEFAULT_AGENT_TYPES: tuple[str, ...] = ("car",)
ACCEL_SMOOTHING_S = 0.5  # centred moving average on dv/dt: raw differences of tracked speeds are noisy
MAX_GAP_S = 0.5  # a larger step between two samples of one track splits it (INTERACTION records at 10 Hz)


@dataclass(frozen=True)
class Gap:
    """A split track: ``track_id`` had no sample from ``from_s`` to ``to_s``."""

    track_id: str
    from_s: float
    to_s: float


def _num(x: object) -> str:
    """A number as the user wrote it: 12 rather than 12.0."""
    try:
        f = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(x)
    return str(int(f)) if f.is_integer() else f"{f:g}"


@dataclass(frozen=True, eq=False)
class Track:
    """One recorded vehicle; arrays have shape (T,) or (T, 2), T ≥ 2 samples.

    Attributes:
        track_id: ``"<track_id>"``, or ``"<file index>:<track_id>"`` when several files are loaded.
        source: index of the file the track came from (times of different files are unrelated).
        t_s: sample times [s], strictly increasing.
        xy_m: front-bumper centre [m].
        yaw_rad: heading [rad, math convention], unwrapped.
        speed_mps: |(vx, vy)| [m/s].
        accel_mps2: d(speed)/dt, smoothed over ``ACCEL_SMOOTHING_S`` [m/s²].
        length_m, width_m: median recorded size [m].
    """

    track_id: str
    source: int
    t_s: np.ndarray
    xy_m: np.ndarray
    yaw_rad: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray
    length_m: float
    width_m: float

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def arc_length_m(self) -> np.ndarray:
        """(T,) distance travelled along the recorded positions [m]."""
        step = np.hypot(*np.diff(self.xy_m, axis=0).T)
        return np.concatenate([[0.0], np.cumsum(step)])

    def rear_xy_m(self) -> np.ndarray:
        """(T, 2) rear-bumper centre [m]."""
        return self.xy_m - self.length_m * np.column_stack([np.cos(self.yaw_rad), np.sin(self.yaw_rad)])


def read_table(path: FsPath | str, layout: str = "interaction",
               agent_types: Sequence[str] | None = DEFAULT_AGENT_TYPES) -> pd.DataFrame:
    """Read and check one trajectory file; return canonical rows of the wanted agent types.

    ``agent_types=None`` keeps every agent type. Checks: the file exists and parses, the
    layout's columns are present, no empty or non-numeric values, time strictly increasing
    within each track, positive sizes, more than one frame overall.
    """
    path = FsPath(path)
    spec = get_layout(layout)
    if not path.is_file():
        raise UserError(f"trajectory file {path} not found; give the path of a CSV in the {layout!r} layout")
    try:
        raw = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({str(exc).splitlines()[0]}); "
                        f"expected columns {','.join(spec.required_columns)}") from None
    raw.columns = [str(c).strip() for c in raw.columns]
    missing = [c for c in spec.required_columns if c not in raw.columns]
    if missing:
        others = [name for name in sorted(LAYOUTS) if name != layout]
        raise UserError(f"{path}: missing column(s) {', '.join(missing)} for the {layout!r} layout "
                        f"(expected {','.join(spec.required_columns)}); for another layout pass one of: {', '.join(others)}")
    try:
        df = spec.convert(raw)
    except UserError as exc:
        raise UserError(f"{path}: {exc}") from None
    df = df.copy()
    df["agent_type"] = df["agent_type"].astype(str).str.strip()
    if agent_types is not None:
        wanted = {a.lower() for a in agent_types}
        keep = df["agent_type"].str.lower().isin(wanted)
        if not keep.any():
            found = ", ".join(sorted(df["agent_type"].unique())[:8])
            raise UserError(f"{path}: no rows with agent_type in {sorted(wanted)} (found: {found}); "
                            "pass --agent-types (e.g. --agent-types all) to select others")
        df = df.loc[keep].reset_index(drop=True)
    for col in NUMERIC_COLUMNS:
        values = pd.to_numeric(df[col], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.to_numpy(float, na_value=np.nan))
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise UserError(f"{path}: column {col!r} is empty, NaN or not a number in track {df['track_id'].iloc[row]} "
                            f"(frame_id {_num(df['frame_id'].iloc[row])}); fill or drop those rows")
        df[col] = values.astype(float)
    check_time_increasing(df, "track_id", "timestamp_ms", str(path))
    if (df["length"] <= 0).any() or (df["width"] <= 0).any():
        raise UserError(f"{path}: vehicle length and width must be > 0 m; fix the length/width columns")
    if df["timestamp_ms"].nunique() < 2:
        raise UserError(f"{path}: all rows are one frame (timestamp_ms {_num(df['timestamp_ms'].iloc[0])}); "
                        "calibration needs trajectories over time")
    return df.loc[:, list(CANONICAL_COLUMNS)]


def tracks_from_table(df: pd.DataFrame, source: int = 0, prefix: str = "", max_gap_s: float = MAX_GAP_S,
                      gaps: list[Gap] | None = None) -> list[Track]:
    """Canonical rows → tracks, split at gaps over ``max_gap_s`` (appended to ``gaps``); pieces with fewer
    than two samples are dropped (no speed history)."""
    cols = {c: df[c].to_numpy(float) for c in ("timestamp_ms", "x", "y", "vx", "vy", "psi_rad", "length", "width")}
    pieces: list[tuple[str, np.ndarray]] = []
    for track_id, rows in df.groupby("track_id", sort=False).indices.items():
        t_all = cols["timestamp_ms"][rows] / 1000.0
        cut = np.flatnonzero(np.diff(t_all) > max_gap_s) + 1
        name = f"{prefix}{_num(track_id)}"
        for k, part in enumerate(np.split(rows, cut)):
            pieces.append((name if k == 0 else f"{name}~{k + 1}", part))
        for c in cut:
            if gaps is not None:
                gaps.append(Gap(name, float(t_all[c - 1]), float(t_all[c])))
    tracks: list[Track] = []
    for track_id, rows in pieces:
        if len(rows) < 2:
            continue
        t = cols["timestamp_ms"][rows] / 1000.0
        yaw = np.unwrap(cols["psi_rad"][rows])
        length = float(np.median(cols["length"][rows]))
        front = np.column_stack([cols["x"][rows] + 0.5 * length * np.cos(yaw), cols["y"][rows] + 0.5 * length * np.sin(yaw)])
        speed = np.hypot(cols["vx"][rows], cols["vy"][rows])
        tracks.append(Track(
            track_id=track_id, source=source, t_s=t, xy_m=front, yaw_rad=yaw, speed_mps=speed,
            accel_mps2=_smoothed_accel(t, speed), length_m=length, width_m=float(np.median(cols["width"][rows]))))
    return tracks


def _smoothed_accel(t_s: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    accel = np.gradient(speed_mps, t_s)
    dt = float(np.median(np.diff(t_s)))
    half = int(round(0.5 * ACCEL_SMOOTHING_S / dt))
    if half < 1 or len(accel) < 3:
        return accel
    kernel = np.ones(2 * half + 1)
    # Normalise by the number of samples actually inside the window, so the ends are not biased to 0.
    num = np.convolve(accel, kernel, mode="same")
    den = np.convolve(np.ones_like(accel), kernel, mode="same")
    return num / den


def load_tracks(files: Iterable[FsPath | str], layout: str = "interaction",
                agent_types: Sequence[str] | None = DEFAULT_AGENT_TYPES, max_gap_s: float = MAX_GAP_S,
                gaps: list[Gap] | None = None) -> list[Track]:
    """Read every file (see :func:`read_table`) into tracks; ids are prefixed by file index when there are several.

    Tracks are split at frame gaps over ``max_gap_s``; each split is appended to ``gaps``.
    """
    files = [FsPath(f) for f in files]
    if not files:
        raise UserError("no trajectory files given; pass at least one CSV")
    tracks: list[Track] = []
    for i, path in enumerate(files):
        df = read_table(path, layout, agent_types)
        found = tracks_from_table(df, source=i, prefix=f"{i}:" if len(files) > 1 else "", max_gap_s=max_gap_s, gaps=gaps)
        if not found:
            raise UserError(f"{path}: every track has a single frame; calibration needs tracks of two or more frames")
        tracks.extend(found)
    return tracks

"""Trajectory CSV layouts: the INTERACTION-dataset layout and adapters from other layouts.

Calibration works on one canonical table, the INTERACTION-dataset layout (SPEC §4)::

    track_id, frame_id, timestamp_ms, agent_type, x, y, vx, vy, psi_rad, length, width

``x, y`` are the centre of the vehicle's bounding box [m], ``vx, vy`` [m/s], ``psi_rad`` the yaw
(math radians), ``length, width`` [m], one row per track and frame.

**Adding a layout.** An adapter is a :class:`Layout`: a name, the columns the raw file must
have, and a ``convert`` callable mapping the raw table (those columns guaranteed present,
rows in file order) to the canonical one. Register it once::

    register_layout(Layout("mydata", ("veh", "time_s", "px", "py"), my_convert, "what it is"))

and pass ``layout="mydata"`` to :func:`ncl_sumo.calibration.loader.load_tracks`. ``convert``
raises :class:`UserError` for data it cannot convert; the loader then checks the result like
any INTERACTION file. :data:`ID_T_XY` below is the worked example: a bare ``id,t,x,y`` file
with speeds and headings derived from the positions.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from ncl_sumo.config import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.errors import UserError

CANONICAL_COLUMNS: tuple[str, ...] = (
    "track_id", "frame_id", "timestamp_ms", "agent_type", "x", "y", "vx", "vy", "psi_rad", "length", "width")
NUMERIC_COLUMNS: tuple[str, ...] = ("frame_id", "timestamp_ms", "x", "y", "vx", "vy", "psi_rad", "length", "width")


@dataclass(frozen=True)
class Layout:
    """One input layout.

    Attributes:
        name: what the user passes as ``layout=``.
        required_columns: columns the raw CSV must have.
        convert: raw table (file order) → canonical table (:data:`CANONICAL_COLUMNS`).
        description: one line for help texts.
    """

    name: str
    required_columns: tuple[str, ...]
    convert: Callable[[pd.DataFrame], pd.DataFrame]
    description: str = ""

    def __post_init__(self) -> None:
        if not self.name or not self.required_columns:
            raise ValueError("a layout needs a name and at least one required column")


LAYOUTS: dict[str, Layout] = {}


def register_layout(layout: Layout) -> Layout:
    """Make ``layout`` available by name (a later registration under the same name wins)."""
    LAYOUTS[layout.name] = layout
    return layout


def get_layout(name: str) -> Layout:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise UserError(f"unknown trajectory layout {name!r}; known layouts: {', '.join(sorted(LAYOUTS))}") from None


def check_time_increasing(df: pd.DataFrame, id_col: str, time_col: str, label: str) -> None:
    """Time must strictly increase, in file order, within every track."""
    dt = df.groupby(id_col, sort=False)[time_col].diff()
    bad = dt <= 0
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        prev = df[time_col].iloc[:row][df[id_col].iloc[:row] == df[id_col].iloc[row]].iloc[-1]
        what = "repeats" if dt.iloc[row] == 0 else "goes backwards"
        raise UserError(
            f"{label}: {time_col} {what} within track {df[id_col].iloc[row]} at data row {row + 1} "
            f"({prev} -> {df[time_col].iloc[row]}); each track's rows must be in strictly increasing time order")


def _interaction(raw: pd.DataFrame) -> pd.DataFrame:
    return raw.loc[:, list(CANONICAL_COLUMNS)]


INTERACTION = register_layout(Layout(
    "interaction", CANONICAL_COLUMNS, _interaction,
    "INTERACTION dataset: track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width"))


def _id_t_xy(raw: pd.DataFrame) -> pd.DataFrame:
    """``id, t [s], x, y [m]`` → canonical; cars of the default size, positions are box centres.

    vx, vy by central differences (one-sided at the ends); yaw = direction of motion, held
    through standstills (below 0.1 m/s) and back-filled before the first motion.
    """
    df = raw.loc[:, ["id", "t", "x", "y"]].copy()
    for col in ("t", "x", "y"):
        df[col] = pd.to_numeric(df[col], errors="coerce")
        if df[col].isna().any():
            row = int(np.flatnonzero(df[col].isna().to_numpy())[0])
            raise UserError(f"id,t,x,y layout: column {col!r} is empty or not a number at data row {row + 1}; "
                            "every row needs numeric t [s], x, y [m]")
    check_time_increasing(df, "id", "t", "id,t,x,y layout")
    parts = []
    step_s = float(np.median(np.diff(np.unique(df["t"].to_numpy())))) if df["t"].nunique() > 1 else 0.1
    for track_id, g in df.groupby("id", sort=False):
        t = g["t"].to_numpy(float)
        x, y = g["x"].to_numpy(float), g["y"].to_numpy(float)
        if len(t) >= 2:
            vx, vy = np.gradient(x, t), np.gradient(y, t)
        else:
            vx = vy = np.zeros(1)
        moving = np.hypot(vx, vy) > 0.1
        yaw = pd.Series(np.where(moving, np.arctan2(vy, vx), np.nan)).ffill().bfill().fillna(0.0).to_numpy()
        parts.append(pd.DataFrame({
            "track_id": track_id, "frame_id": np.round(t / step_s).astype(int), "timestamp_ms": np.round(t * 1000.0),
            "agent_type": "car", "x": x, "y": y, "vx": vx, "vy": vy, "psi_rad": yaw,
            "length": VEHICLE_LENGTH_M, "width": VEHICLE_WIDTH_M}))
    return pd.concat(parts, ignore_index=True).loc[:, list(CANONICAL_COLUMNS)]


ID_T_XY = register_layout(Layout(
    "id_t_xy", ("id", "t", "x", "y"), _id_t_xy,
    "generic id,t,x,y (t in s, x/y box centre in m); speeds and headings derived, cars of 4.5 x 1.8 m"))

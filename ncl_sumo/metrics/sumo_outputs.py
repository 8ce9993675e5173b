"""Readers for SUMO's own output files: tripinfo, SSM device, collisions (SPEC §7, §9).

Every reader streams the file with ``xml.etree.ElementTree.iterparse``. A path of None, a missing file, or one
holding nothing but white space, gives an empty result (SUMO writes no file when the output is
not enabled). A file that is not well-formed XML, or an attribute that is not a number where
SUMO writes one, raises :class:`ncl_sumo.errors.UserError` naming the file.

Formats (SUMO 1.28, checked against its documentation and real output):

- tripinfo: ``<tripinfo id depart arrival duration routeLength timeLoss vType .../>``; with
  ``--tripinfo-output.write-unfinished`` a trip still running at the end has ``arrival="-1.00"``.
- SSM: ``<conflict begin end ego foe>`` elements, each holding (among others) the extreme
  value ``<PET time position="x,y" type value speed/>``; ``NA`` where SUMO found no PET.
  Every SSM-equipped vehicle logs its own encounters, so one encounter between two equipped
  vehicles appears twice (ego and foe swapped, same PET time and value): :func:`read_ssm_pets`
  keeps one of them by default.
- collisions: ``<collision time type lane pos collider victim .../>`` elements.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo.errors import UserError

TRIPINFO_COLUMNS = ["veh_id", "depart_s", "arrival_s", "duration_s", "route_length_m", "time_loss_s", "vtype"]
SSM_PET_COLUMNS = ["ego_id", "foe_id", "begin_s", "end_s", "time_s", "x_m", "y_m", "type", "pet_s"]
COLLISION_COLUMNS = ["time_s", "type", "collider", "victim", "lane"]


def _source(path: str | FsPath | None) -> FsPath | None:
    """The file to read, or None when there is nothing to read: no path, no file, or only
    white space (read in chunks: the file may be large)."""
    if path is None or not FsPath(path).is_file():
        return None
    with FsPath(path).open("rb") as fh:
        while chunk := fh.read(1 << 16):
            if chunk.strip():
                return FsPath(path)
    return None


def _elements(path: FsPath, tag: str) -> Iterator[ET.Element]:
    """Yield every completed ``tag`` element of the file; UserError on malformed XML."""
    try:
        for _, elem in ET.iterparse(path, events=("end",)):
            if elem.tag == tag:
                yield elem
                elem.clear()  # free memory; children have been read by the caller by now
    except ET.ParseError as exc:
        raise UserError(f"{path}: not a well-formed SUMO output file ({exc})") from None


def _num(value: str | None, path: FsPath, what: str) -> float:
    """A SUMO number attribute; ``NA``/missing → NaN; anything else unreadable → UserError."""
    if value is None or value.strip() in ("", "NA"):
        return math.nan
    try:
        return float(value)
    except ValueError:
        raise UserError(f"{path}: attribute {what}={value!r} is not a number") from None


def read_tripinfo(path: str | FsPath | None) -> pd.DataFrame:
    """``tripinfo.xml`` as a table.

    Returns:
        DataFrame ``veh_id, depart_s, arrival_s, duration_s, route_length_m, time_loss_s,
        vtype``, one row per ``<tripinfo>``; ``arrival_s`` is NaN for unfinished trips.
    """
    src = _source(path)
    if src is None:
        return pd.DataFrame(columns=TRIPINFO_COLUMNS)
    rows = []
    for el in _elements(src, "tripinfo"):
        a = el.attrib
        arrival = _num(a.get("arrival"), src, "arrival")
        rows.append((a.get("id", ""), _num(a.get("depart"), src, "depart"),
                     arrival if arrival >= 0 else math.nan, _num(a.get("duration"), src, "duration"),
                     _num(a.get("routeLength"), src, "routeLength"), _num(a.get("timeLoss"), src, "timeLoss"),
                     a.get("vType", "")))
    return pd.DataFrame(rows, columns=TRIPINFO_COLUMNS)


def read_ssm_pets(path: str | FsPath | None, dedupe: bool = True) -> pd.DataFrame:
    """Every positive PET of SUMO's SSM output.

    Values that are ``NA`` or ``<= 0`` are dropped. With ``dedupe`` an encounter reported by
    both vehicles (same unordered pair, same PET time and value) is kept once.

    Returns:
        DataFrame ``ego_id, foe_id, begin_s, end_s, time_s, x_m, y_m, type, pet_s``
        (``type`` SUMO's encounter type code, -1 if NA).
    """
    src = _source(path)
    if src is None:
        return pd.DataFrame(columns=SSM_PET_COLUMNS)
    rows = []
    for el in _elements(src, "conflict"):
        c = el.attrib
        for pet in el.iter("PET"):
            a = pet.attrib
            value = _num(a.get("value"), src, "PET value")
            if not value > 0.0:  # also drops NaN
                continue
            pos = a.get("position", "NA")
            xy = pos.split(",") if pos not in ("", "NA") else ["NA", "NA"]
            kind = _num(a.get("type"), src, "PET type")
            rows.append((c.get("ego", ""), c.get("foe", ""), _num(c.get("begin"), src, "begin"),
                         _num(c.get("end"), src, "end"), _num(a.get("time"), src, "PET time"),
                         _num(xy[0], src, "PET position"), _num(xy[-1], src, "PET position"),
                         -1 if math.isnan(kind) else int(kind), value))
    out = pd.DataFrame(rows, columns=SSM_PET_COLUMNS)
    if dedupe and len(out):
        ego, foe = out["ego_id"].to_numpy(dtype=str), out["foe_id"].to_numpy(dtype=str)
        key = pd.DataFrame({"lo": np.where(ego < foe, ego, foe), "hi": np.where(ego < foe, foe, ego),
                            "t": out["time_s"].round(3), "v": out["pet_s"].round(3)})
        out = out[~key.duplicated().to_numpy()].reset_index(drop=True)
    return out


def read_collisions(path: str | FsPath | None) -> pd.DataFrame:
    """``collisions.xml`` as a table ``time_s, type, collider, victim, lane``, one row per ``<collision>``."""
    src = _source(path)
    if src is None:
        return pd.DataFrame(columns=COLLISION_COLUMNS)
    rows = [(_num(el.get("time"), src, "time"), el.get("type", ""), el.get("collider", ""),
             el.get("victim", ""), el.get("lane", "")) for el in _elements(src, "collision")]
    return pd.DataFrame(rows, columns=COLLISION_COLUMNS)


def count_collisions(path: str | FsPath | None) -> int:
    """Number of ``<collision>`` elements in SUMO's collision output (0 if missing or empty)."""
    return len(read_collisions(path))

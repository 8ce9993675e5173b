"""Interaction events: pairs of recorded vehicles on crossing or merging paths with PET < 3 s.

Paper §III-A: an interaction event is kept if its post-encroachment time is below 3 s.
For a pair (i, j) of tracks of the same file, with recorded front-bumper polylines P_i, P_j:

1. **Where.** O = P_i swept at w_i ∩ P_j swept at w_j (shapely buffers): where the two bodies
   could overlap. At least one centre line must enter O (two lines between w/2 and w apart
   are adjacent lanes brushing, not a conflict). The paths meet at m = midpoint of the first
   point of each centre line inside O (the other's nearest point if only one enters).
2. **Which pairs, which kind** — by directions of travel, not by arm labels alone: two
   vehicles whose headings ``APPROACH_BACK_M`` (10 m) before m (or at their first samples)
   are within ``SAME_DIRECTION_RAD`` (30°) came the same way: following, adjacent lanes or
   diverging, no event. Otherwise they *merge* if their headings 10 m after m (or at their
   last samples) are within 30° (or their known exit arms are the same), else they *cross*.
   Same entry arm (when both movements are known) is never an event.
3. **Conflict zone**, sized from the bodies: Z = O ∩ disc(m, max(w_i, w_j)). A body touches Z
   while its front has reached s_in (first arc length of P_v within w_v/2 of Z) and its rear
   has not passed s_out (the last); enter = first time s_front ≥ s_in, exit = first time
   s_front ≥ s_out + L_v, interpolated on the recorded arc length. Nothing is extrapolated:
   a track that ends before its rear is out (or starts inside Z) has no exit (enter) time,
   and a pair that needs it has no PET and no event.
4. **PET** = enter time of the second vehicle − exit time of the first (SPEC §7). A negative
   PET means the two bodies were both in Z at once (a collision, or a measurement artefact);
   it is kept.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from ncl_sumo.calibration.loader import Track
from ncl_sumo.calibration.paths import Movement
from ncl_sumo.geometry import wrap_angle

PET_THRESHOLD_S = 3.0
SAME_DIRECTION_RAD = np.radians(30.0)
APPROACH_BACK_M = 10.0
_SIMPLIFY_M = 0.05


@dataclass(frozen=True)
class InteractionEvent:
    """One interaction: ``first`` left the conflict zone ``pet_s`` before ``second`` entered it."""

    first: str
    second: str
    kind: str  # "crossing" | "merge"
    pet_s: float
    first_exit_s: float
    second_enter_s: float
    zone_x_m: float
    zone_y_m: float


@dataclass(frozen=True, eq=False)
class _Swept:
    track: Track
    line: LineString
    band: shapely.Geometry
    s_m: np.ndarray  # (T,) recorded arc length


def _swept(track: Track) -> _Swept:
    xy = track.xy_m
    s = track.arc_length_m
    keep = np.concatenate([[True], np.diff(s) > 1e-6])
    if keep.sum() < 2:  # a vehicle that never moved: a short stub along its heading
        xy = np.vstack([xy[0], xy[0] + 1e-3 * np.array([np.cos(track.yaw_rad[0]), np.sin(track.yaw_rad[0])])])
    else:
        xy = xy[keep]
    line = LineString(xy)
    band = line.simplify(_SIMPLIFY_M).buffer(0.5 * track.width_m, cap_style="flat")
    return _Swept(track, line, band, s)


def _first_inside(sw: _Swept, region: shapely.Geometry) -> np.ndarray | None:
    inside = shapely.contains_xy(region, sw.track.xy_m[:, 0], sw.track.xy_m[:, 1])
    return sw.track.xy_m[int(np.argmax(inside))] if inside.any() else None


def _nearest_sample(sw: _Swept, xy: np.ndarray) -> int:
    return int(np.argmin(np.hypot(*(sw.track.xy_m - xy).T)))


def _approach_heading(sw: _Swept, k: int) -> float:
    """Heading ``APPROACH_BACK_M`` before sample k (or at the first sample)."""
    back = int(np.searchsorted(sw.s_m, sw.s_m[k] - APPROACH_BACK_M, side="right")) - 1
    return float(sw.track.yaw_rad[max(back, 0)])


def _leaving_heading(sw: _Swept, k: int) -> float:
    """Heading ``APPROACH_BACK_M`` after sample k (or at the last sample)."""
    ahead = int(np.searchsorted(sw.s_m, sw.s_m[k] + APPROACH_BACK_M, side="left"))
    return float(sw.track.yaw_rad[min(ahead, len(sw.s_m) - 1)])


def _time_at(sw: _Swept, s_target: float) -> float:
    """First time the front has travelled ``s_target`` along the recording; NaN outside the recording."""
    s, t = sw.s_m, sw.track.t_s
    if s_target <= s[0] + 1e-9 or s_target > s[-1]:
        return float("nan")
    k = int(np.searchsorted(s, s_target, side="left"))  # s is non-decreasing: the first reach
    frac = (s_target - s[k - 1]) / max(s[k] - s[k - 1], 1e-9)
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _occupancy(sw: _Swept, zone: shapely.Geometry) -> tuple[float, float] | None:
    touch = sw.line.intersection(zone.buffer(0.5 * sw.track.width_m))
    coords = shapely.get_coordinates(touch)
    if len(coords) == 0:
        return None
    s_along = shapely.line_locate_point(sw.line, shapely.points(coords))
    enter = _time_at(sw, float(s_along.min()))
    exit_ = _time_at(sw, float(s_along.max()) + sw.track.length_m)
    return enter, exit_


def _pair_event(a: _Swept, b: _Swept, mv_a: Movement | None, mv_b: Movement | None,
                pet_threshold_s: float) -> InteractionEvent | None:
    known = mv_a is not None and mv_b is not None
    if known and mv_a[0] == mv_b[0]:
        return None  # same approach: following or diverging
    overlap = a.band.intersection(b.band)
    if overlap.is_empty or overlap.area < 1e-6:
        return None
    e_a, e_b = _first_inside(a, overlap), _first_inside(b, overlap)
    if e_a is None and e_b is None:
        return None  # adjacent lanes brushing: neither centre line enters the common area
    if e_a is None:
        e_a = a.track.xy_m[_nearest_sample(a, e_b)]
    if e_b is None:
        e_b = b.track.xy_m[_nearest_sample(b, e_a)]
    meet = 0.5 * (e_a + e_b)
    k_a, k_b = _nearest_sample(a, meet), _nearest_sample(b, meet)
    same_before = abs(wrap_angle(_approach_heading(a, k_a) - _approach_heading(b, k_b))) < SAME_DIRECTION_RAD
    same_after = abs(wrap_angle(_leaving_heading(a, k_a) - _leaving_heading(b, k_b))) < SAME_DIRECTION_RAD
    if same_before:
        return None  # came the same way: following, adjacent lanes, diverging
    kind = "merge" if same_after or (known and mv_a[1] == mv_b[1]) else "crossing"
    zone = overlap.intersection(Point(meet).buffer(max(a.track.width_m, b.track.width_m)))
    if zone.is_empty or zone.area < 1e-6:
        return None
    occ_a, occ_b = _occupancy(a, zone), _occupancy(b, zone)
    if occ_a is None or occ_b is None:
        return None
    # Order by entry; a track that starts inside Z (entry unknown) entered no later than its first sample.
    entry = lambda sw, occ: occ[0] if np.isfinite(occ[0]) else float(sw.track.t_s[0])  # noqa: E731
    (first, (_, exit_first)), (second, (enter_second, _)) = sorted(
        [(a, occ_a), (b, occ_b)], key=lambda p: entry(*p))
    pet = enter_second - exit_first
    if not np.isfinite(pet) or pet >= pet_threshold_s:
        return None
    c = zone.centroid
    return InteractionEvent(first.track.track_id, second.track.track_id, kind, float(pet), float(exit_first),
                            float(enter_second), float(c.x), float(c.y))


def find_events(tracks: Sequence[Track], movement_of: dict[str, Movement | None] | None = None,
                pet_threshold_s: float = PET_THRESHOLD_S) -> list[InteractionEvent]:
    """All interaction events among ``tracks`` (module docstring), ordered by the second vehicle's entry."""
    movement_of = movement_of or {}
    swept = [_swept(t) for t in tracks]
    tree = shapely.STRtree([s.band for s in swept])
    pairs = tree.query([s.band for s in swept], predicate="intersects")  # (2, n_pairs) candidate pairs
    events: list[InteractionEvent] = []
    for i, j in pairs.T:
        if i >= j:
            continue
        a, b = swept[i], swept[j]
        if a.track.source != b.track.source:
            continue
        if a.track.t_s[0] > b.track.t_s[-1] + pet_threshold_s or b.track.t_s[0] > a.track.t_s[-1] + pet_threshold_s:
            continue
        ev = _pair_event(a, b, movement_of.get(a.track.track_id), movement_of.get(b.track.track_id), pet_threshold_s)
        if ev is not None:
            events.append(ev)
    events.sort(key=lambda e: (e.second_enter_s, e.first, e.second))
    return events


def event_vehicles(events: Sequence[InteractionEvent]) -> list[str]:
    """Ids of the vehicles in at least one event, in order of first appearance."""
    return list(dict.fromkeys(v for e in events for v in (e.first, e.second)))

"""A four-arm Lanelet2 map written from scratch: the test site of ``import-map`` and ``validate``.

One lane per direction on each arm (east, north, west, south), right-hand traffic, lanelets for
approach, exit and each of the 12 movements inside the junction (bounds are cubic Bézier curves
that share their end nodes with the approach and exit bounds, as in a mapped junction). Nodes
carry lat/lon from lanelet2's own UTM projector with the INTERACTION origin convention (origin
(0, 0) unless given), so ``import-map`` with the same origin recovers the metric layout.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

REGULATIONS = ("all_way_stop", "right_of_way", "none")


@dataclass(frozen=True)
class FourArmMap:
    """Geometry of the example map [m]; arms point east (0), north (1), west (2), south (3)."""

    arm_length_m: float = 50.0  # from the junction border to the map's edge
    half_size_m: float = 8.0    # the junction area is the square |x|, |y| <= half_size_m
    lane_width_m: float = 3.5
    regulation: str = "all_way_stop"  # REGULATIONS; right_of_way: east-west has priority
    origin_latlon: tuple[float, float] = (0.0, 0.0)
    bound_points: int = 21  # per bound of a movement lanelet

    def arm_axis(self, arm: int) -> np.ndarray:
        a = 0.5 * np.pi * arm
        return np.array([np.cos(a), np.sin(a)])

    def lane_bounds(self, arm: int, incoming: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(left, right, centre) of an arm's lane, each (2, 2), in driving direction."""
        u = self.arm_axis(arm)
        d = -u if incoming else u  # driving direction
        left_n = np.array([-d[1], d[0]])
        r0, r1 = self.half_size_m, self.half_size_m + self.arm_length_m
        ends = np.array([r1, r0]) if incoming else np.array([r0, r1])
        axis = ends[:, None] * u  # points on the road's middle line (the left bound: one lane per direction)
        left = axis
        right = axis - self.lane_width_m * left_n
        return left, right, 0.5 * (left + right)

    def movement_bounds(self, arm_in: int, arm_out: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(left, right, centre) of the movement lanelet from ``arm_in`` to ``arm_out``."""
        li, ri, _ = self.lane_bounds(arm_in, True)
        lo, ro, _ = self.lane_bounds(arm_out, False)
        d_in, d_out = -self.arm_axis(arm_in), self.arm_axis(arm_out)
        left = _bezier(li[-1], d_in, lo[0], d_out, self.bound_points)
        right = _bezier(ri[-1], d_in, ro[0], d_out, self.bound_points)
        return left, right, 0.5 * (left + right)


def _bezier(p0: np.ndarray, d0: np.ndarray, p1: np.ndarray, d1: np.ndarray, n: int) -> np.ndarray:
    """Cubic Bézier from p0 (heading d0) to p1 (heading d1); a straight line when they are aligned."""
    k = 0.55 * float(np.hypot(*(p1 - p0))) / np.sqrt(2.0)  # ~ a quarter circle for a right angle
    if abs(d0[0] * d1[1] - d0[1] * d1[0]) < 1e-9:
        k = float(np.hypot(*(p1 - p0))) / 3.0
    c0, c1 = p0 + k * d0, p1 - k * d1
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * c0 + 3 * (1 - t) * t ** 2 * c1 + t ** 3 * p1


class _Osm:
    """Collects OSM elements; nodes are shared by position so that consecutive lanelets touch."""

    def __init__(self, origin_latlon: tuple[float, float]):
        from lanelet2.core import BasicPoint3d
        from lanelet2.io import Origin
        from lanelet2.projection import UtmProjector
        self._proj, self._pt = UtmProjector(Origin(*origin_latlon)), BasicPoint3d
        self.nodes: dict[tuple[float, float], tuple[int, str]] = {}
        self.lines: list[str] = []
        self.next_id = 1

    def _id(self) -> int:
        self.next_id += 1
        return self.next_id - 1

    def node(self, xy: np.ndarray) -> int:
        key = (round(float(xy[0]), 4), round(float(xy[1]), 4))
        if key not in self.nodes:
            g = self._proj.reverse(self._pt(key[0], key[1], 0.0))
            nid = self._id()
            self.nodes[key] = (nid, f'  <node id="{nid}" visible="true" version="1" lat="{g.lat:.11f}" lon="{g.lon:.11f}"/>')
        return self.nodes[key][0]

    def way(self, pts: np.ndarray, tags: dict[str, str]) -> int:
        refs = [self.node(p) for p in pts]
        wid = self._id()
        self.lines.append(f'  <way id="{wid}" visible="true" version="1">' + "".join(f'<nd ref="{r}"/>' for r in refs)
                          + "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items()) + "</way>")
        return wid

    def relation(self, members: list[tuple[str, int, str]], tags: dict[str, str], rid: int | None = None) -> int:
        rid = self._id() if rid is None else rid
        self.lines.append(f'  <relation id="{rid}" visible="true" version="1">'
                          + "".join(f'<member type="{t}" ref="{r}" role="{role}"/>' for t, r, role in members)
                          + "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items()) + "</relation>")
        return rid

    def text(self) -> str:
        return ("<?xml version='1.0' encoding='UTF-8'?>\n<osm version='0.6' generator='ncl_sumo'>\n"
                + "\n".join(n for _, n in self.nodes.values()) + "\n" + "\n".join(self.lines) + "\n</osm>\n")


LANELET_TAGS = {"type": "lanelet", "subtype": "road", "location": "urban", "one_way": "yes"}


def write_four_arm_map(out: FsPath | str, geometry: FourArmMap = FourArmMap()) -> FsPath:
    """Write the example map to ``out``; lanelet ids: approach 1000+arm, exit 2000+arm, movement 3000+10·in+out."""
    if geometry.regulation not in REGULATIONS:
        raise ValueError(f"regulation must be one of {REGULATIONS}")
    osm = _Osm(geometry.origin_latlon)
    approach: dict[int, int] = {}
    stop_lines: dict[int, int] = {}
    reg_id = 9000  # the junction's regulatory element, referenced by the lanelets it governs
    governed = geometry.regulation != "none"
    for arm in range(4):
        left, right, _ = geometry.lane_bounds(arm, True)
        lw = osm.way(left, {"type": "line_thin", "subtype": "dashed"})
        rw = osm.way(right, {"type": "curbstone", "subtype": "high"})
        members = [("way", lw, "left"), ("way", rw, "right")] + ([("relation", reg_id, "regulatory_element")] if governed else [])
        approach[arm] = osm.relation(members, LANELET_TAGS, rid=1000 + arm)
        stop_lines[arm] = osm.way(np.array([left[-1], right[-1]]), {"type": "stop_line"})
        left, right, _ = geometry.lane_bounds(arm, False)
        osm.relation([("way", osm.way(left, {"type": "line_thin", "subtype": "dashed"}), "left"),
                      ("way", osm.way(right, {"type": "curbstone", "subtype": "high"}), "right")], LANELET_TAGS, rid=2000 + arm)
    for a in range(4):
        for b in range(4):
            if a == b:
                continue
            left, right, _ = geometry.movement_bounds(a, b)
            osm.relation([("way", osm.way(left, {"type": "virtual"}), "left"),
                          ("way", osm.way(right, {"type": "virtual"}), "right")],
                         {**LANELET_TAGS, "turn_direction": {1: "left", 2: "straight", 3: "right"}[(b - a) % 4]},
                         rid=3000 + 10 * a + b)
    if geometry.regulation == "all_way_stop":
        osm.relation([("relation", approach[a], "yield") for a in range(4)]
                     + [("way", stop_lines[a], "ref_line") for a in range(4)],
                     {"type": "regulatory_element", "subtype": "all_way_stop"}, rid=reg_id)
    elif geometry.regulation == "right_of_way":  # east-west is the main road
        osm.relation([("relation", approach[a], "right_of_way") for a in (0, 2)]
                     + [("relation", approach[a], "yield") for a in (1, 3)]
                     + [("way", stop_lines[a], "ref_line") for a in (1, 3)],
                     {"type": "regulatory_element", "subtype": "right_of_way"}, rid=reg_id)
    out = FsPath(out)
    out.write_text(osm.text())
    return out

"""Path and zone geometry of the NCL controller: where two vehicles' paths run together, and
which stretches of each stream's path it must keep the CAV gap on (SPEC §5)."""
from __future__ import annotations

from collections.abc import Callable, Hashable

import numpy as np

from ncl_sumo.config import VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.geometry import Path
from ncl_sumo.models.reservation import footprint_zones
from ncl_sumo.world import Scenario


def path_map(a: Path, b: Path, together_m: float = 3.0) -> Callable[[np.ndarray], np.ndarray] | None:
    """s on path b → s on path a where the two run together (NaN elsewhere); None if nowhere.

    They run together on the lanes they share and, beyond those, for as long as the paths stay
    within ``together_m`` of each other: just after a diverge (two connections out of one lane)
    a vehicle whose front has turned onto its own junction lane is still in the other's way.
    ``together_m`` is 3 m, the vehicle width plus the off-tracking of a turning body: at 2 m a
    right-turner lost the straight car ahead of it as soon as their centre lines were 2 m apart,
    and its front corner swept the other's rear (fourarm2lane, ROP 0.6, seed 0: a CAV–CAV contact).
    """
    if a is b:
        return lambda s: s
    index = {lane: k for k, lane in enumerate(a.lane_ids)}
    shared = [(k, index[lane]) for k, lane in enumerate(b.lane_ids) if lane in index]
    if not shared:
        return None
    n = len(b.lane_ids)
    a_start, ratio = np.full(n, np.nan), np.ones(n)
    for kb, ka in shared:
        a_start[kb] = a.lane_start_s_m[ka]
        ratio[kb] = a.lane_scale[ka] / b.lane_scale[kb]
    b_start = b.lane_start_s_m
    k0, k1 = shared[0][0], shared[-1][0]
    for k in range(k1 + 1, n):  # continue the arc-length map past the shared lanes ...
        a_start[k], ratio[k] = a_start[k1] + (b_start[k] - b_start[k1]) * ratio[k1], ratio[k1]
    for k in range(k0 - 1, -1, -1):
        a_start[k], ratio[k] = a_start[k0] - (b_start[k0] - b_start[k]) * ratio[k0], ratio[k0]

    def linear(s: np.ndarray) -> np.ndarray:
        k = np.minimum(np.maximum(np.searchsorted(b_start, s, side="right") - 1, 0), n - 1)
        return a_start[k] + (s - b_start[k]) * ratio[k]

    # ... while the paths stay together.
    apart = np.hypot(*(b.xy_m - a.point(linear(b.s_m))).T) >= together_m
    shared_lo, shared_hi = b_start[k0], (b_start[k1 + 1] if k1 + 1 < n else np.inf)
    after = np.flatnonzero(apart & (b.s_m >= shared_hi))
    before = np.flatnonzero(apart & (b.s_m <= shared_lo))
    hi = b.s_m[after[0]] if after.size else np.inf
    lo = b.s_m[before[-1]] if before.size else -np.inf

    def f(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.where((s > lo) & (s < hi), linear(s), np.nan)
    return f


def earliest_s(dist_m: float, v_mps: float, vmax_mps: float, accel_mps2: float) -> float:
    """Time to cover ``dist_m`` from ``v_mps`` accelerating at ``accel_mps2`` up to ``vmax_mps``."""
    t_acc = max(vmax_mps - v_mps, 0.0) / accel_mps2
    d_acc = v_mps * t_acc + 0.5 * accel_mps2 * t_acc**2
    if dist_m <= d_acc:
        return (-v_mps + np.sqrt(v_mps**2 + 2.0 * accel_mps2 * dist_m)) / accel_mps2
    return t_acc + (dist_m - d_acc) / vmax_mps


class PathMaps:
    """:func:`path_map` cached per (path, path): ``maps(a, b)``. Paths hash by identity; the
    key keeps them alive, so ids cannot be reused."""

    def __init__(self) -> None:
        self._maps: dict[tuple[Path, Path], Callable[[np.ndarray], np.ndarray] | None] = {}

    def __call__(self, a: Path, b: Path) -> Callable[[np.ndarray], np.ndarray] | None:
        key = (a, b)
        if key not in self._maps:
            self._maps[key] = path_map(a, b)
        return self._maps[key]


# The footprint margin of NCL's CAV–CAV zones (stream_zones).
_FOOTPRINT_MARGIN_M = 0.1


def near_only_zones(scenario: Scenario, zone_keys: set[Hashable] | None = None) -> frozenset[Hashable]:
    """Those of the zone keys (:func:`stream_zones`'s; computed if not given) whose stream pairs'
    bodies never touch: no conflict area of the pair is ``touching`` (the bodies only come within
    the HVs' contact margin, :func:`ncl_sumo.scenario.conflict_areas`) and their footprints do not
    meet (a footprint zone without margin, FCFS's and Batch's CAV zones), though they come within
    the margin of NCL's zones. Two CAVs, which drive their paths exactly, can pass such a pair at
    once: FCFS and Batch give them no zone against each other there, and PET is not measured there
    (SPEC [D13]'s separation is kept where it is measured). None on the default net, the skewed and
    the five-arm nets; 2, 4, 16 and 3 pairs on the T-junction, the two-lane four-arm net, the
    corridor and the Y-junction."""
    if zone_keys is None:
        zone_keys = {r[0] for rows in stream_zones(scenario).values() for r in rows}
    touch: set[Hashable] = set()
    for j in scenario.junctions:
        touch |= {(j.junction_id, *sorted((c.stream_a, c.stream_b))) for c in j.conflicts if c.touching}
        touch |= {(j.junction_id, *sorted((z.stream_a, z.stream_b)))
                  for z in footprint_zones(j, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, 0.0)}
    return frozenset(set(zone_keys) - touch)


def stream_zones(scenario: Scenario) -> dict[str, list[tuple[Hashable, float, float, str]]]:
    """Per stream: (key, s_in, s_out, other stream) of every stream it must keep the gap to.

    Each pair's zone is the hull of the scenario's conflict area (the centre-line definition
    that PET is measured on, SPEC §7) and the footprint zone of
    :func:`ncl_sumo.models.reservation.footprint_zones` (a 4.5 m body on a curve swings inside
    its lane: opposing left turns can touch although their lane bands do not overlap).
    ``s_out`` is where the rear leaves: a footprint zone's last front position minus the length.
    """
    out: dict[str, list[tuple[Hashable, float, float, str]]] = {}
    for j in scenario.junctions:
        hull: dict[tuple[str, str], list[float]] = {}  # (a, b) sorted → [in_a, out_a, in_b, out_b]

        def add(a: str, b: str, in_a: float, out_a: float, in_b: float, out_b: float) -> None:
            if a > b:
                a, b, in_a, out_a, in_b, out_b = b, a, in_b, out_b, in_a, out_a
            h = hull.setdefault((a, b), [np.inf, -np.inf, np.inf, -np.inf])
            h[:] = [min(h[0], in_a), max(h[1], out_a), min(h[2], in_b), max(h[3], out_b)]

        for c in j.conflicts:
            if all(np.isfinite((c.s_in_a_m, c.s_out_a_m, c.s_in_b_m, c.s_out_b_m))):
                add(c.stream_a, c.stream_b, c.s_in_a_m, c.s_out_a_m, c.s_in_b_m, c.s_out_b_m)
        for z in footprint_zones(j, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, margin_m=_FOOTPRINT_MARGIN_M):
            add(z.stream_a, z.stream_b, z.front_a_m[0], z.front_a_m[1] - VEHICLE_LENGTH_M,
                z.front_b_m[0], z.front_b_m[1] - VEHICLE_LENGTH_M)
        for st in j.streams:
            out.setdefault(st.stream_id, [])
        for (a, b), (in_a, out_a, in_b, out_b) in hull.items():
            key = (j.junction_id, a, b)
            out[a].append((key, in_a, out_a, b))
            out[b].append((key, in_b, out_b, a))
    return out

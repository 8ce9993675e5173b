"""Hand-built scenes for tests: paths, streams, conflict areas, worlds, and a tiny stepper.

Nothing here needs SUMO. Typical use::

    a, b = crossing_paths()
    scenario = crossing_scenario(a, b)
    infos = [vehicle("a0", a, NORMAL, streams=stream_offsets(scenario, "a")), ...]
    world = make_world(infos, s_m=[20.0, 22.0], speed_mps=[4.0, 4.0])
    worlds = simulate(world, lambda w: controller.decide(w, hv_mask(w)), frames=100)

The stepper applies each frame's :class:`Commands` to the commanded vehicles (their s, d
re-projected from x, y, as the co-simulation loop does with SUMO's positions); every other
vehicle is scripted: it moves along its path at its current speed and offset.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from ncl_sumo.config import NORMAL, STEP_S, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, DriverType
from ncl_sumo.geometry import Path
from ncl_sumo.world import Commands, ConflictArea, Junction, Scenario, Stream, VehicleInfo, World

JUNCTION_ID = "J"


# --- paths -------------------------------------------------------------------------------
def straight_path(length_m: float = 100.0, start_xy: tuple[float, float] = (0.0, 0.0),
                  heading_rad: float = 0.0) -> Path:
    """A straight path of ``length_m`` from ``start_xy`` in direction ``heading_rad``."""
    x0, y0 = start_xy
    end = (x0 + length_m * np.cos(heading_rad), y0 + length_m * np.sin(heading_rad))
    return Path.from_polyline(np.array([start_xy, end]))


def curved_path(radius_m: float = 15.0, turn_rad: float = np.pi / 2, lead_in_m: float = 30.0,
                lead_out_m: float = 30.0, left: bool = True, arc_step_m: float = 0.5) -> Path:
    """Straight lead-in along +x from the origin, a circular arc, a straight lead-out."""
    sign = 1.0 if left else -1.0
    n_arc = max(2, int(np.ceil(radius_m * turn_rad / arc_step_m)))
    phi = np.linspace(0.0, turn_rad, n_arc + 1)
    arc = np.column_stack([lead_in_m + radius_m * np.sin(phi), sign * radius_m * (1.0 - np.cos(phi))])
    end_dir = np.array([np.cos(turn_rad), sign * np.sin(turn_rad)])
    pts = np.vstack([[0.0, 0.0], arc, arc[-1] + lead_out_m * end_dir])
    return Path.from_polyline(pts)


def crossing_paths(approach_m: float = 40.0, exit_m: float = 40.0) -> tuple[Path, Path]:
    """Two perpendicular straight paths crossing at the origin: a goes west→east, b south→north.

    On both, the crossing point is at s = ``approach_m``.
    """
    a = straight_path(approach_m + exit_m, (-approach_m, 0.0), 0.0)
    b = straight_path(approach_m + exit_m, (0.0, -approach_m), np.pi / 2)
    return a, b


# --- streams, conflicts, scenario ----------------------------------------------------------
def make_stream(name: str, path: Path, junction_in_s_m: float, junction_out_s_m: float,
                direction: str = "s") -> Stream:
    return Stream(f"{JUNCTION_ID}:{name}_in->{name}_out", JUNCTION_ID, f"{name}_in", f"{name}_out", (), direction,
                  path, junction_in_s_m, junction_out_s_m)


def conflict_area(area_id: int, a: Stream, b: Stream, kind: str = "crossing",
                  width_m: float = VEHICLE_WIDTH_M) -> ConflictArea:
    """The overlap of the two paths swept at ``width_m``, as stretches of s on each path."""
    swept = [LineString(st.path.xy_m).buffer(width_m / 2.0, cap_style="flat") for st in (a, b)]
    overlap = swept[0].intersection(swept[1])
    if overlap.is_empty:
        raise ValueError(f"streams {a.stream_id} and {b.stream_id} do not overlap")

    def stretch(path: Path) -> tuple[float, float]:
        # The cross-section segment at each station; those touching the overlap give the stretch.
        nx, ny = -np.sin(path.heading_rad), np.cos(path.heading_rad)
        h = width_m / 2.0
        segs = shapely.linestrings(np.stack([
            np.column_stack([path.xy_m[:, 0] - h * nx, path.xy_m[:, 1] - h * ny]),
            np.column_stack([path.xy_m[:, 0] + h * nx, path.xy_m[:, 1] + h * ny])], axis=1))
        s = path.s_m[shapely.intersects(segs, overlap)]
        return float(s.min()), float(s.max())

    (ia, oa), (ib, ob) = stretch(a.path), stretch(b.path)
    return ConflictArea(area_id, a.stream_id, b.stream_id, kind, ia, oa, ib, ob)


def make_scenario(streams: Sequence[Stream], conflicting_pairs: Sequence[tuple[int, int]] = ()) -> Scenario:
    """One junction with the given streams and a conflict area per listed pair (index pairs)."""
    conflicts = tuple(conflict_area(k, streams[i], streams[j]) for k, (i, j) in enumerate(conflicting_pairs))
    return Scenario("hand-built", (Junction(JUNCTION_ID, tuple(streams), conflicts),))


def crossing_scenario(a: Path, b: Path, half_junction_m: float = 3.2) -> Scenario:
    """Streams "a" and "b" on :func:`crossing_paths`, a junction box ±``half_junction_m``
    around the crossing, and their one crossing conflict area."""
    sa = make_stream("a", a, a.length_m / 2 - half_junction_m, a.length_m / 2 + half_junction_m)
    sb = make_stream("b", b, b.length_m / 2 - half_junction_m, b.length_m / 2 + half_junction_m)
    return make_scenario([sa, sb], [(0, 1)])


def stream_offsets(scenario: Scenario, name: str) -> tuple[tuple[str, float], ...]:
    """``VehicleInfo.streams`` for a vehicle whose path is exactly stream ``name``'s path."""
    return ((f"{JUNCTION_ID}:{name}_in->{name}_out", 0.0),)


# --- vehicles and worlds -------------------------------------------------------------------
def vehicle(veh_id: str, path: Path, driver: DriverType = NORMAL, streams: tuple[tuple[str, float], ...] = (),
            is_cav: bool = False, length_m: float = VEHICLE_LENGTH_M, width_m: float = VEHICLE_WIDTH_M) -> VehicleInfo:
    return VehicleInfo(veh_id, driver, is_cav, path, streams, 0.0, length_m, width_m)


def make_world(infos: Sequence[VehicleInfo], s_m: Sequence[float], speed_mps: Sequence[float],
               d_m: Sequence[float] | None = None, yaw_offset_rad: Sequence[float] | None = None,
               time_s: float = 0.0) -> World:
    """A World from Frenet states; yaw = path heading (+ offset), accelerations zero."""
    n = len(infos)
    s = np.asarray(s_m, dtype=float)
    d = np.zeros(n) if d_m is None else np.asarray(d_m, dtype=float)
    off = np.zeros(n) if yaw_offset_rad is None else np.asarray(yaw_offset_rad, dtype=float)
    xy = np.zeros((n, 2))
    yaw = np.zeros(n)
    for i, inf in enumerate(infos):
        p, h = inf.path.to_cartesian(s[i], d[i])
        xy[i], yaw[i] = p, h + off[i]
    return World(time_s, [inf.veh_id for inf in infos], list(infos), xy[:, 0], xy[:, 1], yaw,
                 np.asarray(speed_mps, dtype=float).copy(), np.zeros(n), s.copy(), d.copy())


def apply_commands(world: World, commands: Commands, dt_s: float = STEP_S, reproject: bool = True) -> World:
    """The world Δt later: commanded vehicles take their commanded state (s, d re-projected
    from x, y when ``reproject``); the others move along their path at constant speed."""
    x, y, yaw = world.x_m.copy(), world.y_m.copy(), world.yaw_rad.copy()
    v, acc, s, d = world.speed_mps.copy(), np.zeros(world.n), world.s_m + world.speed_mps * dt_s, world.d_m.copy()
    scripted = np.ones(world.n, dtype=bool)
    index = world.index()
    for m, vid in enumerate(commands.ids):
        i = index[vid]
        scripted[i] = False
        x[i], y[i], yaw[i] = commands.x_m[m], commands.y_m[m], commands.yaw_rad[m]
        v[i], acc[i] = commands.speed_mps[m], commands.accel_mps2[m]
        if reproject:
            s_i, d_i = world.info[i].path.to_frenet(np.array([x[i], y[i]]))
            s[i], d[i] = float(s_i), float(d_i)
        else:
            s[i], d[i] = commands.s_m[m], commands.d_m[m]
    for i in np.flatnonzero(scripted):
        p, h = world.info[i].path.to_cartesian(s[i], d[i])
        x[i], y[i], yaw[i] = p[0], p[1], h
    return World(world.time_s + dt_s, list(world.ids), list(world.info), x, y, yaw, v, acc, s, d)


def simulate(world: World, decide: Callable[[World], Commands], frames: int, dt_s: float = STEP_S) -> list[World]:
    """``frames`` steps of decide → apply; returns the worlds, initial one included."""
    worlds = [world]
    for _ in range(frames):
        world = apply_commands(world, decide(world), dt_s)
        worlds.append(world)
    return worlds


def events_of(decide: Callable[[World], Commands], log: dict[str, int]) -> Callable[[World], Commands]:
    """Wrap ``decide`` so that the events of every frame are added up in ``log``."""
    def wrapped(world: World) -> Commands:
        cmd = decide(world)
        for k, n in cmd.events.items():
            log[k] = log.get(k, 0) + n
        return cmd
    return wrapped


# --- geometry checks -------------------------------------------------------------------------
def footprint(world: World, i: int) -> Polygon:
    """Vehicle i's box: from its front bumper back by its length, ± half its width."""
    inf = world.info[i]
    c, s = np.cos(world.yaw_rad[i]), np.sin(world.yaw_rad[i])
    fx, fy, hw = world.x_m[i], world.y_m[i], inf.width_m / 2.0
    rx, ry = fx - inf.length_m * c, fy - inf.length_m * s
    return Polygon([(fx - hw * s, fy + hw * c), (fx + hw * s, fy - hw * c),
                    (rx + hw * s, ry - hw * c), (rx - hw * s, ry + hw * c)])


def footprint_distance(world: World, i: int, j: int) -> float:
    """Euclidean distance between the two boxes [m]; 0 when they touch or overlap."""
    return float(footprint(world, i).distance(footprint(world, j)))


def any_overlap(world: World) -> bool:
    boxes = [footprint(world, i) for i in range(world.n)]
    return any(boxes[i].intersects(boxes[j]) for i in range(world.n) for j in range(i + 1, world.n))

"""The co-simulation loop: observe → decide → actuate → step → record, every 0.1 s.

SUMO inserts vehicles and keeps the books (tripinfo, SSM, collisions, FCD); Python decides
every controlled vehicle's next state and places it with moveToXY. A vehicle is controlled
from its departure until its expected path is used up; then it is released and SUMO finishes
the trip normally, so tripinfo and the arrived count stay right.
"""
from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pandas as pd
import sumolib

from ncl_sumo.config import STEP_S, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, DriverType, RunConfig
from ncl_sumo.geometry import Path
from ncl_sumo.metrics.safety import blocking_spans, junction_spans_of
from ncl_sumo.metrics.stream import TrajectoryMetrics
from ncl_sumo.models.leaders import find_leaders
from ncl_sumo.scenario import _via_chain, lanes_path
from ncl_sumo.sumo_io import Snapshot, SumoSession
from ncl_sumo.world import Commands, Controller, Scenario, VehicleInfo, World

RELEASE_MARGIN_M = 0.05  # release a vehicle this close to its path's end


TRAJECTORY_COLUMNS = ["time_s", "veh_id", "vtype", "stream", "x_m", "y_m", "s_m", "d_m", "speed_mps", "accel_mps2",
                      "heading_rad", "level_k"]
FLUSH_FRAMES = 300  # frames (30 s) the recorder holds before it appends them to trajectories.csv


@dataclass
class Recorder:
    """Per-frame rows, kept as arrays.

    Without ``csv_path`` every frame stays in memory and :meth:`table` joins them at the end.
    With it, every ``flush_frames`` frames the rows held are appended to the CSV (the same
    text as writing the whole table at once) and handed, at full precision, to ``sink``; the
    recorder never holds more than ``flush_frames`` frames, so memory does not grow with the
    run's duration. :meth:`close` writes what is left (and the header of an empty table).
    """

    csv_path: FsPath | None = None
    flush_frames: int = FLUSH_FRAMES
    sink: object = None  # callable(DataFrame) receiving each flushed chunk
    chunks: list[dict[str, np.ndarray]] = field(default_factory=list)
    decision_ms: list[float] = field(default_factory=list)
    events: dict[str, int] = field(default_factory=dict)
    event_rows: list[tuple[float, str, int]] = field(default_factory=list)
    rows_written: int = 0
    _header_written: bool = False

    def frame(self, world: World, vtypes: list[str], streams: list[str], level_k: np.ndarray) -> None:
        if world.n == 0:
            return
        self.chunks.append({
            "time_s": np.full(world.n, round(world.time_s, 3)), "veh_id": np.array(world.ids), "vtype": np.array(vtypes),
            "stream": np.array(streams), "x_m": world.x_m.copy(), "y_m": world.y_m.copy(), "s_m": world.s_m.copy(),
            "d_m": world.d_m.copy(), "speed_mps": world.speed_mps.copy(), "accel_mps2": world.accel_mps2.copy(),
            "heading_rad": world.yaw_rad.copy(), "level_k": level_k.copy(),
        })
        if self.csv_path is not None and len(self.chunks) >= self.flush_frames:
            self.flush()

    def count(self, time_s: float, events: dict[str, int]) -> None:
        for k, v in events.items():
            if v:
                self.events[k] = self.events.get(k, 0) + v
                self.event_rows.append((time_s, k, v))

    def table(self) -> pd.DataFrame:
        """The frames held, as one table (all frames when not streaming)."""
        if not self.chunks:
            return pd.DataFrame(columns=TRAJECTORY_COLUMNS)
        return pd.DataFrame({k: np.concatenate([c[k] for c in self.chunks]) for k in self.chunks[0]})

    def flush(self) -> None:
        """Append the frames held to the CSV, pass them to the sink, and let them go."""
        if self.csv_path is None or not self.chunks:
            return
        df = self.table()
        self.chunks = []
        df.to_csv(self.csv_path, mode="a" if self._header_written else "w", header=not self._header_written,
                  index=False, float_format="%.4f")
        self._header_written = True
        self.rows_written += len(df)
        if self.sink is not None:
            self.sink(df)

    def close(self) -> None:
        if self.csv_path is None:
            return
        self.flush()
        if not self._header_written:
            pd.DataFrame(columns=TRAJECTORY_COLUMNS).to_csv(self.csv_path, index=False)
            self._header_written = True


def read_routes(route_file: FsPath) -> tuple[dict[str, tuple[str, ...]], dict[str, tuple[str, str, int]]]:
    """Routes {id: edges} and vehicles {id: (vType, route id, depart lane index)} of a route file."""
    root = ET.parse(route_file).getroot()
    routes = {r.get("id"): tuple(r.get("edges").split()) for r in root.iter("route")}
    vehicles = {v.get("id"): (v.get("type"), v.get("route"), int(v.get("departLane", "0")))
                for v in root.iter("vehicle")}
    return routes, vehicles


def route_lanes(net: sumolib.net.Net, edges: tuple[str, ...], first_lane: int) -> tuple[str, ...]:
    """The lanes (internal ones included) a vehicle without lane changes drives along ``edges``."""
    lane = net.getEdge(edges[0]).getLane(first_lane)
    lanes = [lane.getID()]
    for nxt in edges[1:]:
        conns = [c for c in lane.getOutgoing() if c.getToLane().getEdge().getID() == nxt]
        if not conns:  # the route needs another lane: take any lane of the edge that connects
            conns = [c for ln in lane.getEdge().getLanes() for c in ln.getOutgoing() if c.getToLane().getEdge().getID() == nxt]
        c = conns[0]
        lanes.extend(_via_chain(net, c))
        lane = c.getToLane()
        lanes.append(lane.getID())
    return tuple(lanes)


class VehicleRegistry:
    """Builds and caches each departing vehicle's :class:`VehicleInfo`."""

    def __init__(self, scenario: Scenario, net: sumolib.net.Net, route_file: FsPath, types: dict[str, DriverType]):
        self.scenario, self.net, self.types = scenario, net, types
        self.routes, self.vehicles = read_routes(route_file)
        self._paths: dict[tuple[str, int], tuple[Path, tuple[tuple[str, float], ...]]] = {}
        self.info: dict[str, VehicleInfo] = {}
        self._by_pair = {(st.from_lane, st.to_lane): st for j in scenario.junctions for st in j.streams}

    def _path(self, route_id: str, lane_index: int) -> tuple[Path, tuple[tuple[str, float], ...]]:
        key = (route_id, lane_index)
        if key not in self._paths:
            lanes = route_lanes(self.net, self.routes[route_id], lane_index)
            path = lanes_path(self.net, lanes)
            streams = []
            real = [(k, ln) for k, ln in enumerate(lanes) if not ln.startswith(":")]
            for (k1, a), (_, b) in zip(real, real[1:]):
                if (a, b) in self._by_pair:
                    streams.append((self._by_pair[(a, b)].stream_id, float(path.lane_start_s_m[k1])))
            self._paths[key] = (path, tuple(streams))
        return self._paths[key]

    def register(self, veh_id: str, time_s: float) -> VehicleInfo:
        vtype, route_id, lane_index = self.vehicles[veh_id]
        driver = self.types[vtype]
        path, streams = self._path(route_id, lane_index)
        info = VehicleInfo(veh_id, driver, vtype == "cav", path, streams, time_s, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M)
        self.info[veh_id] = info
        return info


@dataclass
class LoopResult:
    trajectories: pd.DataFrame | None  # None when streamed to ``trajectories_file``
    vehicles: pd.DataFrame
    decision_ms: np.ndarray
    events: dict[str, int]
    event_rows: list[tuple[float, str, int]]
    wall_time_s: float
    allocations: list[tuple[float, str, dict[str, int]]]
    trajectories_file: FsPath | None = None
    trajectory_metrics: TrajectoryMetrics | None = None  # fed chunk by chunk while streaming


def _stream_label(info: VehicleInfo, s_m: float, scenario: Scenario) -> str:
    cur = info.stream_at(s_m, scenario)
    if cur is not None:
        return cur[0]
    return info.streams[-1][0] if info.streams else ""


def run_loop(cfg: RunConfig, scenario: Scenario, net: sumolib.net.Net, run_dir: FsPath,
             cav_controller: Controller | None, hv_controller: Controller | None,
             progress=None, stream: bool = True, flush_frames: int = FLUSH_FRAMES) -> LoopResult:
    """Run SUMO for ``cfg.duration_s`` with the given controllers (None: SUMO drives that class).

    With ``stream`` (the default) the trajectories go to ``run_dir/trajectories.csv`` every
    ``flush_frames`` frames and into a :class:`TrajectoryMetrics` for the scenario's conflict
    areas and blocking spans (``LoopResult.trajectory_metrics``); ``LoopResult.trajectories``
    is then None. Without it the whole table is returned in memory.

    ``progress(done, total)`` is called after every step with the process's stderr on the
    terminal again (SUMO's own messages go to ``run_dir/sumo.log``).
    """
    types = {cfg.population.cav.name: cfg.population.cav, **{t.name: t for t in cfg.population.hv_types}}
    registry = VehicleRegistry(scenario, net, run_dir / "routes.rou.xml", types)
    acc = None
    done_since_flush: list[str] = []
    if stream:
        conflicts = [c for j in scenario.junctions for c in j.conflicts]
        acc = TrajectoryMetrics(conflicts, blocking_spans(conflicts, junction_spans_of(scenario)))

        def sink(df: pd.DataFrame) -> None:
            ids = pd.unique(df["veh_id"])
            acc.frames(df, _vehicle_table([registry.info[v] for v in ids]))
            if done_since_flush:
                acc.vehicles_done(done_since_flush, _vehicle_table([registry.info[v] for v in done_since_flush]))
                done_since_flush.clear()
        rec = Recorder(run_dir / "trajectories.csv", flush_frames, sink)
    else:
        rec = Recorder()
    state: dict[str, tuple[float, float]] = {}  # controlled vehicles: own (s, d) after the last command
    released: set[str] = set()
    level: dict[str, int] = {}
    departed_s: dict[str, float] = {}
    arrived_s: dict[str, float] = {}
    depart_front_s: dict[str, float] = {}
    last_seen: dict[str, tuple[float, float, float]] = {}  # (time, s, v) in the last recorded frame
    t0 = time.perf_counter()
    with SumoSession(["-c", str(run_dir / "run.sumocfg")], STEP_S, log_file=run_dir / "sumo.log") as sumo:
        for step in range(cfg.steps):
            snap = sumo.snapshot()
            for vid in snap.arrived:
                arrived_s[vid] = _arrival_time(last_seen.get(vid), registry.info[vid], snap.time_s)
                state.pop(vid, None)
                last_seen.pop(vid, None)
                done_since_flush.append(vid)
            new = snap.departed
            for vid in new:
                registry.register(vid, snap.time_s)
                departed_s[vid] = snap.time_s
            world = _world(snap, registry, state, released)
            for i, vid in enumerate(world.ids):
                if vid in new:
                    depart_front_s[vid] = float(world.s_m[i])
            controlled_cav = np.array([(info.is_cav and cav_controller is not None and vid not in released)
                                       for vid, info in zip(world.ids, world.info)], dtype=bool)
            controlled_hv = np.array([(not info.is_cav and hv_controller is not None and vid not in released)
                                      for vid, info in zip(world.ids, world.info)], dtype=bool)
            if new:
                sumo.take_control([v for v in new if (registry.info[v].is_cav and cav_controller is not None)
                                   or (not registry.info[v].is_cav and hv_controller is not None)])
            tic = time.perf_counter()
            parts = []
            if cav_controller is not None and controlled_cav.any():
                parts.append(cav_controller.decide(world, controlled_cav))
            if hv_controller is not None and controlled_hv.any():
                parts.append(hv_controller.decide(world, controlled_hv))
            cmd = Commands.concat(parts)
            if world.n:
                rec.decision_ms.append((time.perf_counter() - tic) * 1e3)
            rec.count(snap.time_s, cmd.events)
            for vid, k in zip(cmd.ids, cmd.level_k):
                level[vid] = int(k)
            rec.frame(world, [info.driver.name for info in world.info],
                      [_stream_label(info, s, scenario) for info, s in zip(world.info, world.s_m)],
                      np.array([level.get(v, -1) for v in world.ids], dtype=int))
            for i, vid in enumerate(world.ids):
                last_seen[vid] = (world.time_s, float(world.s_m[i]), float(world.speed_mps[i]))
            _actuate(sumo, cmd, registry, state, released)
            sumo.step()
            if progress is not None:
                with sumo.terminal():
                    progress(step + 1, cfg.steps)
        # vehicles arriving in the very last step
        end = sumo.snapshot()
        for vid in end.arrived:
            arrived_s[vid] = _arrival_time(last_seen.get(vid), registry.info[vid], end.time_s)
    rec.close()
    wall = time.perf_counter() - t0
    rows = []
    for vid, info in registry.info.items():
        for stream_id, offset in (info.streams or (("", 0.0),)):
            rows.append({
                "veh_id": vid, "vtype": info.driver.name, "is_cav": info.is_cav, "stream": stream_id, "s_offset_m": offset,
                "length_m": info.length_m, "width_m": info.width_m,
                # distance driven in the study area: the route's length in SUMO's lane lengths (what
                # SUMO's timeLoss counts; the path rounds SUMO's corners and is ~0.2 m shorter on
                # a turn) minus where the front bumper was inserted
                "path_length_m": info.path.sumo_length_m - depart_front_s.get(vid, 0.0),
                "vstar_mps": info.driver.vstar_mps, "depart_s": departed_s.get(vid, np.nan),
                "arrived_s": arrived_s.get(vid, np.nan),
            })
    allocations = list(getattr(cav_controller, "allocation_log", []) or [])
    if stream:
        return LoopResult(None, pd.DataFrame(rows), np.array(rec.decision_ms), rec.events, rec.event_rows, wall,
                          allocations, rec.csv_path, acc)
    return LoopResult(rec.table(), pd.DataFrame(rows), np.array(rec.decision_ms), rec.events, rec.event_rows, wall, allocations)


def _vehicle_table(infos: list[VehicleInfo]) -> pd.DataFrame:
    """What the trajectory metrics need of these vehicles: one row per (vehicle, stream)."""
    return pd.DataFrame([{"veh_id": info.veh_id, "stream": stream_id, "s_offset_m": offset, "length_m": info.length_m,
                          "width_m": info.width_m}
                         for info in infos for stream_id, offset in (info.streams or (("", 0.0),))],
                        columns=["veh_id", "stream", "s_offset_m", "length_m", "width_m"])


def _arrival_time(last: tuple[float, float, float] | None, info: VehicleInfo, stamp_s: float) -> float:
    """When the front bumper reached the path's end, interpolated inside the last step.

    SUMO stamps the arrival with the step it happened in, but its ``timeLoss`` counts only
    the part of that step actually driven; interpolating keeps our delay on the same footing.
    """
    if last is None:
        return stamp_s
    t, s, v = last
    return float(min(stamp_s, t + max(info.path.length_m - s, 0.0) / max(v, 1e-3)))


def _world(snap: Snapshot, registry: VehicleRegistry, state: dict[str, tuple[float, float]], released: set[str]) -> World:
    n = len(snap.ids)
    infos = [registry.info[v] for v in snap.ids]
    s = np.empty(n)
    d = np.zeros(n)
    for i, (vid, info) in enumerate(zip(snap.ids, infos)):
        if vid in state and vid not in released:
            s[i], d[i] = state[vid]
        else:
            s_lane = info.path.s_from_lane(snap.lane_ids[i], snap.lane_pos_m[i])
            if np.isnan(s_lane):  # off the expected path's lanes (rare): project the position
                sp, dp = info.path.to_frenet(np.array([snap.x_m[i], snap.y_m[i]]))
                s_lane, d[i] = float(sp), float(dp)
            s[i] = s_lane
    lengths = np.array([info.length_m for info in infos])
    leader, gap = find_leaders([info.path for info in infos], s, snap.lane_ids, snap.lane_pos_m, lengths)
    return World(snap.time_s, snap.ids, infos, snap.x_m, snap.y_m, snap.yaw_rad, snap.speed_mps, snap.accel_mps2,
                 s, d, snap.lane_ids, leader, gap)


def _actuate(sumo: SumoSession, cmd: Commands, registry: VehicleRegistry, state: dict[str, tuple[float, float]],
             released: set[str]) -> None:
    if not cmd.ids:
        return
    done = np.array([cmd.s_m[k] >= registry.info[v].path.length_m - RELEASE_MARGIN_M for k, v in enumerate(cmd.ids)])
    go = np.flatnonzero(~done)
    sumo.move([cmd.ids[k] for k in go], cmd.x_m[go], cmd.y_m[go], cmd.yaw_rad[go], cmd.speed_mps[go])
    for k in go:
        state[cmd.ids[k]] = (float(cmd.s_m[k]), float(cmd.d_m[k]))
    fin = np.flatnonzero(done)
    if fin.size:
        sumo.release([cmd.ids[k] for k in fin], cmd.speed_mps[fin])
        for k in fin:
            released.add(cmd.ids[k])
            state.pop(cmd.ids[k], None)

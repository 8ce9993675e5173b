"""The co-simulation loop: observe → decide → actuate → step → record, every 0.1 s.

SUMO inserts vehicles and keeps the books (tripinfo, SSM, collisions, FCD); Python decides
every controlled vehicle's next state and places it with moveToXY. A vehicle is controlled
from its departure until its expected path is used up; then it is released and SUMO finishes
the trip normally, so tripinfo and the arrived count stay right.
"""
from __future__ import annotations

import gc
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
from ncl_sumo.world import Commands, Controller, Kinematics, Scenario, VehicleInfo, World, per_vehicle_fields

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
    keep_frames: bool = True  # False: count events and decision times only, keep no trajectories
    level_k: dict[str, int] = field(default_factory=dict)  # each CAV's last commanded level
    _header_written: bool = False

    def frame(self, world: World, vtypes: list[str], streams: list[str], level_k: np.ndarray) -> None:
        if world.n == 0 or not self.keep_frames:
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

    def levels(self, cmd: Commands) -> None:
        for vid, k in zip(cmd.ids, cmd.level_k):
            self.level_k[vid] = int(k)

    def level_of(self, ids: list[str]) -> np.ndarray:
        """(n,) each vehicle's last commanded level, -1 if none."""
        return np.array([self.level_k.get(v, -1) for v in ids], dtype=int)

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
    """Which vehicles the loop knows: each departed vehicle's :class:`VehicleInfo` (built once per
    route), when it departed and arrived, where its front was inserted, and whether it is still
    controlled or was released to SUMO at its path's end.

    ``commanded`` holds each controlled vehicle's own (s, d) after its last command: SUMO's lane
    position of a vehicle placed by moveToXY is SUMO's projection, not the controller's state.
    """

    def __init__(self, scenario: Scenario, net: sumolib.net.Net, route_file: FsPath, types: dict[str, DriverType]):
        self.scenario, self.net, self.types = scenario, net, types
        self.routes, self.vehicles = read_routes(route_file)
        self._paths: dict[tuple[str, int], tuple[Path, tuple[tuple[str, float], ...]]] = {}
        self.info: dict[str, VehicleInfo] = {}
        self._by_pair = {(st.from_lane, st.to_lane): st for j in scenario.junctions for st in j.streams}
        self.departed_s: dict[str, float] = {}
        self.arrived_s: dict[str, float] = {}
        self.depart_front_s: dict[str, float] = {}
        self.released: set[str] = set()
        self.commanded: dict[str, tuple[float, float]] = {}
        self.last_seen: dict[str, tuple[float, float, float]] = {}  # (time, s, v) in the last recorded frame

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

    def depart(self, veh_id: str, time_s: float) -> None:
        self.register(veh_id, time_s)
        self.departed_s[veh_id] = time_s

    def arrive(self, veh_id: str, stamp_s: float) -> None:
        self.arrived_s[veh_id] = _arrival_time(self.last_seen.get(veh_id), self.info[veh_id], stamp_s)
        self.commanded.pop(veh_id, None)
        self.last_seen.pop(veh_id, None)

    def seen(self, world: World) -> None:
        """Remember each vehicle's last recorded (time, s, v), to interpolate its arrival."""
        for i, vid in enumerate(world.ids):
            self.last_seen[vid] = (world.time_s, float(world.s_m[i]), float(world.speed_mps[i]))

    def placed(self, veh_id: str, s_m: float, d_m: float) -> None:
        self.commanded[veh_id] = (s_m, d_m)

    def release(self, veh_id: str) -> None:
        self.released.add(veh_id)
        self.commanded.pop(veh_id, None)

    def controlled(self, world: World, is_cav: bool) -> np.ndarray:
        """(n,) mask: the vehicles of this class that the loop (not SUMO) still drives."""
        return np.array([info.is_cav == is_cav and vid not in self.released for vid, info in zip(world.ids, world.info)],
                        dtype=bool)

    def vehicle_rows(self) -> list[dict]:
        """One row per vehicle and stream, for vehicles.csv."""
        rows = []
        for vid, info in self.info.items():
            for stream_id, offset in (info.streams or (("", 0.0),)):
                rows.append({
                    "veh_id": vid, "vtype": info.driver.name, "is_cav": info.is_cav, "stream": stream_id,
                    "s_offset_m": offset, "length_m": info.length_m, "width_m": info.width_m,
                    # distance driven in the study area: the route's length in SUMO's lane lengths (what
                    # SUMO's timeLoss counts; the path rounds SUMO's corners and is ~0.2 m shorter on
                    # a turn) minus where the front bumper was inserted
                    "path_length_m": info.path.sumo_length_m - self.depart_front_s.get(vid, 0.0),
                    "vstar_mps": info.driver.vstar_mps, "depart_s": self.departed_s.get(vid, np.nan),
                    "arrived_s": self.arrived_s.get(vid, np.nan),
                })
        return rows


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


class _MetricsSink:
    """Feeds each flushed chunk of trajectories, and the vehicles that arrived since the last
    chunk, to a :class:`TrajectoryMetrics`, so metrics need not read the whole table back."""

    def __init__(self, scenario: Scenario, registry: VehicleRegistry):
        conflicts = [c for j in scenario.junctions for c in j.conflicts]
        self.metrics = TrajectoryMetrics(conflicts, blocking_spans(conflicts, junction_spans_of(scenario)))
        self.registry = registry
        self.done_since_flush: list[str] = []

    def __call__(self, df: pd.DataFrame) -> None:
        info = self.registry.info
        self.metrics.frames(df, _vehicle_table([info[v] for v in pd.unique(df["veh_id"])]))
        if self.done_since_flush:
            self.metrics.vehicles_done(self.done_since_flush, _vehicle_table([info[v] for v in self.done_since_flush]))
            self.done_since_flush.clear()


class Simulation:
    """The co-simulation, one frame at a time, in its phases.

    A frame is ``world = observe()`` (SUMO's snapshot, arrivals and departures booked, the
    World built), ``cmd = decide(world)`` (the CAV and HV controllers over their vehicles,
    timed) and ``apply(world, cmd)`` (record, actuate, step SUMO); :meth:`step_frame` does all
    three. :meth:`reset` starts SUMO on ``run_dir/run.sumocfg`` with a fresh registry and
    recorder (again after :meth:`close`, e.g. for a learning environment's episodes);
    :meth:`close` books the last step's arrivals, stops SUMO and closes the recorder;
    :meth:`result` is the run's :class:`LoopResult`. A controller of None leaves that vehicle
    class to SUMO.

    ``stream`` sends the trajectories to ``run_dir/trajectories.csv`` every ``flush_frames``
    frames and into a :class:`TrajectoryMetrics`; ``record=False`` keeps no trajectories at
    all (the events and decision times are still counted).
    """

    def __init__(self, scenario: Scenario, net: sumolib.net.Net, run_dir: FsPath, types: dict[str, DriverType],
                 cav_controller: Controller | None, hv_controller: Controller | None,
                 stream: bool = True, flush_frames: int = FLUSH_FRAMES, record: bool = True):
        self.scenario, self.net, self.run_dir, self.types = scenario, net, FsPath(run_dir), types
        self.cav_controller, self.hv_controller = cav_controller, hv_controller
        self.stream, self.flush_frames, self.keep_frames = stream, flush_frames, record
        self.sumo: SumoSession | None = None
        self.registry: VehicleRegistry | None = None
        self.recorder = Recorder()
        self.sink: _MetricsSink | None = None
        self._new: list[str] = []  # departed in the frame last observed
        self._t0 = self._wall_s = 0.0

    # --- episode ------------------------------------------------------------------------
    def reset(self) -> None:
        """Start SUMO (closing a running session first) with fresh books."""
        if self.sumo is not None:
            self.close()
        self.registry = VehicleRegistry(self.scenario, self.net, self.run_dir / "routes.rou.xml", self.types)
        if self.stream and self.keep_frames:
            self.sink = _MetricsSink(self.scenario, self.registry)
            self.recorder = Recorder(self.run_dir / "trajectories.csv", self.flush_frames, self.sink)
        else:
            self.sink = None
            self.recorder = Recorder(keep_frames=self.keep_frames)
        self._t0 = time.perf_counter()
        self.sumo = SumoSession(["-c", str(self.run_dir / "run.sumocfg")], STEP_S, log_file=self.run_dir / "sumo.log")
        # The modules, net and scenario (~90k objects) live for the whole episode: frozen, the
        # garbage collector's full passes skip them. Each pass had cost ~50 ms, the slowest
        # frames of a run (NCL, 500 veh/h); unfrozen again at close.
        gc.collect()
        gc.freeze()

    def close(self) -> None:
        """Book the vehicles arriving in the very last step, stop SUMO, close the recorder."""
        if self.sumo is None:
            return
        try:
            for vid in self.sumo.snapshot().arrived:  # booked only: the metrics sink reduces them at close
                self.registry.arrive(vid, self.sumo.time_s)
        finally:
            self.sumo.close()
            self.sumo = None
            gc.unfreeze()
        self.recorder.close()
        self._wall_s = time.perf_counter() - self._t0

    # --- the phases of a frame ----------------------------------------------------------
    def observe(self) -> World:
        """SUMO's state now as a World; books arrivals and departures, takes control of new vehicles."""
        reg = self.registry
        snap = self.sumo.snapshot()
        self._arrivals(snap)
        self._new = snap.departed
        for vid in self._new:
            reg.depart(vid, snap.time_s)
        world = _world(snap, reg)
        new = set(self._new)
        for i, vid in enumerate(world.ids):
            if vid in new:
                reg.depart_front_s[vid] = float(world.s_m[i])
        if self._new:
            self.sumo.take_control([v for v in self._new if self._controller_of(reg.info[v]) is not None])
        return world

    def decide(self, world: World) -> Commands:
        """The controllers' commands for the vehicles each drives; the decision time is recorded."""
        tic = time.perf_counter()
        parts = []
        for is_cav, ctrl in ((True, self.cav_controller), (False, self.hv_controller)):
            if ctrl is None:
                continue
            mask = self.registry.controlled(world, is_cav)
            if mask.any():
                parts.append(ctrl.decide(world, mask))
        cmd = Commands.concat(parts)
        if world.n:
            self.recorder.decision_ms.append((time.perf_counter() - tic) * 1e3)
        return cmd

    def apply(self, world: World, cmd: Commands) -> None:
        """Record the frame, place the commanded vehicles, and advance SUMO by one step."""
        rec = self.recorder
        rec.count(world.time_s, cmd.events)
        rec.levels(cmd)
        rec.frame(world, [info.driver.name for info in world.info],
                  [_stream_label(info, s, self.scenario) for info, s in zip(world.info, world.s_m)],
                  rec.level_of(world.ids))
        self.registry.seen(world)
        _actuate(self.sumo, cmd, self.registry)
        self.sumo.step()

    def step_frame(self) -> World:
        """One whole frame; returns the World it decided on."""
        world = self.observe()
        self.apply(world, self.decide(world))
        return world

    # --- helpers ------------------------------------------------------------------------
    def _controller_of(self, info: VehicleInfo) -> Controller | None:
        return self.cav_controller if info.is_cav else self.hv_controller

    def _arrivals(self, snap: Snapshot) -> None:
        for vid in snap.arrived:
            self.registry.arrive(vid, snap.time_s)
            if self.sink is not None:
                self.sink.done_since_flush.append(vid)

    def result(self) -> LoopResult:
        """What the run produced (after :meth:`close`)."""
        rec, reg = self.recorder, self.registry
        vehicles = pd.DataFrame(reg.vehicle_rows())
        allocations = list(getattr(self.cav_controller, "allocation_log", []) or [])
        decision_ms = np.array(rec.decision_ms)
        if self.sink is not None:
            return LoopResult(None, vehicles, decision_ms, rec.events, rec.event_rows, self._wall_s, allocations,
                              rec.csv_path, self.sink.metrics)
        return LoopResult(rec.table(), vehicles, decision_ms, rec.events, rec.event_rows, self._wall_s, allocations)


def driver_types(cfg: RunConfig) -> dict[str, DriverType]:
    """The run's driver types by vType name."""
    return {cfg.population.cav.name: cfg.population.cav, **{t.name: t for t in cfg.population.hv_types}}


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
    sim = Simulation(scenario, net, run_dir, driver_types(cfg), cav_controller, hv_controller, stream, flush_frames)
    sim.reset()
    try:
        for step in range(cfg.steps):
            sim.step_frame()
            if progress is not None:
                with sim.sumo.terminal():
                    progress(step + 1, cfg.steps)
    except BaseException:
        if sim.sumo is not None:
            sim.sumo.close()  # as the SumoSession context did: SUMO stopped, stderr back
        raise
    sim.close()
    return sim.result()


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


def _world(snap: Snapshot, registry: VehicleRegistry) -> World:
    """The World of a snapshot: SUMO's kinematics, each vehicle's (s, d) (its own commanded one
    while controlled, else from SUMO's lane position) and its same-lane leader."""
    n = len(snap.ids)
    infos = [registry.info[v] for v in snap.ids]
    s = np.empty(n)
    d = np.zeros(n)
    for i, (vid, info) in enumerate(zip(snap.ids, infos)):
        if vid in registry.commanded and vid not in registry.released:
            s[i], d[i] = registry.commanded[vid]
        else:
            s_lane = info.path.s_from_lane(snap.lane_ids[i], snap.lane_pos_m[i])
            if np.isnan(s_lane):  # off the expected path's lanes (rare): project the position
                sp, dp = info.path.to_frenet(np.array([snap.x_m[i], snap.y_m[i]]))
                s_lane, d[i] = float(sp), float(dp)
            s[i] = s_lane
    lengths = np.array([info.length_m for info in infos])
    leader, gap = find_leaders([info.path for info in infos], s, snap.lane_ids, snap.lane_pos_m, lengths)
    kinematics = {name: getattr(snap, name) for name in per_vehicle_fields(Kinematics)}
    return World(time_s=snap.time_s, info=infos, **kinematics, s_m=s, d_m=d, lane_ids=snap.lane_ids, leader_idx=leader,
                 leader_gap_m=gap)


def _actuate(sumo: SumoSession, cmd: Commands, registry: VehicleRegistry) -> None:
    """moveToXY for the commanded vehicles; those at their path's end are released to SUMO."""
    if not cmd.ids:
        return
    done = np.array([cmd.s_m[k] >= registry.info[v].path.length_m - RELEASE_MARGIN_M for k, v in enumerate(cmd.ids)])
    go = np.flatnonzero(~done)
    sumo.move([cmd.ids[k] for k in go], cmd.x_m[go], cmd.y_m[go], cmd.yaw_rad[go], cmd.speed_mps[go])
    for k in go:
        registry.placed(cmd.ids[k], float(cmd.s_m[k]), float(cmd.d_m[k]))
    fin = np.flatnonzero(done)
    if fin.size:
        sumo.release([cmd.ids[k] for k in fin], cmd.speed_mps[fin])
        for k in fin:
            registry.release(cmd.ids[k])

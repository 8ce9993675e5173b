"""The data the co-simulation loop hands to controllers, and what they hand back.

Scenario types (junctions, streams, conflict areas) are built from a SUMO net by
:mod:`ncl_sumo.scenario`; per-frame state is a :class:`World` of numpy arrays; a controller
returns :class:`Commands` (each controlled vehicle's state one step later). Nothing here
touches SUMO.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import cached_property
from typing import Protocol

import numpy as np

from ncl_sumo.config import DriverType
from ncl_sumo.geometry import Path


@dataclass(frozen=True, eq=False)
class Stream:
    """One SUMO connection through an unsignalized junction (SPEC §1).

    Attributes:
        stream_id: ``"<junction>:<from lane>-><to lane>"``.
        junction_id: SUMO node id.
        from_lane, to_lane: SUMO lane ids; ``via_lanes`` the internal lanes in between.
        direction: SUMO's link direction: ``s`` straight, ``l``/``L`` left, ``r``/``R`` right, ``t`` turn.
        path: incoming lane + internal lanes + outgoing lane as one polyline.
        junction_in_s_m / junction_out_s_m: arc length where the path enters / leaves the
            junction (stop line / start of the outgoing lane) [m].
    """

    stream_id: str
    junction_id: str
    from_lane: str
    to_lane: str
    via_lanes: tuple[str, ...]
    direction: str
    path: Path
    junction_in_s_m: float
    junction_out_s_m: float

    @property
    def is_turn(self) -> bool:
        return self.direction not in ("s",)


@dataclass(frozen=True)
class ConflictArea:
    """Where two streams' paths, swept at vehicle width, overlap inside a junction.

    ``s_in_a..s_out_a`` is the stretch of stream a's path whose swept footprint touches the
    overlap (likewise b). ``kind`` is ``crossing`` or ``merge`` (same outgoing lane).
    ``touching`` False: the two bodies only come within the HVs' contact margin there, never
    touch (:func:`ncl_sumo.scenario.conflict_areas`); such an area orders the vehicles but is no
    conflict for PET.
    """

    area_id: int
    stream_a: str
    stream_b: str
    kind: str
    s_in_a_m: float
    s_out_a_m: float
    s_in_b_m: float
    s_out_b_m: float
    touching: bool = True

    def interval(self, stream_id: str) -> tuple[float, float]:
        """(s_in, s_out) on the given stream's path [m]."""
        if stream_id == self.stream_a:
            return self.s_in_a_m, self.s_out_a_m
        if stream_id == self.stream_b:
            return self.s_in_b_m, self.s_out_b_m
        raise KeyError(stream_id)

    def other(self, stream_id: str) -> str:
        return self.stream_b if stream_id == self.stream_a else self.stream_a


@dataclass(frozen=True, eq=False)
class Junction:
    junction_id: str
    streams: tuple[Stream, ...]
    conflicts: tuple[ConflictArea, ...]

    def stream(self, stream_id: str) -> Stream:
        for st in self.streams:
            if st.stream_id == stream_id:
                return st
        raise KeyError(stream_id)

    def conflicts_of(self, stream_id: str) -> tuple[ConflictArea, ...]:
        return tuple(c for c in self.conflicts if stream_id in (c.stream_a, c.stream_b))

    def diverging(self, a: str, b: str) -> bool:
        """Two streams out of one incoming lane (they queue together, no conflict)."""
        return self.stream(a).from_lane == self.stream(b).from_lane


@dataclass(frozen=True, eq=False)
class Scenario:
    net_file: str
    junctions: tuple[Junction, ...]

    @cached_property
    def _streams_by_id(self) -> dict[str, Stream]:
        return {st.stream_id: st for j in self.junctions for st in j.streams}

    @cached_property
    def _junctions_by_id(self) -> dict[str, Junction]:
        return {j.junction_id: j for j in self.junctions}

    def stream(self, stream_id: str) -> Stream:
        """Look-up by id; called per vehicle and frame, hence the index."""
        return self._streams_by_id[stream_id]

    def junction(self, junction_id: str) -> Junction:
        return self._junctions_by_id[junction_id]


@dataclass(frozen=True, eq=False)
class VehicleInfo:
    """What does not change during a vehicle's trip.

    ``streams`` lists each junction stream on the vehicle's path with the arc length on the
    vehicle's path where that stream's path starts (``s_vehicle = s_stream + offset``).
    """

    veh_id: str
    driver: DriverType
    is_cav: bool
    path: Path
    streams: tuple[tuple[str, float], ...]
    depart_time_s: float
    length_m: float
    width_m: float

    def stream_at(self, s_m: float, scenario: Scenario) -> tuple[str, float] | None:
        """The first stream whose junction the vehicle has not yet left, with its offset."""
        for stream_id, offset in self.streams:
            if s_m - self.length_m < scenario.stream(stream_id).junction_out_s_m + offset:
                return stream_id, offset
        return None


# --- per-vehicle state: declared once ----------------------------------------------------------
# What SUMO reports (:class:`Kinematics`), what controllers see (:class:`World`) and what they
# command (:class:`Commands`) are the same per-vehicle arrays; they are declared here once and
# inherited, and code that handles them generically (``Commands.concat``) asks
# :func:`per_vehicle_fields` rather than naming them.
PER_VEHICLE = "per_vehicle"  # dataclass field metadata key: the field holds one entry per vehicle


def _per_vehicle():
    return field(metadata={PER_VEHICLE: True})


def per_vehicle_fields(cls_or_obj) -> tuple[str, ...]:
    """Names of the per-vehicle fields (lists or arrays of shape (n,)), in declaration order."""
    return tuple(f.name for f in fields(cls_or_obj) if f.metadata.get(PER_VEHICLE))


@dataclass
class Kinematics:
    """Each vehicle's pose and motion, as SUMO reports them; arrays of shape (n,).

    Positions are front-bumper centres [m]; ``yaw_rad`` math radians (counter-clockwise from +x).
    """

    ids: list[str] = _per_vehicle()
    x_m: np.ndarray = _per_vehicle()
    y_m: np.ndarray = _per_vehicle()
    yaw_rad: np.ndarray = _per_vehicle()
    speed_mps: np.ndarray = _per_vehicle()
    accel_mps2: np.ndarray = _per_vehicle()

    @property
    def n(self) -> int:
        return len(self.ids)

    def index(self) -> dict[str, int]:
        return {v: i for i, v in enumerate(self.ids)}


@dataclass
class VehicleState(Kinematics):
    """:class:`Kinematics` plus the Frenet coordinates along each vehicle's own path [m]."""

    s_m: np.ndarray = _per_vehicle()
    d_m: np.ndarray = _per_vehicle()


@dataclass
class _FrameHead:
    """The leading fields of a :class:`World`. A base listed after :class:`VehicleState` so that
    dataclass field order (bases in reverse MRO, a field declared twice keeps its first place)
    stays ``World(time_s, ids, info, x_m, ..., d_m, lane_ids, ...)`` for positional callers."""

    time_s: float
    ids: list[str] = _per_vehicle()
    info: list[VehicleInfo] = _per_vehicle()


@dataclass
class World(VehicleState, _FrameHead):
    """All vehicles in the simulation at one frame: ``time_s`` [s], their :class:`VehicleInfo`
    and :class:`VehicleState`; arrays have shape (n,).

    ``s_m``/``d_m`` are Frenet coordinates along each vehicle's own path. Fields in positional
    order: ``time_s, ids, info, x_m, y_m, yaw_rad, speed_mps, accel_mps2, s_m, d_m, lane_ids,
    leader_idx, leader_gap_m``.
    """

    # SUMO's lane under each vehicle and the position on it [m]; with them the loop finds
    # each vehicle's same-lane leader: index into ``ids`` (-1: none) and the bumper-to-bumper gap.
    lane_ids: list[str] = field(default_factory=list, metadata={PER_VEHICLE: True})
    leader_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int), metadata={PER_VEHICLE: True})
    leader_gap_m: np.ndarray = field(default_factory=lambda: np.zeros(0), metadata={PER_VEHICLE: True})


@dataclass
class Commands(VehicleState):
    """Each controlled vehicle's :class:`VehicleState` one step (Δt) later; arrays of shape (m,).

    ``level_k`` is the CAV's level in the chosen allocation (-1 where it does not apply).
    ``events`` collects counted model events (``fallback``, ``nash_not_converged``, ...).
    Positional order: ``ids, x_m, y_m, yaw_rad, speed_mps, accel_mps2, s_m, d_m, level_k, events``.
    """

    level_k: np.ndarray = _per_vehicle()
    events: dict[str, int] = field(default_factory=dict)

    @staticmethod
    def empty() -> "Commands":
        arrays = {name: np.zeros(0) for name in per_vehicle_fields(Commands)}
        return Commands(**{**arrays, "ids": [], "level_k": np.zeros(0, dtype=int)})

    @staticmethod
    def concat(parts: list["Commands"]) -> "Commands":
        parts = [p for p in parts if p.ids]
        if not parts:
            return Commands.empty()
        events: dict[str, int] = {}
        for p in parts:
            for k, v in p.events.items():
                events[k] = events.get(k, 0) + v
        joined = {name: _join([getattr(p, name) for p in parts]) for name in per_vehicle_fields(Commands)}
        return Commands(**joined, events=events)


def _join(values: list) -> list | np.ndarray:
    """Per-vehicle values of several parts, end to end (lists stay lists)."""
    if isinstance(values[0], list):
        return [v for part in values for v in part]
    return np.concatenate(values)


class Controller(Protocol):
    """Decides, every frame, the next state of the vehicles it controls. How to write one and run
    it (``--method path/to/file.py:ClassName``): :mod:`ncl_sumo.controllers.loader`."""

    def decide(self, world: World, mask: np.ndarray) -> Commands:
        """``mask`` (n,) marks the vehicles of ``world`` this controller must command."""
        ...

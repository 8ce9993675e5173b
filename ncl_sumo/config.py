"""Typed configuration: driver types (paper Tables 1 and 3), vehicle geometry, run options.

Everything here is a frozen dataclass checked once in ``__post_init__``; a bad value raises
:class:`ncl_sumo.errors.UserError` with a message that says how to fix it.
"""
from __future__ import annotations

import enum
import json
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from ncl_sumo.errors import UserError

VEHICLE_LENGTH_M = 4.5
VEHICLE_WIDTH_M = 1.8
STEP_S = 0.1


class Method(str, enum.Enum):
    NCL = "ncl"
    CL = "cl"
    FCFS = "fcfs"
    BATCH = "batch"
    SUMO = "sumo"
    FOLLOWER = "follower"  # loop scaffold: target speed + safe gap, not a model of the paper


@dataclass(frozen=True)
class DriverType:
    """One driver population: speeds from Table 1, reward weights θ from Table 3.

    Attributes:
        name: type name, also the SUMO vType id suffix.
        v0_mps: initial (departure) speed [m/s] = cluster mean speed.
        vstar_mps: target speed [m/s] = cluster max speed; speeds are clamped to [0, v*].
        theta: reward weights (efficiency, comfort, safety), all ≥ 0.
        color: RGB used in SUMO and in figures.
    """

    name: str
    v0_mps: float
    vstar_mps: float
    theta: tuple[float, float, float]
    color: tuple[int, int, int]

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise UserError(f"driver type name {self.name!r} must be a plain identifier (letters, digits, _)")
        if not (0.0 <= self.v0_mps <= self.vstar_mps and self.vstar_mps > 0.0):
            raise UserError(f"driver type {self.name}: need 0 <= v0 <= v* and v* > 0, got v0={self.v0_mps}, v*={self.vstar_mps}")
        if len(self.theta) != 3 or any(t < 0 for t in self.theta):
            raise UserError(f"driver type {self.name}: theta must be three non-negative weights, got {self.theta}")


# Paper Table 1 (cluster centres of the XXJH data) and Table 3 (IRL weights).
AGGRESSIVE = DriverType("aggressive", 6.29, 6.98, (8.33, 1.56, 3.69), (220, 40, 40))
NORMAL = DriverType("normal", 3.31, 4.42, (8.20, 1.72, 5.70), (240, 200, 30))
CONSERVATIVE = DriverType("conservative", 1.34, 1.60, (7.79, 2.10, 8.44), (60, 120, 230))
# §IV-C: the CAV shares the normal HV's speeds and weights, to control variables.
CAV = DriverType("cav", 3.31, 4.42, (8.20, 1.72, 5.70), (40, 190, 60))

DEFAULT_HV_TYPES: tuple[DriverType, ...] = (AGGRESSIVE, NORMAL, CONSERVATIVE)


@dataclass(frozen=True)
class DriverPopulation:
    """The HV types a simulation can draw from, plus the CAV type."""

    hv_types: tuple[DriverType, ...] = DEFAULT_HV_TYPES
    cav: DriverType = CAV

    def hv(self, name: str) -> DriverType:
        for t in self.hv_types:
            if t.name == name:
                return t
        raise UserError(f"unknown HV type {name!r}; known: {', '.join(t.name for t in self.hv_types)}")

    @staticmethod
    def load(path: FsPath) -> "DriverPopulation":
        """Read a driver-types JSON file (as written by ``ncl_sumo calibrate``)."""
        try:
            data = json.loads(FsPath(path).read_text())
            types = tuple(
                DriverType(t["name"], float(t["v0_mps"]), float(t["vstar_mps"]),
                           tuple(float(x) for x in t["theta"]), tuple(int(c) for c in t.get("color", (200, 200, 200))))
                for t in data["hv_types"]
            )
        except FileNotFoundError:
            raise UserError(f"--drivers: no such file {path}") from None
        except (ValueError, KeyError, TypeError) as exc:
            raise UserError(f"--drivers: {path} is not a driver-types file ({exc}); write one with 'python -m ncl_sumo calibrate'") from None
        if not types:
            raise UserError(f"--drivers: {path} lists no HV types")
        return DriverPopulation(hv_types=types, cav=CAV)

    def dump(self) -> dict:
        return {"hv_types": [
            {"name": t.name, "v0_mps": t.v0_mps, "vstar_mps": t.vstar_mps, "theta": list(t.theta), "color": list(t.color)}
            for t in self.hv_types]}


def parse_hv_mix(text: str) -> tuple[tuple[str, float], ...]:
    """``"aggressive=0.13,normal=0.41,conservative=0.46"`` → normalised (name, share) pairs."""
    pairs: list[tuple[str, float]] = []
    for part in text.split(","):
        name, sep, value = part.partition("=")
        try:
            share = float(value)
        except ValueError:
            share = float("nan")
        if not sep or not name.strip() or not (share >= 0.0):
            raise UserError(f"--hv-mix: {part!r} is not NAME=SHARE; write e.g. 'aggressive=0.13,normal=0.41,conservative=0.46'")
        pairs.append((name.strip(), share))
    total = sum(s for _, s in pairs)
    if total <= 0.0:
        raise UserError("--hv-mix: the shares sum to zero; give at least one positive share")
    if len({n for n, _ in pairs}) != len(pairs):
        raise UserError("--hv-mix: a type is named twice")
    return tuple((n, s / total) for n, s in pairs)


@dataclass(frozen=True)
class RunConfig:
    """One simulation run (SPEC §9)."""

    net_file: FsPath
    out_dir: FsPath
    method: Method = Method.NCL
    rop: float = 0.0
    volume_veh_h: float = 300.0
    hv_mix: tuple[tuple[str, float], ...] = (("normal", 1.0),)
    duration_s: float = 120.0
    seed: int = 0
    population: DriverPopulation = field(default_factory=DriverPopulation)
    gui: bool = False
    route_file: FsPath | None = None  # an existing route file instead of generated demand
    turn_shares: tuple[tuple[str, float], ...] = ()  # optional per-stream weights

    def __post_init__(self) -> None:
        if not 0.0 <= self.rop <= 1.0:
            raise UserError(f"--rop must be in [0, 1] (the share of CAVs), got {self.rop}")
        if not self.volume_veh_h >= 0.0:
            raise UserError(f"--volume must be >= 0 veh/h per incoming lane, got {self.volume_veh_h}")
        if not self.duration_s > 0.0:
            raise UserError(f"--duration must be > 0 s, got {self.duration_s}")
        if self.seed < 0:
            raise UserError(f"--seed must be >= 0, got {self.seed}")
        if self.rop < 1.0:
            for name, _ in self.hv_mix:
                self.population.hv(name)  # raises with the list of known names

    @property
    def steps(self) -> int:
        return int(round(self.duration_s / STEP_S))

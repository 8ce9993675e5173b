"""Typed configuration: driver types (paper Tables 1 and 3), vehicle geometry, run options.

Everything here is a frozen dataclass checked once in ``__post_init__``; a bad value raises
:class:`ncl_sumo.errors.UserError` with a message that says how to fix it.
"""
from __future__ import annotations

import enum
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from ncl_sumo.errors import UserError
from ncl_sumo.settings import Settings

VEHICLE_LENGTH_M = 4.5
VEHICLE_WIDTH_M = 1.8
# Clearance the HVs' no-contact rule keeps between two bodies (HVParams.contact_margin_m); two
# streams whose bodies come closer than this somewhere in the junction share a conflict area.
CONTACT_MARGIN_M = 0.25
STEP_S = 0.1
# SPEC [D13]: the least time between one CAV leaving a conflict area and another CAV entering it,
# the same for every CAV method (NCL, CL, FCFS, Batch, optimal), so that they are compared at
# equal safety. 1.4 s keeps every CAV–CAV PET in the paper's "slight or potential" classes
# (>= 1.31 s) with a 0.09 s margin for the 0.1 s frame; `--set separation_s=…` sweeps it.
SEPARATION_S = 1.4

# Table 2's acceleration limits [m/s²], the defaults of every controller's and model's settings.
ACCEL_MPS2 = 2.0  # "accelerate"
DECEL_MPS2 = 2.0  # "decelerate": comfortable braking
BRAKE_MPS2 = 4.0  # "brake": the hardest braking any controller plans
# Upper bounds of the run options (an unbounded value would run, or build demand, forever)
MAX_VOLUME_VEH_H = 3600.0  # one vehicle per second per lane, about twice a lane's saturation flow
MAX_DURATION_S = 86400.0  # one simulated day (864,000 frames)
MAX_SEED = 2**31 - 1  # SUMO's --seed is a signed 32-bit int


class Method(str, enum.Enum):
    NCL = "ncl"
    CL = "cl"
    FCFS = "fcfs"
    BATCH = "batch"
    OPTIMAL = "optimal"  # receding-horizon minimum-delay MILP (controllers/optimal.py)
    SUMO = "sumo"
    FOLLOWER = "follower"  # loop scaffold: target speed + safe gap, not a model of the paper

    @property
    def slug(self) -> str:
        """The method's part of a run directory's name."""
        return self.value


@dataclass(frozen=True)
class UserMethod:
    """A CAV controller class of the user's: ``--method package.module:Class`` or ``--method path/file.py:Class``.

    Only the names are kept (picklable, so that experiment workers re-import the class in their
    own process); :mod:`ncl_sumo.controllers.loader` loads and checks the class and documents
    the protocol it implements.

    Attributes:
        spec: the text as given, the method's name in metrics.json, results tables and reports.
        file: the absolute path of a ``FILE.py`` spec (resolved once, when parsed), None for a module spec.
    """

    spec: str
    file: str | None = None

    @property
    def value(self) -> str:
        """What a run records as its method (as ``Method.value`` does for a built-in one)."""
        return self.spec

    @property
    def slug(self) -> str:
        """The spec as one file-name part: ``docs/examples/rhr.py:RHR`` -> ``docs_examples_rhr.py_RHR``."""
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", self.spec).strip("._-")[:80] or "user"


AnyMethod = Method | UserMethod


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
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise UserError(f"driver type name {self.name!r} must be a plain identifier (letters, digits, _)")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (self.v0_mps, self.vstar_mps)):
            raise UserError(f"driver type {self.name}: v0 and v* must be finite numbers, "
                            f"got v0={self.v0_mps}, v*={self.vstar_mps}")
        if not (0.0 <= self.v0_mps <= self.vstar_mps and self.vstar_mps > 0.0):
            raise UserError(f"driver type {self.name}: need 0 <= v0 <= v* and v* > 0, got v0={self.v0_mps}, v*={self.vstar_mps}")
        if (len(self.theta) != 3 or not all(isinstance(t, (int, float)) and math.isfinite(t) and t >= 0 for t in self.theta)
                or not sum(self.theta) > 0):
            raise UserError(f"driver type {self.name}: theta must be three finite non-negative weights, not all 0, "
                            f"got {self.theta}")
        if len(self.color) != 3 or not all(isinstance(c, int) and 0 <= c <= 255 for c in self.color):
            raise UserError(f"driver type {self.name}: color must be three integers 0..255 (RGB), got {self.color}")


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

    def __post_init__(self) -> None:
        names = [t.name for t in self.hv_types]
        if not names:
            raise UserError("driver types: no HV type given")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise UserError(f"driver types: the name {dup[0]!r} is given twice; give each HV type its own name")
        if self.cav.name in names:
            raise UserError(f"driver types: an HV type may not be named {self.cav.name!r} (that is the CAV type)")

    def hv(self, name: str) -> DriverType:
        for t in self.hv_types:
            if t.name == name:
                return t
        raise UserError(f"--hv-mix: unknown HV type {name!r}; known: {', '.join(t.name for t in self.hv_types)}")

    @staticmethod
    def load(path: FsPath) -> "DriverPopulation":
        """Read a driver-types JSON file (as written by ``ncl_sumo calibrate``)."""
        path = FsPath(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            types = tuple(
                DriverType(t["name"], float(t["v0_mps"]), float(t["vstar_mps"]),
                           tuple(float(x) for x in t["theta"]), tuple(_color(c) for c in t.get("color", (200, 200, 200))))
                for t in data["hv_types"]
            )
        except FileNotFoundError:
            raise UserError(f"--drivers: no such file {path}") from None
        except IsADirectoryError:
            raise UserError(f"--drivers: {path} is a directory; give the driver_types.json file") from None
        except OSError as exc:
            raise UserError(f"--drivers: cannot read {path} ({exc.strerror})") from None
        except UserError as exc:
            raise UserError(f"--drivers: {path}: {exc}") from None
        except (ValueError, KeyError, TypeError, AttributeError, OverflowError) as exc:
            raise UserError(f"--drivers: {path} is not a driver-types file ({type(exc).__name__}: {exc}); "
                            "write one with 'python -m ncl_sumo calibrate'") from None
        if not types:
            raise UserError(f"--drivers: {path} lists no HV types")
        try:
            return DriverPopulation(hv_types=types, cav=CAV)
        except UserError as exc:
            raise UserError(f"--drivers: {path}: {exc}") from None

    def dump(self) -> dict:
        return {"hv_types": [
            {"name": t.name, "v0_mps": t.v0_mps, "vstar_mps": t.vstar_mps, "theta": list(t.theta), "color": list(t.color)}
            for t in self.hv_types]}


def _color(c) -> int:
    if isinstance(c, bool) or not isinstance(c, (int, float)) or not float(c).is_integer():
        raise ValueError(f"colour component {c!r} is not an integer")
    return int(c)


def parse_hv_mix_shares(text: str) -> tuple[tuple[str, float], ...]:
    """``"aggressive=0.13,normal=0.41,conservative=0.46"`` → (name, share) pairs as given (finite, >= 0)."""
    pairs: list[tuple[str, float]] = []
    for part in text.split(","):
        name, sep, value = part.partition("=")
        try:
            share = float(value)
        except ValueError:
            share = float("nan")
        if not sep or not name.strip() or not (math.isfinite(share) and share >= 0.0):
            raise UserError(f"--hv-mix: {part!r} is not NAME=SHARE with a finite share >= 0; "
                            "write e.g. 'aggressive=0.13,normal=0.41,conservative=0.46'")
        pairs.append((name.strip(), share))
    total = sum(s for _, s in pairs)
    if not total > 0.0:
        raise UserError("--hv-mix: the shares sum to zero; give at least one positive share")
    if len({n for n, _ in pairs}) != len(pairs):
        raise UserError("--hv-mix: a type is named twice")
    return tuple(pairs)


def mix_is_normalised(pairs: tuple[tuple[str, float], ...]) -> bool:
    return abs(sum(s for _, s in pairs) - 1.0) <= 1e-6


def parse_hv_mix(text: str) -> tuple[tuple[str, float], ...]:
    """``"aggressive=0.13,normal=0.41,conservative=0.46"`` → normalised (name, share) pairs."""
    pairs = parse_hv_mix_shares(text)
    total = sum(s for _, s in pairs)
    return tuple((n, s / total) for n, s in pairs)


@dataclass(frozen=True)
class RunConfig:
    """One simulation run (SPEC §9)."""

    net_file: FsPath
    out_dir: FsPath
    method: AnyMethod = Method.NCL  # a built-in method or a user's controller class (UserMethod)
    rop: float = 0.0
    volume_veh_h: float = 300.0
    hv_mix: tuple[tuple[str, float], ...] = (("normal", 1.0),)
    duration_s: float = 120.0
    seed: int = 0
    population: DriverPopulation = field(default_factory=DriverPopulation)
    gui: bool = False
    route_file: FsPath | None = None  # an existing route file instead of generated demand
    turn_shares: tuple[tuple[str, float], ...] = ()  # optional per-stream weights
    settings: Settings = field(default_factory=Settings)  # --set (ncl_sumo.settings)
    overwrite: bool = False  # replace a finished run at out_dir
    hv_mix_given: tuple[tuple[str, float], ...] | None = None  # --hv-mix as given, when it had to be normalised

    def __post_init__(self) -> None:
        if not 0.0 <= self.rop <= 1.0:
            raise UserError(f"--rop must be in [0, 1] (the share of CAVs), got {self.rop}")
        if not 0.0 <= self.volume_veh_h <= MAX_VOLUME_VEH_H:
            raise UserError(f"--volume must be in [0, {MAX_VOLUME_VEH_H:g}] veh/h per incoming lane, got {self.volume_veh_h}")
        if not STEP_S <= self.duration_s <= MAX_DURATION_S:
            raise UserError(f"--duration must be in [{STEP_S:g}, {MAX_DURATION_S:g}] s, got {self.duration_s}")
        if not 0 <= self.seed <= MAX_SEED:
            raise UserError(f"--seed must be in [0, {MAX_SEED}] (SUMO takes a 32-bit seed), got {self.seed}")
        for name, _ in self.hv_mix:
            self.population.hv(name)  # raises with the list of known names, at any ROP

    @property
    def steps(self) -> int:
        return int(round(self.duration_s / STEP_S))

"""The one module that talks to SUMO (libsumo, in process).

Every frame the loop calls :meth:`SumoSession.snapshot` (one batched read of all vehicles via
subscriptions), then :meth:`move` for controlled vehicles (``moveToXY`` plus ``setSpeed`` so
that SUMO's speed, and so its ``timeLoss``, is the controller's), then :meth:`step`.
SUMO's camelCase and its navigational degrees stay inside this file.

libsumo allows one simulation per process: a second ``start`` silently replaces the first,
so runs in parallel go to separate processes (see :mod:`ncl_sumo.experiments`).
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np

from ncl_sumo.geometry import heading_from_sumo_deg, sumo_angle_deg

# libsumo picks up its SUMO data (xsd, osm typemaps) from SUMO_HOME; the eclipse-sumo wheel
# knows where it lives, so users never have to set it.
if "SUMO_HOME" not in os.environ:
    try:
        import sumo as _sumo_pkg

        os.environ["SUMO_HOME"] = _sumo_pkg.SUMO_HOME
    except ImportError:  # pragma: no cover - eclipse-sumo is a dependency
        pass

import libsumo  # noqa: E402
from libsumo import constants as tc  # noqa: E402

_VARS = (tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_ACCELERATION, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION)
# moveToXY keepRoute bits: 1 = stay on the vehicle's own route, 2 = exact position (keeps the
# lateral offset of HV detours instead of snapping to the lane centre).
KEEP_ROUTE_EXACT = 3
SPEED_MODE_NO_CHECKS = 32  # the controller is responsible for safety, SUMO must not override it


@dataclass
class Snapshot:
    """All vehicles after the last step; arrays of shape (n,). Positions: front bumper [m]."""

    time_s: float
    ids: list[str]
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray
    lane_ids: list[str]
    lane_pos_m: np.ndarray
    departed: list[str]
    arrived: list[str]


class SumoSession:
    """A running SUMO simulation. Use as a context manager so that SUMO is always closed."""

    def __init__(self, sumo_args: list[str], step_s: float, log_file: str | os.PathLike | None = None):
        self._step_s = step_s
        # SUMO writes its warnings to the process's stderr from C++; send them to the run's log
        # file instead of burying the user's terminal (they are still there to read).
        self._saved_fd: int | None = None
        if log_file is not None:
            sys.stderr.flush()
            self._saved_fd = os.dup(2)
            fd = os.open(log_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(fd, 2)
            os.close(fd)
        try:
            libsumo.start(["sumo", *sumo_args])
        except Exception:
            self._restore_stderr()
            raise
        self._subscribed: set[str] = set()

    def _restore_stderr(self) -> None:
        if self._saved_fd is not None:
            os.dup2(self._saved_fd, 2)
            os.close(self._saved_fd)
            self._saved_fd = None

    def __enter__(self) -> "SumoSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            libsumo.close()
        except Exception:  # already closed (e.g. SUMO ended the run itself)
            pass
        self._restore_stderr()

    @property
    def time_s(self) -> float:
        """Time stamp of the state SUMO holds now, in SUMO's output convention.

        ``simulationStep()`` moves vehicles for the current time t, writes outputs (FCD,
        tripinfo) stamped t, and only then advances the clock to t + Δt; so the state read
        after a step belongs to ``getTime() − Δt``.
        """
        return float(libsumo.simulation.getTime()) - self._step_s

    def step(self) -> None:
        libsumo.simulationStep()

    def expected_remaining(self) -> int:
        """Vehicles loaded or running that have not arrived yet."""
        return int(libsumo.simulation.getMinExpectedNumber())

    def snapshot(self) -> Snapshot:
        departed = list(libsumo.simulation.getDepartedIDList())
        arrived = list(libsumo.simulation.getArrivedIDList())
        for vid in departed:
            libsumo.vehicle.subscribe(vid, _VARS)
        for vid in arrived:
            self._subscribed.discard(vid)
        self._subscribed.update(departed)
        res = libsumo.vehicle.getAllSubscriptionResults()
        # libsumo keeps results of an earlier session in the same process; only ours count
        ids = sorted(v for v in res if v in self._subscribed)
        n = len(ids)
        x = np.empty(n)
        y = np.empty(n)
        ang = np.empty(n)
        v = np.empty(n)
        a = np.empty(n)
        pos = np.empty(n)
        lanes: list[str] = []
        for i, vid in enumerate(ids):
            r = res[vid]
            x[i], y[i] = r[tc.VAR_POSITION]
            ang[i] = r[tc.VAR_ANGLE]
            v[i] = r[tc.VAR_SPEED]
            a[i] = r[tc.VAR_ACCELERATION]
            lanes.append(r[tc.VAR_LANE_ID])
            pos[i] = r[tc.VAR_LANEPOSITION]
        return Snapshot(self.time_s, ids, x, y, heading_from_sumo_deg(ang), v, a, lanes, pos, departed, arrived)

    def take_control(self, ids: list[str]) -> None:
        """Switch SUMO's own speed and lane-change logic off for these vehicles."""
        for vid in ids:
            libsumo.vehicle.setSpeedMode(vid, SPEED_MODE_NO_CHECKS)
            libsumo.vehicle.setLaneChangeMode(vid, 0)

    def move(self, ids: list[str], x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, speed_mps: np.ndarray) -> None:
        """Place each vehicle (front bumper, math yaw) for the next step and set its speed."""
        angles = sumo_angle_deg(yaw_rad)
        for i, vid in enumerate(ids):
            libsumo.vehicle.moveToXY(vid, "", -1, float(x_m[i]), float(y_m[i]), float(angles[i]), KEEP_ROUTE_EXACT)
            libsumo.vehicle.setSpeed(vid, float(speed_mps[i]))

    def release(self, ids: list[str], speed_mps: np.ndarray) -> None:
        """Stop placing these vehicles; SUMO carries them over their last metres at this speed."""
        for i, vid in enumerate(ids):
            libsumo.vehicle.setSpeed(vid, float(max(speed_mps[i], 0.5)))

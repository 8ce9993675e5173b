"""The one module that talks to SUMO (libsumo, in process).

Every frame the loop calls :meth:`SumoSession.snapshot` (one batched read of all vehicles via
subscriptions), then :meth:`move` for controlled vehicles (``moveToXY`` plus ``setSpeed`` so
that SUMO's speed, and so its ``timeLoss``, is the controller's), then :meth:`step`.
SUMO's camelCase and its navigational degrees stay inside this file.

libsumo allows one simulation per process: a second ``start`` silently replaces the first,
so runs in parallel go to separate processes (see :mod:`ncl_sumo.experiments`).
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.geometry import heading_from_sumo_deg, sumo_angle_deg
from ncl_sumo.world import PER_VEHICLE, Kinematics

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
class Snapshot(Kinematics):
    """All vehicles after the last step (:class:`~ncl_sumo.world.Kinematics`, arrays of shape (n,)),
    with SUMO's lane under each and the position on it, and who departed / arrived in that step."""

    time_s: float
    lane_ids: list[str] = field(metadata={PER_VEHICLE: True})
    lane_pos_m: np.ndarray = field(metadata={PER_VEHICLE: True})
    departed: list[str]
    arrived: list[str]


class SumoSession:
    """A running SUMO simulation. Use as a context manager so that SUMO is always closed."""

    def __init__(self, sumo_args: list[str], step_s: float, log_file: str | os.PathLike | None = None):
        self._step_s = step_s
        # SUMO writes its warnings to the process's stderr from C++; send them to the run's log
        # file instead of burying the user's terminal (they are still there to read).
        self._saved_fd: int | None = None
        self._log_fd: int | None = None
        self._log_file = log_file
        if log_file is not None:
            sys.stderr.flush()
            self._saved_fd = os.dup(2)
            self._log_fd = os.open(log_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
            os.dup2(self._log_fd, 2)
        try:
            libsumo.start(["sumo", *sumo_args])
        except BaseException:  # also Ctrl-C / SIGTERM during start-up: stderr must come back
            self._restore_stderr()
            raise
        self._subscribed: set[str] = set()

    def _restore_stderr(self) -> None:
        if self._saved_fd is not None:
            sys.stderr.flush()
            os.dup2(self._saved_fd, 2)
            os.close(self._saved_fd)
            self._saved_fd = None
        if self._log_fd is not None:
            os.close(self._log_fd)
            self._log_fd = None

    @contextlib.contextmanager
    def terminal(self) -> Iterator[None]:
        """The process's own stderr (the user's terminal) for the duration, e.g. for progress
        lines, which must not land in sumo.log with SUMO's messages."""
        if self._saved_fd is None:
            yield
            return
        sys.stderr.flush()
        os.dup2(self._saved_fd, 2)
        try:
            yield
        finally:
            sys.stderr.flush()
            os.dup2(self._log_fd, 2)

    def __enter__(self) -> "SumoSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            libsumo.close()
        except Exception:  # already closed (e.g. SUMO ended the run itself)
            pass
        was_logging = self._saved_fd is not None
        self._restore_stderr()
        if was_logging and self._log_file is not None:
            aggregate_log(self._log_file)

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
        return Snapshot(ids=ids, x_m=x, y_m=y, yaw_rad=heading_from_sumo_deg(ang), speed_mps=v, accel_mps2=a,
                        time_s=self.time_s, lane_ids=lanes, lane_pos_m=pos, departed=departed, arrived=arrived)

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


_SSM_COLLISION = re.compile(r"^Warning: SSM device of vehicle '(.+)' detected collision with vehicle '(.+)' at time=([0-9.]+)\.$")
SSM_COLLISION_NOTE = (
    "Note (ncl_sumo): an 'SSM device ... detected collision' line is SSM's own encounter class 111: both vehicles "
    "inside the conflict zone SSM derives from lane distances to the centre lines' crossing point, widened by the "
    "vehicles' widths. It is not contact: with vehicles placed by moveToXY, or on internal lanes whose centre lines "
    "never cross (opposing left turns), it fires for cars metres apart. Contact is in collisions.xml (SUMO's own "
    "check) and in metrics.json 'collisions' (vehicle footprints).")


def aggregate_log(log_file: str | os.PathLike) -> dict[str, int]:
    """Rewrite a SUMO log with each distinct message once, repeats counted.

    SUMO repeats some warnings every step (on a two-junction net, 70,000 times "Cannot compute
    SSM due to bad internal lane geometry", once per pair of vehicles on two opposing left
    turns and step). The log keeps the first occurrence's place and text, followed by
    ``[repeated N times]``; distinct messages keep their order. SSM's per-step "detected
    collision" lines become one line per vehicle pair with the time span and count, and a note
    at the end says what they are (:data:`SSM_COLLISION_NOTE`). Returns {message: count}.
    """
    path = FsPath(log_file)
    counts: dict[str, int] = {}
    ssm: dict[tuple[str, str], list] = {}  # pair -> [first time, last time, lines]
    try:
        with path.open(encoding="utf-8", errors="replace") as fh:
            for line in fh:
                line = line.rstrip("\n")
                if not line:
                    continue
                m = _SSM_COLLISION.match(line)
                if m:
                    key = tuple(sorted(m.group(1, 2)))
                    t = m.group(3)
                    if key not in ssm:
                        ssm[key] = [t, t, 0]
                        counts[f"\0ssm{key}"] = 0  # keeps the pair's place among the messages
                    ssm[key][1] = t
                    ssm[key][2] += 1
                    counts[f"\0ssm{key}"] += 1
                    continue
                counts[line] = counts.get(line, 0) + 1
    except FileNotFoundError:
        return {}
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as out:
        for line, n in counts.items():
            if line.startswith("\0ssm"):
                key = next(k for k in ssm if line == f"\0ssm{k}")
                first, last, lines = ssm[key]
                span = f"time={first}" if first == last else f"time={first}..{last}"
                out.write(f"Warning: SSM device detected collision between vehicles '{key[0]}' and '{key[1]}' at "
                          f"{span} [{lines} lines, both vehicles' devices, every step]\n")
            else:
                out.write(f"{line} [repeated {n} times]\n" if n > 1 else f"{line}\n")
        if ssm:
            out.write(SSM_COLLISION_NOTE + "\n")
    os.replace(tmp, path)
    return counts


_HEADER_END = b"-->"


def relocate_output_header(file: str | os.PathLike, partial_dir: str | os.PathLike, final_dir: str | os.PathLike) -> bool:
    """Make the configuration SUMO copies into an output's header comment name ``final_dir``.

    SUMO writes the run's options, with absolute paths, into a comment at the top of every
    output (FCD, tripinfo, SSM, collisions); they name the hidden ``.<run>.partial`` directory
    the run was built in. The comment is rewritten in place, padded with spaces to its old
    length (the final name is the shorter one), so a large FCD file is not copied. Returns
    whether anything changed.
    """
    path = FsPath(file)
    old = f"{os.sep}{FsPath(partial_dir).name}{os.sep}".encode()
    new = f"{os.sep}{FsPath(final_dir).name}{os.sep}".encode()
    if len(new) > len(old) or not path.is_file():
        return False
    with path.open("r+b") as fh:
        head = fh.read(1 << 16)
        start = head.find(b"<!--")
        end = head.find(_HEADER_END, start)
        if start < 0 or end < 0:
            return False
        comment = head[start:end]
        fixed = comment.replace(old, new)
        if fixed == comment:
            return False
        fixed += b" " * (len(comment) - len(fixed))
        fh.seek(start)
        fh.write(fixed)
    return True

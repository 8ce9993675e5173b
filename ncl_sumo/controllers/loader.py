"""Your own CAV controller: THE way to add a method, and how ``--method MODULE:CLASS`` loads it.

A controller is a class; nothing in the package needs to change. Run it with::

    python -m ncl_sumo --method path/to/my_controller.py:MyController      # a file
    python -m ncl_sumo --method mypackage.controllers:MyController           # an importable module
    python -m ncl_sumo experiment case1 --methods ncl=path/to/my_controller.py:MyController

It then drives the CAVs exactly like a built-in CAV method (``ncl``, ``fcfs``, ...): on the same
seeded demand, with the HVs still deciding by the HV game (``hv.*`` settings apply to them).
A module spec is imported with ``import`` (it must be on ``sys.path``; ``python -m`` puts the
working directory there); a file spec is loaded from that file (resolved against the working
directory once, when parsed, so experiment workers load the same file). The spec string, as
given, is the method's name in metrics.json (``"method"``), in an experiment's results table and
REPORT.md; run directories use it with ``/``, ``:`` and the like replaced by ``_``.
``docs/examples/right_hand_rule.py`` is a complete example of a few dozen lines.

The protocol (:class:`ncl_sumo.world.Controller`)
--------------------------------------------------

``__init__(self, scenario)``
    Called once per run, before the first frame, with the run's
    :class:`ncl_sumo.world.Scenario`: ``scenario.junctions`` (each with its ``streams`` -- one
    per SUMO connection, with its ``path`` and the arc lengths ``junction_in_s_m`` /
    ``junction_out_s_m`` where it enters / leaves the junction -- and its ``conflicts``, the
    areas where two streams' paths overlap: ``ConflictArea.interval(stream_id)`` is the stretch
    of that stream's path [m]). It is also constructed once up front (``--dry-run``, and the
    experiment's validation before any run), so a constructor that raises is a one-line error
    before anything is simulated. It gets no settings: ``--set`` has no keys for user
    controllers (a ``--set`` key for one is the usual "unknown key" error) and ``separation_s``
    is not applied to them; :data:`ncl_sumo.config.SEPARATION_S` is the built-in methods' default.

``decide(self, world, mask) -> Commands``
    Called every frame (``ncl_sumo.config.STEP_S`` = 0.1 s of simulated time) while any CAV is
    under control.

    ``world`` (:class:`ncl_sumo.world.World`) holds *all* vehicles in the simulation, CAVs and
    HVs, as arrays of shape (n,): ``ids``, ``info`` (per vehicle :class:`~ncl_sumo.world.VehicleInfo`:
    ``driver`` with ``v0_mps``/``vstar_mps``, ``is_cav``, ``path`` -- its expected path,
    ``streams`` -- each junction stream on it with its offset, ``s_on_path = s_on_stream + offset``,
    ``length_m``, ``width_m``), ``x_m``, ``y_m`` (front-bumper centre in the net's coordinates
    [m]), ``yaw_rad`` (math convention: 0 = +x, counter-clockwise), ``speed_mps``,
    ``accel_mps2``, ``s_m``/``d_m`` (Frenet coordinates on the vehicle's own path: arc length of
    the front bumper, lateral offset [m]), ``lane_ids``, and each vehicle's same-lane leader
    (``leader_idx``, -1 for none, and ``leader_gap_m``, leader's rear to own front [m]).
    ``world.time_s`` is the simulated time [s]. Do not modify ``world``.

    ``mask`` is a boolean array (n,): the vehicles this controller must command this frame --
    the CAVs under the loop's control (from their departure until their expected path is used
    up; then the loop releases them and SUMO finishes the trip). The others are in ``world``
    only to be looked at: HVs (driven by the HV game) and released vehicles.

    Return :class:`ncl_sumo.world.Commands` with one entry per masked vehicle (``ids`` in any
    order): its state one step (0.1 s) later -- ``x_m``, ``y_m``, ``yaw_rad`` (where the loop
    places it with moveToXY, SUMO's own safety checks off), ``speed_mps``, ``accel_mps2``, and
    ``s_m``, ``d_m`` on its path (fed back as the next frame's ``world.s_m``/``d_m``);
    ``path.to_cartesian(s, d)`` gives (xy, yaw). ``level_k`` is -1 unless the method has
    levels. ``events`` ({name: count}, optional) are summed into metrics.json ``"events"``
    (``"fallback"`` also into ``"fallbacks"``). Leave no masked vehicle out: one left out is
    not placed that frame. Keep speeds in [0, v*] and accelerations within your own limits:
    nothing clips them, and collisions are counted (metrics.json ``"collisions"``), not prevented.
    :func:`ncl_sumo.controllers.follower.idm_accel` and :func:`~ncl_sumo.controllers.follower.advance`
    are a ready car-following model and integrator.

    Between frames the instance may keep whatever it likes (e.g. grants per vehicle id): the
    same instance sees every frame of one run and nothing else. Key it by vehicle id, never by
    index (indices change every frame as vehicles depart and arrive); ids that left ``world``
    have arrived. Do not call SUMO (``libsumo``/``traci``): the loop owns it. For paired
    comparisons keep it deterministic (seed any randomness you use).

    An exception in ``decide`` is a bug in the controller: the run stops with its traceback (an
    experiment records the run as failed) and the unfinished run directory is removed.

Load errors -- a missing file, no such module or class, not a class, no ``decide`` method, a
constructor that raises -- are one line on stderr and exit code 2 (:class:`UserError`), found
before any simulation starts and before a run directory is made.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from functools import cache
from pathlib import Path as FsPath

from ncl_sumo.config import AnyMethod, Method, UserMethod
from ncl_sumo.errors import UserError
from ncl_sumo.world import Controller, Scenario

__all__ = ["Controller", "parse_method", "load_class", "build", "check_builds", "SPEC_HELP"]

SPEC_HELP = "package.module:ClassName or path/to/file.py:ClassName"


def _short(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def parse_method(text: str, option: str = "--method") -> AnyMethod:
    """A built-in method name, or a user's controller spec whose class is loaded and checked now.

    Raises UserError (one line, naming ``option``) for an unknown name or an unloadable spec."""
    text = text.strip()
    try:
        return Method(text)
    except ValueError:
        pass
    if ":" not in text:
        raise UserError(f"{option}: unknown method {text!r}; choose from {', '.join(m.value for m in Method)}, "
                        f"or give your own controller class as {SPEC_HELP}")
    target, _, name = text.rpartition(":")
    target, name = target.strip(), name.strip()
    if not target or not name:
        raise UserError(f"{option} {text!r}: give your own controller class as {SPEC_HELP}")
    is_file = target.endswith(".py") or "/" in target or "\\" in target
    try:
        file = str(FsPath(target).expanduser().resolve()) if is_file else None
    except (OSError, ValueError, RuntimeError) as exc:
        raise UserError(f"{option} {text!r}: not a usable path ({_short(exc)})") from None
    method = UserMethod(text, file)
    try:
        load_class(method)
    except UserError as exc:
        raise UserError(f"{option} {text!r}: {exc}") from None
    return method


def _load_file(path: str):
    file = FsPath(path)
    if not file.is_file():
        raise UserError(f"no such file {file}" if not file.exists() else f"{file} is not a file")
    # one module name per file, registered in sys.modules (dataclasses and pickle look classes up there)
    mod_name = f"_ncl_sumo_user_{file.stem}_{hashlib.sha1(str(file).encode()).hexdigest()[:10]}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    spec = importlib.util.spec_from_file_location(mod_name, file)
    if spec is None or spec.loader is None:
        raise UserError(f"cannot load {file} as Python source; give a .py file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a broken user file: its error, in one line
        del sys.modules[mod_name]
        raise UserError(f"loading {file} raised {_short(exc)}") from None
    return module


def _load_module(name: str):
    if not all(part.isidentifier() for part in name.split(".")):
        raise UserError(f"{name!r} is neither a module name (package.module) nor a .py file")
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
            raise UserError(f"no module named {exc.name!r} (is its package on the Python path? "
                            "or give path/to/file.py:ClassName)") from None
        raise UserError(f"importing {name} raised {_short(exc)}") from None
    except Exception as exc:
        raise UserError(f"importing {name} raised {_short(exc)}") from None


@cache
def load_class(method: UserMethod) -> type:
    """The controller class a spec names, checked to be a class with a ``decide`` method (cached)."""
    target, _, name = method.spec.rpartition(":")
    target, name = target.strip(), name.strip()
    module = _load_file(method.file) if method.file is not None else _load_module(target)
    where = method.file or target
    if not hasattr(module, name):
        found = sorted(n for n, v in vars(module).items()
                       if inspect.isclass(v) and callable(getattr(v, "decide", None)) and not n.startswith("_"))
        hint = f"; controller classes there: {', '.join(found)}" if found else ""
        raise UserError(f"{where} has no class {name!r}{hint}")
    cls = getattr(module, name)
    if not inspect.isclass(cls):
        raise UserError(f"{name} in {where} is not a class (it is a {type(cls).__name__}); "
                        "give a class whose instances have decide(world, mask)")
    if not callable(getattr(cls, "decide", None)):
        raise UserError(f"class {name} in {where} has no decide(world, mask) method "
                        "(see ncl_sumo.controllers.loader for the protocol)")
    return cls


def build(method: UserMethod, scenario: Scenario, option: str = "--method") -> Controller:
    """``Class(scenario)``; a spec that does not load or a constructor that raises is a UserError naming the spec."""
    try:
        cls = load_class(method)
    except UserError as exc:
        raise UserError(f"{option} {method.spec!r}: {exc}") from None
    try:
        return cls(scenario)
    except Exception as exc:
        raise UserError(f"{option} {method.spec!r}: {cls.__name__}(scenario) raised {_short(exc)}") from None


@cache
def check_builds(method: UserMethod, net_file: str, option: str = "--methods") -> None:
    """Construct the controller once on ``net_file``'s scenario (up front: an experiment's
    validation), so that a constructor that raises stops the sweep before any run. Cached."""
    from ncl_sumo.scenario import load_scenario

    scenario, _ = load_scenario(FsPath(net_file))
    build(method, scenario, option)

"""Which controller drives which vehicle class, chosen from the method name."""
from __future__ import annotations

from ncl_sumo.config import Method
from ncl_sumo.controllers.follower import PathFollower
from ncl_sumo.errors import UserError
from ncl_sumo.world import Controller, Scenario


def _hv_controller(scenario: Scenario) -> Controller:
    try:
        from ncl_sumo.controllers.hv import HVController
    except ImportError:  # the human-driver game is not in this build
        return PathFollower()
    return HVController(scenario)


def build_controllers(method: Method, scenario: Scenario) -> tuple[Controller | None, Controller | None]:
    """(CAV controller, HV controller); None means SUMO drives that class itself."""
    if method is Method.SUMO:
        return None, None
    if method is Method.FOLLOWER:
        return PathFollower(), PathFollower()
    if method in (Method.NCL, Method.CL):
        try:
            from ncl_sumo.controllers.ncl import NCLController
        except ImportError:
            raise UserError(f"--method {method.value}: not implemented yet in this build; use --method follower or sumo") from None
        return NCLController(scenario, normalized=method is Method.NCL), _hv_controller(scenario)
    if method is Method.FCFS:
        try:
            from ncl_sumo.controllers.fcfs import FCFSController
        except ImportError:
            raise UserError("--method fcfs: not implemented yet in this build; use --method follower or sumo") from None
        return FCFSController(scenario), _hv_controller(scenario)
    if method is Method.BATCH:
        try:
            from ncl_sumo.controllers.batch import BatchController
        except ImportError:
            raise UserError("--method batch: not implemented yet in this build; use --method follower or sumo") from None
        return BatchController(scenario), _hv_controller(scenario)
    raise UserError(f"--method {method}: unknown")  # pragma: no cover - argparse restricts choices

"""Which controller drives which vehicle class, chosen from the method name.

``--method`` chooses the CAV controller; HVs always decide by the non-cooperative game, except
under ``sumo`` (SUMO drives everyone) and ``follower`` (the loop scaffold drives everyone).
Each controller gets its effective parameters from :mod:`ncl_sumo.settings` (defaults, then
``separation_s``, then ``--set <controller>.<field>=...``). A user's controller class
(``--method package.module:Class`` or ``path/file.py:Class``, a :class:`UserMethod`) is built as
``Class(scenario)`` and drives the CAVs like a built-in CAV method; see
:mod:`ncl_sumo.controllers.loader` for the protocol.
"""
from __future__ import annotations

from ncl_sumo.config import AnyMethod, Method, UserMethod
from ncl_sumo.controllers.batch import BatchController
from ncl_sumo.controllers.fcfs import FCFSController
from ncl_sumo.controllers.follower import PathFollower
from ncl_sumo.controllers.hv import HVController
from ncl_sumo.controllers.ncl import NCLController
from ncl_sumo.controllers.optimal import OptimalController
from ncl_sumo.settings import Settings, params_for
from ncl_sumo.world import Controller, Scenario


def build_controllers(method: AnyMethod, scenario: Scenario,
                      settings: Settings | None = None) -> tuple[Controller | None, Controller | None]:
    """(CAV controller, HV controller); None means SUMO drives that class itself."""
    if isinstance(method, UserMethod):
        from ncl_sumo.controllers.loader import build
        return build(method, scenario), HVController(scenario, params_for("hv", settings))
    if method is Method.SUMO:
        return None, None
    if method is Method.FOLLOWER:
        return PathFollower(), PathFollower()
    cav: Controller
    if method is Method.OPTIMAL:
        return OptimalController(scenario, params_for("optimal", settings)), HVController(scenario, params_for("hv", settings))
    params = params_for(method.value, settings)
    hv = HVController(scenario, params_for("hv", settings))
    if method in (Method.NCL, Method.CL):
        cav = NCLController(scenario, normalized=method is Method.NCL, config=params, hv_claims=hv.claims_s,
                            hv_waits=hv.waits_for)
    elif method is Method.FCFS:
        cav = FCFSController(scenario, params)
    else:
        cav = BatchController(scenario, params)
    return cav, hv

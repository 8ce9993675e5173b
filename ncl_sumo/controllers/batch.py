"""Batch strategy (SPEC §6; paper §V-A Case 1 and its 8-vehicle case, Fig. 7).

Consecutive CAVs of one entry lane whose arrivals (entering the control zone) follow each other
by less than ``headway_s`` form a batch; batches are served first-come-first-served by their
head's arrival, and each passes as a whole: at every conflict area, a batch's windows start
only after every conflicting window of earlier batches (plus the 1 s buffer), never in a gap
between them (:class:`ncl_sumo.models.reservation.BatchSequencer`). Inside a batch, same-lane
vehicles follow at the platoon headway. Everything else (grants, HVs, commitment, safety
filter) is the shared reservation machinery of :mod:`ncl_sumo.controllers.fcfs`.

Batches are formed per *entry lane* rather than per stream: vehicles of the two streams that
diverge from one lane queue in that lane and cannot overtake each other, so a batch of one
stream that skipped a same-lane vehicle of the other could not be served whole.

A vehicle joins its lane's open batch only while no later batch has a committed vehicle
(otherwise that batch is crossing and the newcomer could not go before it); it then goes
before every uncommitted vehicle of later batches, whose grants are re-planned behind it.

Tuning (quick sweep, 120 s runs, ROP 1, default net, seeds 0–2, zero footprint collisions in
every run; the shared settings as in :mod:`ncl_sumo.controllers.fcfs`):

- ``headway_s = 3.0``: 2 / 3 / 4 / 6 s gave 3.59 / 3.77 / 3.61 / 3.62 m/s at 300 veh/h;
  with the final zones 2.5 / 3 / 3.5 s gave 3.67 / 3.84 / 3.74 m/s (300 veh/h) and
  2.88 / 3.10 / 3.19 m/s (500 veh/h): 3 s is best on the mean of the two volumes (tied with 3.5).
- ``max_size = 0`` (no limit): a cap of 4 or 6 changed nothing, batches stay short at these
  volumes.
- ``platoon_headway_s = 1.0``: 0.5 / 1.0 / 1.5 s changed nothing; the follower's braking-distance
  gap (2.5 m at equal speed, ≈ 1.6 s at v*) is what binds inside a platoon.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ncl_sumo.controllers.fcfs import ReservationController, ReservationParams
from ncl_sumo.models.reservation import BatchRule, BatchSequencer
from ncl_sumo.world import Scenario


@dataclass(frozen=True)
class BatchParams:
    """Batch formation plus the shared reservation settings."""

    rule: BatchRule = field(default_factory=BatchRule)
    reservation: ReservationParams = field(default_factory=ReservationParams)


class BatchController(ReservationController):
    """Batch reservation, ``level_k = -1`` for every CAV."""

    def __init__(self, scenario: Scenario, params: BatchParams = BatchParams()):
        super().__init__(scenario, BatchSequencer(params.rule), params.reservation)
        self.batch_params = params

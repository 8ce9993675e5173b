"""An example CAV controller: first come, first served at the stop line, ties to the vehicle on the right.

    python -m ncl_sumo --method docs/examples/right_hand_rule.py:RightHandRule --duration 60

A CAV that comes within ``REQUEST_M`` of its next junction asks to enter. Requests are taken in
the order they were made (in ``TIE_S`` windows; within one, the one that has the other on its
left goes first). A request is granted if its stream is compatible with every vehicle in the
junction, every grant and every earlier waiting request -- compatible: the same stream, or two
straight streams out of different lanes with no conflict area between them (conservative: a
turning car's rear can swing into the next lane, nearer than any conflict area says) -- and the
CAV is not queued behind a waiting one and its exit lane has room. A granted CAV drives through; any
other stops before its stop line. Everyone follows its leader with the IDM. HVs obey no grant: they
count only while inside a junction, so the rule is safe at 100 % CAV, not in mixed traffic.
The protocol it implements is documented in ncl_sumo/controllers/loader.py.
"""
from __future__ import annotations

from functools import cmp_to_key

import numpy as np

from ncl_sumo.controllers.follower import IDMParams, advance, idm_accel
from ncl_sumo.world import Commands, Scenario, World

REQUEST_M = 25.0  # ask for the junction this far before the stop line [m]
TIE_S = 1.0  # requests in the same window of this length [s] count as simultaneous: the right-hand rule decides
ROOM_M = 10.0  # don't block the box: no grant while a car stands within this far past the junction exit [m]
STOP_MARGIN_M = 0.5  # wait this far before the stop line (or the first conflict area, if that comes first) [m]


class RightHandRule:
    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.idm = IDMParams()
        self.asked: dict[str, float] = {}  # vehicle id -> when it asked for its next junction [s]
        self.granted: dict[str, str] = {}  # vehicle id -> the stream it may drive through

    def _compatible(self, a: str, b: str) -> bool:
        sa, sb = self.scenario.stream(a), self.scenario.stream(b)
        if a == b or sa.junction_id != sb.junction_id:
            return True
        junction = self.scenario.junction(sa.junction_id)
        return (not sa.is_turn and not sb.is_turn and not junction.diverging(a, b)
                and all(c.other(a) != b for c in junction.conflicts_of(a)))

    def _room(self, world: World, stream_id: str) -> bool:
        lane = self.scenario.stream(stream_id).to_lane
        for j, info in enumerate(world.info):
            if world.lane_ids[j] == lane and world.speed_mps[j] < 1.0:
                rear = world.s_m[j] - info.length_m - info.path.lane_start_s_m[info.path.lane_ids.index(lane)]
                if rear < ROOM_M:
                    return False
        return True

    def _stop_s(self, stream_id: str) -> float:
        st = self.scenario.stream(stream_id)
        areas = self.scenario.junction(st.junction_id).conflicts_of(stream_id)
        return min([st.junction_in_s_m] + [c.interval(stream_id)[0] for c in areas]) - STOP_MARGIN_M

    def decide(self, world: World, mask: np.ndarray) -> Commands:
        where = {}  # vehicle index -> (its next stream, distance from its front to the stop position [m])
        for i, info in enumerate(world.info):
            at = info.stream_at(float(world.s_m[i]), self.scenario)
            if at is not None:
                where[i] = (at[0], self._stop_s(at[0]) + at[1] - float(world.s_m[i]))
        self.granted = {world.ids[i]: st for i, (st, _) in where.items() if self.granted.get(world.ids[i]) == st}
        busy = [st for i, (st, gap) in where.items() if gap < 0.0 or world.ids[i] in self.granted]  # in or cleared
        waiting = [i for i, (st, gap) in where.items() if mask[i] and 0.0 <= gap < REQUEST_M and world.ids[i] not in self.granted]
        present = set(world.ids)
        self.asked = {v: t for v, t in self.asked.items() if v in present and v not in self.granted}
        for i in waiting:
            self.asked.setdefault(world.ids[i], world.time_s)

        def first(i: int, j: int) -> int:  # earlier window first; in one window, the one with the other on its left
            ti, tj = (self.asked[world.ids[k]] // TIE_S for k in (i, j))
            if ti != tj:
                return -1 if ti < tj else 1
            hx, hy = np.cos(world.yaw_rad[i]), np.sin(world.yaw_rad[i])
            return -1 if hx * (world.y_m[j] - world.y_m[i]) - hy * (world.x_m[j] - world.x_m[i]) > 0 else 1
        for i in sorted(waiting, key=cmp_to_key(first)):
            stream, lead = where[i][0], world.leader_idx[i]
            behind_waiting = (lead >= 0 and lead in where and where[lead][1] >= 0.0 and world.ids[lead] not in self.granted
                              and self.scenario.stream(where[lead][0]).from_lane == self.scenario.stream(stream).from_lane)
            if (not behind_waiting and all(self._compatible(stream, other) for other in busy)
                    and self._room(world, stream)):
                self.granted[world.ids[i]] = stream
                self.asked.pop(world.ids[i], None)
            busy.append(stream)  # granted or not: a later request must not cut in

        idx = np.flatnonzero(mask)
        v = world.speed_mps[idx]
        vstar = np.array([world.info[i].driver.vstar_mps for i in idx])
        lead = world.leader_idx[idx]
        gap = np.where(lead >= 0, world.leader_gap_m[idx], np.inf)
        dv = np.where(lead >= 0, v - world.speed_mps[np.maximum(lead, 0)], 0.0)
        for k, i in enumerate(idx):  # not granted: a standing obstacle at the stop position
            if i in where and world.ids[i] not in self.granted and 0.0 <= where[i][1] < gap[k]:
                gap[k], dv[k] = where[i][1], v[k]
        s_new, v_new, a = advance(world.s_m[idx], v, idm_accel(v, vstar, gap, dv, self.idm), vstar)
        xy_yaw = [world.info[i].path.to_cartesian(s, 0.0) for i, s in zip(idx, s_new)]
        return Commands([world.ids[i] for i in idx], np.array([p[0][0] for p in xy_yaw]),
                        np.array([p[0][1] for p in xy_yaw]), np.array([float(p[1]) for p in xy_yaw]),
                        v_new, a, s_new, np.zeros(idx.size), np.full(idx.size, -1, dtype=int))

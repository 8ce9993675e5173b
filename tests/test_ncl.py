"""The NCL / CL game (SPEC §5, Algorithm 2) on hand-built junctions, stepped frame by frame."""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scenes import JUNCTION_ID, any_overlap, conflict_area, make_stream

from ncl_sumo.config import CAV, NORMAL
from ncl_sumo.controllers.ncl import GameConfig, NCLController, allocations, objective, straight_equivalent_m
from ncl_sumo.controllers.ncl_frame import Frame, Memory
from ncl_sumo.controllers.ncl_game import same_order
from ncl_sumo.controllers.ncl_paths import near_only_zones
from ncl_sumo.geometry import Path
from ncl_sumo.metrics.pet import pet_pairs
from ncl_sumo.world import ConflictArea, Junction, Scenario, Stream, VehicleInfo, World

DT = 0.1
L = 4.5


def line(x0: float, y0: float, x1: float, y1: float) -> Path:
    return Path.from_polyline(np.array([[x0, y0], [x1, y1]]))


def scenario(streams: Sequence[Stream], pairs: Sequence[tuple[int, int]]) -> Scenario:
    areas = tuple(conflict_area(k, streams[i], streams[j]) for k, (i, j) in enumerate(pairs))
    return Scenario("hand-built", (Junction(JUNCTION_ID, tuple(streams), areas),))


# Two straight streams crossing at the origin, 40 m from their starts; a 6.4 m junction box.
A = make_stream("a", line(-40, 0, 40, 0), 36.8, 43.2)
B = make_stream("b", line(0, -40, 0, 40), 36.8, 43.2)
CROSS = scenario([A, B], [(0, 1)])


class Sim:
    """Vehicles take their commanded state exactly; HVs drive at constant speed. Vehicles
    appear at their spawn time at s = 0 and leave at their path's end."""

    def __init__(self, scen: Scenario, controller: NCLController):
        self.scen, self.ctrl = scen, controller
        self.info: dict[str, VehicleInfo] = {}
        self.state: dict[str, list[float]] = {}  # s, v, a, x, y, yaw
        self.rows: list[tuple] = []
        self.worlds: list[World] = []
        self.events: dict[str, int] = {}
        self.levels: dict[str, set[int]] = {}

    def add(self, veh_id: str, stream: Stream, s_m: float = 0.0, v_mps: float = CAV.v0_mps, cav: bool = True) -> None:
        self.info[veh_id] = VehicleInfo(veh_id, CAV if cav else NORMAL, cav, stream.path, ((stream.stream_id, 0.0),),
                                        0.0, L, 1.8)
        xy, h = stream.path.to_cartesian(s_m, 0.0)
        self.state[veh_id] = [s_m, v_mps, 0.0, float(xy[0]), float(xy[1]), float(h)]

    def step(self, t: float) -> None:
        ids = [v for v in self.state if self.state[v][0] < self.info[v].path.length_m]
        self.state = {v: self.state[v] for v in ids}
        if not ids:
            return
        S = np.array([self.state[v] for v in ids])
        w = World(t, ids, [self.info[v] for v in ids], S[:, 3], S[:, 4], S[:, 5], S[:, 1], S[:, 2], S[:, 0],
                  np.zeros(len(ids)))
        self.worlds.append(w)
        for v, row in zip(ids, S):
            self.rows.append((round(t, 3), v, "cav" if self.info[v].is_cav else "normal", row[0], row[1]))
        mask = np.array([self.info[v].is_cav for v in ids])
        cmd = self.ctrl.decide(w, mask)
        for k, n in cmd.events.items():
            self.events[k] = self.events.get(k, 0) + n
        for m, v in enumerate(cmd.ids):
            self.state[v] = [cmd.s_m[m], cmd.speed_mps[m], cmd.accel_mps2[m], cmd.x_m[m], cmd.y_m[m], cmd.yaw_rad[m]]
            self.levels.setdefault(v, set()).add(int(cmd.level_k[m]))
        for v in ids:
            if not self.info[v].is_cav:
                s, sp = self.state[v][0] + self.state[v][1] * DT, self.state[v][1]
                xy, h = self.info[v].path.to_cartesian(s, 0.0)
                self.state[v] = [s, sp, 0.0, float(xy[0]), float(xy[1]), float(h)]

    def run(self, seconds: float, spawns: Sequence[tuple[float, str, Stream]] = ()) -> "Sim":
        """Step for ``seconds``; a due spawn waits (like SUMO's insertion) while the start of its
        path is occupied."""
        todo = sorted(spawns, key=lambda r: r[0])
        for k in range(int(round(seconds / DT))):
            t = k * DT
            for due in [r for r in todo if r[0] <= t + 1e-9]:
                _, vid, stream = due
                if all(self.info[v].path is not stream.path or self.state[v][0] - L > 6.0 for v in self.state):
                    todo.remove(due)
                    self.add(vid, stream)
            self.step(t)
        return self

    def pets(self) -> pd.DataFrame:
        traj = pd.DataFrame(self.rows, columns=["time_s", "veh_id", "vtype", "s_m", "speed_mps"])
        veh = pd.DataFrame([{"veh_id": v, "stream": i.streams[0][0], "s_offset_m": 0.0, "length_m": L}
                            for v, i in self.info.items()])
        return pet_pairs(traj, veh, list(self.scen.junctions[0].conflicts))

    def trajectory(self, veh_id: str) -> pd.DataFrame:
        """The recorded frames of one vehicle, indexed by time."""
        df = pd.DataFrame(self.rows, columns=["time_s", "veh_id", "vtype", "s_m", "speed_mps"])
        return df[df.veh_id == veh_id].set_index("time_s")


def first_time(traj: pd.DataFrame, s_m: float) -> float:
    """First recorded time at which the front reaches ``s_m`` (inf if never)."""
    hit = traj.index[traj.s_m >= s_m]
    return float(hit[0]) if len(hit) else np.inf


# --- allocations and the objective -------------------------------------------------------------
@given(st.integers(1, 7))
def test_allocation_count_is_m_times_m_minus_one(m: int) -> None:
    ids = [f"s{i}" for i in range(m)]
    allocs = allocations(ids)
    assert len(allocs) == (m * (m - 1) if m > 1 else 1)
    assert len({tuple(sorted(a.items())) for a in allocs}) == len(allocs)
    for a in allocs:
        levels = sorted(a.values())
        assert set(a) == set(ids)
        assert levels == ([0] if m == 1 else [0, 1] + [2] * (m - 2))
    assert allocations([]) == []


def test_turning_streams_are_normalised_to_a_straight_equivalent() -> None:
    ncl, cl = GameConfig(normalized=True), GameConfig(normalized=False)
    assert straight_equivalent_m(50.0, True, ncl) == pytest.approx((50.0 + 25.4) / 1.44)
    assert straight_equivalent_m(50.0, False, ncl) == 50.0 and straight_equivalent_m(50.0, True, cl) == 50.0
    # [D11] keeps short turning distances positive (the printed Eq. 17 would go negative).
    assert straight_equivalent_m(5.0, True, ncl) > 5.0
    assert objective({"x": 0.2, "y": 50.0}, {"x": False, "y": True}, ncl) == pytest.approx(1.0 + 1.44 / 75.4)


# --- the game's choices ------------------------------------------------------------------------
S_PATH = line(-40, 0, 42, 0)
_phi = np.linspace(0, np.pi / 2, 40)
T_PATH = Path.from_polyline(np.vstack([[0, -40], np.column_stack([-8 + 8 * np.cos(_phi), 5 + 8 * np.sin(_phi)]),
                                        [-25.4, 13]]))
STRAIGHT = make_stream("s", S_PATH, 34.0, 46.0, "s")
LEFT = make_stream("t", T_PATH, 34.0, 57.6, "l")
TURN_SCENE = scenario([STRAIGHT, LEFT], [(0, 1)])


@pytest.mark.parametrize("gap_m", [12.0, 16.0, 20.0])
def test_normalisation_gives_the_straight_stream_priority(gap_m: float) -> None:
    """Equal distance to the crossing; the left turn has the shorter remaining path, so CL
    (1/d̄ alone) lets it go first and NCL's straight-equivalent distance lets the straight go.
    (Both can still stop comfortably before the junction entry at 34 m, so neither is
    committed and the game decides.)"""
    chosen = {}
    for normalized in (True, False):
        sim = Sim(TURN_SCENE, NCLController(TURN_SCENE, normalized=normalized))
        sim.add("s0", STRAIGHT, 40.0 - gap_m, CAV.vstar_mps)
        sim.add("t0", LEFT, 40.0 - gap_m, CAV.vstar_mps)
        sim.step(0.0)
        (_, _, alloc), = sim.ctrl.allocation_log
        chosen[normalized] = alloc
    assert chosen[True] == {STRAIGHT.stream_id: 0, LEFT.stream_id: 1}
    assert chosen[False] == {STRAIGHT.stream_id: 1, LEFT.stream_id: 0}


def test_a_committed_vehicle_keeps_priority_and_never_stops_in_the_junction() -> None:
    """The left-turner has entered the conflict area slowly; normalisation alone would give the
    straight stream level 0, but then the committed vehicle could only stop inside [D12]: it is
    planned before the game (its stream is not allocated) and every allocation avoids it."""
    area = TURN_SCENE.junctions[0].conflicts[0]
    sim = Sim(TURN_SCENE, NCLController(TURN_SCENE))
    sim.add("t0", LEFT, area.s_in_b_m + 0.5, 1.0)
    sim.add("s0", STRAIGHT, area.s_in_a_m - 12.0, CAV.vstar_mps)  # can still yield comfortably
    sim.run(15.0)
    first = sim.ctrl.allocation_log[0][2]
    assert LEFT.stream_id not in first and first[STRAIGHT.stream_id] == 0
    t0 = sim.trajectory("t0")
    inside = (t0.s_m > area.s_in_b_m) & (t0.s_m - L < LEFT.junction_out_s_m)
    assert (t0.speed_mps[inside] > 0.1).all()
    assert sim.events.get("fallback", 0) == 0
    # t0 started inside the area (no entry time, so no PET row): compare exit and entry directly.
    t0_exit = first_time(t0, area.s_out_b_m + L)
    s0_entry = first_time(sim.trajectory("s0"), area.s_in_a_m)
    assert s0_entry - t0_exit >= 1.5 - DT


def test_cav_yields_to_a_predicted_hv_and_keeps_the_gap() -> None:
    sim = Sim(CROSS, NCLController(CROSS))
    sim.add("hv", B, 30.0, 3.0, cav=False)  # reaches the area in ~3 s and never yields
    sim.add("cav", A, 25.0, CAV.vstar_mps)  # alone it would be first, at ~3 s
    sim.run(12.0)
    pets = sim.pets()
    assert len(pets) == 1 and pets.first_id.iloc[0] == "hv"
    assert pets.pet_s.iloc[0] >= NCLController(CROSS).cfg.lattice.hv_gap_s - 0.05
    assert not any(any_overlap(w) for w in sim.worlds)
    assert sim.levels["cav"] <= {0, -1}  # alone in the game; -1 once past the junction


def test_released_vehicle_goes_straight_on_and_free_vehicle_follows_its_path() -> None:
    ctrl = NCLController(CROSS)
    info = VehicleInfo("r", CAV, True, A.path, ((A.stream_id, 0.0),), 0.0, L, 1.8)
    s_end = A.path.length_m
    w = World(0.0, ["r", "f"], [info, VehicleInfo("f", CAV, True, A.path, ((A.stream_id, 0.0),), 0.0, L, 1.8)],
              np.array([40.0, 20.0]), np.zeros(2), np.zeros(2), np.array([3.0, 3.0]), np.zeros(2),
              np.array([s_end, 60.0]), np.zeros(2))
    cmd = ctrl.decide(w, np.array([True, True]))
    assert cmd.ids == ["r", "f"]
    assert cmd.x_m[0] == pytest.approx(40.3) and cmd.speed_mps[0] == 3.0 and cmd.level_k[0] == -1
    assert cmd.level_k[1] == -1 and cmd.s_m[1] > 60.0  # past the junction: not in any game
    assert ctrl.allocation_log == []


# --- closed loops ------------------------------------------------------------------------------
def check_safe(sim: Sim, min_pet_s: float = 1.31) -> pd.DataFrame:
    assert not any(any_overlap(w) for w in sim.worlds)
    pets = sim.pets()
    assert (pets.pet_s >= min_pet_s).all(), pets
    return pets


def test_two_crossing_cav_streams_never_overlap_and_keep_pet_above_1_31_s() -> None:
    # Alternating arrivals, 3 s apart in each stream.
    spawns = [(3.0 * k + 0.5 * (name == "b"), f"{name}{k}", stream)
              for k in range(4) for name, stream in (("a", A), ("b", B))]
    sim = Sim(CROSS, NCLController(CROSS)).run(40.0, spawns)
    pets = check_safe(sim)
    assert len(pets) >= 2  # the streams met at the crossing (pairs closer than 5 s)
    assert sim.events.get("fallback", 0) == 0
    assert not sim.state  # everybody reached the end of its path: no deadlock
    assert set().union(*sim.levels.values()) == {-1, 0, 1}
    assert all(len(a) in (0, 1, 2) for _, _, a in sim.ctrl.allocation_log)  # 0: everybody committed


def test_three_mutually_crossing_streams_with_level_2() -> None:
    c = make_stream("c", line(-28.28, -28.28, 28.28, 28.28), 36.0, 44.0)
    scen = scenario([A, B, c], [(0, 1), (0, 2), (1, 2)])
    spawns = [(0.0, "a0", A), (0.0, "b0", B), (0.0, "c0", c), (2.5, "a1", A), (3.0, "b1", B), (3.5, "c1", c)]
    sim = Sim(scen, NCLController(scen)).run(40.0, spawns)
    pets = check_safe(sim)
    assert len(pets) >= 3
    assert not sim.state and sim.events.get("fallback", 0) == 0
    assert set().union(*sim.levels.values()) == {-1, 0, 1, 2}
    assert max(len(a) for _, _, a in sim.ctrl.allocation_log) == 3


# --- geometry the scenario's conflict areas miss ---------------------------------------------
def _diverge() -> tuple[Stream, Stream]:
    """One incoming lane (0–40 m) splitting into a straight connection and a left arc (R = 12 m)."""
    phi = np.linspace(0.0, np.pi / 2, 60)
    arc = np.column_stack([12.0 * np.sin(phi), 12.0 * (1.0 - np.cos(phi))])
    s_path = Path.from_polyline(np.array([[-40.0, 0.0], [0.0, 0.0], [12.0, 0.0], [52.0, 0.0]]),
                                ("in_0", ":J_0_0", "s_out_0"), np.array([0.0, 40.0, 52.0]))
    l_path = Path.from_polyline(np.vstack([[-40.0, 0.0], arc, [12.0, 52.0]]), ("in_0", ":J_1_0", "l_out_0"),
                                np.array([0.0, 40.0, 40.0 + 6.0 * np.pi]))
    straight = Stream("J:in_0->s_out_0", JUNCTION_ID, "in_0", "s_out_0", (":J_0_0",), "s", s_path, 40.0, 52.0)
    left = Stream("J:in_0->l_out_0", JUNCTION_ID, "in_0", "l_out_0", (":J_1_0",), "l", l_path, 40.0, 40.0 + 6.0 * np.pi)
    return straight, left


def test_path_map_follows_a_diverging_connection_until_the_paths_part() -> None:
    from ncl_sumo.controllers.ncl_paths import path_map
    straight, left = _diverge()
    f = path_map(straight.path, left.path)
    assert f(np.array([30.0]))[0] == pytest.approx(30.0)  # the shared lane
    assert f(np.array([44.0]))[0] == pytest.approx(44.0, abs=0.05)  # turned, still < 2 m apart
    assert np.isnan(f(np.array([50.0]))[0])  # 12 (1 − cos(10/12)) ≈ 3.9 m apart
    assert path_map(straight.path, line(0, 5, 10, 5)) is None


def test_a_cav_stops_behind_a_vehicle_that_turned_off_but_still_blocks_the_lane() -> None:
    straight, left = _diverge()
    scen = Scenario("hand-built", (Junction(JUNCTION_ID, (straight, left), ()),))
    sim = Sim(scen, NCLController(scen))
    # Front and rear both on its own junction lane (rear 1.5 m past the split, 9 cm off the
    # straight path): SUMO's same-lane leader no longer sees it, but it is in the way.
    sim.add("hv", left, 46.0, 0.0, cav=False)
    sim.add("cav", straight, 20.0, CAV.vstar_mps)
    sim.run(10.0)
    s = sim.trajectory("cav").s_m
    assert s.max() < 46.0 - L - 1.5 and s.iloc[-1] > 46.0 - L - 3.0  # waits close behind, no contact
    assert not any(any_overlap(w) for w in sim.worlds)


def test_streams_crossing_without_a_scenario_conflict_area_are_still_kept_apart() -> None:
    scen = Scenario("hand-built", (Junction(JUNCTION_ID, (A, B), ()),))  # the areas "missed"
    spawns = [(0.0, "a0", A), (0.0, "b0", B), (3.0, "a1", A), (3.0, "b1", B)]
    sim = Sim(scen, NCLController(scen)).run(30.0, spawns)
    assert not any(any_overlap(w) for w in sim.worlds)
    assert not sim.state and sim.events.get("fallback", 0) == 0


# --- liveness guard, objective variant, fallback counting --------------------------------------
def test_a_stream_that_waited_too_long_goes_first() -> None:
    chosen = []
    for waited_s in (0.0, 25.0):
        ctrl = NCLController(CROSS)
        sim = Sim(CROSS, ctrl)
        sim.add("b0", B, 30.0, 0.0)  # standing 8 m short of the crossing (at 38 m the game itself lets b go first)
        sim.add("a0", A, 33.0, CAV.vstar_mps)
        sim.add("a1", A, 23.0, CAV.vstar_mps)
        ctrl.memory = dataclasses.replace(ctrl.memory, still_since={"b0": -waited_s})
        sim.step(0.0)
        chosen.append(ctrl.allocation_log[-1][2][B.stream_id])
    assert chosen == [1, 0]  # the game alone lets stream a go; after 25 s standing, b goes
    assert sim.events["fallback"] == 0


def test_per_vehicle_objective_favours_the_fuller_approach() -> None:
    """SPEC [D11] averages d̄ over a stream's vehicles; summing 1/d̄ over vehicles instead
    (another reading of Algorithm 2) gives the platoon of three priority over the single car."""
    chosen = {}
    for per_vehicle in (False, True):
        ctrl = NCLController(CROSS, config=GameConfig(per_vehicle_objective=per_vehicle))
        sim = Sim(CROSS, ctrl)
        for k, s in enumerate((30.0, 22.0, 14.0)):
            sim.add(f"a{k}", A, s, CAV.vstar_mps)
        sim.add("b0", B, 30.0, CAV.vstar_mps)
        sim.step(0.0)
        chosen[per_vehicle] = ctrl.allocation_log[-1][2][A.stream_id]
    assert chosen == {False: 1, True: 0}


def test_a_stuck_committed_vehicle_counts_one_fallback_not_one_per_frame() -> None:
    a_long = make_stream("a", line(-40, 0, 50, 0), 36.8, 53.2)  # crosses b at x = 0 and c at x = 10
    c = make_stream("c", line(10, -40, 10, 40), 36.8, 43.2)
    scen = scenario([a_long, B, c], [(0, 1), (0, 2)])
    sim = Sim(scen, NCLController(scen))
    sim.add("cav", a_long, 41.5, 1.0)  # past the crossing with b: committed
    sim.add("hv", c, 41.0, 0.0, cav=False)  # standing in the crossing with a, for good
    sim.run(3.0)
    assert {k: sim.events[k] for k in ("fallback", "fallback_frames")} == {"fallback": 1, "fallback_frames": 30}
    # Why: the HV standing in the area is a static reservation; the candidates that stop short
    # of it would stop inside the junction [D12]; the rest break the limits.
    rejects = {k.removeprefix("lattice_reject_") for k in sim.events if k.startswith("lattice_reject_")}
    assert rejects == {"speed", "accel", "hold_line", "static_windows"}
    assert sim.trajectory("cav").s_m.max() < 49.0 - 0.25  # it stops short of the blocked crossing


# --- commitment honoured by every allocation ([D12]) --------------------------------------------
def test_a_starving_stream_does_not_override_a_committed_vehicle() -> None:
    """Found at 400 veh/h: the starvation guard put a waiting stream at level 0 while a vehicle
    of another stream was in their conflict area; level 0 ignored it and drove into it. A
    committed vehicle is planned before the game, so even the urgent stream yields to it."""
    area = CROSS.junctions[0].conflicts[0]
    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, area.s_in_a_m + 0.5, 0.5)  # inside the area, slow
    sim.add("b0", B, area.s_in_b_m - 3.0, 0.0)  # standing before it ...
    ctrl.memory = dataclasses.replace(ctrl.memory, still_since={"b0": -25.0})  # ... for 25 s: urgent
    sim.run(15.0)
    assert A.stream_id not in ctrl.allocation_log[0][2] and ctrl.allocation_log[0][2][B.stream_id] == 0
    assert not any(any_overlap(w) for w in sim.worlds)
    a0 = sim.trajectory("a0")
    inside = (a0.s_m > area.s_in_a_m) & (a0.s_m - L < A.junction_out_s_m)
    assert (a0.speed_mps[inside] > 0.1).all() and sim.events.get("fallback", 0) == 0
    gap_s = first_time(sim.trajectory("b0"), area.s_in_b_m) - first_time(a0, area.s_out_a_m + L)
    assert gap_s >= ctrl.cfg.lattice.cav_gap_s - DT - 1e-9  # the separation, on the 0.1 s frame grid


@pytest.mark.parametrize("latched", [True, False])
def test_the_guard_holds_a_front_it_put_first_until_it_commits(latched: bool) -> None:
    """Found at 400-500 veh/h: a left turner the guard put at level 0 set off, reached 0.5 m/s,
    its wait clock restarted and it lost level 0 on the way to its line (seed 4 at 300 veh/h:
    three times); it then waited over 30 s there. A front the guard put first keeps its clock,
    moving or not, until it commits; one it did not put first restarts it when it moves."""
    from ncl_sumo.controllers.ncl_frame import Frame, Memory

    area = CROSS.junctions[0].conflicts[0]
    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("b0", B, area.s_in_b_m - 12.0, 1.0)  # moving at 1 m/s, far from committed
    sim.add("a0", A, area.s_in_a_m - 30.0, CAV.vstar_mps)
    sim.step(0.0)
    world = sim.worlds[-1]
    mem = Memory(still_since={"b0": -20.0}, urgent=frozenset({"b0"}) if latched else frozenset())
    frame = Frame(ctrl, world, np.ones(world.n, dtype=bool), mem)
    _, memory = frame.run()
    b0 = world.ids.index("b0")
    assert b0 not in frame.committed
    assert (frame.level[b0] == 0) is latched
    assert (memory.urgent == frozenset({"b0"})) is latched
    assert (memory.still_since.get("b0") == -20.0) is latched


def test_a_vehicle_that_can_no_longer_stop_before_the_area_is_committed() -> None:
    """Commitment starts where comfortable braking (the HV norm's 2 m/s²) can no longer stop
    the vehicle before its hold line (the junction entry or the first area, whichever comes
    first): the game then plans only the other stream, around it."""
    area = CROSS.junctions[0].conflicts[0]
    cfg = GameConfig()
    zone_in = min(r[1] for r in NCLController(CROSS).zones[A.stream_id])
    hold = min(zone_in - cfg.lattice.zone_margin_m, A.junction_in_s_m)
    stop_m = CAV.vstar_mps**2 / (2.0 * cfg.hv_commit_decel_mps2)  # ≈ 4.9 m
    for gap_m, committed in ((stop_m - 0.5, True), (stop_m + 0.5, False)):
        ctrl = NCLController(CROSS)
        sim = Sim(CROSS, ctrl)
        sim.add("a0", A, hold - gap_m, CAV.vstar_mps)
        sim.add("b0", B, area.s_in_b_m - 8.0, CAV.vstar_mps)
        sim.add("b1", B, area.s_in_b_m - 16.0, CAV.vstar_mps)
        sim.step(0.0)
        assert (A.stream_id not in ctrl.allocation_log[-1][2]) is committed


@pytest.mark.parametrize("order_decel", [0.0, 1.0])
def test_a_car_that_cannot_stop_comfortably_joins_the_committed_order(order_decel: float) -> None:
    """Found at 300 veh/h: a car that crawled to its line and set off for its slot was re-ordered
    1-6 m before the line, braked to a stop there and stood until the starvation guard. With
    ``cav_order_decel_mps2`` a car that can no longer stop before its hold line at that braking
    joins the committed order (the game plans only the other stream, around it), while its
    commitment towards HVs stays the HV norm's (``Frame.own``)."""
    area = CROSS.junctions[0].conflicts[0]
    cfg = GameConfig(cav_order_decel_mps2=order_decel)
    zone_in = min(r[1] for r in NCLController(CROSS).zones[A.stream_id])
    hold = min(zone_in - cfg.lattice.zone_margin_m, A.junction_in_s_m)
    v = 3.0  # stops in 2.25 m at 2 m/s², in 4.5 m at 1 m/s²
    ctrl = NCLController(CROSS, config=cfg)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, hold - 3.5, v)
    sim.add("b0", B, area.s_in_b_m - 8.0, CAV.vstar_mps)
    sim.add("b1", B, area.s_in_b_m - 16.0, CAV.vstar_mps)
    sim.step(0.0)
    world = sim.worlds[-1]
    frame = Frame(ctrl, world, np.ones(world.n, dtype=bool), Memory())
    a0 = world.ids.index("a0")
    assert a0 not in frame.own
    assert (a0 in frame.committed) is (order_decel > 0)
    assert (A.stream_id not in ctrl.allocation_log[-1][2]) is (order_decel > 0)


def test_a_standing_vehicle_claims_a_later_slot_in_a_crossing_platoon() -> None:
    """Found at 300 veh/h: a vehicle standing at the crossing whose only plans were "stay" or
    "go now" could never fit between the committed members of a dense crossing flow, so every
    follower of that flow went first. Wait-then-go candidates let its level-0 plan claim the
    next slot; the flow's uncommitted followers then yield to it."""
    area = CROSS.junctions[0].conflicts[0]
    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("b0", B, area.s_in_b_m - 1.0, 0.0)
    for k in range(4):  # the first one is committed; 8 m apart at v*
        sim.add(f"a{k}", A, area.s_in_a_m - 1.0 - 8.0 * k, CAV.vstar_mps)
    ctrl.memory = dataclasses.replace(ctrl.memory, still_since={"b0": -25.0})  # urgent: the starvation guard makes it level 0
    sim.run(20.0, [(1.8 * (k + 1), f"a{k + 4}", A) for k in range(10)])
    assert not any(any_overlap(w) for w in sim.worlds)
    assert first_time(sim.trajectory("b0"), area.s_out_b_m + L) < 8.0  # 12.5 s without the candidates


def test_a_committed_vehicle_stops_for_a_committed_one_stuck_in_its_area() -> None:
    """Found at 400 veh/h: of two committed vehicles, the one planned first (further past its
    commitment point) ignored the other, which had stopped inside their shared area (it could
    not keep its gap), and drove into it."""
    a_long = make_stream("a", line(-40, 0, 50, 0), 36.8, 53.2)  # crosses b at x = 0 and c at x = 10
    c = make_stream("c", line(10, -40, 10, 40), 36.8, 43.2)
    scen = scenario([a_long, B, c], [(0, 1), (0, 2)])
    ctrl = NCLController(scen)
    zone_c = [r for r in ctrl.zones[c.stream_id] if r[3] == a_long.stream_id][0]
    zone_a = [r for r in ctrl.zones[a_long.stream_id] if r[3] == c.stream_id][0]
    sim = Sim(scen, ctrl)
    sim.add("c0", c, zone_c[1] + 0.2, 0.0)  # standing in the crossing with a ...
    sim.add("hv", c, zone_c[2] + ctrl.cfg.lattice.hv_margin_m + L + 0.1, 0.0, cav=False)  # ... behind a standing HV
    sim.add("a0", a_long, zone_a[1] - 4.0, 2.0)  # past the crossing with b: committed
    sim.run(3.0)
    assert not any(any_overlap(w) for w in sim.worlds)
    assert sim.trajectory("a0").s_m.max() < zone_a[1]


def test_vehicles_committed_in_the_same_frame_keep_their_order_at_the_shared_area() -> None:
    """Found at 300 veh/h: two vehicles became committed in the same frame; the one whose first
    conflict area came sooner was planned first, although at the area they share the other one's
    plan passed first — which then could not keep the gap and braked (a fallback). Committed
    vehicles keep the order their last plans had at every shared area."""
    a_long = make_stream("a", line(-40, 0, 50, 0), 36.8, 53.2)  # crosses b at x = 0 and c at x = 10
    c = make_stream("c", line(10, -40, 10, 40), 36.8, 43.2)
    scen = scenario([a_long, B, c], [(0, 1), (0, 2)])
    for a_s, c_s in ((32.6, 32.0), (33.0, 32.2), (33.2, 32.4)):
        sim = Sim(scen, NCLController(scen))
        sim.add("a0", a_long, a_s, CAV.vstar_mps)
        sim.add("c0", c, c_s, CAV.vstar_mps)
        sim.run(12.0)
        assert not any(any_overlap(w) for w in sim.worlds)
        assert sim.events.get("fallback", 0) == 0
        assert sim.pets().pet_s.min() >= 1.31


@pytest.mark.parametrize("hv_speed_mps, reserved", [(0.0, False), (0.2, False), (1.0, True)])
def test_an_hv_crawling_before_the_area_is_waiting_not_arriving(hv_speed_mps: float, reserved: bool) -> None:
    """Found in case 2 (ROP 0.6): an HV creeping at its stop line at 0.1 m/s was predicted to
    arrive early (accelerating) and to leave at its crawl (after minutes), so a committed CAV
    in the junction had no feasible plan and stood, while the HV waited for it. Slower than
    ``hv_crawl_mps`` an HV before the area reserves nothing; faster, it is predicted as before."""
    ctrl = NCLController(CROSS)
    zone_b = [r for r in ctrl.zones[B.stream_id] if r[3] == A.stream_id][0]
    zone_a = [r for r in ctrl.zones[A.stream_id] if r[3] == B.stream_id][0]
    sim = Sim(CROSS, ctrl)
    sim.add("hv", B, zone_b[1] - 2.5, hv_speed_mps, cav=False)
    sim.add("cav", A, zone_a[1] - 1.0, 2.0)  # committed: cannot stop before the area
    sim.step(0.0)
    w = sim.worlds[-1]
    vehs = [ctrl.vehicle(w, i) for i in range(w.n)]
    rows = ctrl.static_rows(w, vehs, np.array([False, True]), np.zeros(2, dtype=bool), ctrl.memory.exits)
    assert any(r[0] == "hv" for rr in rows.values() for r in rr) == reserved
    if not reserved:
        sim.state["hv"][1] = 0.0  # it keeps waiting
        for k in range(1, 30):
            sim.state["hv"][1] = hv_speed_mps if sim.state["hv"][0] < zone_b[1] - 1.0 else 0.0
            sim.step(k * DT)
        assert sim.events.get("fallback", 0) == 0
        assert sim.trajectory("cav").s_m.max() > zone_a[2] + L  # through the area
        assert not any(any_overlap(w) for w in sim.worlds)


def test_a_queued_front_waits_for_the_other_stream_ahead_of_it() -> None:
    """Found at 500 veh/h: a straight car queued behind a left turner on the same lane had waited
    longest, so the starvation guard gave the straight stream level 0 — which moved nobody, as
    the left turner in front of it was the one starving. The wait counts for the stream ahead."""
    straight, left = _diverge()
    c = make_stream("c", Path.from_polyline(np.array([[6.0, -40.0], [6.0, 40.0]])), 36.0, 44.0)
    scen = Scenario("hand-built", (Junction(JUNCTION_ID, (straight, left, c), ()),))
    levels = {}
    for queued in (True, False):
        ctrl = NCLController(scen)
        sim = Sim(scen, ctrl)
        sim.add("l0", left, 38.0, 0.0)
        sim.add("s0", straight, 38.0 - L - 2.0 if queued else 20.0, 0.0)
        sim.add("c0", c, 20.0, CAV.vstar_mps)
        ctrl.memory = dataclasses.replace(ctrl.memory, still_since={"l0": -9.0, "s0": -25.0})
        sim.step(0.0)
        levels[queued] = ctrl.allocation_log[-1][2]
    assert levels[True][left.stream_id] == 0 and levels[True][straight.stream_id] != 0
    assert levels[False][straight.stream_id] == 0


# --- one frame on its own ---------------------------------------------------------------------
def test_one_frame_is_a_function_of_world_and_memory() -> None:
    """A frame reads the previous frame's Memory and returns the next one; it changes nothing
    else, so replaying it from the same (world, memory) gives the same commands and memory."""
    from ncl_sumo.controllers.ncl_frame import Frame

    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, 30.0, CAV.vstar_mps)
    sim.add("a1", A, 20.0, CAV.vstar_mps)
    sim.add("b0", B, 32.0, 0.0)  # standing before the crossing: the game lets it go, a0 waits
    for k in range(25):  # a0 slows to a wait (its clock runs)
        sim.step(k * 0.1)
    world = sim.worlds[-1]
    mask = np.ones(world.n, dtype=bool)
    before = ctrl.memory
    runs = [Frame(ctrl, world, mask, before).run() for _ in range(2)]
    assert ctrl.memory is before  # the frame did not write into the controller
    (c1, m1), (c2, m2) = runs
    assert np.array_equal(c1.x_m, c2.x_m) and np.array_equal(c1.speed_mps, c2.speed_mps) and m1 == m2
    assert m1.last_plan.keys() == m2.last_plan.keys() and all(
        np.array_equal(a, b) for v in m1.last_plan for a, b in zip(m1.last_plan[v], m2.last_plan[v]))
    waiting = set(m1.still_since) & set(before.still_since)
    assert waiting and all(m1.still_since[v] == before.still_since[v] < world.time_s for v in waiting)
    assert set(m1.committed_at) <= set(world.ids) and m1.lateral_acc.keys() == set(world.ids)
    # from an empty memory the same world is another frame: those waits start now
    _, fresh = Frame(ctrl, world, mask).run()
    assert all(fresh.still_since[v] == world.time_s for v in waiting)


def test_the_delay_objective_weighs_cars_where_the_paper_weighs_streams() -> None:
    """A lone car and a two-car stream reach the crossing almost together: the paper's objective
    (Σ over streams of 1/d̄) gives the lone car right of way, the delay ablation (least total
    remaining distance over every car) the stream with two cars."""
    chosen = {}
    for delay in (False, True):
        ctrl = NCLController(CROSS, config=GameConfig(delay_objective=delay))
        sim = Sim(CROSS, ctrl)
        sim.add("b0", B, 28.0, CAV.vstar_mps)  # the lone car
        sim.add("a0", A, 27.0, CAV.vstar_mps)
        sim.add("a1", A, 18.0, CAV.vstar_mps)
        sim.step(0.0)
        chosen[delay] = ctrl.allocation_log[-1][2][B.stream_id]
    assert chosen == {False: 0, True: 1}


def test_a_leader_is_kept_across_a_diverge_until_the_paths_are_a_body_width_plus_apart(fourarm2lane_net) -> None:
    """fourarm2lane, ROP 0.6, seed 0: a right-turner lost the straight car ahead of it (same
    entry lane) when their centre lines were 2 m apart, and its front corner swept the other's
    rear. The leader now stays mapped onto the follower's path until they are 3 m apart."""
    from ncl_sumo.controllers.ncl_paths import path_map
    from ncl_sumo.scenario import load_scenario

    scen, _ = load_scenario(fourarm2lane_net)
    streams = {s.stream_id: s for j in scen.junctions for s in j.streams}
    straight, right = streams["C:W2C_0->C2E_0"], streams["C:W2C_0->C2S_0"]
    f = path_map(right.path, straight.path)  # the straight car's positions on the right-turner's path
    s = np.linspace(straight.junction_in_s_m, straight.junction_out_s_m, 200)
    apart = np.hypot(*(straight.path.xy_m[np.searchsorted(straight.path.s_m, s).clip(0, len(straight.path.s_m) - 1)]
                       - right.path.point(s)).T)
    mapped = np.isfinite(f(s))
    assert mapped[apart < 2.9].all()  # still "in the way" where the centre lines are up to 2.9 m apart
    assert not mapped[apart > 3.5].any()


def test_a_vehicle_that_commits_while_yielding_keeps_yielding() -> None:
    """a0 commits (it can no longer stop comfortably) while its last plan let the farther b0 go
    first: b0 joins the committed order ahead of it, so a0 keeps yielding instead of taking the
    slot b0 was planned into (b0 would have had to brake hard)."""
    area = CROSS.junctions[0].conflicts[0]
    cfg = GameConfig()
    key = NCLController(CROSS).zones[A.stream_id][0][0]
    hold_a = min(min(r[1] for r in NCLController(CROSS).zones[A.stream_id]) - cfg.lattice.zone_margin_m,
                 A.junction_in_s_m)
    for yielded in (True, False):
        ctrl = NCLController(CROSS)
        sim = Sim(CROSS, ctrl)
        sim.add("a0", A, hold_a - 4.0, CAV.vstar_mps)  # inside its comfortable stopping distance
        sim.add("b0", B, area.s_in_b_m - 14.0, CAV.vstar_mps)  # can still yield comfortably
        first, second = (2.0, 3.5) if yielded else (3.5, 2.0)
        ctrl.memory = dataclasses.replace(ctrl.memory, last_zone_entry={"b0": {key: first}, "a0": {key: second}},
                                          last_entry={"b0": first, "a0": second})
        sim.step(0.0)
        alloc = ctrl.allocation_log[-1][2]
        assert (B.stream_id not in alloc) is yielded  # b0 committed with a0, ahead of it
        sim.run(12.0)
        t_a, t_b = first_time(sim.trajectory("a0"), area.s_in_a_m), first_time(sim.trajectory("b0"), area.s_in_b_m)
        assert (t_b < t_a) is yielded
        assert not any(any_overlap(w) for w in sim.worlds) and sim.events.get("fallback", 0) == 0


def test_a_car_committed_earlier_but_standing_keeps_behind_one_that_went_ahead_of_it() -> None:
    """Found on the four-arm two-lane net (CL, ROP 0.6, seed 1): a car crept 3 mm past its hold
    line at t = 111 s (committed from then on) and stood; a car committed at 112 s crossed in
    front of its standstill; at 115 s the first set off, planned first by commitment time as if
    the second were not there, and entered their area 0.47 s after it (a CAV–CAV PET of 0.47 s).
    The last plans' order at the shared area comes before the commitment time."""
    from ncl_sumo.controllers.ncl_frame import Frame, Memory

    ctrl = NCLController(CROSS)
    key_a = [r for r in ctrl.zones[A.stream_id] if r[3] == B.stream_id][0]
    key = key_a[0]
    sim = Sim(CROSS, ctrl)
    hold = min(key_a[1] - ctrl.cfg.lattice.zone_margin_m, A.junction_in_s_m)
    sim.add("a0", A, hold + 0.003, 0.0)  # standing just past its hold line: committed
    sim.add("b0", B, key_a[1] - 3.0, CAV.vstar_mps)  # about to cross: committed, its plan goes first
    sim.step(0.0)
    world = sim.worlds[-1]
    mem = Memory(committed_at={"a0": -4.0, "b0": -3.0},
                 commit_stream={"a0": A.stream_id, "b0": B.stream_id},
                 last_zone_entry={"a0": {key: np.inf}, "b0": {key: 0.5}})
    frame = Frame(ctrl, world, np.ones(world.n, dtype=bool), mem)
    a0, b0 = world.ids.index("a0"), world.ids.index("b0")
    assert {a0, b0} <= frame.committed
    assert frame._commit_order([a0, b0]) == [b0, a0]
    frame.run()
    entry_a = frame.final[a0].window(key)[0]
    exit_b = frame.final[b0].window([r for r in ctrl.zones[B.stream_id] if r[3] == A.stream_id][0][0])[1]
    assert entry_a >= exit_b + ctrl.cfg.lattice.cav_gap_s - 1e-6


@pytest.mark.parametrize("cav_claim_s, bound", [(None, True), (1.0, True), (9.0, False)])
def test_an_hv_whose_claim_is_old_reserves_its_area_except_for_older_claimants(cav_claim_s, bound) -> None:
    """Found on the four-arm two-lane net (ROP 0.6): NCL took an HV standing at its line as
    waiting (reserving nothing), so streams of CAVs kept it there for 30 s. An HV whose claim
    under the HV norm is ``hv_claim_s`` old reserves its area as if it set off now; a CAV whose
    own claim is older ignores it (the norm makes the HV wait for that CAV: a cycle otherwise)."""
    zone_b = [r for r in NCLController(CROSS).zones[B.stream_id] if r[3] == A.stream_id][0]
    claims = {"hv": 6.0} | ({} if cav_claim_s is None else {"cav": cav_claim_s})
    ctrl = NCLController(CROSS, config=GameConfig(hv_claim_s=4.0), hv_claims=lambda: claims)
    sim = Sim(CROSS, ctrl)
    sim.add("hv", B, zone_b[1] - 2.5, 0.0, cav=False)  # standing at its line
    zone_a = [r for r in ctrl.zones[A.stream_id] if r[3] == B.stream_id][0]
    # moving towards the junction, or waiting at its own line
    start = (20.0, CAV.vstar_mps) if cav_claim_s is None else (zone_a[1] - 2.5, 0.0)
    sim.add("cav", A, *start)
    for k in range(80):
        sim.state["hv"][1] = 0.0  # the HV keeps waiting: the reservation slides with it
        sim.step(k * DT)
    entered = sim.trajectory("cav").s_m.max() >= zone_a[1]
    assert entered != bound
    # without the claims (another HV controller, or none), or with the rule off, the standing HV reserves nothing
    free = Sim(CROSS, NCLController(CROSS, config=GameConfig(hv_claim_s=np.inf), hv_claims=lambda: claims))
    free.add("hv", B, zone_b[1] - 2.5, 0.0, cav=False)
    free.add("cav", A, *start)
    free.run(8.0)
    assert free.trajectory("cav").s_m.max() >= zone_a[1]


@pytest.mark.parametrize("held_for, avoided", [(frozenset({"cav"}), False), (frozenset({"other"}), True),
                                               (frozenset(), True)])
def test_a_cav_does_not_plan_around_an_hv_the_norm_holds_for_it(held_for, avoided) -> None:
    """Found on the skewed net (ROP 0.6): a CAV waiting at its line (a claimant under the HV norm)
    planned around an HV approaching at speed, which the norm was stopping at its own line for
    that CAV: both waited until the HV had slowed to a crawl. An HV the norm holds at its entry
    for a CAV, and that can still stop there, no longer reserves its area for that CAV; for any
    other CAV it does."""
    ctrl = NCLController(CROSS, hv_waits=lambda: {"hv": held_for})
    zone_b = [r for r in ctrl.zones[B.stream_id] if r[3] == A.stream_id][0]
    zone_a = [r for r in ctrl.zones[A.stream_id] if r[3] == B.stream_id][0]
    sim = Sim(CROSS, ctrl)
    sim.add("hv", B, zone_b[1] - 15.0, 3.0, cav=False)  # 3 m/s, 12 m before its line: can stop
    sim.add("cav", A, zone_a[1] - 2.5, 0.0)             # waiting at its line
    sim.step(0.0)
    w = sim.worlds[-1]
    frame = Frame(ctrl, w, np.array([False, True]), ctrl.memory)
    cav = w.ids.index("cav")
    assert (len(frame.statics[cav].zone) > 0) == avoided
    # off: every CAV plans around it
    off = NCLController(CROSS, config=GameConfig(hv_norm_waits=False), hv_waits=lambda: {"hv": held_for})
    assert len(Frame(off, w, np.array([False, True]), off.memory).statics[cav].zone) > 0


def test_a_committed_car_waiting_at_its_line_lets_nobody_go_first_by_waiting() -> None:
    """Found on the four-arm two-lane net (NCL, ROP 1, seed 4): a committed car waited at its
    line; its plan entered no area within the horizon, and that counted as letting every car of
    a crossing stream go first, so each arrival joined the committed order ahead of it — 22
    cars crossed in 30 s, it never went. A plan that waits beyond its horizon lets nobody go
    first: arrivals that can still stop stay in the game, and the waiting car gets its turn."""
    ctrl = NCLController(CROSS)
    key_a = [r for r in ctrl.zones[A.stream_id] if r[3] == B.stream_id][0]
    key = key_a[0]
    hold = min(key_a[1] - ctrl.cfg.lattice.zone_margin_m, A.junction_in_s_m)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, hold + 0.003, 0.0)              # just past its hold line, standing: committed
    sim.add("b0", B, key_a[1] - 30.0, CAV.vstar_mps)  # 30 m away: can still stop comfortably
    sim.step(0.0)
    world = sim.worlds[-1]
    mem = Memory(committed_at={"a0": -4.0}, commit_stream={"a0": A.stream_id},
                 last_zone_entry={"a0": {key: np.inf}, "b0": {key: 6.0}})
    frame = Frame(ctrl, world, np.ones(world.n, dtype=bool), mem)
    a0, b0 = world.ids.index("a0"), world.ids.index("b0")
    assert a0 in frame.committed and b0 not in frame.committed
    # closed loop: a0 committed and waiting, a platoon arriving on B 2.5 s apart
    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, hold + 0.003, 0.0)
    for k in range(8):
        sim.add(f"b{k}", B, key_a[1] - 12.0 - 2.5 * CAV.vstar_mps * k, CAV.vstar_mps)
    sim.run(30.0)
    t_a = first_time(sim.trajectory("a0"), key_a[1])
    t_b = [first_time(sim.trajectory(f"b{k}"), [r for r in ctrl.zones[B.stream_id] if r[3] == A.stream_id][0][1])
           for k in range(8)]
    assert np.isfinite(t_a) and t_a < max(t_b)  # it does not wait for the whole platoon
    assert not any(any_overlap(w) for w in sim.worlds)


def test_the_planning_slack_applies_to_uncertain_windows_not_to_committed_plans() -> None:
    """``plan_slack_s`` absorbs what another vehicle's plan may still change; a committed
    vehicle's plan is made first, in a fixed order, and an exit that happened is a fact. An
    uncommitted car behind a committed one therefore plans with the separation itself (at
    100 veh/h the slack against committed cars cost NCL 0.003 m/s against Batch)."""
    area = CROSS.junctions[0].conflicts[0]
    cfg = dataclasses.replace(GameConfig(), plan_slack_s=1.0)
    sep = cfg.lattice.cav_gap_s
    sim = Sim(CROSS, NCLController(CROSS, cfg))
    sim.add("a0", A, area.s_in_a_m - 3.0, CAV.vstar_mps)  # committed from the first frame
    sim.add("b0", B, area.s_in_b_m - 15.0, CAV.vstar_mps)  # at v* it would enter 0.4 s after a0 left
    sim.run(12.0)
    pets = sim.pets()
    assert not any(any_overlap(w) for w in sim.worlds)
    assert sep - 0.09 <= pets.pet_s.min() < sep + 0.2  # 1.67 s with the slack against a0 as well


def test_a_frame_hands_its_plans_on_and_the_next_frame_continues_them() -> None:
    """Memory.last_plan: the next frame's lattice of a vehicle that followed its plan holds that
    plan continued (one frame later, where the vehicle is); a vehicle that is not where its plan
    put it (here: moved by hand) gets none."""
    ctrl = NCLController(CROSS)
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, 10.0, CAV.v0_mps)
    sim.add("b0", B, 12.0, CAV.v0_mps)
    sim.step(0.0)
    assert set(ctrl.memory.last_plan) == {"a0", "b0"}
    sim.state["b0"][0] += 1.0  # b0 did not do what its plan said
    S = {v: sim.state[v] for v in ("a0", "b0")}
    cols = (np.array([S[v][k] for v in S]) for k in (3, 4, 5, 1, 2, 0))  # x, y, yaw, v, a, s
    w = World(DT, ["a0", "b0"], [sim.info[v] for v in ("a0", "b0")], *cols, np.zeros(2))
    frame = Frame(ctrl, w, np.array([True, True]), ctrl.memory)
    cont = {v: frame.planners[i].ego.continuation for i, v in enumerate(w.ids)}
    made = ctrl.memory.last_plan["a0"]
    assert cont["b0"] is None
    assert cont["a0"] is not None and cont["a0"][0][0] == pytest.approx(S["a0"][0])
    assert cont["a0"][1][:10] == pytest.approx(np.asarray(made[2])[1:11], abs=1e-9)


def test_a_committed_car_standing_past_its_line_waits_the_full_separation_for_a_slow_cav() -> None:
    """A committed car a fallback left standing past its hold line has no plan that both waits
    and keeps moving inside the junction [D12]; relaxing the separation to the CAV ahead of it
    in the committed order (which never waits for it) let it merge 0.80 s behind one held up
    by a conservative HV (Case 3a, seed 3). Standing, it waits instead: nothing stops by it."""
    area = CROSS.junctions[0].conflicts[0]
    sep = GameConfig().lattice.cav_gap_s
    sim = Sim(CROSS, NCLController(CROSS))
    sim.add("hv", A, area.s_out_a_m + L + 0.5, 1.0, cav=False)  # just past the area, at 1 m/s
    sim.add("a0", A, area.s_in_a_m - 0.3, 1.0)  # behind it: crosses at about 1 m/s
    sim.add("b0", B, B.junction_in_s_m + 0.5, 0.0)  # standing inside the junction, short of the area
    sim.run(15.0)
    assert not any(any_overlap(w) for w in sim.worlds)
    b0 = sim.trajectory("b0")
    assert first_time(b0, area.s_in_b_m) < 15.0  # it does go
    assert sim.pets().pet_s.min() >= sep - DT
    assert sim.events.get("separation_relaxed", 0) == 0


@pytest.mark.parametrize("wait", [False, True])
def test_a_committed_car_short_of_its_first_area_waits_there_for_a_late_cav_only_when_set(wait: bool) -> None:
    """A car that has just set off past its junction entry is committed [D12], yet it can still
    stop short of its first area, where it blocks none. ``wait_before_area``: it does, keeping the
    full separation to the CAV ahead of it in the committed order, which a slow HV holds up;
    without it, it relaxes the separation or brakes as on a fallback (Case 3b, 15 s plans, seed 1:
    1.06 s)."""
    area = CROSS.junctions[0].conflicts[0]
    sep = GameConfig().lattice.cav_gap_s
    sim = Sim(CROSS, NCLController(CROSS, config=GameConfig(wait_before_area=wait)))
    sim.add("hv", A, area.s_out_a_m + L + 0.5, 1.0, cav=False)  # just past the area, at 1 m/s
    sim.add("a0", A, area.s_in_a_m - 0.3, 1.0)  # behind it: crosses at about 1 m/s
    sim.add("b0", B, B.junction_in_s_m + 0.2, 1.5)  # moving, past its entry, short of the area
    sim.run(15.0)
    assert not any(any_overlap(w) for w in sim.worlds)
    assert first_time(sim.trajectory("b0"), area.s_in_b_m) < 15.0  # it does go
    relaxed_or_braked = sim.events.get("separation_relaxed", 0) + sim.events.get("fallback_frames", 0)
    if wait:  # a planned wait: no emergency braking, nothing relaxed, the full separation
        assert sim.events.get("waited_before_area", 0) > 0 and relaxed_or_braked == 0
        assert sim.pets().pet_s.min() >= sep - DT
    else:  # no plan both stops inside the junction and keeps the separation
        assert relaxed_or_braked > 0 and "waited_before_area" not in sim.events


@pytest.mark.parametrize("blocks", [False, True])
def test_an_hv_standing_at_its_line_inside_an_area_blocks_a_committed_cav_only_when_set(
        blocks: bool) -> None:
    """Found with 15 s plans on the skewed net (CL, ROP 0.6, seed 2): a conflict area begins
    before one path's junction entry, and a committed CAV set off across the nose of an HV
    standing at its line, inside that area (it could still stop at its entry, so the CAV left it
    to wait there). ``hv_at_area_blocks``: an HV whose window has begun is planned around."""
    b_near = make_stream("b", line(0, -40, 0, 40), 39.5, 43.2)  # its entry 0.5 m past the area's start
    scen = scenario([A, b_near], [(0, 1)])
    ctrl = NCLController(scen, config=GameConfig(hv_at_area_blocks=blocks))
    zone_a = [r for r in ctrl.zones[A.stream_id] if r[3] == b_near.stream_id][0]
    zone_b = [r for r in ctrl.zones[b_near.stream_id] if r[3] == A.stream_id][0]
    sim = Sim(scen, ctrl)
    sim.add("hv", b_near, b_near.junction_in_s_m - 0.3, 0.0, cav=False)  # standing at its line, in the area
    sim.add("cav", A, zone_a[1] - 1.0, 2.0)  # committed: cannot stop before the area
    sim.step(0.0)
    w = sim.worlds[-1]
    vehs = [ctrl.vehicle(w, i) for i in range(w.n)]
    assert zone_b[1] <= float(w.s_m[0]) < b_near.junction_in_s_m  # in the area, yet it can stop at its entry
    rows = ctrl.static_rows(w, vehs, np.array([False, True]), np.zeros(2, dtype=bool), ctrl.memory.exits)
    res = ctrl.static_for("cav", float(w.s_m[1]), vehs[1], rows, {"hv": False, "cav": True}, committed=True)
    assert res.size == (1 if blocks else 0)
    if blocks:
        assert res.t_enter_s[0] == -np.inf and res.t_exit_s[0] == np.inf  # standing there: for good


def test_a_starving_hv_just_short_of_an_area_does_not_hold_the_committed_cav_it_waits_for() -> None:
    """Found on the four-arm two-lane net (NCL, ROP 0.6, seed 3, ``near_areas_separate_cavs`` off):
    an HV waiting at its line with an old claim, its front within ``hv_margin_m`` short of an
    area that begins before its entry, reserved the area from −∞ (as if already in it), so with
    ``hv_at_area_blocks`` a committed CAV beside it planned around it, while the HV norm held the
    HV for that committed CAV: both stood 29 s. Standing before the area, its window begins now at
    the earliest: a committed CAV goes (the HV waits for it), an uncommitted one still yields."""
    b_near = make_stream("b", line(0, -40, 0, 40), 39.5, 43.2)  # its entry 0.5 m past the area's start
    scen = scenario([A, b_near], [(0, 1)])
    ctrl = NCLController(scen, config=GameConfig(hv_claim_s=4.0), hv_claims=lambda: {"hv": 6.0})
    zone_a = [r for r in ctrl.zones[A.stream_id] if r[3] == b_near.stream_id][0]
    zone_b = [r for r in ctrl.zones[b_near.stream_id] if r[3] == A.stream_id][0]
    sim = Sim(scen, ctrl)
    sim.add("hv", b_near, zone_b[1] - 0.5, 0.0, cav=False)  # waiting 0.5 m short of the area
    sim.add("cav", A, zone_a[1] - 1.0, 2.0)
    sim.step(0.0)
    w = sim.worlds[-1]
    vehs = [ctrl.vehicle(w, i) for i in range(w.n)]
    assert zone_b[1] - ctrl.cfg.lattice.hv_margin_m < float(w.s_m[0]) < zone_b[1]
    rows = ctrl.static_rows(w, vehs, np.array([False, True]), np.zeros(2, dtype=bool), ctrl.memory.exits,
                            starving={0: 6.0})
    mask_cav = {"hv": False, "cav": True}
    assert ctrl.static_for("cav", float(w.s_m[1]), vehs[1], rows, mask_cav, committed=True).size == 0
    res = ctrl.static_for("cav", float(w.s_m[1]), vehs[1], rows, mask_cav, committed=False)
    assert res.size == 1 and res.t_enter_s[0] == 0.0 and np.isfinite(res.t_exit_s[0])


def test_same_order_compares_only_the_streams_of_both_frames() -> None:
    last_ids = frozenset({"a", "b", "c"})
    last = frozenset({("b", "a"), ("c", "a")})  # b and c plan around a
    assert same_order(frozenset({("b", "a")}), frozenset({"a", "b"}), last, last_ids)  # c has left
    assert not same_order(frozenset({("a", "b")}), frozenset({"a", "b"}), last, last_ids)  # flipped
    assert same_order(frozenset({("b", "a"), ("d", "b")}), frozenset({"a", "b", "d"}), last, last_ids)  # d is new
    assert not same_order(frozenset(), frozenset({"a", "b"}), last, last_ids)  # b no longer yields


@pytest.mark.parametrize("h", [0.0, 10.0])
def test_with_a_large_hysteresis_the_order_between_two_streams_does_not_flip(h: float) -> None:
    """Two cars abreast and a third arriving behind one of them: the paper's game (h = 0) flips
    the order between the two streams frame after frame (near-ties of the objective); with
    allocation_hysteresis = 10 the first order holds while both streams are in the game."""
    ctrl = NCLController(CROSS, config=GameConfig(allocation_hysteresis=h))
    sim = Sim(CROSS, ctrl)
    sim.add("a0", A, 14.0, CAV.vstar_mps)
    sim.add("b0", B, 14.0, CAV.vstar_mps)
    orders = []
    for k in range(100):
        if k == 10:
            sim.add("a1", A, 0.0, CAV.vstar_mps)
        sim.step(DT)
        ids, order = ctrl.memory.last_order.get(JUNCTION_ID, (frozenset(), frozenset()))
        if len(ids) == 2:
            orders.append(order)
    assert not any(any_overlap(w) for w in sim.worlds)
    flips = sum(a != b for a, b in zip(orders, orders[1:]))
    assert len(orders) > 20 and (flips == 0) == (h > 0)


@pytest.mark.parametrize("separate", [False, True])
def test_cavs_pass_a_pair_whose_bodies_never_touch_side_by_side_unless_set(separate: bool) -> None:
    """Held-out Y-junction: half its stream pairs have an area only because the bodies come
    within the HVs' contact margin (``touching`` False), and NCL kept the 1.4 s CAV–CAV gap there
    while FCFS and Batch, whose CAV zones are where footprints meet, let two CAVs pass at once
    (NCL 0.108 m/s below FCFS at ROP 1). Two parallel streams 0.2 m apart body to body, one such
    area: side by side at v*, neither slows with ``near_areas_separate_cavs`` off (the default); on, one yields."""
    a = make_stream("a", line(-40, 0, 40, 0), 36.8, 43.2)
    p = make_stream("p", line(-40, 2.0, 40, 2.0), 36.8, 43.2)
    near = ConflictArea(0, a.stream_id, p.stream_id, "crossing", 36.8, 43.2, 36.8, 43.2, touching=False)
    scen = Scenario("hand-built", (Junction(JUNCTION_ID, (a, p), (near,)),))
    ctrl = NCLController(scen, config=GameConfig(near_areas_separate_cavs=separate))
    assert bool(ctrl.cav_free) is not separate
    assert near_only_zones(scen) == {(JUNCTION_ID, a.stream_id, p.stream_id)}
    sim = Sim(scen, ctrl)
    sim.add("a0", a, 20.0, CAV.vstar_mps)
    sim.add("p0", p, 20.0, CAV.vstar_mps)
    for k in range(60):
        sim.step(k * DT)
    slowest = min(v for *_, v in sim.rows)
    assert (slowest > CAV.vstar_mps - 0.05) is not separate, slowest
    assert not any(any_overlap(w) for w in sim.worlds)

"""HV behaviour of SPEC §3 with Table 3's θ, on hand-built scenes stepped without SUMO."""
from __future__ import annotations

import numpy as np
import pytest
from scenes import (
    any_overlap,
    crossing_paths,
    crossing_scenario,
    curved_path,
    events_of,
    footprint_distance,
    make_world,
    simulate,
    straight_path,
    stream_offsets,
    vehicle,
)

from ncl_sumo.config import AGGRESSIVE, CAV, CONSERVATIVE, NORMAL, DriverType
from ncl_sumo.controllers.hv import HVController, HVParams, off_path_penalty
from ncl_sumo.models.kinematics import ACCELERATE, MAINTAIN, TURN_LEFT, TURN_RIGHT
from ncl_sumo.world import World

A_PATH, B_PATH = crossing_paths()
CROSSING = crossing_scenario(A_PATH, B_PATH)
CONFLICT = CROSSING.junctions[0].conflicts[0]


def _hv_mask(world: World) -> np.ndarray:
    return np.array([not inf.is_cav for inf in world.info])


def _run(world: World, frames: int, controller: HVController | None = None, log: dict | None = None) -> list[World]:
    ctl = controller or HVController(CROSSING)
    decide = lambda w: ctl.decide(w, _hv_mask(w))  # noqa: E731
    return simulate(world, events_of(decide, log if log is not None else {}), frames)


@pytest.mark.parametrize("driver", [NORMAL, AGGRESSIVE, CONSERVATIVE])
@pytest.mark.parametrize("path", [straight_path(120.0), curved_path(radius_m=12.0, lead_in_m=10.0)],
                         ids=["straight", "curve"])
def test_alone_an_hv_reaches_its_target_speed_and_follows_its_lane(driver: DriverType, path) -> None:
    world = make_world([vehicle("h", path, driver)], [1.0], [driver.v0_mps])
    worlds = _run(world, 150, HVController(None))
    speed = np.array([w.speed_mps[0] for w in worlds])
    offset = np.array([abs(w.d_m[0]) for w in worlds])
    assert speed[-1] == pytest.approx(driver.vstar_mps)
    assert speed.max() <= driver.vstar_mps + 1e-12
    assert offset.max() < 0.2
    assert worlds[-1].s_m[0] > 1.0 + 0.9 * driver.vstar_mps * 10.0 or worlds[-1].s_m[0] >= path.length_m


@pytest.mark.parametrize("driver", [NORMAL, AGGRESSIVE, CONSERVATIVE])
def test_an_hv_stops_behind_a_stopped_leader_without_contact(driver: DriverType) -> None:
    path = straight_path(100.0)
    world = make_world([vehicle("f", path, driver), vehicle("l", path, NORMAL, is_cav=True)], [5.0, 45.0],
                       [driver.vstar_mps, 0.0])
    worlds = _run(world, 450)
    gaps = np.array([w.s_m[1] - w.info[1].length_m - w.s_m[0] for w in worlds])
    assert gaps.min() > 0.0
    assert min(footprint_distance(w, 0, 1) for w in worlds[::5]) > 0.0
    assert worlds[-1].speed_mps[0] < 0.25          # (nearly) stopped
    assert gaps[-1] < 3.0                          # and close behind, not frozen far away


def _crossing_world(driver_a: DriverType, driver_b: DriverType, s_a: float = 20.0, s_b: float = 20.0,
                    v: float = 3.31) -> World:
    infos = [vehicle("a", A_PATH, driver_a, stream_offsets(CROSSING, "a")),
             vehicle("b", B_PATH, driver_b, stream_offsets(CROSSING, "b"))]
    return make_world(infos, [s_a, s_b], [v, v])


def _occupancy(worlds: list[World], i: int) -> tuple[float, float]:
    """Entry and exit time [s] of vehicle i in the conflict area (front in, rear out)."""
    s_in, s_out = CONFLICT.interval(worlds[0].info[i].streams[0][0])
    s = np.array([w.s_m[i] for w in worlds])
    t = np.array([w.time_s for w in worlds])
    inside = (s > s_in) & (s - worlds[0].info[i].length_m < s_out)
    assert inside.any() and not inside[-1], "the vehicle must cross the conflict area within the run"
    return float(t[inside][0]), float(t[inside][-1])


def _free_entry_time(world: World, i: int) -> float:
    """When vehicle i would enter the conflict area with nobody else around [s]."""
    alone = make_world([world.info[i]], [world.s_m[i]], [world.speed_mps[i]])
    return _occupancy(_run(alone, 150), 0)[0]


@pytest.mark.parametrize("s_a, s_b", [(20.0, 20.0), (21.0, 20.0), (20.0, 21.5)])
def test_two_hvs_at_a_crossing_one_passes_first_the_other_yields(s_a: float, s_b: float) -> None:
    log: dict[str, int] = {}
    world = _crossing_world(NORMAL, NORMAL, s_a, s_b)
    worlds = _run(world, 200, log=log)
    assert not any(any_overlap(w) for w in worlds)
    occ = [_occupancy(worlds, 0), _occupancy(worlds, 1)]
    first, second = (0, 1) if occ[0][1] < occ[1][1] else (1, 0)
    assert occ[second][0] >= occ[first][1] - 0.35     # the second enters (about) as the first leaves
    delay = [occ[i][0] - _free_entry_time(world, i) for i in (0, 1)]
    assert delay[first] < 0.3                          # the first passes as if alone
    assert delay[second] > 0.5                         # the second waits for it
    assert log.get("nash_not_converged", 0) <= 5


@pytest.mark.parametrize("nearest_first, passes_first", [(True, "b"), (False, "a")])
def test_the_sweep_order_decides_near_ties(nearest_first: bool, passes_first: str) -> None:
    # a is 1 m nearer; the first in the sweep answers the other's "maintain" by yielding.
    ctl = HVController(CROSSING, HVParams(nearest_first=nearest_first))
    worlds = _run(_crossing_world(NORMAL, NORMAL, 21.0, 20.0), 200, ctl)
    assert not any(any_overlap(w) for w in worlds)
    out_a, out_b = _occupancy(worlds, 0)[1], _occupancy(worlds, 1)[1]
    assert ("a" if out_a < out_b else "b") == passes_first


def test_an_aggressive_hv_passes_earlier_and_closer_than_a_conservative_one() -> None:
    outcome = {}
    for driver in (AGGRESSIVE, CONSERVATIVE):
        worlds = _run(_crossing_world(driver, NORMAL, 20.0, 20.0, v=3.31), 250)
        assert not any(any_overlap(w) for w in worlds)
        (in_e, out_e), (in_o, _) = _occupancy(worlds, 0), _occupancy(worlds, 1)
        outcome[driver.name] = (out_e < in_o, in_e, min(footprint_distance(w, 0, 1) for w in worlds))
    assert outcome["aggressive"][0] and not outcome["conservative"][0]   # goes first / yields
    assert outcome["aggressive"][1] < outcome["conservative"][1]
    assert outcome["aggressive"][2] < outcome["conservative"][2]


def test_an_aggressive_hv_closes_in_on_a_stopped_leader_with_a_smaller_time_gap() -> None:
    path = straight_path(120.0)
    min_time_gap = {}
    for driver in (AGGRESSIVE, CONSERVATIVE):   # each at its type's initial speed (Table 1)
        world = make_world([vehicle("f", path, driver), vehicle("l", path, NORMAL, is_cav=True)], [5.0, 45.0],
                           [driver.v0_mps, 0.0])
        worlds = _run(world, 300)
        gaps = np.array([(w.s_m[1] - 4.5 - w.s_m[0], w.speed_mps[0]) for w in worlds])
        moving = gaps[:, 1] > 0.3
        min_time_gap[driver.name] = float((gaps[moving, 0] / gaps[moving, 1]).min())
    assert min_time_gap["aggressive"] < 0.5 * min_time_gap["conservative"]


def test_an_hv_yields_to_a_vehicle_it_does_not_command() -> None:
    # The CAV on stream b is scripted (constant speed, it never reacts) and arrives first.
    infos = [vehicle("a", A_PATH, NORMAL, stream_offsets(CROSSING, "a")),
             vehicle("cav", B_PATH, CAV, stream_offsets(CROSSING, "b"), is_cav=True)]
    worlds = _run(make_world(infos, [20.0, 27.0], [3.31, 3.31]), 200)
    assert not any(any_overlap(w) for w in worlds)
    assert worlds[-1].s_m[1] == pytest.approx(27.0 + 3.31 * 20.0)
    (in_a, _), (_, out_cav) = _occupancy(worlds, 0), _occupancy(worlds, 1)
    assert in_a > out_cav - 0.35


def test_commands_cover_the_masked_vehicles_only() -> None:
    world = _crossing_world(NORMAL, NORMAL, 10.0, 10.0)
    cmd = HVController(CROSSING).decide(world, np.array([False, True]))
    assert cmd.ids == ["b"]
    assert cmd.level_k.tolist() == [-1]
    s, d = B_PATH.to_frenet(np.array([cmd.x_m[0], cmd.y_m[0]]))
    assert (float(s), float(d)) == pytest.approx((cmd.s_m[0], cmd.d_m[0]), abs=1e-6)
    assert cmd.speed_mps[0] == pytest.approx(world.speed_mps[1] + 0.1 * cmd.accel_mps2[0])
    assert HVController(CROSSING).decide(world, np.zeros(2, dtype=bool)).ids == []


def test_a_vehicle_past_its_path_end_keeps_going_straight() -> None:
    path = straight_path(50.0, heading_rad=0.5)
    world = make_world([vehicle("h", path, NORMAL)], [50.5], [3.0])
    cmd = HVController(None).decide(world, np.ones(1, dtype=bool))
    assert cmd.speed_mps[0] == 3.0 and cmd.accel_mps2[0] == 0.0
    assert cmd.yaw_rad[0] == pytest.approx(world.yaw_rad[0])
    assert (cmd.x_m[0], cmd.y_m[0]) == pytest.approx((world.x_m[0] + 0.3 * np.cos(0.5), world.y_m[0] + 0.3 * np.sin(0.5)))


def test_non_converged_games_are_counted() -> None:
    # One sweep is never enough to confirm an equilibrium once somebody moved in it.
    log: dict[str, int] = {}
    ctl = HVController(None, HVParams(max_sweeps=1))
    _run(make_world([vehicle("h", straight_path(), NORMAL)], [1.0], [1.0]), 3, ctl, log)
    assert log == {"nash_not_converged": 3}


def test_hv_params_are_checked() -> None:
    with pytest.raises(ValueError):
        HVParams(max_sweeps=0)
    with pytest.raises(ValueError):
        HVParams(horizon_s=-1.0)


def test_an_hv_waits_before_a_conflict_area_that_another_stream_occupies() -> None:
    # A stopped CAV (scripted) stands in the middle of the crossing; the HV must not enter.
    infos = [vehicle("a", A_PATH, AGGRESSIVE, stream_offsets(CROSSING, "a")),
             vehicle("cav", B_PATH, CAV, stream_offsets(CROSSING, "b"), is_cav=True)]
    worlds = _run(make_world(infos, [15.0, CONFLICT.s_in_b_m + 2.0], [AGGRESSIVE.v0_mps, 0.0]), 150)
    front = np.array([w.s_m[0] for w in worlds])
    assert front.max() <= CONFLICT.s_in_a_m - HVParams().right_of_way.keep_clear_margin_m + 0.05
    assert front.max() > CONFLICT.s_in_a_m - 5.0          # it does come up to the area
    assert worlds[-1].speed_mps[0] < 0.5                   # creeping at most
    free = _run(make_world(infos[:1], [15.0], [AGGRESSIVE.v0_mps]), 120)   # alone it drives through
    assert free[-1].s_m[0] > CONFLICT.s_out_a_m + 5.0


def test_detour_bound_applies_to_turn_actions_only() -> None:
    d = np.zeros((2, 6, 10))
    d[0, TURN_LEFT] = np.linspace(0.0, 1.0, 10)     # a detour to 1 m
    d[0, TURN_RIGHT] = np.linspace(0.0, -0.5, 10)   # within the bound
    d[1, :] = np.linspace(1.2, 1.3, 10)             # already off the path; tracking drifts
    pen = off_path_penalty(d, np.array([0.0, 1.2]), 0.7)
    assert pen[0, TURN_LEFT] > 0.0 and pen[0, TURN_RIGHT] == 0.0
    assert pen[1, MAINTAIN] == 0.0 and pen[1, ACCELERATE] == 0.0   # never stuck by the rule
    assert pen[1, TURN_LEFT] > 0.0


def test_a_fast_hv_stops_at_the_entry_for_a_committed_vehicle_without_overshooting() -> None:
    # Bug: the stop position was checked at the horizon end only, so an aggressive HV kept its
    # 6.98 m/s until it could no longer stop and overshot into the junction. A committed
    # vehicle (scripted, creeping into the junction towards the shared area) needs the area.
    entry_a = CROSSING.junctions[0].stream("J:a_in->a_out").junction_in_s_m
    entry_b = CROSSING.junctions[0].stream("J:b_in->b_out").junction_in_s_m
    infos = [vehicle("a", A_PATH, AGGRESSIVE, stream_offsets(CROSSING, "a")),
             vehicle("cav", B_PATH, CAV, stream_offsets(CROSSING, "b"), is_cav=True)]
    worlds = _run(make_world(infos, [entry_a - 20.0, entry_b + 0.5], [AGGRESSIVE.vstar_mps, 0.6]), 80)
    front = np.array([w.s_m[0] for w in worlds])
    assert front.max() <= entry_a - HVParams().right_of_way.entry_margin_m + 0.05
    assert front[-1] > entry_a - 3.0                       # it comes up to the stop line


def test_clearing_the_junction_does_not_push_an_hv_into_a_car_beside_its_curve() -> None:
    """An HV standing at the start of a tight left turn inside the junction, a car standing just
    outside the curve where the HV's rear swings: the norm's "clear the junction" penalty moves it
    on only while the collision course is mild (f_safe), so it still stops short of the car. With
    a penalty above every feature difference (100, tried) it drove its rear into the car: the
    no-contact rule's 1 s horizon alone did not keep it off."""
    from scenes import make_scenario, make_stream

    from ncl_sumo.geometry import Path

    a = curved_path(radius_m=8.0, turn_rad=np.pi / 2, lead_in_m=30.0, lead_out_m=30.0, left=True)
    b = Path.from_polyline(np.array([[34.0, -30.0], [34.0, 30.0]]))
    scen = make_scenario([make_stream("a", a, 28.0, 30.0 + 4.0 * np.pi + 2.0), make_stream("b", b, 26.0, 34.0)], [(0, 1)])
    beside = Path.from_polyline(np.array([[13.5, -1.2], [78.0, -1.2]]))
    world = make_world([vehicle("h", a, NORMAL, stream_offsets(scen, "a")), vehicle("c", beside, NORMAL, is_cav=True)],
                       [31.0, 24.5], [0.0, 0.0])
    ctl = HVController(scen)
    worlds = simulate(world, lambda w: ctl.decide(w, np.array([True, False])), 60)
    assert not any(any_overlap(w) for w in worlds)
    assert worlds[-1].s_m[0] > worlds[0].s_m[0] + 1.0  # it did move up to the car

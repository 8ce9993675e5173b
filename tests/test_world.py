"""Issue 17 item 3: one vehicle-state type for what SUMO reports, what controllers see and what they command."""
from __future__ import annotations

from dataclasses import fields

import numpy as np

from ncl_sumo.sumo_io import Snapshot
from ncl_sumo.world import Commands, Kinematics, VehicleState, World, per_vehicle_fields

STATE = ("ids", "x_m", "y_m", "yaw_rad", "speed_mps", "accel_mps2", "s_m", "d_m")


def test_the_state_arrays_are_declared_once_and_shared():
    assert per_vehicle_fields(VehicleState) == STATE
    assert per_vehicle_fields(Kinematics) == STATE[:6]
    for cls in (World, Commands, Snapshot):
        assert issubclass(cls, Kinematics)
        own = {f.name for f in fields(cls)} - {f.name for f in fields(Kinematics)}
        assert not own & set(STATE[:6]), cls  # nothing of Kinematics declared again
    assert issubclass(World, VehicleState) and issubclass(Commands, VehicleState)
    assert per_vehicle_fields(Snapshot) == (*STATE[:6], "lane_ids", "lane_pos_m")


def test_positional_order_is_the_one_controllers_and_tests_use():
    assert [f.name for f in fields(World)] == ["time_s", "ids", "info", *STATE[1:], "lane_ids", "leader_idx",
                                               "leader_gap_m"]
    assert [f.name for f in fields(Commands)] == [*STATE, "level_k", "events"]
    z = np.zeros(2)
    w = World(1.5, ["a", "b"], [None, None], z, z + 1, z + 2, z + 3, z + 4, z + 5, z + 6)
    assert w.time_s == 1.5 and w.n == 2 and w.y_m[0] == 1 and w.d_m[1] == 6 and w.index() == {"a": 0, "b": 1}
    assert w.lane_ids == [] and w.leader_idx.dtype.kind == "i"


def _cmd(ids: list[str], base: float, events: dict[str, int]) -> Commands:
    n = len(ids)
    arrays = [np.arange(n) + base + k / 10 for k in range(7)]
    return Commands(ids, *arrays, np.full(n, int(base), dtype=int), events)


def test_concat_joins_every_per_vehicle_field_and_sums_events():
    a = _cmd(["a", "b"], 10.0, {"fallback": 1})
    b = _cmd(["c"], 20.0, {"fallback": 2, "nash_not_converged": 1})
    cat = Commands.concat([a, Commands.empty(), b])
    assert cat.ids == ["a", "b", "c"]
    for name in STATE[1:]:
        np.testing.assert_array_equal(getattr(cat, name), np.concatenate([getattr(a, name), getattr(b, name)]))
    np.testing.assert_array_equal(cat.level_k, [10, 10, 20])
    assert cat.level_k.dtype.kind == "i"
    assert cat.events == {"fallback": 3, "nash_not_converged": 1}
    assert a.events == {"fallback": 1}  # the parts are not changed


def test_empty_commands_have_every_field_empty():
    e = Commands.empty()
    assert e.ids == [] and e.events == {}
    assert all(len(getattr(e, name)) == 0 for name in per_vehicle_fields(Commands))
    assert e.level_k.dtype.kind == "i"
    assert Commands.concat([]).ids == [] and Commands.concat([Commands.empty()]).n == 0

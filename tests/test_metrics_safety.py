"""Footprint collisions (separating axes) and deadlock detection on synthetic trajectories."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ncl_sumo.metrics.safety import deadlocks, footprint_collisions, footprints_overlap

L, W = 4.5, 1.8


def overlap(a: tuple[float, float, float], b: tuple[float, float, float], la: float = L, wa: float = W,
            lb: float = L, wb: float = W) -> bool:
    return bool(footprints_overlap(np.array(a[0]), np.array(a[1]), np.array(a[2]), np.array(la), np.array(wa),
                                   np.array(b[0]), np.array(b[1]), np.array(b[2]), np.array(lb), np.array(wb)))


def polygon(x: float, y: float, h: float, length: float = L, width: float = W) -> shapely.Polygon:
    u, v = np.array([math.cos(h), math.sin(h)]), np.array([-math.sin(h), math.cos(h)])
    front = np.array([x, y])
    corners = [front + v * width / 2, front - v * width / 2, front - u * length - v * width / 2,
               front - u * length + v * width / 2]
    return shapely.Polygon(corners)


def test_axis_aligned_boxes() -> None:
    assert overlap((10.0, 0.0, 0.0), (9.0, 0.0, 0.0))  # 1 m apart, same lane: overlap
    assert not overlap((10.0, 0.0, 0.0), (5.0, 0.0, 0.0))  # 5 m apart: gap 0.5 m
    assert not overlap((10.0, 0.0, 0.0), (5.5, 0.0, 0.0))  # bumper to bumper: touching only
    assert not overlap((10.0, 0.0, 0.0), (10.0, 3.2, 0.0))  # side by side, adjacent lanes
    assert overlap((10.0, 0.0, 0.0), (10.0, 1.7, 0.0))


def test_rotated_boxes() -> None:
    # A occupies x in [5.5, 10]; B points north, centred 2.25 m behind its front: x in [c-0.9, c+0.9].
    assert overlap((10.0, 0.0, 0.0), (4.8, 2.25, math.pi / 2))  # B spans x 3.9..5.7
    assert not overlap((10.0, 0.0, 0.0), (4.5, 2.25, math.pi / 2))  # B spans x 3.6..5.4
    # Both at 45°, offset sideways: their axis-aligned bounding boxes overlap either way.
    h = math.pi / 4
    side = np.array([-math.sin(h), math.cos(h)])
    assert overlap((0.0, 0.0, h), tuple(side * 1.7) + (h,))
    assert not overlap((0.0, 0.0, h), tuple(side * 1.9) + (h,))
    # Heading opposite (π) is the same rectangle if the front moves to the other end.
    assert overlap((10.0, 0.0, 0.0), (5.5 + 0.5, 0.0, math.pi))


@settings(max_examples=150, deadline=None)
@given(st.floats(-6, 6), st.floats(-6, 6), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi),
       st.floats(3.0, 6.0), st.floats(1.5, 2.5))
def test_separating_axes_agree_with_polygon_intersection(x: float, y: float, ha: float, hb: float,
                                                         lb: float, wb: float) -> None:
    pa, pb = polygon(0.0, 0.0, ha), polygon(x, y, hb, lb, wb)
    area, gap = pa.intersection(pb).area, pa.distance(pb)
    assume(area > 0.02 or gap > 0.01)  # away from touching, where the tolerance decides
    assert overlap((0.0, 0.0, ha), (x, y, hb), lb=lb, wb=wb) == (area > 0.0)


def moving(veh_id: str, x0: float, y0: float, speed: float, heading: float, n: int = 100) -> pd.DataFrame:
    t = np.round(np.arange(n) * 0.1, 10)
    return pd.DataFrame({"time_s": t, "veh_id": veh_id, "x_m": x0 + speed * t * math.cos(heading),
                         "y_m": y0 + speed * t * math.sin(heading), "heading_rad": heading, "speed_mps": speed})


def test_collision_pairs_are_counted_once_with_first_time() -> None:
    # a drives at 5 m/s from x=0 into b standing at front x=30 (rear 25.5): contact after 5.1 s.
    # c drives alongside in the next lane (3.2 m) and touches nobody.
    traj = pd.concat([moving("a", 0.0, 0.0, 5.0, 0.0), moving("b", 30.0, 0.0, 0.0, 0.0),
                      moving("c", 0.0, 3.2, 5.0, 0.0)], ignore_index=True)
    coll = footprint_collisions(traj)
    assert coll[["veh_a", "veh_b"]].values.tolist() == [["a", "b"]]
    assert coll["first_time_s"].iloc[0] == pytest.approx(5.2)


def test_no_collision_when_vehicles_are_apart_or_in_different_frames() -> None:
    a = moving("a", 0.0, 0.0, 0.0, 0.0, n=10)
    b = moving("b", 0.0, 0.0, 0.0, 0.0, n=10).assign(time_s=lambda f: f["time_s"] + 5.0)  # same spot, later
    assert footprint_collisions(pd.concat([a, b], ignore_index=True)).empty
    vehicles = pd.DataFrame([{"veh_id": "a", "length_m": 2.0, "width_m": 1.0},
                             {"veh_id": "b", "length_m": 2.0, "width_m": 1.0}])
    short = pd.concat([moving("a", 0.0, 0.0, 0.0, 0.0, 5), moving("b", 2.5, 0.0, 0.0, 0.0, 5)], ignore_index=True)
    assert footprint_collisions(short, vehicles).empty  # 2 m long cars 2.5 m apart
    assert len(footprint_collisions(short)) == 1  # default 4.5 m cars overlap


def stop_and_go(veh_id: str, s_stop: float, t_stop: float, t_go: float | None, t_end: float,
                stream: str = "J:a->b", speed: float = 4.0) -> pd.DataFrame:
    """Drives along +x at ``speed`` until s_stop (reached at t_stop), waits, moves on at t_go."""
    t = np.round(np.arange(int(round(t_end / 0.1)) + 1) * 0.1, 10)
    s0 = s_stop - speed * t_stop
    s = np.where(t < t_stop, s0 + speed * t, s_stop)
    v = np.where(t < t_stop, speed, 0.0)
    if t_go is not None:
        s = np.where(t >= t_go, s_stop + speed * (t - t_go), s)
        v = np.where(t >= t_go, speed, v)
    return pd.DataFrame({"time_s": t, "veh_id": veh_id, "stream": stream, "x_m": s, "y_m": 0.0, "s_m": s,
                         "heading_rad": 0.0, "speed_mps": v})


SPANS = {"J:a->b": (40.0, 55.0)}


def test_stalled_vehicle_is_a_deadlock_and_a_short_wait_is_not() -> None:
    traj = pd.concat([stop_and_go("long", 20.0, 5.0, 40.0, 60.0), stop_and_go("short", 20.0, 5.0, 25.0, 60.0)],
                     ignore_index=True)
    rep = deadlocks(traj)
    assert rep.stalled_ids == ("long",) and rep.count == 1


def test_creeping_vehicle_is_not_stalled() -> None:
    t = np.round(np.arange(601) * 0.1, 10)
    creep = pd.DataFrame({"time_s": t, "veh_id": "c", "x_m": 0.02 * t, "y_m": 0.0})  # 0.6 m per 30 s
    assert deadlocks(creep).count == 0
    assert deadlocks(creep.assign(x_m=0.01 * t)).stalled_ids == ("c",)  # 0.3 m per 30 s


def test_vehicle_stopped_inside_junction_at_end_is_blocked() -> None:
    # Run ends at 60 s. "inside" stops at s=45 (inside 40..55) at 45 s; "queue" waits at the stop
    # line (front at 40.0, not inside) since 45 s; "late" stops inside only at 55 s (5 s < 10 s).
    traj = pd.concat([stop_and_go("inside", 45.0, 45.0, None, 60.0), stop_and_go("queue", 40.0, 45.0, None, 60.0),
                      stop_and_go("late", 45.0, 55.0, None, 60.0)], ignore_index=True)
    rep = deadlocks(traj, junction_spans=SPANS)
    assert rep.blocked_at_end_ids == ("inside",) and rep.stalled_ids == ()
    assert deadlocks(traj).count == 0  # without spans the end-of-run test is skipped
    # The vehicle's own path starts 10 m before the stream's: junction at 50..65 on its path.
    vehicles = pd.DataFrame([{"veh_id": "inside", "stream": "J:a->b", "s_offset_m": 10.0, "length_m": 4.5,
                              "width_m": 1.8}])
    assert deadlocks(traj, vehicles, SPANS).blocked_at_end_ids == ()
    # Rear still inside counts: front at 58.0 > out 55 but rear 53.5 < 55.
    rear = stop_and_go("rear", 58.0, 40.0, None, 60.0)
    assert deadlocks(rear, junction_spans=SPANS).blocked_at_end_ids == ("rear",)


def test_vehicle_that_is_both_stalled_and_blocked_counts_once() -> None:
    traj = stop_and_go("x", 45.0, 10.0, None, 60.0)
    rep = deadlocks(traj, junction_spans=SPANS)
    assert rep.stalled_ids == ("x",) and rep.blocked_at_end_ids == ("x",)
    assert rep.count == 1 and rep.ids == ("x",)


def test_blocking_spans_start_at_the_first_conflict_area():
    from ncl_sumo.metrics.safety import blocking_spans
    from ncl_sumo.world import ConflictArea
    areas = [ConflictArea(0, "a", "b", "crossing", 44.7, 46.4, 47.9, 49.6),
             ConflictArea(1, "a", "c", "crossing", 45.2, 49.3, 45.8, 49.5)]
    spans = blocking_spans(areas, {"a": (40.0, 54.4), "b": (40.0, 54.4), "c": (40.0, 54.2), "d": (40.0, 54.0)})
    assert spans == {"a": (44.7, 54.4), "b": (47.9, 54.4), "c": (45.8, 54.2), "d": (40.0, 54.0)}


def test_a_deadlock_while_the_junction_serves_others_is_not_a_gridlock() -> None:
    # "wait" stands at the stop line (s = 39) from 5 s to 45 s: a 30 s stall. "through" crosses
    # the junction (rear past 55 m) at ~25 s, during that wait: the junction was serving.
    wait = stop_and_go("wait", 39.0, 5.0, 45.0, 60.0)
    through = stop_and_go("through", 80.0, 26.0, 26.5, 60.0).assign(y_m=10.0)  # passes 59.5 m at ~20.9 s
    vehicles = pd.DataFrame([{"veh_id": v, "stream": "J:a->b", "s_offset_m": 0.0, "length_m": 4.5, "width_m": 1.8}
                             for v in ("wait", "through")])
    served = deadlocks(pd.concat([wait, through], ignore_index=True), vehicles, SPANS)
    assert served.ids == ("wait",) and served.gridlock_ids == ()
    # Alone, nobody leaves the junction during its wait: a gridlock.
    alone = deadlocks(wait, vehicles, SPANS)
    assert alone.ids == ("wait",) and alone.gridlock_ids == ("wait",)
    # A crossing after the wait does not count for it.
    late = stop_and_go("through", 80.0, 55.0, 55.5, 60.0).assign(y_m=10.0)
    assert deadlocks(pd.concat([wait, late], ignore_index=True), vehicles, SPANS).gridlock_ids == ("wait",)

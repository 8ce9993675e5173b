"""PET on hand-built constant-speed trajectories with known answers (SPEC §7)."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ncl_sumo.metrics.pet import area_crossings, classify_pet, pet_class_counts, pet_pairs
from ncl_sumo.world import ConflictArea

L = 4.5
DT = 0.1


def constant_speed(veh_id: str, stream: str, depart_k: int, speed: float, path_m: float = 100.0,
                   vtype: str = "normal", offset_m: float = 0.0) -> tuple[pd.DataFrame, dict]:
    """Rows of a vehicle departing at frame ``depart_k`` from s=0 at constant speed until path end."""
    n = int(math.ceil(path_m / (speed * DT))) + 1
    t = np.round((depart_k + np.arange(n)) * DT, 10)
    s = speed * (t - t[0])
    traj = pd.DataFrame({"time_s": t, "veh_id": veh_id, "vtype": vtype, "stream": stream, "x_m": s,
                         "y_m": 0.0, "s_m": s, "d_m": 0.0, "speed_mps": speed, "accel_mps2": 0.0,
                         "heading_rad": 0.0, "level_k": -1})
    row = {"veh_id": veh_id, "stream": stream, "s_offset_m": offset_m, "length_m": L, "width_m": 1.8,
           "path_length_m": path_m, "vstar_mps": 4.42, "depart_s": t[0], "arrived_s": t[-1]}
    return traj, row


def build(vehs: list[tuple[pd.DataFrame, dict]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    return (pd.concat([v[0] for v in vehs], ignore_index=True), pd.DataFrame([v[1] for v in vehs]))


CROSS = ConflictArea(7, "A", "B", "crossing", 50.0, 53.0, 40.3, 43.3)


def test_crossing_pet_matches_analytic_value() -> None:
    # A: enters at 50/5 = 10.0 s, rear clears 53 at (53+4.5)/5 = 11.5 s.
    # B: departs 3.0 s at 4.3 m/s, enters at 3 + 40.3/4.3 s (between frames: tests interpolation).
    traj, veh = build([constant_speed("a", "A", 0, 5.0, vtype="cav"), constant_speed("b", "B", 30, 4.3)])
    cross = area_crossings(traj, veh, [CROSS]).set_index("veh_id")
    assert cross.loc["a", "entry_s"] == pytest.approx(10.0, abs=1e-9)
    assert cross.loc["a", "exit_s"] == pytest.approx(11.5, abs=1e-9)
    assert cross.loc["b", "entry_s"] == pytest.approx(3.0 + 40.3 / 4.3, abs=1e-9)
    pets = pet_pairs(traj, veh, [CROSS])
    assert len(pets) == 1
    row = pets.iloc[0]
    assert (row.first_id, row.second_id, row.first_vtype, row.second_vtype) == ("a", "b", "cav", "normal")
    assert row.pet_s == pytest.approx(3.0 + 40.3 / 4.3 - 11.5, abs=1e-9)  # 0.872 s
    assert row.pet_class == "general" and row.kind == "crossing" and row.area_id == 7


def test_stream_offset_shifts_the_area_on_the_vehicle_path() -> None:
    # Same as above but b's path starts 10 m before the stream's path: it enters 10/4.3 s later.
    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 30, 4.3, offset_m=10.0)])
    pets = pet_pairs(traj, veh, [CROSS])
    assert pets["pet_s"].iloc[0] == pytest.approx(3.0 + 50.3 / 4.3 - 11.5, abs=1e-9)


def test_overlapping_occupation_gives_zero_and_far_apart_gives_no_pair() -> None:
    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 5, 4.3)])
    assert pet_pairs(traj, veh, [CROSS])["pet_s"].tolist() == [0.0]
    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 100, 4.3)])
    assert pet_pairs(traj, veh, [CROSS]).empty  # PET ≈ 7.9 s > 5 s window
    assert len(pet_pairs(traj, veh, [CROSS], pet_window_s=10.0)) == 1


def test_an_area_where_the_bodies_never_touch_gives_no_pet() -> None:
    """A near pair's area (bodies only within the HVs' contact margin) orders vehicles but is no
    conflict: the same simultaneous occupation that gives PET 0 on a touching area gives no pair."""
    from dataclasses import replace
    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 5, 4.3)])
    assert pet_pairs(traj, veh, [CROSS])["pet_s"].tolist() == [0.0]
    near = replace(CROSS, touching=False)
    assert pet_pairs(traj, veh, [near]).empty
    assert area_crossings(traj, veh, [near]).empty
    assert pet_pairs(traj, veh, [near, replace(CROSS, area_id=8)])["area_id"].tolist() == [8]


def test_partner_is_the_most_recent_other_stream_entrant() -> None:
    # a1 (enters 10.0) and a2 (enters 12.0) on A, then b (enters 3 + 40.3/4.3 + 2 = 14.37 s) on B.
    traj, veh = build([constant_speed("a1", "A", 0, 5.0), constant_speed("a2", "A", 20, 5.0),
                       constant_speed("b", "B", 50, 4.3)])
    pets = pet_pairs(traj, veh, [CROSS])
    pair = pets[pets["second_id"] == "b"]
    assert pair["first_id"].tolist() == ["a2"]
    assert pair["pet_s"].iloc[0] == pytest.approx(5.0 + 40.3 / 4.3 - 13.5, abs=1e-9)
    # a2 entered after b? No: a2 at 12.0 < b at 14.37, so a2 is nobody's second vehicle.
    assert set(pets["second_id"]) == {"b"}


def test_merge_pairs_alternate_between_streams() -> None:
    merge = ConflictArea(1, "A", "C", "merge", 45.0, 50.0, 30.0, 35.0)
    traj, veh = build([constant_speed("a1", "A", 0, 5.0), constant_speed("c1", "C", 60, 4.0),
                       constant_speed("a2", "A", 50, 5.0)])
    pets = pet_pairs(traj, veh, [merge]).set_index("second_id")
    # c1: entry 6 + 30/4 = 13.5, exit 6 + 39.5/4 = 15.875; a1: exit (50+4.5)/5 = 10.9.
    assert pets.loc["c1", "first_id"] == "a1"
    assert pets.loc["c1", "pet_s"] == pytest.approx(13.5 - 10.9, abs=1e-9)
    assert pets.loc["c1", "pet_class"] == "potential"
    # a2: entry 5 + 45/5 = 14.0 while c1 (entered 13.5) is still inside → PET 0, serious.
    assert pets.loc["a2", "first_id"] == "c1" and pets.loc["a2", "pet_s"] == 0.0
    assert pets.loc["a2", "pet_class"] == "serious" and pets.loc["a2", "kind"] == "merge"
    assert len(pets) == 2


def test_vehicle_stuck_inside_the_area_gives_zero_pet() -> None:
    # a drives at 5 m/s, stops with its front at s = 52 (inside 50..53) and is still there at the
    # end of the run (20 s); b enters at 3 + 40.3/4.3 s while a occupies the area.
    t = np.round(np.arange(201) * DT, 10)
    s = np.minimum(5.0 * t, 52.0)
    a = pd.DataFrame({"time_s": t, "veh_id": "a", "vtype": "normal", "stream": "A", "s_m": s})
    b_traj, b_row = constant_speed("b", "B", 30, 4.3)
    traj = pd.concat([a, b_traj[b_traj["time_s"] <= 20.0]], ignore_index=True)
    veh = pd.DataFrame([{"veh_id": "a", "stream": "A", "s_offset_m": 0.0, "length_m": L}, b_row])
    cross = area_crossings(traj, veh, [CROSS]).set_index("veh_id")
    assert cross.loc["a", "exit_s"] == pytest.approx(20.0)  # never cleared: its last recorded frame
    pets = pet_pairs(traj, veh, [CROSS])
    assert pets[["first_id", "second_id", "pet_s"]].values.tolist() == [["a", "b", 0.0]]


def test_classes_and_counts_follow_qi_boundaries() -> None:
    values = [0.0, 0.69, 0.7, 1.3, 1.31, 2.24, 2.25, 4.0]
    assert list(classify_pet(values)) == ["serious", "serious", "general", "general", "slight", "slight",
                                          "potential", "potential"]
    assert pet_class_counts(values) == {"serious": 2, "general": 2, "slight": 2, "potential": 2}
    assert pet_class_counts([]) == {"serious": 0, "general": 0, "slight": 0, "potential": 0}


def test_no_conflicts_or_no_traffic_gives_empty_table() -> None:
    traj, veh = build([constant_speed("a", "A", 0, 5.0)])
    assert pet_pairs(traj, veh, []).empty
    assert pet_pairs(traj, veh, [CROSS]).empty
    assert list(pet_pairs(traj.iloc[:0], veh.iloc[:0], [CROSS]).columns)[:8] == [
        "area_id", "kind", "first_id", "second_id", "first_vtype", "second_vtype", "pet_s", "pet_class"]


vehicle_st = st.tuples(st.sampled_from(["A", "B"]), st.integers(0, 300), st.floats(1.0, 7.0))


@settings(max_examples=40, deadline=None)
@given(st.lists(vehicle_st, min_size=2, max_size=8))
def test_pet_matches_reference_and_is_label_symmetric(specs: list[tuple[str, int, float]]) -> None:
    area = ConflictArea(3, "A", "B", "crossing", 30.0, 34.0, 20.0, 23.5)
    entries = sorted(k * DT + area.interval(stream)[0] / v for stream, k, v in specs)
    assume(np.all(np.diff(entries) > 1e-6))  # "most recent entrant" is ambiguous on exact ties
    vehs = [constant_speed(f"v{i}", stream, k, v, path_m=60.0) for i, (stream, k, v) in enumerate(specs)]
    traj, veh = build(vehs)
    pets = pet_pairs(traj, veh, [area])
    assert (pets["pet_s"] >= 0.0).all() and (pets["pet_s"] <= 5.0).all()

    # Reference: analytic entry/exit times and the pairing rule written as a plain loop.
    times = {}
    for i, (stream, k, v) in enumerate(specs):
        s_in, s_out = area.interval(stream)
        times[f"v{i}"] = (stream, k * DT + s_in / v, k * DT + (s_out + L) / v)
    expected = {}
    for b, (sb, entry_b, _) in times.items():
        before = [(e, a) for a, (sa, e, _) in times.items() if sa != sb and e <= entry_b]
        if before:
            a = max(before)[1]
            pet = max(0.0, entry_b - times[a][2])
            if pet <= 5.0:
                expected[frozenset((a, b))] = pet
    got = {frozenset((r.first_id, r.second_id)): r.pet_s for r in pets.itertuples()}
    assert got.keys() == expected.keys()
    for key, pet in expected.items():
        assert got[key] == pytest.approx(pet, abs=1e-6)

    # Swapping which stream the area calls "a" changes nothing.
    swapped = ConflictArea(3, "B", "A", "crossing", 20.0, 23.5, 30.0, 34.0)
    got_swapped = {frozenset((r.first_id, r.second_id)): r.pet_s for r in pet_pairs(traj, veh, [swapped]).itertuples()}
    assert got_swapped == pytest.approx(got)

    # Renaming the vehicles (reversing the order of their ids) changes nothing either.
    rename = {f"v{i}": f"w{len(specs) - i}" for i in range(len(specs))}
    traj2, veh2 = traj.assign(veh_id=traj["veh_id"].map(rename)), veh.assign(veh_id=veh["veh_id"].map(rename))
    back = {v: k for k, v in rename.items()}
    got_renamed = {frozenset((back[r.first_id], back[r.second_id])): r.pet_s
                   for r in pet_pairs(traj2, veh2, [area]).itertuples()}
    assert got_renamed == pytest.approx(got)


# --- issue 14, item 1: area ids restart at 0 per junction ----------------------------------------

J1_AREA = ConflictArea(0, "J1:a_0->b_0", "J1:c_0->d_0", "crossing", 50.0, 53.0, 40.3, 43.3)
J2_AREA = ConflictArea(0, "J2:e_0->f_0", "J2:g_0->h_0", "crossing", 50.0, 53.0, 40.3, 43.3)


def test_areas_with_the_same_id_at_two_junctions_are_kept_apart() -> None:
    # At J1, a (enters 10.0 s) and c (enters 3 + 40.3/4.3 s) interact: PET 0.872 s as above. At J2,
    # e crosses alone at the same times as c would (one stream only: no pair), and g long after.
    # Grouped by area id alone, J1 and J2 area 0 were one area of four streams (skipped, so the real
    # J1 pair was lost) or, with J2's two streams crossed against J1's, a PET between cars 100 m apart.
    traj, veh = build([constant_speed("a", "J1:a_0->b_0", 0, 5.0), constant_speed("c", "J1:c_0->d_0", 30, 4.3),
                       constant_speed("e", "J2:e_0->f_0", 31, 5.0), constant_speed("g", "J2:g_0->h_0", 400, 4.3)])
    pets = pet_pairs(traj, veh, [J1_AREA, J2_AREA])
    assert pets[["junction", "area_id", "first_id", "second_id"]].values.tolist() == [["J1", 0, "a", "c"]]
    assert pets["pet_s"].iloc[0] == pytest.approx(3.0 + 40.3 / 4.3 - 11.5, abs=1e-9)
    cross = area_crossings(traj, veh, [J1_AREA, J2_AREA])
    assert dict(zip(cross.veh_id, cross.junction)) == {"a": "J1", "c": "J1", "e": "J2", "g": "J2"}


def test_two_junction_pairs_only_within_their_junction() -> None:
    # Both junctions busy at the same moments: every pair stays inside its junction.
    vehs = [constant_speed("a", "J1:a_0->b_0", 0, 5.0), constant_speed("c", "J1:c_0->d_0", 30, 4.3),
            constant_speed("e", "J2:e_0->f_0", 2, 5.0), constant_speed("g", "J2:g_0->h_0", 31, 4.3)]
    pets = pet_pairs(*build(vehs), [J1_AREA, J2_AREA])
    got = {(r.junction, r.first_id, r.second_id): round(r.pet_s, 6) for r in pets.itertuples()}
    assert got == {("J1", "a", "c"): round(3.0 + 40.3 / 4.3 - 11.5, 6),
                   ("J2", "e", "g"): round(3.1 + 40.3 / 4.3 - 11.7, 6)}


# --- issue 14, item 2: a vehicle SUMO moved to another lane is off its path ----------------------

def test_pair_with_a_vehicle_off_its_path_is_not_comparable() -> None:
    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 5, 4.3)])
    assert pet_pairs(traj, veh, [CROSS])["pet_s"].tolist() == [0.0]  # on their paths: overlapping, PET 0
    # b is in the next lane (3.2 m to the side), as after a SUMO lane change: its s is a projection
    traj.loc[traj.veh_id == "b", "d_m"] = 3.2
    assert pet_pairs(traj, veh, [CROSS]).empty
    both = pet_pairs(traj, veh, [CROSS], include_not_comparable=True)
    assert both["comparable"].tolist() == [False]
    cross = area_crossings(traj, veh, [CROSS]).set_index("veh_id")
    assert cross.loc["a", "on_path"] and not cross.loc["b", "on_path"]
    # off its path only long before the area (e.g. a detour on the approach): still comparable
    traj.loc[traj.veh_id == "b", "d_m"] = np.where(traj.loc[traj.veh_id == "b", "s_m"] < 20.0, 3.2, 0.0)
    assert pet_pairs(traj, veh, [CROSS])["comparable"].tolist() == [True]


def test_metrics_count_the_pairs_left_out(tmp_path) -> None:
    from ncl_sumo.metrics.summary import compute_metrics

    traj, veh = build([constant_speed("a", "A", 0, 5.0), constant_speed("b", "B", 5, 4.3)])
    traj.loc[traj.veh_id == "b", "d_m"] = -3.2
    m = compute_metrics(traj, veh, [CROSS], None, None, None)
    assert m["pet_s"] == [] and m["pet_not_comparable"] == 1 and m["min_pet_s"] is None

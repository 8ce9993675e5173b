"""PET on a two-junction corridor against an independent computation from SUMO's FCD (issue 14, item 1).

The independent side uses none of the run's tables: for every junction stream it takes the FCD
frames of the vehicles that drove that stream's internal lanes, projects their (x, y) onto the
stream's path, finds entry (front reaches ``s_in``) and exit (rear passes ``s_out``) by linear
interpolation, and pairs each vehicle with the other stream's latest entrant, area by area of
each junction, in plain Python loops.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import defaultdict

import numpy as np
import pandas as pd
import pytest
from builtnets import two_junction_net

from ncl_sumo.config import VEHICLE_LENGTH_M, Method, RunConfig
from ncl_sumo.metrics.pet import pet_pairs
from ncl_sumo.run import run
from ncl_sumo.scenario import load_scenario

pytestmark = pytest.mark.sumo
WINDOW_S = 5.0


def _fcd(path) -> dict[str, list[tuple[float, float, float, str]]]:
    out: dict[str, list] = defaultdict(list)
    for _, el in ET.iterparse(path, events=("end",)):
        if el.tag == "timestep":
            t = float(el.get("time"))
            for v in el.iter("vehicle"):
                out[v.get("id")].append((t, float(v.get("x")), float(v.get("y")), v.get("lane")))
            el.clear()
    return out


def _first_time(t: np.ndarray, s: np.ndarray, thr: float) -> float:
    s = np.maximum.accumulate(s)
    for k in range(len(s)):
        if s[k] >= thr:
            if k == 0:
                return float("nan")  # already past when first seen
            return float(t[k - 1] + (thr - s[k - 1]) / (s[k] - s[k - 1]) * (t[k] - t[k - 1]))
    return float("inf")


def independent_pets(net_file, fcd_file, window_s: float) -> dict[tuple[str, int, frozenset], float]:
    scenario, _ = load_scenario(net_file)
    fcd = _fcd(fcd_file)
    out = {}
    for j in scenario.junctions:
        crossings = {}  # stream id -> [(veh, entry, exit)]
        for st in j.streams:
            lanes = {st.from_lane, *st.via_lanes, st.to_lane}
            rows = []
            for vid, frames in fcd.items():
                if not any(f[3] in st.via_lanes for f in frames):
                    continue
                mine = [f for f in frames if f[3] in lanes]
                t = np.array([f[0] for f in mine])
                s, _ = st.path.to_frenet(np.array([(f[1], f[2]) for f in mine]))
                rows.append((vid, t, np.asarray(s), frames[-1][0]))
            crossings[st.stream_id] = rows
        for c in j.conflicts:
            if not c.touching:  # bodies only within the contact margin there: no conflict, no PET
                continue
            sides = []
            for sid in (c.stream_a, c.stream_b):
                s_in, s_out = c.interval(sid)
                side = []
                for vid, t, s, last in crossings[sid]:
                    entry = _first_time(t, s, s_in)
                    if not np.isfinite(entry):
                        continue
                    exit_ = _first_time(t, s, s_out + VEHICLE_LENGTH_M)
                    side.append((vid, entry, min(max(exit_, entry), last) if np.isfinite(exit_) else max(last, entry)))
                sides.append(side)
            for me, other in ((sides[0], sides[1]), (sides[1], sides[0])):
                for vid, entry, _ in me:
                    before = [o for o in other if o[1] <= entry]
                    if not before:
                        continue
                    a = max(before, key=lambda o: (o[1], o[2]))
                    pet = max(0.0, entry - a[2])
                    if pet <= window_s:
                        out.setdefault((j.junction_id, c.area_id, frozenset((vid, a[0]))), pet)
    return out


@pytest.fixture(scope="module")
def corridor_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("corridor")
    net = two_junction_net(d / "net")
    cfg = RunConfig(net, d / "run", Method.SUMO, rop=1.0, volume_veh_h=300.0, duration_s=150.0, seed=0)
    run_dir, metrics = run(cfg)
    return net, run_dir, metrics


def test_corridor_pet_matches_an_independent_computation_from_the_fcd(corridor_run):
    net, run_dir, metrics = corridor_run
    scenario, _ = load_scenario(net)
    assert [j.junction_id for j in scenario.junctions] == ["J1", "J2"]
    assert {c.area_id for c in scenario.junctions[0].conflicts} & {c.area_id for c in scenario.junctions[1].conflicts}
    conflicts = [c for j in scenario.junctions for c in j.conflicts]
    ours = pet_pairs(pd.read_csv(run_dir / "trajectories.csv"), pd.read_csv(run_dir / "vehicles.csv"), conflicts,
                     pet_window_s=WINDOW_S + 0.5)
    got = {(r.junction, int(r.area_id), frozenset((r.first_id, r.second_id))): float(r.pet_s) for r in ours.itertuples()}
    ref = independent_pets(net, run_dir / "fcd.xml", WINDOW_S + 0.5)
    # pairs at most 5 s on either side must be found by both, with the same PET within 0.1 s
    keys = {k for k, v in got.items() if v <= WINDOW_S} | {k for k, v in ref.items() if v <= WINDOW_S}
    assert len(keys) >= 10 and {k[0] for k in keys} == {"J1", "J2"}
    missing = sorted((k for k in keys if k not in got or k not in ref), key=str)
    assert not missing, missing[:5]
    worst = max(keys, key=lambda k: abs(got[k] - ref[k]))
    assert abs(got[worst] - ref[worst]) <= 0.1, (worst, got[worst], ref[worst])
    # metrics.json reports exactly these pairs (all on their paths on single-lane roads)
    assert sorted(metrics["pet_s"]) == pytest.approx(sorted(v for v in got.values() if v <= WINDOW_S), abs=1e-3)
    assert metrics["pet_not_comparable"] == 0


def test_sumo_lane_changes_on_two_lane_roads_leave_no_off_path_pet(tmp_path):
    """Issue 14, item 2: SUMO changes lanes on two-lane roads; a PET on the lane the car left is no PET."""
    from ncl_sumo.metrics.pet import OFF_PATH_M, area_crossings

    net = two_junction_net(tmp_path / "net", lanes=2)
    run_dir, metrics = run(RunConfig(net, tmp_path / "run", Method.SUMO, rop=1.0, volume_veh_h=300.0,
                                     duration_s=150.0, seed=0))
    traj, veh = pd.read_csv(run_dir / "trajectories.csv"), pd.read_csv(run_dir / "vehicles.csv")
    assert (traj.d_m.abs() > OFF_PATH_M).any()  # SUMO did move cars off their original lanes
    scenario, _ = load_scenario(net)
    conflicts = [c for j in scenario.junctions for c in j.conflicts]
    pairs = pet_pairs(traj, veh, conflicts)
    assert len(pairs) and pairs.comparable.all()
    cross = area_crossings(traj, veh, conflicts).set_index(["junction", "area_id", "veh_id"])
    for r in pairs.itertuples():
        for vid in (r.first_id, r.second_id):
            entry, exit_ = cross.loc[(r.junction, r.area_id, vid), ["entry_s", "exit_s"]]
            frames = traj[(traj.veh_id == vid) & (traj.time_s >= entry - 1e-6) & (traj.time_s <= exit_ + 1e-6)]
            assert frames.d_m.abs().max() <= OFF_PATH_M, (r, vid)
    assert metrics["pet_not_comparable"] > 0
    assert len(metrics["pet_s"]) == len(pairs)

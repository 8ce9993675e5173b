"""Every bundled net: how ncl_sumo reads it, and short real-SUMO runs of the CAV methods on it.

The scenario tests check what ncl_sumo derives from each net (junctions, streams, conflict areas,
demand) against the net's own geometry; only the junction types and stream counts are typed in.
The runs check invariants any correct controller keeps: no collision (our footprint check and
SUMO's), every vehicle with time to spare arrived, PETs measured on the derived conflict areas.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import shapely

from ncl_sumo.config import VEHICLE_LENGTH_M, Method, RunConfig
from ncl_sumo.demand import _fringe_in, route_choices
from ncl_sumo.metrics.pet import PET_WINDOW_S
from ncl_sumo.scenario import UNSIGNALIZED_TYPES, load_scenario
from ncl_sumo.simulation import route_lanes

NETWORKS = Path(__file__).resolve().parent.parent / "networks"
ARM_M = 40.0
LANE_WIDTH_M = 3.2

# junction id -> (SUMO type, number of streams); everything else is derived from the net
EXPECTED = {
    "xxjh": {"C": ("right_before_left", 6)},
    "tjunction": {"C": ("priority", 6)},
    "skewed": {"C": ("priority", 14)},
    "fourarm2lane": {"C": ("right_before_left", 16)},
    "corridor": {"A": ("priority", 12), "B": ("allway_stop", 12)},
    # held out: built after the controllers were tuned (docs/results/README.md, "Held-out nets")
    "yjunction": {"C": ("right_before_left", 6)},
    "fivearm": {"C": ("right_before_left", 20)},
}
NETS = sorted(p.name.split(".")[0] for p in NETWORKS.glob("*.net.xml"))


def _net(name: str) -> Path:
    return NETWORKS / f"{name}.net.xml"


@functools.cache
def _scenario(name: str):
    """load_scenario of a bundled net, once per session (deriving the conflict areas takes ~1 s)."""
    return load_scenario(_net(name))


def test_every_bundled_net_is_listed():
    assert sorted(EXPECTED) == NETS


@pytest.mark.parametrize("name", NETS)
def test_junctions_and_streams(name):
    sc, net = _scenario(name)
    got = {j.junction_id: (net.getNode(j.junction_id).getType(), len(j.streams)) for j in sc.junctions}
    assert got == EXPECTED[name]
    assert all(t in UNSIGNALIZED_TYPES for t, _ in got.values())
    for j in sc.junctions:
        node = net.getNode(j.junction_id)
        # one stream per SUMO connection through the junction, none twice
        conns = {(c.getFromLane().getID(), c.getToLane().getID()) for c in node.getConnections()
                 if not c.getFromLane().getID().startswith(":")}
        assert {(s.from_lane, s.to_lane) for s in j.streams} == conns
        for st in j.streams:
            assert net.getLane(st.from_lane).getEdge().getToNode().getID() == j.junction_id
            steps = np.hypot(*np.diff(st.path.xy_m, axis=0).T)
            assert steps.max() < 0.2  # the path is continuous through the junction's internal lanes
            approach = net.getLane(st.from_lane).getLength()
            assert st.junction_in_s_m == pytest.approx(approach, abs=0.1)
            assert st.junction_out_s_m > st.junction_in_s_m


@pytest.mark.parametrize("name", NETS)
def test_lane_widths_and_border_arm_lengths(name):
    _, net = _scenario(name)
    for e in net.getEdges(withInternal=False):
        for ln in e.getLanes():
            assert ln.getWidth() == pytest.approx(LANE_WIDTH_M)
        border = len(e.getFromNode().getNeighboringNodes()) == 1 or len(e.getToNode().getNeighboringNodes()) == 1
        if border:
            for ln in e.getLanes():
                assert ln.getLength() == pytest.approx(ARM_M, abs=0.05)


def _centre_line(st) -> shapely.LineString:
    s = np.linspace(st.junction_in_s_m, st.junction_out_s_m, 200)
    xy, _ = st.path.to_cartesian(s, 0.0)
    return shapely.LineString(xy)


@pytest.mark.parametrize("name", NETS)
def test_conflict_areas_follow_the_geometry(name):
    """Merges are exactly the pairs that share an exit lane; crossing centre lines have a crossing area;
    parallel lanes of one road have none; every area lies in the junction on both streams."""
    sc, _ = _scenario(name)
    for j in sc.junctions:
        assert j.conflicts
        pairs = {frozenset((c.stream_a, c.stream_b)): c for c in j.conflicts}
        assert len(pairs) == len(j.conflicts)  # one area per pair
        lines = {st.stream_id: _centre_line(st) for st in j.streams}
        for i, a in enumerate(j.streams):
            for b in j.streams[i + 1:]:
                c = pairs.get(frozenset((a.stream_id, b.stream_id)))
                if a.from_lane == b.from_lane:
                    assert c is None  # a diverge: the leader rule handles it
                elif a.to_lane == b.to_lane:
                    assert c is not None and c.kind == "merge"
                elif lines[a.stream_id].crosses(lines[b.stream_id]):
                    assert c is not None and c.kind == "crossing", (a.stream_id, b.stream_id)
                elif a.direction == b.direction == "s" and a.from_lane.rsplit("_", 1)[0] == b.from_lane.rsplit("_", 1)[0]:
                    assert c is None  # two lanes of one road straight on
        for c in j.conflicts:
            for sid in (c.stream_a, c.stream_b):
                st = j.stream(sid)
                s_in, s_out = c.interval(sid)
                assert st.junction_in_s_m - VEHICLE_LENGTH_M <= s_in <= s_out <= st.junction_out_s_m + 1e-6


def test_a_right_turns_rear_swing_is_a_conflict_with_the_left_turn_into_its_side_road():
    """T-junction: the right turn west → south swings its rear across the start of the left
    turn south → west, although SUMO does not list them as foes and their centre lines stay
    apart. Without this area two HVs inside the junction blocked each other's next move for
    good (ROP 0.6, seeds 2 and 3, every method): the junction norm must order them."""
    sc, _ = _scenario("tjunction")
    (j,) = sc.junctions
    pairs = {frozenset((c.stream_a, c.stream_b)): c for c in j.conflicts}
    for a, b in (("C:W2C_0->C2S_0", "C:S2C_0->C2W_0"), ("C:S2C_0->C2E_0", "C:E2C_0->C2S_0")):
        c = pairs.get(frozenset((a, b)))
        assert c is not None and c.kind == "crossing", (a, b)
        for sid in (a, b):  # inside the junction on both, front enters before the rear leaves
            s_in, s_out = c.interval(sid)
            assert j.stream(sid).junction_in_s_m - VEHICLE_LENGTH_M <= s_in <= s_out < j.stream(sid).junction_out_s_m


def test_bodies_within_the_contact_margin_share_an_area_and_touching_ones_keep_their_exact_area():
    """Corridor, all-way stop B: the right turn east → north leaves its rear within the HVs'
    0.25 m contact margin of the through lane west → east beside it; the bodies never touch, so
    only the margin finds the pair (without it two HVs stood there for good, seed 1). Pairs whose
    bodies touch keep the overlap of the exact bodies: on the bundled net nothing changes."""
    from ncl_sumo.scenario import conflict_areas
    sc, _ = _scenario("corridor")
    b = next(j for j in sc.junctions if j.junction_id == "B")
    pair = frozenset(("B:E2B_0->B2NB_0", "B:A2B_0->B2E_0"))
    assert pair in {frozenset((c.stream_a, c.stream_b)) for c in b.conflicts}
    assert pair not in {frozenset((c.stream_a, c.stream_b)) for c in conflict_areas(b.streams, margin_m=0.0)}
    xxjh, _ = _scenario("xxjh")
    for j in xxjh.junctions:
        assert j.conflicts == conflict_areas(j.streams, margin_m=0.0)


@pytest.mark.parametrize("name", NETS)
def test_demand_reaches_every_approach(name):
    """Every border lane gets arrivals and every approach lane of a controlled junction is on some route."""
    sc, net = _scenario(name)
    choices = route_choices(sc, net)
    fringe = {st.from_lane for j in sc.junctions for st in j.streams if _fringe_in(net.getLane(st.from_lane).getEdge())}
    assert {c.from_lane for c in choices} == fringe
    driven = set()
    for c in choices:
        driven.update(route_lanes(net, c.edges, int(c.from_lane.rsplit("_", 1)[1])))
    approaches = {st.from_lane for j in sc.junctions for st in j.streams}
    assert approaches <= driven


def _direction(net, edge_id: str) -> np.ndarray:
    shape = np.asarray(net.getEdge(edge_id).getLane(0).getShape())
    d = shape[-1] - shape[0]
    return d / np.hypot(*d)


def test_skewed_roads_meet_at_70_degrees():
    _, net = _scenario("skewed")
    angle = math.degrees(math.acos(float(np.dot(_direction(net, "C2E"), _direction(net, "C2N")))))
    assert angle == pytest.approx(70.0, abs=0.5)
    assert len(net.getEdge("W2C").getLanes()) == 2 and len(net.getEdge("S2C").getLanes()) == 1


def test_corridor_junctions_are_100_m_apart():
    sc, net = _scenario("corridor")
    (ax, ay), (bx, by) = net.getNode("A").getCoord(), net.getNode("B").getCoord()
    assert math.hypot(bx - ax, by - ay) == pytest.approx(100.0, abs=0.01)
    # the link is the exit of A's eastbound streams and the approach of B's westbound-from-A streams
    link = net.getEdge("A2B").getLane(0).getID()
    assert any(s.to_lane == link for s in sc.junction("A").streams)
    assert any(s.from_lane == link for s in sc.junction("B").streams)


# ---------------------------------------------------------------- short real-SUMO runs

DURATION_S = 50.0
VOLUME_VEH_H = 300.0
SEED = 0


def _case(net: str, method: Method, rop: float, xfail: str | None = None):
    marks = [pytest.mark.xfail(strict=True, reason=xfail)] if xfail else []
    return pytest.param(net, method, rop, marks=marks, id=f"{net}-{method.value}-rop{rop:g}")


RUN_CASES = [_case(n, m, r) for n in NETS for m in (Method.NCL, Method.BATCH) for r in (1.0, 0.6)]


@pytest.mark.sumo
@pytest.mark.parametrize(("name", "method", "rop"), RUN_CASES)
def test_cav_method_keeps_the_invariants(name, method, rop, tmp_path):
    from ncl_sumo.run import run

    cfg = RunConfig(_net(name), tmp_path / "run", method, rop=rop, volume_veh_h=VOLUME_VEH_H,
                    duration_s=DURATION_S, seed=SEED)
    run_dir, m = run(cfg)
    assert m["collisions"] == 0, m["collision_pairs"]
    assert m["sumo_collisions"] == 0
    veh = pd.read_csv(run_dir / "vehicles.csv").drop_duplicates("veh_id")
    free_flow_s = veh.path_length_m / veh.vstar_mps
    early = veh[veh.depart_s + 1.5 * free_flow_s + 5.0 <= DURATION_S]  # half its free-flow time and 5 s to spare
    assert len(early) >= 1
    late = early[early.arrived_s.isna()]
    assert late.empty, f"not arrived: {list(late.veh_id)} (departed {list(late.depart_s)})"
    assert m["vehicles_departed"] == len(veh) and m["vehicles_arrived"] == veh.arrived_s.notna().sum()
    assert m["pet_s"], "no PET measured on the derived conflict areas"
    assert all(0.0 <= p <= PET_WINDOW_S for p in m["pet_s"])
    assert sum(m["pet_classes"].values()) == len(m["pet_s"])


@pytest.mark.sumo
def test_a_committed_turn_passes_the_car_waiting_beside_it(tmp_path):
    """Skewed net, ROP 0.6, seed 2: an HV turning right from lane 0 swings its rear within the
    no-contact margin of the HV waiting for it at the line of lane 1. With the margin against a
    car that waits for it, the turn never moved and nine vehicles stood behind the two from
    t ≈ 60 s; a committed vehicle passing one that waits for it keeps real clearance instead."""
    from ncl_sumo.run import run

    cfg = RunConfig(_net("skewed"), tmp_path / "run", Method.NCL, rop=0.6, volume_veh_h=VOLUME_VEH_H,
                    duration_s=120.0, seed=2)
    _, m = run(cfg)
    assert m["deadlocks"] == 0, m["deadlock_ids"]
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0


# ---------------------------------------------------------------- tools/net_sweep.py

def _net_sweep():
    import importlib.util
    import sys

    tools = Path(__file__).resolve().parent.parent / "tools"
    if str(tools) not in sys.path:
        sys.path.insert(0, str(tools))  # the spawned workers import net_sweep from here too
    spec = importlib.util.spec_from_file_location("net_sweep", tools / "net_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["net_sweep"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_net_sweep_rejects_an_unknown_net(tmp_path, capsys):
    sweep = _net_sweep()
    assert sweep.main(["--nets", "nosuchnet", "--runs", str(tmp_path / "r"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuchnet" in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.sumo
def test_net_sweep_runs_writes_the_table_and_resumes(tmp_path):
    sweep = _net_sweep()
    argv = ["--nets", "tjunction", "--methods", "batch", "--rops", "1", "--seeds", "0", "--duration", "20",
            "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")]
    assert sweep.main(argv) == 0
    (metrics,) = list((tmp_path / "runs").rglob("metrics.json"))
    table = (tmp_path / "out" / "README.md").read_text()
    assert "| tjunction | batch | 1 | 1 |" in table
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(rows) == 1 and rows.loc[0, "collisions"] == 0 and rows.loc[0, "seed"] == 0
    stamp = metrics.stat().st_mtime_ns
    assert sweep.main(argv) == 0  # resumed: nothing to run again
    assert metrics.stat().st_mtime_ns == stamp
    assert (tmp_path / "out" / "README.md").read_text() == table

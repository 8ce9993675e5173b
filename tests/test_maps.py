"""import-map: a Lanelet2 map written here (four arms, one lane per direction) → a SUMO net."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString

from ncl_sumo.cli import main
from ncl_sumo.errors import UserError
from ncl_sumo.maps.example import FourArmMap, write_four_arm_map
from ncl_sumo.maps.lanelet_map import read_lanelet_map
from ncl_sumo.maps.net_import import import_map, plan_net

ROOT = Path(__file__).resolve().parent.parent


def _max_offset_m(shape: np.ndarray, centre: np.ndarray) -> float:
    line = LineString(centre)
    return max(line.distance(LineString(shape).interpolate(f, normalized=True)) for f in np.linspace(0, 1, 41))


def test_plan_of_the_four_arm_map(tmp_path: Path) -> None:
    for regulation, jtype in (("all_way_stop", "allway_stop"), ("right_of_way", "priority"), ("none", "right_before_left")):
        data = read_lanelet_map(write_four_arm_map(tmp_path / f"{regulation}.osm", FourArmMap(regulation=regulation)))
        plan = plan_net(data)
        assert [j.node_type for j in plan.junctions] == [jtype]
        assert len(plan.edges) == 8 and len(plan.connections) == 12
        assert {c.lanelets for c in plan.connections} == {(3000 + 10 * a + b,) for a in range(4) for b in range(4) if a != b}
        prio = {e.edge_id: e.priority for e in plan.edges if e.edge_id.startswith("ll10")}
        if regulation == "right_of_way":  # east-west is the main road
            assert prio == {"ll1000": 3, "ll1002": 3, "ll1001": 1, "ll1003": 1}
        else:
            assert set(prio.values()) == {2}
        assert all(abs(e.width_m - 3.5) < 1e-6 for e in plan.edges)


@pytest.mark.sumo
def test_imported_lanes_follow_the_lanelet_centre_lines(tmp_path: Path) -> None:
    import sumolib
    osm = write_four_arm_map(tmp_path / "aws.osm", FourArmMap(lane_width_m=3.3))
    res = import_map(osm, tmp_path / "net")
    data = read_lanelet_map(osm)
    net = sumolib.net.readNet(str(res.net_file), withInternal=True)
    assert net.getNode("J0").getType() == "allway_stop"
    for e in res.plan.edges:
        lane = net.getEdge(e.edge_id).getLane(0)
        centre = data.lanelets[e.lanelets[0]].centre_m
        assert _max_offset_m(np.array(lane.getShape()), centre) < 0.2
        assert lane.getLength() > 0.95 * LineString(centre).length  # not cut back into the arm
        assert lane.getWidth() == pytest.approx(3.3, abs=0.01)
    for c in res.plan.connections:
        conns = [k for k in net.getEdge(c.from_edge).getLane(0).getOutgoing() if k.getTo().getID() == c.to_edge]
        assert len(conns) == 1
        via = np.array(net.getLane(conns[0].getViaLaneID()).getShape())
        assert _max_offset_m(via, data.lanelets[c.lanelets[0]].centre_m) < 0.2
    outgoing = [k for e in net.getEdges(withInternal=False) for ln in e.getLanes() for k in ln.getOutgoing()]
    assert len(outgoing) == 12  # netconvert invented none
    summary = json.loads((tmp_path / "net" / "import.json").read_text())
    assert summary["junctions"][0]["type"] == "allway_stop" and summary["notes"] == []


@pytest.mark.sumo
def test_origin_convention(tmp_path: Path) -> None:
    """A map stored with lat/lon around another origin comes back in the same metric frame with --origin."""
    import sumolib
    osm = write_four_arm_map(tmp_path / "far.osm", FourArmMap(origin_latlon=(37.5, -122.3)))
    assert main(["import-map", str(osm), "--out", str(tmp_path / "a"), "--origin", "37.5,-122.3"]) == 0
    net = sumolib.net.readNet(str(tmp_path / "a" / "far.net.xml"))
    x0, y0 = net.getEdge("ll1000").getLane(0).getShape()[0]
    assert (x0, y0) == pytest.approx((58.0, 1.75), abs=0.01)
    with pytest.raises(UserError, match="UTM zone"):  # the INTERACTION default origin (0, 0) is 122° away
        read_lanelet_map(osm)


@pytest.mark.sumo
@pytest.mark.parametrize("method", ["ncl", "cl", "fcfs", "batch", "optimal", "follower", "sumo"])
def test_methods_run_on_the_imported_net(tmp_path: Path, method: str) -> None:
    res = import_map(write_four_arm_map(tmp_path / "aws.osm"), tmp_path / "net")
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "ncl_sumo", "--net", str(res.net_file), "--method", method,
                        "--rop", "0.5", "--volume", "400", "--duration", "25", "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["vehicles_departed"] >= 4 and m["collisions"] == 0


def _assert_one_line_exit_2(argv: list[str], capsys, needle: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_maps(tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "o")
    broken = tmp_path / "broken.osm"
    broken.write_text("<osm><node id='1'")
    _assert_one_line_exit_2(["import-map", str(broken), "--out", out], capsys, "not OSM XML")
    good = write_four_arm_map(tmp_path / "good.osm").read_text()
    no_bound = tmp_path / "nobound.osm"  # lanelet 1000 loses its right bound
    no_bound.write_text(good.replace('role="right"/><member type="relation" ref="9000"', 'role="kerb"/>'
                                     '<member type="relation" ref="9000"', 1))
    _assert_one_line_exit_2(["import-map", str(no_bound), "--out", out], capsys, "right border")
    no_junction = tmp_path / "road.osm"  # only the lanelets of one straight road: nothing branches or crosses
    geo = FourArmMap(regulation="none")
    write_four_arm_map(no_junction, geo)
    text = no_junction.read_text().splitlines()
    keep = [ln for ln in text if "<relation" not in ln or 'id="1000"' in ln or 'id="3002"' in ln or 'id="2002"' in ln]
    no_junction.write_text("\n".join(keep))
    _assert_one_line_exit_2(["import-map", str(no_junction), "--out", out], capsys, "no junction")
    _assert_one_line_exit_2(["import-map", str(tmp_path / "missing.osm"), "--out", out], capsys, "not found")
    _assert_one_line_exit_2(["import-map", str(broken), "--out", out, "--origin", "north"], capsys, "--origin")

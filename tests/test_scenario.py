import subprocess

import numpy as np
import pytest

from ncl_sumo.errors import UserError
from ncl_sumo.scenario import load_scenario


def test_default_net_meets_the_spec(xxjh_net):
    sc, net = load_scenario(xxjh_net)
    (j,) = sc.junctions
    assert net.getNode(j.junction_id).getType() == "right_before_left"
    kinds = [c.kind for c in j.conflicts]
    assert kinds.count("crossing") >= 8 and kinds.count("merge") >= 1
    from_lanes = [s.from_lane for s in j.streams]
    assert any(from_lanes.count(x) == 2 for x in from_lanes)  # a diverge
    for e in net.getEdges(withInternal=False):
        assert abs(e.getLength() - 40.0) < 0.05 and abs(e.getLane(0).getWidth() - 3.2) < 1e-9


def test_stream_paths_are_continuous_and_cover_the_junction(xxjh_net):
    sc, _ = load_scenario(xxjh_net)
    for st in sc.junctions[0].streams:
        steps = np.hypot(*np.diff(st.path.xy_m, axis=0).T)
        assert steps.max() < 0.2  # no jump between lanes
        assert st.junction_in_s_m == pytest.approx(40.0, abs=0.05)
        assert st.path.length_m - st.junction_out_s_m == pytest.approx(40.0, abs=0.05)


def test_conflict_intervals_lie_inside_the_junction(xxjh_net):
    sc, _ = load_scenario(xxjh_net)
    j = sc.junctions[0]
    for c in j.conflicts:
        for sid in (c.stream_a, c.stream_b):
            s_in, s_out = c.interval(sid)
            st = j.stream(sid)
            assert st.junction_in_s_m - 1.9 <= s_in < s_out <= st.junction_out_s_m + 1e-6


def test_crossing_area_contains_the_centre_line_crossing(xxjh_net):
    # southbound lane (x = cx - 1.6) meets the westbound lane (y = cy + 1.6), right-hand traffic
    sc, net = load_scenario(xxjh_net)
    j = sc.junctions[0]
    c = next(c for c in j.conflicts if c.stream_a.endswith("N2C_0->C2S_0") and c.stream_b.endswith("E2C_0->C2W_0"))
    cx, cy = net.getNode("C").getCoord()
    a = j.stream(c.stream_a)
    s_centre, _ = a.path.to_frenet(np.array([cx - 1.6, cy + 1.6]))  # where the two lane centres cross
    assert c.s_in_a_m < float(s_centre) < c.s_out_a_m


def test_t_junction_has_merges_and_crossings(tjunction_net):
    sc, _ = load_scenario(tjunction_net)
    j = sc.junctions[0]
    assert len(j.streams) == 6
    assert {c.kind for c in j.conflicts} == {"crossing", "merge"}


def test_missing_and_malformed_nets(tmp_path):
    with pytest.raises(UserError, match="no such file"):
        load_scenario(tmp_path / "nope.net.xml")
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge id='a'")
    with pytest.raises(UserError, match="well-formed"):
        load_scenario(bad)


@pytest.mark.sumo
def test_net_without_unsignalized_junction(tmp_path):
    import sumolib
    d = tmp_path
    (d / "n.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="b" x="100" y="0"/></nodes>')
    (d / "e.edg.xml").write_text('<edges><edge id="ab" from="a" to="b" numLanes="1"/></edges>')
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(d / "n.nod.xml"), "-e", str(d / "e.edg.xml"),
                    "-o", str(d / "road.net.xml")], check=True, capture_output=True)
    with pytest.raises(UserError, match="no unsignalized junction"):
        load_scenario(d / "road.net.xml")

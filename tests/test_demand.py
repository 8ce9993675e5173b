import xml.etree.ElementTree as ET

import pytest

from ncl_sumo.config import Method, RunConfig, parse_hv_mix
from ncl_sumo.demand import generate_routes, route_choices
from ncl_sumo.errors import UserError
from ncl_sumo.scenario import load_scenario


def _vehicles(cfg, tmp_path, net_file):
    sc, net = load_scenario(net_file)
    out = tmp_path / "r.rou.xml"
    n = generate_routes(cfg, sc, net, out)
    vs = list(ET.parse(out).getroot().iter("vehicle"))
    assert len(vs) == n
    return vs


def test_same_seed_same_routes(tmp_path, xxjh_net):
    cfg = RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=0.5, seed=3)
    a = [v.attrib for v in _vehicles(cfg, tmp_path, xxjh_net)]
    b = [v.attrib for v in _vehicles(cfg, tmp_path, xxjh_net)]
    assert a == b and len(a) > 0
    c = [v.attrib for v in _vehicles(RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=0.5, seed=4), tmp_path, xxjh_net)]
    assert a != c


def test_volume_matches_poisson_rate(tmp_path, xxjh_net):
    cfg = RunConfig(xxjh_net, tmp_path, Method.SUMO, volume_veh_h=400, duration_s=3600)
    vs = _vehicles(cfg, tmp_path, xxjh_net)
    lanes = 4
    expected = 400 * lanes
    assert abs(len(vs) - expected) < 4 * expected ** 0.5  # within 4 sigma of the Poisson count
    departs = [float(v.get("depart")) for v in vs]
    assert departs == sorted(departs)  # ids follow departure order


def test_rop_and_mix_choose_types(tmp_path, xxjh_net):
    all_cav = _vehicles(RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=1.0), tmp_path, xxjh_net)
    assert {v.get("type") for v in all_cav} == {"cav"}
    mix = parse_hv_mix("aggressive=0.5,conservative=0.5")
    hv = _vehicles(RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=0.0, hv_mix=mix, duration_s=600), tmp_path, xxjh_net)
    assert {v.get("type") for v in hv} == {"aggressive", "conservative"}
    speeds = {v.get("type"): float(v.get("departSpeed")) for v in hv}
    assert speeds == {"aggressive": 6.29, "conservative": 1.34}


def test_route_choices_cover_every_stream(xxjh_net, tjunction_net):
    for f in (xxjh_net, tjunction_net):
        sc, net = load_scenario(f)
        assert len(route_choices(sc, net)) == len(sc.junctions[0].streams)


@pytest.mark.parametrize("text", ["normal", "normal=x", "=0.3", "normal=-1", "normal=0", "normal=0.5,normal=0.5"])
def test_bad_hv_mix(text):
    with pytest.raises(UserError, match="--hv-mix"):
        parse_hv_mix(text)


def test_hv_mix_is_normalised():
    assert parse_hv_mix("aggressive=1,normal=3") == (("aggressive", 0.25), ("normal", 0.75))


@pytest.mark.parametrize("kw,msg", [({"rop": 1.5}, "--rop"), ({"rop": -0.1}, "--rop"), ({"volume_veh_h": -1}, "--volume"),
                                    ({"duration_s": 0}, "--duration"), ({"seed": -1}, "--seed")])
def test_out_of_range_options(tmp_path, xxjh_net, kw, msg):
    with pytest.raises(UserError, match=msg):
        RunConfig(xxjh_net, tmp_path, Method.SUMO, **kw)


def test_unknown_hv_type(tmp_path, xxjh_net):
    with pytest.raises(UserError, match="unknown HV type"):
        RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=0.5, hv_mix=(("reckless", 1.0),))


def test_prepared_route_file_gets_the_configured_vtypes(tmp_path, xxjh_net):
    from ncl_sumo.demand import adopt_routes
    src = tmp_path / "hand.rou.xml"
    src.write_text('<routes><vType id="cav" maxSpeed="99"/><route id="r" edges="S2C C2N"/>'
                   '<vehicle id="v0" type="cav" route="r" depart="0"/></routes>')
    cfg = RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=1.0)
    assert adopt_routes(cfg, src, tmp_path / "out.rou.xml") == 1
    vt = {v.get("id"): v for v in ET.parse(tmp_path / "out.rou.xml").getroot().iter("vType")}
    assert vt["cav"].get("maxSpeed") == "4.420"
    src.write_text('<routes><route id="r" edges="S2C C2N"/><vehicle id="v0" type="truck" route="r" depart="0"/></routes>')
    with pytest.raises(UserError, match="truck"):
        adopt_routes(cfg, src, tmp_path / "out.rou.xml")


@pytest.mark.parametrize("seed", [0, 7])
def test_demand_does_not_depend_on_duration(tmp_path, xxjh_net, seed):
    """Issue 14, item 10: the first 60 s of a 300 s run are the 60 s run's demand."""
    mix = parse_hv_mix("aggressive=0.3,normal=0.4,conservative=0.3")
    runs = {}
    for duration in (60.0, 300.0):
        cfg = RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=0.5, hv_mix=mix, duration_s=duration, seed=seed)
        runs[duration] = [v.attrib for v in _vehicles(cfg, tmp_path, xxjh_net)]
    short = runs[60.0]
    assert len(short) > 10
    assert [v for v in runs[300.0] if float(v["depart"]) < 60.0 - 1e-9] == [v for v in short if float(v["depart"]) < 60.0 - 1e-9]
    assert len(runs[300.0]) > 3 * len(short)


def test_rop_changes_types_not_arrivals(tmp_path, xxjh_net):
    def demand(rop):
        return _vehicles(RunConfig(xxjh_net, tmp_path, Method.SUMO, rop=rop, duration_s=300, seed=2), tmp_path, xxjh_net)
    a, b = demand(0.2), demand(0.8)
    assert [(v.get("depart"), v.get("route"), v.get("departLane")) for v in a] == \
        [(v.get("depart"), v.get("route"), v.get("departLane")) for v in b]
    cav = lambda vs: {v.get("id") for v in vs if v.get("type") == "cav"}  # noqa: E731
    assert cav(a) < cav(b)  # the CAVs at 20 % stay CAVs at 80 %

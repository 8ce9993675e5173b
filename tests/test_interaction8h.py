"""Case 3 (paper Fig. 14, ``interaction8h``): the eight-vehicle interaction with heterogeneous HVs.

Without SUMO: the case definition, each point's route file (eight vehicles, the intended vType
per vehicle), ``experiment all --quick --dry-run`` and the F18 rule on hand-made tables. One
real SUMO test runs both points at seed 0 through the sweep's own path (a worker process per run).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from ncl_sumo.cli import main as cli_main
from ncl_sumo.experiments import findings, interaction8, results, sweep
from ncl_sumo.experiments.cases import CASE_ORDER, CASES, SweepPlan
from ncl_sumo.experiments.figures import make_figures
from ncl_sumo.experiments.findings import Verdict
from ncl_sumo.experiments.pool import ProcessPerCall
from ncl_sumo.scenario import load_scenario

CASE = "interaction8h"
# by departure order at seed 0: V1 (E→W), then N, S, N, S, N, S, N (the approaches interleave)
SEED0_HV = ["normal", "normal", "normal", "normal", "aggressive", "conservative", "conservative", "conservative"]


def specs(tmp_path, net, seeds=1, duration=80.0):
    return SweepPlan((CASE,), seeds, duration, net, {CASE: tmp_path}).specs()


def routes(spec, tmp_path) -> ET.Element:
    cfg = spec.config()
    scenario, net = load_scenario(cfg.net_file)
    out = tmp_path / f"{spec.key}.rou.xml"
    assert interaction8.write_routes(cfg, scenario, net, out, spec.demand) == 8
    return ET.parse(out).getroot()


def test_case_definition_and_order():
    c = CASES[CASE]
    assert c.demand == CASE and c.roles == ("ncl",) and c.findings == ("F18",)
    assert CASE_ORDER.index(CASE) == CASE_ORDER.index("interaction8") + 1
    hv, cav = c.points
    assert (hv.label, cav.label) == ("all-hv", "cav")
    # the points state the shares their routes realise: 1 aggressive, 4 normal, 3 conservative of 8
    assert (hv.rop, dict(hv.hv_mix)) == (0.0, {"aggressive": 1 / 8, "normal": 4 / 8, "conservative": 3 / 8})
    assert (cav.rop, dict(cav.hv_mix)) == (0.5, {"aggressive": 1 / 4, "conservative": 3 / 4})
    for p, want in ((hv, False), (cav, True)):
        rop, mix = interaction8.hetero_shares(want)
        assert p.rop == pytest.approx(rop) and dict(p.hv_mix) == pytest.approx(dict(mix))


@pytest.mark.parametrize("seed", [0, 1, 3])
def test_route_files_give_each_vehicle_its_type(tmp_path, xxjh_net, seed):
    by_point = {}
    for spec in specs(tmp_path, xxjh_net, seeds=seed + 1):
        if spec.seed != seed:
            continue
        root = routes(spec, tmp_path)
        vehicles = root.findall("vehicle")
        assert [v.get("id") for v in vehicles] == [f"v{i:04d}" for i in range(8)]
        defined = {t.get("id") for t in root.findall("vType")}
        assert {v.get("type") for v in vehicles} <= defined  # every type the routes use has its vType
        rows = interaction8.schedule(seed, interaction8.LONE_DEPART_H_S)
        assert [float(v.get("depart")) for v in vehicles] == [r[0] for r in rows]
        lone = next(k for k, r in enumerate(rows) if r[1] == interaction8.LONE[0])
        by_point[spec.point] = [v.get("type") for v in vehicles]
    hv, cav = by_point["all-hv"], by_point["cav"]
    assert hv[lone] == cav[lone] == "aggressive"  # V1 (the lone vehicle) stays an aggressive HV
    assert "cav" not in hv and hv.count("normal") == 4 and hv.count("conservative") == 3
    assert cav == ["cav" if t == "normal" else t for t in hv]  # exactly the normal HVs became CAVs
    if seed == 0:
        assert hv == SEED0_HV


def test_types_stay_with_their_vehicle_across_seeds():
    """Each approach's k-th vehicle has the same type at every seed (the jitter may reorder the approaches)."""
    def per_lane(seed):
        rows = interaction8.schedule(seed)
        out: dict[str, list[str]] = {}
        for (_, lane, _), name in zip(rows, interaction8.hetero_types(rows, cav=False)):
            out.setdefault(lane, []).append(name)
        return out
    want = {interaction8.LONE[0]: [interaction8.LONE_TYPE], **{k: list(v) for k, v in interaction8.HETERO_TYPES.items()}}
    assert all(per_lane(s) == want for s in range(10))


def test_a_mix_without_a_used_type_is_refused(tmp_path, xxjh_net):
    import dataclasses

    from ncl_sumo.errors import UserError

    spec = specs(tmp_path, xxjh_net)[0]
    bad = dataclasses.replace(spec, hv_mix=(("normal", 1.0),))
    with pytest.raises(UserError, match="aggressive, conservative"):
        routes(bad, tmp_path)


def test_experiment_all_quick_includes_the_case(tmp_path, capsys):
    assert cli_main(["experiment", "all", "--quick", "--dry-run", "--out", str(tmp_path)]) == 0
    quick = SweepPlan(CASE_ORDER, 2, 40.0, tmp_path / "x.net.xml", {c: tmp_path / c for c in CASE_ORDER}).specs()
    assert f"ok: {len(quick)} run(s)" in capsys.readouterr().out
    mine = [s for s in quick if s.case == CASE]
    assert [(s.point, s.role, s.seed) for s in mine] == [("all-hv", "ncl", 0), ("all-hv", "ncl", 1),
                                                          ("cav", "ncl", 0), ("cav", "ncl", 1)]


# ---------------------------------------------------------------- F18 on hand-made tables

def table(delay_cav: float, seeds=range(6), points=("all-hv", "cav")) -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = []
    for p in points:
        for s in seeds:
            rows.append({"case": CASE, "point": p, "role": "ncl", "method": "ncl", "rop": 0.0 if p == "all-hv" else 0.5,
                         "volume_veh_h": 0.0, "seed": s, "avg_travel_speed_mps": 3.0 + 0.1 * (p == "cav"),
                         "total_delay_s": (40.0 if p == "all-hv" else delay_cav) + 3 * s + rng.normal(0, 0.5)})
    return pd.DataFrame(rows)


def f18(t):
    return findings.evaluate({CASE: t} if t is not None else {}, ("F18",))[0]


def test_f18_holds_fails_and_not_measured():
    held = f18(table(25.0))
    assert held.verdict is Verdict.HOLDS and held.case == CASE
    assert held.ours.startswith("total delay cav − all-hv -1") and "; speed all-hv 3.00 " in held.ours
    assert ", cav 3.10 " in held.ours  # the mean speed of both points is reported
    assert f18(table(40.0)).verdict is Verdict.FAILS  # no difference: the CI straddles 0
    assert f18(table(55.0)).verdict is Verdict.FAILS  # CAVs make it worse
    assert f18(None).verdict is Verdict.NOT_MEASURED
    assert f18(table(25.0, points=("all-hv",))).verdict is Verdict.NOT_MEASURED  # a point missing
    assert f18(table(25.0, seeds=[0])).verdict is Verdict.NOT_MEASURED  # one seed: no interval
    assert "F18" in findings.CRITERIA and "F18" in findings.RULES


# ---------------------------------------------------------------- real SUMO

@pytest.mark.sumo
def test_both_points_run_through_the_sweep(tmp_path, xxjh_net):
    # 80 s: the conservative HVs (v* = 1.6 m/s) need about 56 s for the 89.8 m route; the last departs at ~10 s
    todo = specs(tmp_path, xxjh_net, seeds=1, duration=80.0)
    res = sweep.run_sweep(todo, {CASE: tmp_path}, lambda: ProcessPerCall(1), progress=False)
    assert res.failed == [] and res.ran == 2
    t = results.load(tmp_path / results.TABLE_NAME)
    assert list(t["point"]) == ["all-hv", "cav"]
    for spec in todo:
        assert (spec.run_dir / "metrics.json").is_file()
        veh = pd.read_csv(spec.run_dir / "vehicles.csv").drop_duplicates("veh_id")
        assert len(veh) == 8 and veh["arrived_s"].notna().all()  # every vehicle arrived
        assert (veh["vtype"] == "aggressive").sum() == 1  # V1
        assert ("cav" in set(veh["vtype"])) == (spec.point == "cav")
    assert (t["vehicles_arrived"] == 8).all() and (t["collisions"] == 0).all()
    figs = make_figures(CASE, t, tmp_path)
    assert [f.name for f in figs] == ["interaction8h.png"] and figs[0].read_bytes()[:4] == b"\x89PNG"
    assert f18(t).verdict is Verdict.NOT_MEASURED  # one seed: no interval

"""Experiments without SUMO: statistics, case definitions, the F1–F17 rules on hand-made tables, resume checks."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import time

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ncl_sumo.cli import main as cli_main
from ncl_sumo.config import Method
from ncl_sumo.errors import UserError
from ncl_sumo.experiments import findings, interaction8, report, results, sweep
from ncl_sumo.experiments.cases import CASES, SweepPlan, parse_methods
from ncl_sumo.experiments.findings import Verdict
from ncl_sumo.experiments.pool import ProcessPerCall, RemoteTraceback
from ncl_sumo.experiments.stats import by_seed, mean_ci, paired, ratio, slope_by_seed

SEEDS = range(6)
RNG = np.random.default_rng(7)


# ---------------------------------------------------------------- statistics

def test_mean_ci_matches_student_t():
    e = mean_ci([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * np.std([1, 2, 3, 4], ddof=1) / 2.0  # t(0.975, 3)
    assert e.mean == pytest.approx(2.5)
    assert (e.lo, e.hi) == pytest.approx((2.5 - half, 2.5 + half))
    assert e.n == 4 and e.measured


def test_mean_ci_single_and_empty_have_no_interval():
    one, none = mean_ci([3.0, None, float("nan")]), mean_ci([])
    assert one.n == 1 and one.mean == 3.0 and not one.measured and not one.above(0)
    assert none.n == 0 and math.isnan(none.mean) and none.fmt() == "n/a"


@given(st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=30))
def test_interval_contains_mean(xs):
    e = mean_ci(xs)
    assert e.lo <= e.mean + 1e-9 and e.mean <= e.hi + 1e-9


def test_paired_uses_common_seeds_only():
    a = pd.Series({0: 5.0, 1: 6.0, 2: 7.0, 3: 100.0})
    b = pd.Series({0: 4.0, 1: 5.0, 2: 6.5})
    e = paired(a, b)
    assert e.n == 3 and e.mean == pytest.approx((1 + 1 + 0.5) / 3)
    assert ratio(pd.Series({0: 1.0, 1: 2.0}), pd.Series({0: 2.0, 1: 0.0})).n == 1  # b == 0 dropped


def test_slope_by_seed_recovers_a_known_trend():
    t = pd.DataFrame([{"seed": s, "role": "x", "volume_veh_h": v, "y": 10 - 0.01 * v + 0.1 * s}
                      for s in SEEDS for v in (100, 200, 300)])
    e = slope_by_seed(t, "volume_veh_h", "y", role="x")
    assert e.mean == pytest.approx(-0.01) and e.n == len(SEEDS)
    assert by_seed(t, "y", role="x", volume_veh_h=200.0).index.tolist() == list(SEEDS)


# ---------------------------------------------------------------- cases and --methods

def test_case_definitions_follow_spec():
    c1 = CASES["case1"]
    assert [p.volume_veh_h for p in c1.points] == [100, 200, 300, 400, 500]
    assert set(c1.roles) == {"fcfs", "batch", "cl", "ncl", "optimal"}
    assert all(p.rop == 1.0 for p in c1.points)
    assert [p.rop for p in CASES["case2"].points] == [1.0, 0.6, 0.2] and set(CASES["case2"].roles) == {"ncl", "batch"}
    a = {p.label: dict(p.hv_mix) for p in CASES["case3a"].points}
    assert a["half-aggressive"] == {"aggressive": 0.5, "normal": 0.5}
    assert a["half-conservative"] == {"conservative": 0.5, "normal": 0.5}
    hv, cav = CASES["case3b"].points
    assert (hv.rop, dict(hv.hv_mix)) == (0.0, {"aggressive": 0.13, "normal": 0.41, "conservative": 0.46})
    # the normal share became CAVs: overall shares aggressive 13 %, CAV 41 %, conservative 46 %
    assert cav.rop == 0.41
    assert (1 - cav.rop) * dict(cav.hv_mix)["aggressive"] == pytest.approx(0.13)
    assert (1 - cav.rop) * dict(cav.hv_mix)["conservative"] == pytest.approx(0.46)


def test_specs_cross_points_methods_seeds(tmp_path, xxjh_net):
    plan = SweepPlan(("case1",), 3, 40.0, xxjh_net, {"case1": tmp_path}, parse_methods("cl=sumo"))
    specs = plan.specs()
    assert len(specs) == 5 * 5 * 3 and len({s.run_dir for s in specs}) == len(specs)
    cl = [s for s in specs if s.role == "cl"]
    assert {s.method for s in cl} == {Method.SUMO} and all("__sumo__" in s.key for s in cl)
    assert specs[0].config().duration_s == 40.0


@pytest.mark.parametrize("text, needle", [
    ("ncl=sumo,follower", "mix"), ("warp", "unknown method"), ("ncl=warp", "unknown method"),
    ("sumo,sumo", "twice"), ("", "empty"),
])
def test_bad_methods_are_user_errors(text, needle):
    with pytest.raises(UserError, match=needle):
        parse_methods(text)


def test_two_roles_running_one_method_is_refused(tmp_path, xxjh_net):
    plan = SweepPlan(("case2",), 1, 40.0, xxjh_net, {"case2": tmp_path}, parse_methods("ncl=sumo,batch=sumo"))
    with pytest.raises(UserError, match="same method"):
        plan.specs()


def test_cli_usage_errors_exit_2(capsys):
    assert cli_main(["experiment", "case9"]) == 2
    assert cli_main(["experiment", "case1", "--seeds", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(ln.startswith("ncl_sumo: error:") for ln in err)


def test_interaction8_schedule():
    for seed in range(5):
        rows = interaction8.schedule(seed)
        assert len(rows) == 8
        t, lane, _ = rows[0]
        assert lane == interaction8.LONE[0] and sum(r[1] == lane for r in rows) == 1  # alone in its stream, first
        assert all(r[0] > t for r in rows[1:])
        for lane_id, _, _ in interaction8.PLATOONS:
            times = [r[0] for r in rows if r[1] == lane_id]
            assert np.min(np.diff(times)) >= interaction8.HEADWAY_S - 1e-9
    assert interaction8.schedule(0) != interaction8.schedule(1)


# ---------------------------------------------------------------- results table and resume checks

def test_row_flattens_nested_metrics(tmp_path, xxjh_net):
    spec = SweepPlan(("case2",), 1, 40.0, xxjh_net, {"case2": tmp_path}).specs()[0]
    m = {"method": "ncl", "rop": 1.0, "avg_travel_speed_mps": 4.0, "pet_s": [1.0, 2.0, 4.0],
         "pet_classes": {"serious": 0, "general": 0, "slight": 2, "potential": 1},
         "avg_travel_speed_by_vtype_mps": {"cav": 4.0}, "events": {"fallback": 2}, "collision_pairs": [["a", "b", 1.0]]}
    r = results.row(spec, m, tmp_path)
    assert r["pet_slight"] == 2 and r["speed_cav_mps"] == 4.0 and r["event_fallback"] == 2
    assert r["pet_n"] == 3 and r["pet_iqr_s"] == pytest.approx(1.5) and "pet_s" not in r and "collision_pairs" not in r
    assert r["run_dir"] == "runs/rop1__ncl__s0" and r["method"] == "ncl" and r["case"] == "case2"


def test_finished_run_with_other_parameters_is_refused(tmp_path, xxjh_net):
    specs = SweepPlan(("case2",), 2, 40.0, xxjh_net, {"case2": tmp_path}).specs()
    done = specs[1]
    done.run_dir.mkdir(parents=True)
    meta = {"method": done.method.value, "rop": done.rop, "volume_veh_h": done.volume_veh_h, "seed": done.seed,
            "duration_s": 40.0, "hv_mix": {"normal": 1.0}}
    (done.run_dir / "metrics.json").write_text(json.dumps(meta))
    todo, finished = sweep.pending(specs)
    assert [s for s, _ in finished] == [done] and len(todo) == len(specs) - 1
    (done.run_dir / "metrics.json").write_text(json.dumps({**meta, "duration_s": 120.0}))
    with pytest.raises(UserError, match="duration_s=120"):
        sweep.pending(specs)


# ---------------------------------------------------------------- F1–F17 on hand-made tables

def _rows(case: str, points: list[dict], value) -> pd.DataFrame:
    """One row per (point, role, seed); ``value(point, role, seed)`` gives the metric columns."""
    rows = []
    for p in points:
        for role in p["roles"]:
            for s in SEEDS:
                base = {"case": case, "point": p["point"], "role": role, "method": role, "rop": p.get("rop", 1.0),
                        "volume_veh_h": p.get("volume", 300.0), "seed": s}
                rows.append({**base, **value(p, role, s)})
    return pd.DataFrame(rows)


def _noise() -> float:
    return float(RNG.normal(0, 0.01))


def case1(mutate=lambda role, v, speed: speed) -> pd.DataFrame:
    roles = ("fcfs", "batch", "cl", "ncl")

    def speed(p, role, s):
        v = p["volume"]
        cl = 5.5 - 0.002 * v
        x = {"cl": cl, "ncl": cl + 0.5 - 0.0008 * v, "batch": 4.3 - 0.002 * v,
             "fcfs": 4.5 - 0.001 * v if v <= 200 else 4.3 - 0.006 * (v - 200)}[role]
        return {"avg_travel_speed_mps": mutate(role, v, x) + 0.03 * (s % 3) + _noise()}
    return _rows("case1", [{"point": f"v{v}", "volume": float(v), "roles": roles} for v in (100, 200, 300, 400, 500)], speed)


def case2(mutate=lambda role, rop, m: m) -> pd.DataFrame:
    def value(p, role, s):
        r = p["rop"]
        m = {"avg_travel_speed_mps": (4.0 if role == "ncl" else 2.5) + 1.0 * r + _noise(),
             "total_delay_s": (100 if role == "ncl" else 300) - 80 * r + _noise(),
             "pet_iqr_s": 2.0 - 1.5 * r + _noise(), "min_pet_s": 0.2 + 1.2 * r + _noise(),
             "pet_n": 10, "pet_serious": 0 if r == 1.0 else 2, "pet_general": 0 if r == 1.0 else 1}
        return mutate(role, r, m)
    return _rows("case2", [{"point": f"rop{r:g}", "rop": r, "roles": ("ncl", "batch")} for r in (1.0, 0.6, 0.2)], value)


def case3a(mutate=lambda point, m: m) -> pd.DataFrame:
    base = {"all-normal": (3.6, 0.22, 500), "half-aggressive": (3.2, 0.30, 520), "half-conservative": (2.6, 0.66, 540)}

    def value(p, role, s):
        v, low, d = base[p["point"]]
        m = {"avg_travel_speed_mps": v + _noise(), "low_speed_share": low + _noise(), "total_delay_s": d + 5 * _noise(),
             "collisions": 0, "sumo_collisions": 0, "deadlocks": 0}
        return mutate(p["point"], m)
    return _rows("case3a", [{"point": k, "rop": 0.6, "roles": ("ncl",)} for k in base], value)


def case3b(mutate=lambda point, m: m) -> pd.DataFrame:
    base = {"xxjh-hv": (2.5, 800, 1.5, 0.3), "xxjh-cav": (2.8, 460, 0.9, 0.8)}

    def value(p, role, s):
        v, d, iqr, low = base[p["point"]]
        m = {"avg_travel_speed_mps": v + _noise(), "total_delay_s": d + 5 * _noise(), "pet_iqr_s": iqr + _noise(),
             "min_pet_s": low + _noise()}
        return mutate(p["point"], m)
    return _rows("case3b", [{"point": k, "rop": 0.0, "roles": ("ncl",)} for k in base], value)


def interaction(ncl_delay: float) -> pd.DataFrame:
    return _rows("interaction8", [{"point": "8veh", "roles": ("batch", "ncl")}],
                 lambda p, role, s: {"total_delay_s": (ncl_delay if role == "ncl" else 100.0) + 2 * _noise()})


def verdict(fid: str, table: pd.DataFrame) -> Verdict:
    return findings.evaluate({findings.STATEMENTS[fid][0]: table}, (fid,))[0].verdict


HOLDS = [(f, case1) for f in ("F1", "F2", "F3", "F4", "F5")] + [("F6", lambda: interaction(50.0))] + \
    [(f, case2) for f in ("F7", "F8", "F9", "F10")] + [(f, case3a) for f in ("F11", "F12", "F13", "F14")] + \
    [(f, case3b) for f in ("F15", "F16", "F17")]

FAILS = [
    ("F1", lambda: case1(lambda r, v, x: x + 0.004 * v if r == "batch" else x)),  # Batch speeds up with volume
    ("F2", lambda: case1(lambda r, v, x: x + 2.0 if r == "batch" and v == 500 else x)),
    ("F3", lambda: case1(lambda r, v, x: x + 0.5 if r == "batch" and v == 100 else x)),
    ("F4", lambda: case1(lambda r, v, x: 4.5 - 0.001 * v if r == "fcfs" else x)),  # FCFS declines gently
    ("F5", lambda: case1(lambda r, v, x: x + 0.002 * v if r == "ncl" else x)),  # the gap widens
    ("F6", lambda: interaction(90.0)),  # NCL better, but not about half
    ("F7", lambda: case2(lambda r, rop, m: {**m, "total_delay_s": 100 + 80 * rop} if r == "batch" else m)),
    ("F8", lambda: case2(lambda r, rop, m: {**m, "avg_travel_speed_mps": m["avg_travel_speed_mps"] + 1.8}
                         if r == "batch" else m)),  # Batch's best is above NCL's worst
    ("F9", lambda: case2(lambda r, rop, m: {**m, "min_pet_s": 1.0 + 0.01 * np.sin(rop * 9)})),
    ("F10", lambda: case2(lambda r, rop, m: {**m, "pet_general": 1} if r == "ncl" else m)),
    ("F11", lambda: case3a(lambda p, m: {**m, "avg_travel_speed_mps": 4.0} if p == "half-aggressive" else m)),
    ("F12", lambda: case3a(lambda p, m: {**m, "low_speed_share": 0.35} if p == "half-conservative" else m)),
    ("F13", lambda: case3a(lambda p, m: {**m, "total_delay_s": 800.0} if p == "half-conservative" else m)),
    ("F13", lambda: case3a(lambda p, m: {**m, "total_delay_s": 500 + RNG.normal(0, 200)} if p == "half-aggressive" else m)),
    ("F14", lambda: case3a(lambda p, m: {**m, "deadlocks": 1} if p == "all-normal" else m)),
    ("F15", lambda: case3b(lambda p, m: {**m, "avg_travel_speed_mps": 3.5} if p == "xxjh-cav" else m)),
    ("F16", lambda: case3b(lambda p, m: {**m, "total_delay_s": 900.0} if p == "xxjh-cav" else m)),
    ("F17", lambda: case3b(lambda p, m: {**m, "min_pet_s": 0.1} if p == "xxjh-cav" else m)),
]


@pytest.mark.parametrize("fid, make", HOLDS, ids=[f for f, _ in HOLDS])
def test_finding_holds_on_a_table_built_to_hold(fid, make):
    assert verdict(fid, make()) is Verdict.HOLDS


@pytest.mark.parametrize("fid, make", FAILS, ids=[f"{f}-{i}" for i, (f, _) in enumerate(FAILS)])
def test_finding_fails_when_one_part_is_broken(fid, make):
    assert verdict(fid, make()) is Verdict.FAILS


def test_not_measured_without_case_method_or_seeds():
    t = case1()
    assert verdict("F1", t[t["role"] != "ncl"]) is Verdict.NOT_MEASURED
    assert verdict("F1", t[t["seed"] == 0]) is Verdict.NOT_MEASURED  # one seed: no interval
    f = findings.evaluate({}, ("F15",))[0]
    assert f.verdict is Verdict.NOT_MEASURED and f.ours == "case not run"


def test_report_names_substitutes_and_counts_verdicts(tmp_path):
    t = case2()
    t.loc[t["role"] == "ncl", "method"] = "follower"
    fs = findings.evaluate({"case2": t}, CASES["case2"].findings)
    text = report.render(fs, {"case2": t}, report.ReportContext("cmd", 6, 120.0, "xxjh.net.xml"), tmp_path)
    assert "NCL was run by `follower`" in text
    assert "**4 hold, 0 do not hold, 0 not measured**" in text
    assert text.count("| **holds** †") == 4
    for fid in CASES["case2"].findings:
        assert f"| {fid} | case2 |" in text


# ---------------------------------------------------------------- the process-per-run executor (stdlib callables: fast to spawn)

def test_pool_runs_every_call_in_a_fresh_process():
    ex = ProcessPerCall(2)
    futs = [ex.submit(os.getpid) for _ in range(3)]
    pids = [f.result(timeout=60) for f in futs]
    ex.shutdown()
    assert len(set(pids)) == 3 and os.getpid() not in pids


def test_pool_returns_the_exception_with_the_remote_traceback():
    ex = ProcessPerCall(1)
    fut = ex.submit(int, "not a number")
    exc = fut.exception(timeout=60)
    ex.shutdown()
    assert isinstance(exc, ValueError) and isinstance(exc.__cause__, RemoteTraceback)
    assert "ValueError" in str(exc.__cause__)


def test_pool_shutdown_cancels_queued_calls_and_stops_running_ones():
    ex = ProcessPerCall(1)
    futs = [ex.submit(time.sleep, 60) for _ in range(3)]
    deadline = time.monotonic() + 30
    while not futs[0].running() and time.monotonic() < deadline:
        time.sleep(0.05)
    t0 = time.monotonic()
    ex.shutdown(wait=True, cancel_futures=True)
    assert time.monotonic() - t0 < 20
    assert futs[0].done() and futs[0].exception() is not None  # stopped, not finished
    assert all(f.cancelled() for f in futs[1:])
    with pytest.raises(RuntimeError):
        ex.submit(os.getpid)


def test_a_failing_run_is_reported_and_the_others_kept(tmp_path, xxjh_net, capsys):
    spec = SweepPlan(("case2",), 1, 40.0, xxjh_net, {"case2": tmp_path}).specs()[0]
    bad = dataclasses.replace(spec, net_file=tmp_path / "missing.net.xml")
    res = sweep.run_sweep([bad], {"case2": tmp_path}, lambda: ProcessPerCall(1), progress=False)
    assert res.ran == 0 and len(res.failed) == 1
    key, msg = res.failed[0]
    assert key == f"case2/{bad.key}" and msg.startswith("UserError") and "missing.net.xml" in msg
    assert results.load(tmp_path / "results.csv").empty
    assert not bad.run_dir.exists()

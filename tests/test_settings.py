"""--set KEY=VALUE: keys found by introspection, values parsed by type, bad input one line and exit 2,
and the settings reach the controllers of a real run."""
from __future__ import annotations

import json

import pytest

from ncl_sumo import settings as S
from ncl_sumo.cli import main
from ncl_sumo.config import Method
from ncl_sumo.errors import UserError


def one_line_error(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err, err
    return lines[0]


def test_keys_cover_nested_dataclasses():
    keys = S.keys()
    for k in ("ncl.lattice.cav_gap_s", "cl.lattice.cav_gap_s", "fcfs.grant.buffer_s", "batch.reservation.grant.buffer_s",
              "batch.rule.headway_s", "hv.right_of_way.patience_s", "hv.assumed_theta", "hv.keep_clear"):
        assert k in keys, k
    assert "ncl.normalized" not in keys  # the method decides (ncl vs cl)
    assert keys["fcfs.grant.buffer_s"].unit == "s" and keys["hv.brake_mps2"].unit == "m/s²"
    assert keys["fcfs.grant.buffer_s"].meaning  # from the GrantRule docstring


def test_parse_nested_tuple_and_bool():
    s = S.parse_settings(["fcfs.grant.buffer_s=1.2", "ncl.lattice.horizons_s=1,2,3", "hv.keep_clear=false",
                          "hv.assumed_theta=1,2,3", "batch.rule.max_size=4", "hv.features.efficiency_scale_m=none"])
    assert dict(s.values) == {"fcfs.grant.buffer_s": 1.2, "ncl.lattice.horizons_s": (1.0, 2.0, 3.0),
                              "hv.keep_clear": False, "hv.assumed_theta": (1.0, 2.0, 3.0), "batch.rule.max_size": 4,
                              "hv.features.efficiency_scale_m": None}
    assert S.params_for("fcfs", s).grant.buffer_s == 1.2
    assert S.params_for("ncl", s).lattice.horizons_s == (1.0, 2.0, 3.0)
    assert S.params_for("hv", s).keep_clear is False
    assert hash(s) == hash(S.parse_settings(list(reversed(s.as_args()))))  # frozen, order-free


def test_a_user_controllers_run_records_the_hv_settings_that_drive_its_hvs():
    s = S.parse_settings(["hv.min_gap_m=1.5"])
    assert S.record(s, "docs/examples/right_hand_rule.py:RightHandRule")["changed"] == {"hv.min_gap_m": 1.5}
    assert S.record(s, "sumo")["changed"] == {} and S.record(s, "follower")["changed"] == {}  # SUMO / IDM drive HVs


def test_dependent_fields_of_one_dataclass_are_set_together():
    """cost_horizon_s must lie in [horizon_s, lookahead_s]: raising both at once must pass the
    check against the new lookahead, in either order on the command line; one alone is refused."""
    for args in (["ncl.lattice.lookahead_s=20", "ncl.lattice.cost_horizon_s=20"],
                 ["ncl.lattice.cost_horizon_s=20", "ncl.lattice.lookahead_s=20"]):
        lat = S.params_for("ncl", S.parse_settings(args)).lattice
        assert (lat.lookahead_s, lat.cost_horizon_s) == (20.0, 20.0)
    with pytest.raises(UserError, match="cost_horizon_s"):
        S.params_for("ncl", S.parse_settings(["ncl.lattice.cost_horizon_s=20"]))


def test_separation_maps_onto_every_cav_method_and_a_field_key_overrides_it():
    s = S.parse_settings(["separation_s=1.3", "fcfs.grant.buffer_s=0.8"])
    assert S.params_for("ncl", s).lattice.cav_gap_s == 1.3
    assert S.params_for("cl", s).lattice.cav_gap_s == 1.3
    assert S.params_for("batch", s).reservation.grant.buffer_s == 1.3
    assert S.params_for("fcfs", s).grant.buffer_s == 0.8  # the explicit key wins
    from ncl_sumo.models.lattice_types import LatticeConfig
    assert S.params_for("ncl", S.Settings()).lattice.cav_gap_s == LatticeConfig().cav_gap_s  # unset: own default
    rec = S.record(s, "batch")
    assert rec["separation_s"] == 1.3 and rec["changed"] == {"batch.reservation.grant.buffer_s": 1.3}


@pytest.mark.parametrize("item,needle", [
    ("fcfs.nope=1", "unknown key"), ("fcfs.grant.buffer_s=x", "takes float"), ("fcfs.grant.buffer_s=nan", "takes float"),
    ("fcfs.grant.buffer_s=-1", "rejected"),  # GrantRule.__post_init__ raises ValueError
    ("ncl.lattice.horizon_s=inf", "rejected"), ("hv.keep_clear=maybe", "true or false"),
    ("hv.assumed_theta=1,2", "3 comma-separated"), ("separation_s=-1", "separation_s"), ("nokey", "KEY=VALUE"),
    ("hv.brake_mps2=0", "rejected"), ("batch.rule.max_size=1.5", "takes int"),
])
def test_bad_settings_are_one_line_and_exit_2(capsys, tmp_path, item, needle):
    one_line_error(capsys, ["--set", item, "--dry-run", "--out", str(tmp_path / "o")], needle)
    assert not (tmp_path / "o").exists()
    with pytest.raises(UserError):
        S.parse_settings([item])


def test_experiment_rejects_bad_settings(capsys, tmp_path):
    one_line_error(capsys, ["experiment", "case1", "--set", "fcfs.grant.buffer_s=oops", "--out", str(tmp_path / "e")],
                   "fcfs.grant.buffer_s")
    assert not (tmp_path / "e").exists()


def test_settings_command_lists_every_key(capsys):
    assert main(["settings"]) == 0
    out = capsys.readouterr().out
    for k in S.keys():
        assert k in out
    assert "separation_s" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("fcfs.grant.buffer_s "))
    from ncl_sumo.models.reservation import GrantRule
    assert f" {GrantRule().buffer_s:g} " in line and " s " in line and "separation" in line


def test_build_controllers_gets_the_effective_params(xxjh_net):
    from ncl_sumo.controllers.registry import build_controllers
    from ncl_sumo.scenario import load_scenario

    scenario, _ = load_scenario(xxjh_net)
    s = S.parse_settings(["separation_s=1.1", "hv.min_gap_m=1.5", "batch.rule.headway_s=2"])
    cav, hv = build_controllers(Method.NCL, scenario, s)
    assert cav.cfg.lattice.cav_gap_s == 1.1 and cav.cfg.normalized and hv.params.min_gap_m == 1.5
    cav, _ = build_controllers(Method.CL, scenario, s)
    assert cav.cfg.lattice.cav_gap_s == 1.1 and not cav.cfg.normalized
    cav, _ = build_controllers(Method.BATCH, scenario, s)
    assert cav.params.grant.buffer_s == 1.1 and cav.batch_params.rule.headway_s == 2.0
    cav, _ = build_controllers(Method.FCFS, scenario, s)
    assert cav.rule.buffer_s == 1.1


@pytest.mark.sumo
def test_a_real_run_records_and_uses_the_setting(tmp_path, xxjh_net, monkeypatch, capsys):
    import ncl_sumo.run as run_mod

    built = []
    real = run_mod.build_controllers

    def spy(method, scenario, settings=None):
        built.append(real(method, scenario, settings))
        return built[-1]
    monkeypatch.setattr(run_mod, "build_controllers", spy)
    out = tmp_path / "r"
    rc = main(["--method", "fcfs", "--net", str(xxjh_net), "--duration", "10", "--quiet", "--out", str(out),
               "--set", "fcfs.grant.buffer_s=1.2"])
    assert rc == 0, capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text())
    assert m["settings"]["changed"] == {"fcfs.grant.buffer_s": 1.2} and m["settings"]["separation_s"] is None
    (cav, hv), = built
    assert cav.params.grant.buffer_s == 1.2 and cav.rule.buffer_s == 1.2  # the controller that drove the run


def test_experiment_settings_reach_every_run_spec_and_the_report(tmp_path, xxjh_net):
    import pickle

    import pandas as pd

    from ncl_sumo.experiments import report
    from ncl_sumo.experiments.cases import SweepPlan
    from ncl_sumo.experiments.cli import settings_line, write_experiment

    s = S.parse_settings(["separation_s=1.0", "batch.rule.headway_s=2"])
    specs = SweepPlan(cases=("case1",), seeds=1, duration_s=10.0, net_file=xxjh_net,
                      out_dirs={"case1": tmp_path / "c1"}, settings=s).specs()
    assert specs and all(pickle.loads(pickle.dumps(sp)).config().settings == s for sp in specs)
    line = settings_line({"case1": tmp_path / "c1"}, s)
    text = report.render([], {"case1": pd.DataFrame()}, report.ReportContext("cmd", 1, 10.0, "x", settings=line), tmp_path)
    assert "**Settings:** `separation_s=1`, `batch.rule.headway_s=2`" in text
    write_experiment(tmp_path / "c1", "case1", s)  # --report-only reads them back from experiment.json
    assert settings_line({"case1": tmp_path / "c1"}, None) == "`separation_s=1 batch.rule.headway_s=2`"


def test_optimal_is_a_namespace_and_takes_the_separation(xxjh_net):
    from ncl_sumo.controllers.registry import build_controllers
    from ncl_sumo.scenario import load_scenario

    s = S.parse_settings(["separation_s=1.2", "optimal.time_limit_s=0.2"])
    assert "optimal.reservation.grant.buffer_s" in S.keys()
    cav, _ = build_controllers(Method.OPTIMAL, load_scenario(xxjh_net)[0], s)
    assert cav.opt.time_limit_s == 0.2 and cav.opt.reservation.grant.buffer_s == 1.2

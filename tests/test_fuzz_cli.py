"""Fuzz the command line (issue 14 item 12): whatever the option values, every call exits 0 or 2
within a bound, prints no traceback, and leaves nothing half-written under a final name.

In-process (``ncl_sumo.cli.main``) so that a call costs a fraction of a second: a call that
passes validation stops right after it (``--dry-run``), except for one in ten calls of the run
command, which really simulate one second with SUMO's own driving. Signals are tested in
tests/test_cli.py with subprocesses.
"""
from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ncl_sumo.cli import main
from ncl_sumo.rundir import RUN_FILES

ROOT = Path(__file__).resolve().parent.parent
CALL_BOUND_S = 60  # a call that takes longer counts as a hang

pytestmark = pytest.mark.sumo

NUMBERS = ["inf", "-inf", "nan", "NaN", "1e9", "1e308", "-1", "0", "0.5", "1", "3", "120", "2147483648", "9" * 25,
           "", " ", "é", "日本", "0x10", "1_000", "--", "-0"]
MIXES = ["normal=1", "normal=inf", "normal=nan", "normal=2,aggressive=2", "normal=1,normal=2", "bold=1", "normal",
         "=1", "", "normal=-1", "calm=1", "normal=0", "é=1"]
SETS = ["fcfs.grant.buffer_s=1.2", "separation_s=1", "separation_s=inf", "separation_s=nan", "ncl.lattice.horizon_s=inf",
        "hv.keep_clear=maybe", "hv.assumed_theta=1,2", "nokey", "=1", "fcfs.nope=1", "batch.rule.max_size=1e9",
        "hv.features.footprint=é", "ncl.lattice.horizons_s=", "separation_s=1e308"]
METHODS = ["ncl", "cl", "fcfs", "batch", "sumo", "follower", "magic", ""]


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    (d / "file.txt").write_text("not a net\n")
    (d / "dir").mkdir()
    (d / "dir" / "notes.txt").write_text("mine\n")
    (d / "done").mkdir()
    for name in ("metrics.json", "trajectories.csv"):
        (d / "done" / name).write_text("{}\n")
    calm = {"name": "calm", "v0_mps": 3.0, "vstar_mps": 4.0, "theta": [8.0, 1.7, 5.7], "color": [1, 2, 3]}
    (d / "drivers.json").write_text(json.dumps({"hv_types": [calm]}))
    (d / "nan.json").write_text(json.dumps({"hv_types": [{**calm, "theta": [float("nan"), 1, 1]}]}))
    return d


def paths(sandbox: Path) -> st.SearchStrategy[str]:
    return st.sampled_from([str(sandbox / n) for n in ("file.txt", "dir", "done", "drivers.json", "nan.json",
                                                        "new", "newé", "file.txt/sub")]
                           + ["", "/proc/ncl_sumo_fuzz", "/proc/ncl_sumo_fuzz/sub", str(ROOT / "networks" / "xxjh.net.xml")])


def values(sandbox: Path) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from(NUMBERS), st.text(max_size=6), paths(sandbox))


def run_argv(sandbox: Path):
    v = values(sandbox)
    options = {
        "--rop": v, "--volume": v, "--duration": v, "--seed": v, "--hv-mix": st.one_of(st.sampled_from(MIXES), v),
        "--drivers": paths(sandbox), "--net": paths(sandbox), "--method": st.sampled_from(METHODS),
        "--set": st.one_of(st.sampled_from(SETS), v), "--out": paths(sandbox),
    }
    flags = st.lists(st.sampled_from(["--overwrite", "--quiet"]), unique=True, max_size=2)
    chosen = st.dictionaries(st.sampled_from(sorted(options)), st.just(None), max_size=5).flatmap(
        lambda keys: st.fixed_dictionaries({k: options[k] for k in keys}))
    return st.tuples(chosen, flags, st.sampled_from([False] * 9 + [True]))


def experiment_argv(sandbox: Path):
    v = values(sandbox)
    options = {"--duration": v, "--seeds": v, "--workers": v, "--methods": st.one_of(st.sampled_from(METHODS), v),
               "--set": st.one_of(st.sampled_from(SETS), v), "--out": paths(sandbox), "--drivers": paths(sandbox),
               "--net": paths(sandbox)}
    chosen = st.dictionaries(st.sampled_from(sorted(options)), st.just(None), max_size=4).flatmap(
        lambda keys: st.fixed_dictionaries({k: options[k] for k in keys}))
    name = st.sampled_from(["case1", "interaction8", "case2", "case3a", "case3b", "all", "nope", ""])
    return st.tuples(name, chosen, st.lists(st.sampled_from(["--quick", "--report-only"]), unique=True, max_size=1))


class Hang(Exception):
    pass


def call(argv: list[str], capsys) -> tuple[int, str]:
    def alarm(signum, frame):
        raise Hang(f"no answer within {CALL_BOUND_S} s: {argv}")
    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(CALL_BOUND_S)
    try:
        rc = main(argv)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    captured = capsys.readouterr()
    return rc, captured.err + captured.out


def check(argv: list[str], rc: int, output: str, sandbox: Path) -> None:
    assert rc in (0, 2), (argv, rc, output)
    assert "Traceback" not in output, (argv, output)
    if rc == 2:
        errors = [ln for ln in output.splitlines() if ln.strip() and not ln.startswith("ncl_sumo: note:")]
        assert len(errors) == 1 and errors[0].startswith("ncl_sumo: error:"), (argv, output)
    for d, dirs, files in os.walk(sandbox):
        for name in dirs + files:
            assert not name.endswith((".partial", ".tmp", ".old")), (argv, Path(d) / name)
        if set(files) & RUN_FILES and Path(d) != sandbox:
            assert "metrics.json" in files, (argv, d, files)  # a final name holds a complete run


SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.data_too_large])


@pytest.mark.timeout(600)
def test_fuzz_run_options(sandbox, capsys):
    @SETTINGS
    @given(run_argv(sandbox))
    def inner(drawn):
        options, flags, real = drawn
        argv = [a for k, val in options.items() for a in (k, val)] + flags
        if "--out" not in options:
            argv += ["--out", str(sandbox / "new")]
        argv += ["--method", "sumo", "--duration", "1"] if real else ["--dry-run"]
        rc, out = call(argv, capsys)
        check(argv, rc, out, sandbox)
    inner()


@pytest.mark.timeout(600)
def test_fuzz_experiment_options(sandbox, capsys):
    @settings(SETTINGS, max_examples=20)
    @given(experiment_argv(sandbox))
    def inner(drawn):
        name, options, flags = drawn
        argv = ["experiment", name, *[a for k, val in options.items() for a in (k, val)], *flags, "--dry-run", "--quiet"]
        if "--out" not in options:
            argv += ["--out", str(sandbox / "exp")]
        rc, out = call(argv, capsys)
        check(argv, rc, out, sandbox)
    inner()


@pytest.mark.timeout(600)
def test_fuzz_metrics_and_settings(sandbox, capsys):
    @settings(SETTINGS, max_examples=15)
    @given(st.sampled_from(["metrics", "settings"]), paths(sandbox),
           st.lists(st.tuples(st.sampled_from(["--pet-window", "--nope"]), values(sandbox)), max_size=1))
    def inner(cmd, path, opts):
        argv = [cmd, path, *[a for o in opts for a in o]] if cmd == "metrics" else [cmd, *[a for o in opts for a in o]]
        rc, out = call(argv, capsys)
        check(argv, rc, out, sandbox)
    inner()

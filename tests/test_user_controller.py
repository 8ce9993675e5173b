"""A user's own CAV controller (issue 17 item 1): ``--method package.module:Class`` and
``--method path/file.py:Class`` for runs and ``experiment --methods``; an unloadable spec is one
line on stderr and exit code 2 before anything runs; the example controller runs for real."""
from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ncl_sumo.cli import main
from ncl_sumo.config import Method, RunConfig, UserMethod
from ncl_sumo.controllers.loader import load_class, parse_method
from ncl_sumo.errors import UserError
from ncl_sumo.experiments.cases import parse_methods

ROOT = Path(__file__).resolve().parent.parent
NET = ROOT / "networks" / "xxjh.net.xml"
EXAMPLE = ROOT / "docs" / "examples" / "right_hand_rule.py"
EXAMPLE_REL = "docs/examples/right_hand_rule.py:RightHandRule"  # relative to ROOT, the working directory of the CLI tests

GOOD = """
    import numpy as np
    from ncl_sumo.controllers.follower import PathFollower

    class Good:
        def __init__(self, scenario):
            self.inner = PathFollower()

        def decide(self, world, mask):
            return self.inner.decide(world, mask)

    class NoDecide:
        def __init__(self, scenario):
            pass

    class Raising:
        def __init__(self, scenario):
            raise ValueError("no model weights here")

        def decide(self, world, mask):
            raise AssertionError

    def not_a_class(scenario):
        return None
"""


@pytest.fixture
def user_file(tmp_path) -> Path:
    f = tmp_path / "my_ctrl.py"
    f.write_text(textwrap.dedent(GOOD))
    return f


@pytest.fixture
def user_package(tmp_path, monkeypatch) -> str:
    """An importable package, unique per test (sys.modules caches imports)."""
    name = f"userpkg_{os.getpid()}_{tmp_path.name.replace('-', '_')}"
    (tmp_path / name).mkdir()
    (tmp_path / name / "__init__.py").write_text("")
    (tmp_path / name / "ctrl.py").write_text(textwrap.dedent(GOOD))
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def dry(capsys, method: str, out: Path, *extra: str) -> tuple[int, str, str]:
    rc = main(["--method", method, "--net", str(NET), "--dry-run", "--out", str(out), *extra])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_one_line_error(rc: int, err: str, needle: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert "Traceback" not in err and len(lines) == 1, lines
    assert lines[0].startswith("ncl_sumo: error:") and needle in lines[0], lines


# ------------------------------------------------------------------------- loading

def test_builtin_names_unchanged():
    assert parse_method("ncl") is Method.NCL and parse_method(" fcfs ") is Method.FCFS
    assert Method.NCL.slug == "ncl"


def test_module_spec_loads(capsys, tmp_path, user_package):
    spec = f"{user_package}.ctrl:Good"
    method = parse_method(spec)
    assert method == UserMethod(spec, None) and method.value == spec and load_class(method).__name__ == "Good"
    rc, out, err = dry(capsys, spec, tmp_path / "o")
    assert rc == 0, err
    assert out.startswith(f"ok: {spec} on xxjh.net.xml") and not (tmp_path / "o").exists()


def test_file_spec_loads(capsys, tmp_path, user_file):
    spec = f"{user_file}:Good"
    method = parse_method(spec)
    assert method.value == spec and method.file == str(user_file.resolve())
    assert load_class(method).__name__ == "Good"
    rc, out, err = dry(capsys, spec, tmp_path / "o")
    assert rc == 0 and out.startswith(f"ok: {spec} on "), err
    # the example, relative to the working directory, as a user types it
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        assert parse_method(EXAMPLE_REL).file == str(EXAMPLE)
    finally:
        os.chdir(cwd)


def test_run_config_stays_frozen_and_picklable(tmp_path, user_file):
    method = parse_method(f"{user_file}:Good")
    cfg = RunConfig(net_file=NET, out_dir=tmp_path / "o", method=method)
    back = pickle.loads(pickle.dumps(cfg))
    assert back == cfg and back.method.spec == f"{user_file}:Good"  # a worker re-loads the class from the names
    with pytest.raises(AttributeError):
        cfg.method = Method.NCL  # type: ignore[misc]
    assert "/" not in method.slug and ":" not in method.slug and method.slug.endswith("my_ctrl.py_Good")


def test_experiment_methods_take_specs(tmp_path, user_file, user_package):
    spec = f"{user_file}:Good"
    plan = parse_methods(f"ncl={spec},batch={user_package}.ctrl:Good")
    assert dict(plan.substitute) == {"ncl": UserMethod(spec, str(user_file.resolve())),
                                     "batch": UserMethod(f"{user_package}.ctrl:Good")}
    assert parse_methods(f"fcfs,{spec}").replace == (Method.FCFS, UserMethod(spec, str(user_file.resolve())))
    with pytest.raises(UserError, match="--methods"):
        parse_methods(f"ncl={tmp_path / 'missing.py'}:Good")
    with pytest.raises(UserError, match="role"):
        parse_methods(f"{spec}=ncl")


# ------------------------------------------------------------------------- bad specs: one line, exit 2

@pytest.mark.parametrize("spec, needle", [
    ("{dir}/missing.py:Good", "no such file"),
    ("no_such_module_xyz.ctrl:Good", "no module named 'no_such_module_xyz'"),
    ("{file}:Missing", "has no class 'Missing'"),
    ("{file}:not_a_class", "is not a class"),
    ("{file}:NoDecide", "has no decide(world, mask) method"),
    ("{file}:Raising", "Raising(scenario) raised ValueError: no model weights here"),
    ("{file}:", "give your own controller class"),
    ("{broken}:Good", "loading"),
    ("json:loads", "is not a class"),
    ("magic", "unknown method 'magic'"),
])
def test_bad_spec_is_one_line_exit_2(capsys, tmp_path, user_file, spec, needle):
    broken = tmp_path / "broken.py"
    broken.write_text("def oops(:\n    pass\n")
    spec = spec.format(dir=tmp_path, file=user_file, broken=broken)
    out = tmp_path / "o"
    rc, _, err = dry(capsys, spec, out)
    assert_one_line_error(rc, err, needle)
    assert "--method" in err and not out.exists()
    # the same spec in an experiment, up front (nothing is run, no directory is made)
    exp = tmp_path / "exp"
    rc = main(["experiment", "interaction8", "--methods", f"ncl={spec}", "--net", str(NET), "--seeds", "1", "--quick",
               "--dry-run", "--out", str(exp)])
    assert_one_line_error(rc, capsys.readouterr().err, needle)
    assert not exp.exists()


def test_bad_spec_without_dry_run_leaves_no_run_directory(capsys, tmp_path, user_file):
    out = tmp_path / "o"
    rc = main(["--method", f"{user_file}:Raising", "--net", str(NET), "--duration", "1", "--out", str(out), "--quiet"])
    assert_one_line_error(rc, capsys.readouterr().err, "raised ValueError")
    assert not out.exists() and not list(tmp_path.glob(".o*"))
    exp = tmp_path / "exp"
    rc = main(["experiment", "interaction8", "--methods", f"ncl={user_file}:Raising", "--net", str(NET), "--seeds", "1",
               "--quick", "--quiet", "--out", str(exp)])
    assert_one_line_error(rc, capsys.readouterr().err, "raised ValueError")
    assert not exp.exists()


def test_set_key_for_a_user_controller_is_a_clean_error(capsys, tmp_path, user_file):
    rc, _, err = dry(capsys, f"{user_file}:Good", tmp_path / "o", "--set", "Good.gap_m=2")
    assert_one_line_error(rc, err, "unknown key 'Good.gap_m'")


# ------------------------------------------------------------------------- the example, for real

def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ncl_sumo", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.mark.sumo
@pytest.mark.timeout(600)
def test_example_controller_runs_and_is_safe(tmp_path):
    out = tmp_path / "rhr"
    p = _cli("--method", EXAMPLE_REL, "--duration", "60", "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["method"] == EXAMPLE_REL
    assert m["collisions"] == 0 and m["sumo_collisions"] == 0 and m["vehicles_arrived"] > 0, m

    exp = tmp_path / "exp"
    p = _cli("experiment", "interaction8", "--methods", f"ncl={EXAMPLE_REL}", "--seeds", "1", "--quick",
             "--workers", "1", "--quiet", "--out", str(exp))
    assert p.returncode == 0, p.stderr
    run = exp / "runs" / f"8veh__{UserMethod(EXAMPLE_REL).slug}__s0"
    m = json.loads((run / "metrics.json").read_text())
    assert m["method"] == EXAMPLE_REL
    assert m["collisions"] == 0 and m["vehicles_arrived"] == m["vehicles_generated"] == 8, m
    table = (exp / "results.csv").read_text()
    assert f"interaction8,8veh,ncl,{EXAMPLE_REL}," in table

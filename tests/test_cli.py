"""The command line as a user meets it: bad input is one line, exit code 2, nothing left behind."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ncl_sumo", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})


def assert_clean_error(p: subprocess.CompletedProcess, needle: str) -> None:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert needle in p.stderr
    assert len(lines) == 1, lines


def test_missing_net(tmp_path):
    p = cli("--net", str(tmp_path / "missing.net.xml"), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "no such file")
    assert not (tmp_path / "o").exists()


def test_malformed_net(tmp_path):
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge")
    p = cli("--net", str(bad), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "not well-formed")


def test_net_without_unsignalized_junction(tmp_path):
    import sumolib
    (tmp_path / "n.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="b" x="100" y="0"/></nodes>')
    (tmp_path / "e.edg.xml").write_text('<edges><edge id="ab" from="a" to="b"/></edges>')
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(tmp_path / "n.nod.xml"), "-e", str(tmp_path / "e.edg.xml"),
                    "-o", str(tmp_path / "road.net.xml")], check=True, capture_output=True)
    p = cli("--net", str(tmp_path / "road.net.xml"), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "no unsignalized junction")


@pytest.mark.parametrize("args,needle", [
    (["--rop", "1.5"], "--rop"), (["--rop", "x"], "--rop"), (["--volume", "-10"], "--volume"),
    (["--hv-mix", "normal"], "--hv-mix"), (["--hv-mix", "bold=1"], "unknown HV type"), (["--method", "magic"], "--method"),
    (["--duration", "0"], "--duration"),
])
def test_bad_options(tmp_path, args, needle):
    p = cli(*args, "--rop", "0.5", "--out", str(tmp_path / "o")) if "--rop" not in args else cli(*args, "--out", str(tmp_path / "o"))
    assert_clean_error(p, needle)
    assert not (tmp_path / "o").exists()


def test_unwritable_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = cli("--method", "sumo", "--duration", "5", "--out", str(blocker / "run"))
    assert_clean_error(p, "--out")


def test_out_that_is_not_a_run_is_not_replaced(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    p = cli("--method", "sumo", "--duration", "5", "--out", str(tmp_path / "mine"))
    assert_clean_error(p, "not an ncl_sumo run")
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "precious"


@pytest.mark.sumo
def test_a_short_run_prints_a_summary(tmp_path):
    p = cli("--method", "sumo", "--duration", "20", "--out", str(tmp_path / "r"), "--quiet")
    assert p.returncode == 0, p.stderr
    assert "avg travel speed" in p.stdout and (tmp_path / "r" / "metrics.json").is_file()


def test_metrics_on_an_unreadable_trajectory_file(tmp_path):
    (tmp_path / "trajectories.csv").write_bytes(b"\x00\xff\xfe garbage \x00")
    p = cli("metrics", str(tmp_path))
    assert_clean_error(p, "trajectories.csv")


def test_metrics_on_a_directory_that_is_not_a_run(tmp_path):
    p = cli("metrics", str(tmp_path))
    assert_clean_error(p, "no such file")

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


@pytest.mark.sumo
def test_missing_net(tmp_path):
    p = cli("--net", str(tmp_path / "missing.net.xml"), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "no such file")
    assert not (tmp_path / "o").exists()


@pytest.mark.sumo
def test_malformed_net(tmp_path):
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge")
    p = cli("--net", str(bad), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "not well-formed")


@pytest.mark.sumo
def test_net_without_unsignalized_junction(tmp_path):
    import sumolib
    (tmp_path / "n.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/><node id="b" x="100" y="0"/></nodes>')
    (tmp_path / "e.edg.xml").write_text('<edges><edge id="ab" from="a" to="b"/></edges>')
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(tmp_path / "n.nod.xml"), "-e", str(tmp_path / "e.edg.xml"),
                    "-o", str(tmp_path / "road.net.xml")], check=True, capture_output=True)
    p = cli("--net", str(tmp_path / "road.net.xml"), "--out", str(tmp_path / "o"))
    assert_clean_error(p, "no unsignalized junction")


@pytest.mark.sumo
@pytest.mark.parametrize("args,needle", [
    (["--rop", "1.5"], "--rop"), (["--rop", "x"], "--rop"), (["--volume", "-10"], "--volume"),
    (["--hv-mix", "normal"], "--hv-mix"), (["--hv-mix", "bold=1"], "unknown HV type"), (["--method", "magic"], "--method"),
    (["--duration", "0"], "--duration"),
])
def test_bad_options(tmp_path, args, needle):
    out = ("--out", str(tmp_path / "o"))
    p = cli(*args, "--rop", "0.5", *out) if "--rop" not in args else cli(*args, *out)
    assert_clean_error(p, needle)
    assert not (tmp_path / "o").exists()


@pytest.mark.sumo
def test_unwritable_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    p = cli("--method", "sumo", "--duration", "5", "--out", str(blocker / "run"))
    assert_clean_error(p, "--out")


@pytest.mark.sumo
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


@pytest.mark.sumo
def test_metrics_on_an_unreadable_trajectory_file(tmp_path):
    (tmp_path / "trajectories.csv").write_bytes(b"\x00\xff\xfe garbage \x00")
    p = cli("metrics", str(tmp_path))
    assert_clean_error(p, "trajectories.csv")


@pytest.mark.sumo
def test_metrics_on_a_directory_that_is_not_a_run(tmp_path):
    p = cli("metrics", str(tmp_path))
    assert_clean_error(p, "no such file")


# --- issue 14: no input that crashes, hangs or silently misleads -----------------------------------------------
import json  # noqa: E402

from ncl_sumo import rundir  # noqa: E402
from ncl_sumo.cli import main  # noqa: E402

TYPE = {"name": "calm", "v0_mps": 3.0, "vstar_mps": 4.0, "theta": [8.0, 1.7, 5.7], "color": [10, 20, 30]}


def in_process_error(capsys, argv, needle):
    """main(argv) in this process: exit 2, one line on stderr that names the problem, no traceback."""
    rc = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert "Traceback" not in err and len(lines) == 1 and needle in lines[0], lines
    return lines[0]


def drivers_file(tmp_path, *types, raw=None):
    f = tmp_path / "drivers.json"
    f.write_text(raw if raw is not None else json.dumps({"hv_types": list(types)}))
    return f


@pytest.mark.parametrize("args,needle", [
    (["--volume", "inf"], "[0, 3600]"), (["--volume", "1e9"], "[0, 3600]"), (["--volume", "nan"], "--volume"),
    (["--duration", "inf"], "[0.1, 86400]"), (["--duration", "1e12"], "[0.1, 86400]"),
    (["experiment", "case1", "--duration", "inf"], "[0.1, 86400]"),
    (["experiment", "case1", "--seeds", "1000000000"], "[1, 1000]"),
])
def test_unbounded_values_are_refused_with_the_range(capsys, tmp_path, args, needle):  # item 3
    in_process_error(capsys, [*args, "--out", str(tmp_path / "o")], needle)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("bad,needle", [
    ({"name": 7}, "identifier"), ({"color": [1, 2]}, "color"), ({"color": [1.5, 2, 3]}, "not an integer"),
    ({"name": "cav"}, "'cav'"), ({"theta": [float("nan"), 1, 1]}, "theta"), ({"vstar_mps": float("inf")}, "finite"),
    ({"theta": "abc"}, "driver-types"),
])
def test_bad_driver_types_are_one_line(capsys, tmp_path, bad, needle):  # items 4 and 5
    f = drivers_file(tmp_path, raw=json.dumps({"hv_types": [{**TYPE, **bad}]}).replace("NaN", "NaN"))
    in_process_error(capsys, ["--drivers", str(f), "--rop", "0.5", "--hv-mix", "calm=1", "--dry-run",
                              "--out", str(tmp_path / "o")], needle)


def test_duplicate_driver_names_and_a_directory_are_one_line(capsys, tmp_path):  # item 4
    f = drivers_file(tmp_path, TYPE, TYPE)
    in_process_error(capsys, ["--drivers", str(f), "--dry-run", "--out", str(tmp_path / "o")], "twice")
    in_process_error(capsys, ["--drivers", str(tmp_path), "--dry-run", "--out", str(tmp_path / "o")], "directory")


@pytest.mark.parametrize("args,needle", [
    (["--hv-mix", "normal=inf", "--rop", "0.5"], "--hv-mix"),
    (["--hv-mix", "bold=1", "--rop", "1"], "unknown HV type"),  # item 5: at ROP 1 too
    (["--seed", str(2**31)], "[0, 2147483647]"), (["--seed", "-1"], "--seed"),
])
def test_misleading_run_options_are_refused(capsys, tmp_path, args, needle):  # items 4, 5
    in_process_error(capsys, [*args, "--dry-run", "--out", str(tmp_path / "o")], needle)


@pytest.mark.parametrize("args,needle", [
    (["--pet-window", "-1"], "--pet-window"), (["--pet-window", "nan"], "--pet-window"),
    (["--pet-window", "inf"], "--pet-window"),
])
def test_metrics_argument_validation(capsys, tmp_path, args, needle):  # items 4, 5
    in_process_error(capsys, ["metrics", str(tmp_path), *args], needle)


def test_metrics_on_a_file(capsys, tmp_path):  # item 4
    f = tmp_path / "f.txt"
    f.write_text("x")
    in_process_error(capsys, ["metrics", str(f)], "not a directory")


def test_experiment_out_naming_a_file(capsys, tmp_path):  # item 4
    f = tmp_path / "f.txt"
    f.write_text("x")
    in_process_error(capsys, ["experiment", "case1", "--out", str(f)], "is a file")
    in_process_error(capsys, ["experiment", "case1", "--out", str(f / "sub")], "is a file")


def test_experiment_validates_up_front(capsys, tmp_path):  # item 6
    out = tmp_path / "e"
    bad = drivers_file(tmp_path, raw="{not json")
    in_process_error(capsys, ["experiment", "case3a", "--drivers", str(bad), "--out", str(out)], "driver-types")
    only_calm = drivers_file(tmp_path, TYPE)  # case3a needs normal, aggressive, conservative
    in_process_error(capsys, ["experiment", "case3a", "--drivers", str(only_calm), "--out", str(out)], "unknown HV type")
    in_process_error(capsys, ["experiment", "case1", "--methods", "magic", "--out", str(out)], "--methods")
    in_process_error(capsys, ["experiment", "case1", "--net", str(tmp_path / "no.net.xml"), "--out", str(out)], "--net")
    in_process_error(capsys, ["experiment", "case1", "--set", "hv.nope=1", "--out", str(out)], "unknown key")
    assert not out.exists()  # no header-only results.csv, no REPORT.md


def test_report_only_refuses_a_directory_that_is_not_an_experiment(capsys, tmp_path):  # item 6
    (tmp_path / "notes.txt").write_text("mine")
    in_process_error(capsys, ["experiment", "case1", "--report-only", "--out", str(tmp_path)], "not an experiment")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_experiment_refuses_a_directory_made_with_other_settings(capsys, tmp_path):
    from ncl_sumo.experiments.cli import write_experiment
    from ncl_sumo.settings import parse_settings

    write_experiment(tmp_path / "e", "case1", parse_settings(["separation_s=1.0"]))
    in_process_error(capsys, ["experiment", "case1", "--out", str(tmp_path / "e")], "other settings")
    in_process_error(capsys, ["experiment", "case1", "--set", "separation_s=1.2", "--out", str(tmp_path / "e")],
                     "new --out")
    assert main(["experiment", "case1", "--set", "separation_s=1", "--dry-run", "--out", str(tmp_path / "e")]) == 0


def _finished_run(d: Path, tag: str) -> None:
    d.mkdir(parents=True)
    for name in ("trajectories.csv", "metrics.json"):
        (d / name).write_text(tag)


def test_out_at_a_finished_run_needs_overwrite(capsys, tmp_path):  # item 7
    out = tmp_path / "r"
    _finished_run(out, "old")
    in_process_error(capsys, ["--method", "sumo", "--dry-run", "--out", str(out)], "--overwrite")
    assert main(["--method", "sumo", "--dry-run", "--overwrite", "--out", str(out)]) == 0
    assert (out / "metrics.json").read_text() == "old"


def test_replacement_is_atomic_even_if_killed_between_the_renames(tmp_path, monkeypatch):  # item 7
    out = tmp_path / "r"
    _finished_run(out, "old")
    partial = rundir.prepare(out, overwrite=True)
    (partial / "trajectories.csv").write_text("new")
    real_replace, calls = os.replace, []

    def killed_after_moving_the_old_run_aside(src, dst):
        calls.append((src, dst))
        if len(calls) == 3:  # metrics.json.tmp -> metrics.json, old run aside, (kill) new run in
            raise KeyboardInterrupt
        real_replace(src, dst)
    monkeypatch.setattr(rundir.os, "replace", killed_after_moving_the_old_run_aside)
    with pytest.raises(KeyboardInterrupt):
        rundir.finalize(partial, out, {"new": True})
    monkeypatch.setattr(rundir.os, "replace", real_replace)
    complete = [d for d in tmp_path.iterdir() if (d / "metrics.json").is_file()]
    assert complete, "a kill between the renames left no complete run"
    rundir.recover(out)  # the next run at that name puts the old run back
    assert (out / "metrics.json").read_text() == "old" and not (tmp_path / ".r.old").exists()
    partial = rundir.prepare(out, overwrite=True)
    (partial / "trajectories.csv").write_text("new")
    rundir.finalize(partial, out, {"new": True})
    assert json.loads((out / "metrics.json").read_text()) == {"new": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


@pytest.mark.sumo
def test_normalised_hv_mix_is_said_and_recorded(capsys, tmp_path, xxjh_net):  # item 5
    out = tmp_path / "r"
    rc = main(["--method", "sumo", "--net", str(xxjh_net), "--rop", "0.5", "--hv-mix", "normal=2,aggressive=2",
               "--duration", "2", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert [ln for ln in err.splitlines() if "normalised" in ln] == [
        "ncl_sumo: note: --hv-mix shares sum to 4, not 1; normalised to normal=0.5,aggressive=0.5"]
    m = json.loads((out / "metrics.json").read_text())
    assert m["hv_mix"] == {"normal": 0.5, "aggressive": 0.5} and m["hv_mix_given"] == {"normal": 2.0, "aggressive": 2.0}


def _wait_for(pred, timeout_s: float = 120.0, step_s: float = 0.2):
    import time
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step_s)
    return False


@pytest.mark.sumo
def test_sigterm_is_like_ctrl_c(tmp_path):  # item 8
    import signal
    out = tmp_path / "r"
    p = subprocess.Popen([sys.executable, "-m", "ncl_sumo", "--method", "sumo", "--duration", "3000", "--quiet",
                          "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert _wait_for(lambda: (tmp_path / ".r.partial" / "routes.rou.xml").exists()), "the run never started"
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert [ln for ln in err.splitlines() if ln.strip()] == ["ncl_sumo: terminated; unfinished runs were removed"]
    assert list(tmp_path.iterdir()) == []


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status


@pytest.mark.sumo
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads /proc")
def test_killing_an_experiment_stops_its_workers(tmp_path):  # item 8
    import signal
    out = tmp_path / "e"
    p = subprocess.Popen([sys.executable, "-m", "ncl_sumo", "experiment", "case1", "--methods", "sumo", "--seeds", "1",
                          "--duration", "3000", "--workers", "1", "--quiet", "--out", str(out)], cwd=ROOT,
                         stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    workers: list[int] = []

    def started() -> bool:
        # the run processes: spawned children of the sweep, or forked children of its fork server
        kids = _children(p.pid) if _alive(p.pid) else []
        workers[:] = [c for c in kids + [g for k in kids for g in _children(k)]
                      if b"multiprocessing" in Path(f"/proc/{c}/cmdline").read_bytes()]
        return bool(workers) and any((out / "runs").glob(".*.partial/routes.rou.xml"))
    assert _wait_for(started), "no worker started"
    p.send_signal(signal.SIGKILL)  # the parent dies without stopping anything
    p.wait(timeout=60)
    assert _wait_for(lambda: not any(_alive(w) for w in workers)), "an orphaned worker runs on"
    with p.stderr:
        err = p.stderr.read()
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert not list((out / "runs").glob(".*.partial")), "the worker left its partial run"


def _run_files(d, traj_rows, scenario):
    cols = "time_s,veh_id,vtype,stream,x_m,y_m,s_m,speed_mps,heading_rad"
    (d / "trajectories.csv").write_text(cols + "\n" + "\n".join(traj_rows) + "\n")
    (d / "vehicles.csv").write_text("veh_id,stream,s_offset_m,length_m,path_length_m,depart_s,arrived_s\n"
                                    "v0,S,0,4.5,90,0,\n")
    (d / "scenario.json").write_text(json.dumps(scenario))


def test_metrics_on_a_trajectory_table_with_nan(capsys, tmp_path):  # item 4
    ok = {"junctions": [{"conflicts": [], "streams": [{"stream_id": "S", "junction_in_s_m": 40, "junction_out_s_m": 50}]}]}
    _run_files(tmp_path, ["0.0,v0,cav,S,0,0,0,4,0", "0.1,v0,cav,S,nan,0,0.4,4,0"], ok)
    in_process_error(capsys, ["metrics", str(tmp_path)], "x_m")


def test_metrics_on_a_scenario_file_missing_keys(capsys, tmp_path):  # item 4
    _run_files(tmp_path, ["0.0,v0,cav,S,0,0,0,4,0"], {"junctions": [{"streams": []}]})
    in_process_error(capsys, ["metrics", str(tmp_path)], "scenario.json")

"""Experiment sweeps with real SUMO: end to end through the CLI, a killed and resumed sweep, the Dask path.

The paper's methods are stood in for by the path follower and SUMO's own driving
(``--methods ncl=follower,...``), so these tests exercise the machinery, not the models. Local
sweeps spawn a process per run (~2 s each on 2 cores), so they use the smallest cases; the
Dask workers are long-lived and take the bigger one.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from ncl_sumo.cli import main as cli_main
from ncl_sumo.experiments import results

ROOT = Path(__file__).resolve().parent.parent
QUICK = ["--seeds", "2", "--duration", "40", "--quiet"]
N_CASE3A = 3 * 1 * 2  # HV compositions × roles × seeds
PNG = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.sumo


def comparable(t: pd.DataFrame) -> pd.DataFrame:
    """The table without wall-clock columns (they differ between two runs of the same simulation)."""
    return t.drop(columns=[c for c in results.TIMING_COLUMNS if c in t.columns]).reset_index(drop=True)


@pytest.fixture(scope="module")
def case3a_sweep(tmp_path_factory, xxjh_net):
    out = tmp_path_factory.mktemp("exp") / "case3a"
    rc = cli_main(["experiment", "case3a", *QUICK, "--methods", "ncl=follower", "--workers", "2",
                   "--net", str(xxjh_net), "--out", str(out)])
    return rc, out


def test_quick_sweep_end_to_end(case3a_sweep):
    rc, out = case3a_sweep
    assert rc == 0
    t = results.load(out / "results.csv")
    assert len(t) == N_CASE3A
    assert t[["point", "seed"]].drop_duplicates().shape[0] == N_CASE3A
    assert set(t["method"]) == {"follower"} and set(t["role"]) == {"ncl"}
    assert list(t["point"].unique()) == ["all-normal", "half-aggressive", "half-conservative"]
    assert set(t["hv_mix"]) == {"normal=1", "aggressive=0.5,normal=0.5", "conservative=0.5,normal=0.5"}
    assert (t["rop"] == 0.6).all() and (t["duration_s"] == 40.0).all()
    for col in ("avg_travel_speed_mps", "total_delay_s", "pet_serious", "pet_n", "min_pet_s", "collisions", "wall_time_s"):
        assert col in t.columns
    # every row is its run's metrics.json
    for r in t.itertuples(index=False):
        m = json.loads((out / r.run_dir / "metrics.json").read_text())
        assert (m["method"], m["seed"], m["rop"]) == (r.method, r.seed, r.rop)
        assert m["hv_mix"] == {k: float(v) for k, v in (p.split("=") for p in r.hv_mix.split(","))}
        assert m["vehicles_departed"] == r.vehicles_departed and m["total_delay_s"] == pytest.approx(r.total_delay_s)
        assert len(m["pet_s"]) == r.pet_n
    assert t["vehicles_arrived"].sum() > 0
    png = out / "figures" / "case3a.png"
    assert png.read_bytes()[:8] == PNG and png.stat().st_size > 10_000
    text = (out / "REPORT.md").read_text()
    rows = [ln for ln in text.splitlines() if re.match(r"\| F\d+ \|", ln)]
    assert [ln.split("|")[1].strip() for ln in rows] == ["F11", "F12", "F13", "F14"]
    assert all("**holds**" in ln or "**does not hold**" in ln for ln in rows)  # measured, with substitutes
    assert "NCL was run by `follower`" in text and "](figures/case3a.png)" in text
    # --report-only redraws from the finished runs without simulating
    png.unlink()
    assert cli_main(["experiment", "case3a", *QUICK, "--methods", "ncl=follower", "--report-only", "--out", str(out),
                     "--net", str(ROOT / "networks" / "xxjh.net.xml")]) == 0
    assert png.is_file() and rows == [ln for ln in (out / "REPORT.md").read_text().splitlines() if re.match(r"\| F\d+ \|", ln)]


def test_killed_sweep_resumes_to_the_same_table(case3a_sweep, tmp_path, xxjh_net, capsys):
    _, reference = case3a_sweep
    out = tmp_path / "case3a"
    args = ["experiment", "case3a", *QUICK, "--methods", "ncl=follower", "--net", str(xxjh_net), "--out", str(out)]
    with open(tmp_path / "stderr.txt", "w") as err:
        # a process started from a background shell inherits SIGINT ignored, and Python then keeps
        # ignoring it: restore the default so that the signal below is a real Ctrl-C wherever CI runs
        proc = subprocess.Popen([sys.executable, "-m", "ncl_sumo", *args, "--workers", "1"], cwd=tmp_path,
                                start_new_session=True, stdout=subprocess.DEVNULL, stderr=err,
                                env={**os.environ, "PYTHONPATH": str(ROOT)},
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        table = out / "results.csv"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if table.is_file() and len(results.load(table)) >= 2:
                break
            time.sleep(0.1)
        assert proc.poll() is None, (tmp_path / "stderr.txt").read_text()
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the sweep and its worker
        proc.wait(timeout=60)
    assert proc.returncode != 0
    kept = results.load(table)
    assert 2 <= len(kept) < N_CASE3A
    assert all((out / d / "metrics.json").is_file() for d in kept["run_dir"])
    assert not list((out / "runs").glob(".*.partial"))  # the interrupted run left nothing behind

    assert cli_main([*args, "--workers", "2"]) == 0
    assert f"{N_CASE3A - len(kept)} run(s) done, {len(kept)} already finished" in capsys.readouterr().err
    pd.testing.assert_frame_equal(comparable(results.load(table)), comparable(results.load(reference / "results.csv")))


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_dask_cluster_runs_case2(dask_cluster, tmp_path, xxjh_net):
    out = tmp_path / "case2"
    rc = cli_main(["experiment", "case2", *QUICK, "--methods", "ncl=sumo,batch=follower", "--scheduler", dask_cluster,
                   "--net", str(xxjh_net), "--out", str(out)])
    assert rc == 0
    t = results.load(out / "results.csv")
    assert len(t) == 3 * 2 * 2 and sorted(t["rop"].unique()) == [0.2, 0.6, 1.0]
    assert set(zip(t["role"], t["method"])) == {("ncl", "sumo"), ("batch", "follower")}
    for name in ("case2_speed_delay", "case2_pet_box", "case2_conflict_classes"):
        assert (out / "figures" / f"{name}.png").read_bytes()[:8] == PNG
    text = (out / "REPORT.md").read_text()
    assert [ln.split("|")[1].strip() for ln in text.splitlines() if re.match(r"\| F\d+ \|", ln)] == ["F7", "F8", "F9", "F10"]


def test_dask_cluster_runs_the_interaction_case(dask_cluster, tmp_path, xxjh_net):
    out = tmp_path / "interaction8"
    rc = cli_main(["experiment", "interaction8", *QUICK, "--methods", "ncl=follower,batch=sumo",
                   "--scheduler", dask_cluster, "--net", str(xxjh_net), "--out", str(out)])
    assert rc == 0
    t = results.load(out / "results.csv")
    assert len(t) == 6 and set(t["role"]) == {"batch", "ncl", "optimal"}  # optimal runs itself
    for d in t["run_dir"]:
        veh = pd.read_csv(out / d / "vehicles.csv").drop_duplicates("veh_id").sort_values("depart_s")
        assert len(veh) == 8 and veh["veh_id"].iloc[0] == "v0000"
        lone = veh["stream"].iloc[0]
        assert (veh["stream"] == lone).sum() == 1  # alone in its stream and first to depart
    assert (out / "figures" / "interaction8.png").read_bytes()[:8] == PNG
    row = next(ln for ln in (out / "REPORT.md").read_text().splitlines() if ln.startswith("| F6 |"))
    assert "NCL/Batch total delay" in row and ("**holds**" in row or "**does not hold**" in row)

"""Speed benchmark: co-simulation wall time against SUMO alone, and decision time per frame.

    python tools/bench.py                     # default scenario, 300 and 500 veh/h, every method present
    python tools/bench.py --volumes 300 --methods follower --seeds 0

For each (method, volume, seed) it runs the full co-simulation (``ncl_sumo.run.run``), then runs
plain ``sumo -c run.sumocfg`` on the same run directory — SUMO driving the same demand itself, no
Python in the loop — and reports both wall times and their ratio, plus the controllers'
decision time per frame (p50, p99 over all frames with vehicles), as wall time (the run's own
``decision_ms``) and as the thread's CPU time. Timings on a shared 2-core machine are noisy:
compare the ratios, which come from the same run, and the CPU times, which do not count the
time spent waiting for a core.

It also prints, per method, how the decision's CPU time per frame grows with the number of
vehicles in the frame (pooled over volumes and seeds).

For ``optimal`` it also prints how the solve time grows with the number of vehicles in the
programme (the uncommitted CAVs in the control zone): solves, p50 and p99 of the wall time per
solve (compile + HiGHS), the share stopped by the time limit and their median gap, per bucket.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sumolib

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ncl_sumo.run as run_module  # noqa: E402
import ncl_sumo.simulation as sim_module  # noqa: E402
from ncl_sumo.config import Method, RunConfig, parse_hv_mix  # noqa: E402
from ncl_sumo.run import run  # noqa: E402

_built: list = []  # the CAV controllers of the runs, for their solve logs


def _keep_controllers(build):
    def wrapped(*a, **k):
        ctrl = build(*a, **k)
        _built.append(ctrl[0])
        return ctrl
    return wrapped


run_module.build_controllers = _keep_controllers(run_module.build_controllers)

# The decision's CPU time per frame beside its wall time (the run's decision_ms): on a shared
# machine the wall time also counts the time the process waits for a core, the CPU time hardly.
_cpu_ms: list[float] = []
_frame_n: list[int] = []  # vehicles in the frame of each _cpu_ms entry


def _cpu_timed(decide):
    def wrapped(self, world):
        tic = time.thread_time()
        cmd = decide(self, world)
        if world.n:  # the frames the run's decision_ms counts
            _cpu_ms.append((time.thread_time() - tic) * 1e3)
            _frame_n.append(world.n)
        return cmd
    return wrapped


sim_module.Simulation.decide = _cpu_timed(sim_module.Simulation.decide)


def solve_table(logs: list[tuple[float, float, int, float, float]]) -> list[str]:
    """Solve time per bucket of vehicles in the programme, from OptimalController.solve_log rows
    (time, vehicles, binaries, ms, gap), pooled over runs."""
    a = np.array(logs, dtype=float).reshape(-1, 5)
    lines = ["| vehicles in the programme | solves | binaries (median) | solve p50 [ms] | solve p99 [ms] | "
             "stopped by the time limit | their median gap |", "|---|---|---|---|---|---|---|"]
    for lo, hi in BUCKETS:
        b = a[(a[:, 1] >= lo) & (a[:, 1] <= hi)]
        if not b.size:
            continue
        cut = b[b[:, 4] > 0]
        lines.append(f"| {lo}–{hi if hi < 10_000 else ''} | {len(b)} | {np.median(b[:, 2]):.0f} | "
                     f"{np.percentile(b[:, 3], 50):.1f} | {np.percentile(b[:, 3], 99):.1f} | {len(cut) / len(b):.0%} | "
                     f"{f'{np.median(cut[:, 4]):.0%}' if cut.size else '—'} |")
    return lines


def growth_table(by_method: dict[str, list[tuple[int, float]]]) -> list[str]:
    """Decision CPU time per frame by vehicles in the frame, per method: frames, p50, p99."""
    lines = ["| method | vehicles in the frame | frames | decision CPU p50 [ms] | decision CPU p99 [ms] |",
             "|---|---|---|---|---|"]
    for method, rows in by_method.items():
        a = np.array(rows, dtype=float).reshape(-1, 2)
        for lo, hi in BUCKETS:
            b = a[(a[:, 0] >= lo) & (a[:, 0] <= hi), 1]
            if b.size:
                lines.append(f"| {method} | {lo}–{hi if hi < 10_000 else ''} | {b.size} | "
                             f"{np.percentile(b, 50):.2f} | {np.percentile(b, 99):.2f} |")
    return lines


# HV game, NCL/CL, FCFS and Batch appear here as their controllers land.
CANDIDATES = ["follower", "hv", "ncl", "cl", "fcfs", "batch", "optimal"]
BUCKETS = ((1, 4), (5, 8), (9, 12), (13, 16), (17, 24), (25, 10_000))  # vehicles per solve, and per frame (growth_table)


def available(name: str) -> bool:
    mods = {"follower": "ncl_sumo.controllers.follower", "hv": "ncl_sumo.controllers.hv", "ncl": "ncl_sumo.controllers.ncl",
            "cl": "ncl_sumo.controllers.ncl", "fcfs": "ncl_sumo.controllers.fcfs", "batch": "ncl_sumo.controllers.batch",
            "optimal": "ncl_sumo.controllers.optimal"}
    try:
        __import__(mods[name])
        return True
    except ImportError:
        return False


def sumo_alone_s(run_dir: Path) -> float:
    t = time.perf_counter()
    subprocess.run([sumolib.checkBinary("sumo"), "-c", str(run_dir / "run.sumocfg"), "--no-warnings", "true",
                    "--fcd-output", "fcd_sumo_alone.xml", "--tripinfo-output", "tripinfo_sumo_alone.xml",
                    "--device.ssm.file", "ssm_sumo_alone.xml", "--collision-output", "collisions_sumo_alone.xml"],
                   check=True, capture_output=True, cwd=run_dir)
    return time.perf_counter() - t


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from importlib.metadata import version
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, eclipse-sumo {version('eclipse-sumo')}"


def load() -> str:
    """The 1, 5 and 15 min load averages (timings on a shared machine are only comparable at
    similar loads), or "n/a" where the platform has none."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--volumes", type=float, nargs="+", default=[300.0, 500.0])
    ap.add_argument("--methods", nargs="+", default=[m for m in CANDIDATES if available(m)])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--net", type=Path, default=ROOT / "networks" / "xxjh.net.xml")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    print(f"load average at the start: {load()}")
    print(f"scenario: {args.net.name}, {args.duration:g} s, seeds {args.seeds}\n")
    print("| method | veh/h/lane | vehicles | co-sim wall [s] | SUMO alone [s] | ratio | decision p50 [ms] | decision p99 [ms] "
          "| decision CPU p50 [ms] | decision CPU p99 [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    solves: dict[float, list] = {}
    growth: dict[str, list[tuple[int, float]]] = {}
    for method in args.methods:
        for vol in args.volumes:
            walls, alone, p50, p99, nveh, cpu50, cpu99 = [], [], [], [], [], [], []
            for seed in args.seeds:
                with tempfile.TemporaryDirectory() as tmp:
                    # "hv" times the human-driver game alone: every vehicle an HV (rop 0); the CAV
                    # method then only chooses the HV controller, it drives nobody.
                    if method == "hv":
                        m = next((Method(x) for x in ("ncl", "fcfs", "batch") if available(x)), None)
                    else:
                        m = Method(method)
                    if m is None:
                        continue
                    cfg = RunConfig(args.net, Path(tmp) / "run", m, rop=0.0 if method == "hv" else 1.0,
                                    volume_veh_h=vol, duration_s=args.duration, seed=seed, hv_mix=parse_hv_mix("normal=1"))
                    _cpu_ms.clear()
                    _frame_n.clear()
                    run_dir, metrics = run(cfg)
                    growth.setdefault(method, []).extend(zip(_frame_n, _cpu_ms))
                    cpu50.append(float(np.percentile(_cpu_ms, 50)) if _cpu_ms else 0.0)
                    cpu99.append(float(np.percentile(_cpu_ms, 99)) if _cpu_ms else 0.0)
                    if method == "optimal":
                        solves.setdefault(vol, []).extend(getattr(_built[-1], "solve_log", []))
                    walls.append(metrics["loop_wall_time_s"])
                    alone.append(sumo_alone_s(run_dir))
                    p50.append(metrics["decision_ms_p50"] or 0.0)
                    p99.append(metrics["decision_ms_p99"] or 0.0)
                    nveh.append(metrics["vehicles_departed"])
            if not walls:
                continue
            w, a = float(np.mean(walls)), float(np.mean(alone))
            print(f"| {method} | {vol:g} | {np.mean(nveh):.0f} | {w:.2f} | {a:.2f} | {w / a:.1f} | "
                  f"{np.mean(p50):.2f} | {np.max(p99):.2f} | {np.mean(cpu50):.2f} | {np.max(cpu99):.2f} |", flush=True)
    print(f"\nload average at the end: {load()}", flush=True)
    print("\nDecision CPU time per frame by vehicles in the frame (every volume and seed above)\n")
    print("\n".join(growth_table(growth)), flush=True)
    for vol, logs in solves.items():
        print(f"\noptimal, {vol:g} veh/h/lane, seeds {args.seeds}: solve time by vehicles in the programme\n")
        print("\n".join(solve_table(logs)), flush=True)


if __name__ == "__main__":
    main()

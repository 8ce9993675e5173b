"""The CAV methods on every bundled net: net × method × ROP × seed, one process per run, resumable.

    python tools/net_sweep.py --workers 2                       # every bundled net × 4 methods × 2 ROPs × 5 seeds, 120 s
    python tools/net_sweep.py --nets skewed corridor --methods ncl batch --seeds 0 1 --duration 60
    python tools/net_sweep.py --methods ncl cl --set ncl.hv_claim_s=inf --set cl.hv_claim_s=inf --runs runs/claim_off

Each run is ``ncl_sumo.run.run`` at ``--volume`` veh/h per incoming lane (normal HVs at ROP < 1)
into ``--runs/<net>/<method>_rop<R>_v<Q>_d<T>_s<seed>``, in its own spawned process
(:class:`ncl_sumo.experiments.pool.ProcessPerCall`); a run whose ``metrics.json`` exists is not
run again, so a killed sweep resumes. When every run is done (or failed) it writes
``--out/README.md`` (one row per net × method × ROP: mean speed, mean total delay, deadlocks,
gridlocks, the largest number of fallbacks in one run, collisions, the smallest PET and the
smallest CAV–CAV PET) and ``--out/results.csv`` (one row per run). Deadlocks and gridlocks are the
runs' ``metrics.json`` counts (:func:`ncl_sumo.metrics.safety.deadlocks`); CAV–CAV PETs come from
``tools/safety_table.py`` (the project's PET code on each run's trajectories).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from build_networks import NETS  # noqa: E402
from safety_table import cav_cav_pets, cav_ids  # noqa: E402

from ncl_sumo.cli_args import add_set_option  # noqa: E402
from ncl_sumo.errors import UserError  # noqa: E402

METHODS = ("ncl", "cl", "fcfs", "batch")
ROPS = (1.0, 0.6)
NETWORKS = ROOT / "networks"


@dataclass(frozen=True)
class Job:
    net: Path
    method: str
    rop: float
    seed: int
    duration_s: float
    volume_veh_h: float
    run_dir: Path
    settings: tuple[str, ...] = ()  # --set KEY=VALUE, as for a run (give each setting its own --runs)

    @property
    def point(self) -> tuple[str, str, float]:
        return (self.net.stem.removesuffix(".net"), self.method, self.rop)


def run_job(job: Job) -> dict:
    """Worker (a fresh process): one simulation; returns its metrics."""
    from ncl_sumo.config import Method, RunConfig
    from ncl_sumo.run import run
    from ncl_sumo.settings import parse_settings

    cfg = RunConfig(job.net, job.run_dir, Method(job.method), rop=job.rop, volume_veh_h=job.volume_veh_h,
                    duration_s=job.duration_s, seed=job.seed, settings=parse_settings(list(job.settings)))
    metrics = run(cfg)[1]
    run_cav_cav_pets(job)  # here, in parallel, rather than in the parent when it writes the table
    return metrics


CAV_CAV_FILE = "cav_cav_pets.json"


def run_cav_cav_pets(job: Job) -> list[float]:
    """The run's CAV–CAV PETs (``tools/safety_table.py``), kept in the run directory once computed:
    each needs the net's conflict areas, which take a second or two to derive."""
    f = job.run_dir / CAV_CAV_FILE
    if f.is_file():
        try:
            return [float(x) for x in json.loads(f.read_text())]
        except ValueError:
            pass
    cavs = cav_ids(job.run_dir) if job.rop > 0 else set()
    pets = cav_cav_pets(job.run_dir, cavs) if cavs else []
    _write_atomic(f, json.dumps(pets) + "\n")
    return pets


def bundled_nets() -> list[Path]:
    """The nets of tools/build_networks.py first, then any other ``networks/*.net.xml``."""
    known = [NETWORKS / f"{n}.net.xml" for n in NETS if (NETWORKS / f"{n}.net.xml").is_file()]
    return known + sorted(p for p in NETWORKS.glob("*.net.xml") if p not in known)


def resolve_net(text: str) -> Path:
    """A bundled net's name (``skewed``) or a path to a .net.xml."""
    for p in (NETWORKS / f"{text}.net.xml", Path(text)):
        if p.is_file():
            return p.resolve()
    raise UserError(f"--nets: no net {text!r}; give a bundled name ({', '.join(p.name.split('.')[0] for p in bundled_nets())}) "
                    "or a .net.xml path")


def jobs(nets: list[Path], methods: list[str], rops: list[float], seeds: list[int], duration_s: float,
         volume_veh_h: float, runs_dir: Path, settings: tuple[str, ...] = ()) -> list[Job]:
    out = []
    for net in nets:
        name = net.name.split(".")[0]
        for method in methods:
            for rop in rops:
                for seed in seeds:
                    d = runs_dir / name / f"{method}_rop{rop:g}_v{volume_veh_h:g}_d{duration_s:g}_s{seed}"
                    out.append(Job(net, method, rop, seed, duration_s, volume_veh_h, d, settings))
    return out


def finished(job: Job) -> dict | None:
    f = job.run_dir / "metrics.json"
    if not f.is_file():
        return None
    try:
        return json.loads(f.read_text())
    except ValueError:
        return None


def run_all(todo: list[Job], workers: int) -> list[tuple[Job, str]]:
    """Run ``todo`` ``workers`` at a time; returns the failed jobs with a one-line reason."""
    from ncl_sumo.experiments.pool import ProcessPerCall

    failed: list[tuple[Job, str]] = []
    if not todo:
        return failed
    executor = ProcessPerCall(workers)
    clean = False
    try:
        futures = {executor.submit(run_job, j): j for j in todo}
        for k, fut in enumerate(cf.as_completed(futures), 1):
            job = futures[fut]
            rel = _shown(job.run_dir)
            try:
                m = fut.result()
            except Exception as exc:  # one crashed run must not stop the others
                msg = (str(exc).splitlines() or [""])[0]
                failed.append((job, f"{type(exc).__name__}: {msg}"))
                print(f"[{k}/{len(todo)}] {rel} FAILED {type(exc).__name__}: {msg}", file=sys.stderr)
            else:
                print(f"[{k}/{len(todo)}] {rel}: {_f(m.get('avg_travel_speed_mps'))} m/s, "
                      f"{m['deadlocks']} deadlocks, {m['collisions']} collisions", file=sys.stderr)
        clean = True
    finally:
        executor.shutdown(wait=True, cancel_futures=not clean)
    return failed


def run_row(job: Job, m: dict) -> dict:
    """The CSV row of one finished run."""
    cc = run_cav_cav_pets(job)
    name, method, rop = job.point
    return {"net": name, "method": method, "rop": rop, "seed": job.seed, "duration_s": job.duration_s,
            "volume_veh_h": job.volume_veh_h, "vehicles_departed": m["vehicles_departed"],
            "vehicles_arrived": m["vehicles_arrived"], "avg_travel_speed_mps": m["avg_travel_speed_mps"],
            "total_delay_s": m["total_delay_s"], "deadlocks": m["deadlocks"], "gridlocks": m.get("gridlocks", 0),
            "fallbacks": m["fallbacks"], "collisions": m["collisions"], "sumo_collisions": m["sumo_collisions"],
            "min_pet_s": m["min_pet_s"], "min_cav_cav_pet_s": min(cc) if cc else None, "cav_cav_pets": len(cc),
            "run_dir": _shown(job.run_dir)}


def _shown(path: Path) -> str:
    """``path`` relative to the repository if it is inside it, else absolute."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def _f(x, fmt: str = ".2f") -> str:
    return "-" if x is None else format(x, fmt)


def markdown(rows: list[dict], jobs_by_point: dict[tuple, int], failed: list[tuple[Job, str]], args_text: str,
             out_dir: Path) -> str:
    nets_doc = os.path.relpath(NETWORKS / "README.md", Path(out_dir).resolve())
    out = ["# The CAV methods on every bundled net", "",
           f"`python tools/net_sweep.py {args_text}` (each run: `ncl_sumo.run.run`, normal HVs at ROP < 1; "
           f"nets: [`networks/README.md`]({nets_doc})). Per net × method × ROP over its seeds: "
           "mean of the runs' average travel speed and total delay, deadlocks and gridlocks summed, the largest "
           "number of fallbacks in one run, collisions summed (ours / SUMO's), the smallest PET and the smallest "
           "PET between two CAVs. One row per run: `results.csv`.", "",
           "| net | method | ROP | runs | speed [m/s] | total delay [s] | deadlocks | gridlocks | fallbacks/run (max) | "
           "collisions (ours / SUMO) | min PET [s] | min CAV–CAV PET [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    points: dict[tuple, list[dict]] = {}
    for r in rows:
        points.setdefault((r["net"], r["method"], r["rop"]), []).append(r)
    for key, n_jobs in jobs_by_point.items():
        rs = points.get(key, [])
        net, method, rop = key
        if not rs:
            out.append(f"| {net} | {method} | {rop:g} | 0 of {n_jobs} | - | - | - | - | - | - | - | - |")
            continue
        speeds = [r["avg_travel_speed_mps"] for r in rs if r["avg_travel_speed_mps"] is not None]
        pets = [r["min_pet_s"] for r in rs if r["min_pet_s"] is not None]
        cc = [r["min_cav_cav_pet_s"] for r in rs if r["min_cav_cav_pet_s"] is not None]
        out.append(f"| {net} | {method} | {rop:g} | {len(rs)}{'' if len(rs) == n_jobs else f' of {n_jobs}'} | "
                   f"{_f(sum(speeds) / len(speeds) if speeds else None)} | "
                   f"{_f(sum(r['total_delay_s'] for r in rs) / len(rs), '.1f')} | {sum(r['deadlocks'] for r in rs)} | "
                   f"{sum(r['gridlocks'] for r in rs)} | {max(r['fallbacks'] for r in rs)} | "
                   f"{sum(r['collisions'] for r in rs)} / {sum(r['sumo_collisions'] for r in rs)} | "
                   f"{_f(min(pets) if pets else None)} | {_f(min(cc) if cc else None)} |")
    if failed:
        out += ["", "Failed runs:", ""] + [f"- `{_shown(j.run_dir)}`: {msg}" for j, msg in failed]
    return "\n".join(out) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nets", nargs="+", default=None, help="bundled net names or .net.xml paths (default: all bundled)")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--rops", nargs="+", type=float, default=list(ROPS), help="shares of CAVs (default: 1 0.6)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--duration", type=float, default=120.0, help="simulated seconds per run")
    ap.add_argument("--volume", type=float, default=300.0, help="veh/h per incoming lane")
    ap.add_argument("--workers", type=int, default=1, help="runs at a time (one process each)")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "net_sweep", help="where the run directories go")
    add_set_option(ap)  # for every run; give such a sweep its own --runs (finished runs are not re-run)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "nets", help="where README.md and results.csv go")
    args = ap.parse_args(argv)
    try:
        if args.workers < 1:
            raise UserError(f"--workers must be >= 1, got {args.workers}")
        if args.duration <= 0 or args.volume < 0 or any(not 0 <= r <= 1 for r in args.rops) or any(s < 0 for s in args.seeds):
            raise UserError("--duration must be > 0, --volume >= 0, --rops in [0, 1] and --seeds >= 0")
        from ncl_sumo.settings import parse_settings
        parse_settings(args.settings)  # a bad key or value: one line here, not one per run
        nets = [resolve_net(n) for n in args.nets] if args.nets else bundled_nets()
        todo_all = jobs(nets, args.methods, args.rops, args.seeds, args.duration, args.volume, args.runs.resolve(),
                        tuple(args.settings))
        done = {j: m for j in todo_all if (m := finished(j)) is not None}
        todo = [j for j in todo_all if j not in done]
        print(f"{len(todo_all)} runs: {len(done)} already finished, {len(todo)} to do", file=sys.stderr)
        failed = run_all(todo, args.workers)
        rows = [run_row(j, m) for j in todo_all if (m := done.get(j) or finished(j)) is not None]
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    import pandas as pd

    jobs_by_point: dict[tuple, int] = {}
    for j in todo_all:
        jobs_by_point[j.point] = jobs_by_point.get(j.point, 0) + 1
    args_text = " ".join([f"--nets {' '.join(p.name.split('.')[0] for p in nets)}", f"--methods {' '.join(args.methods)}",
                          f"--rops {' '.join(f'{r:g}' for r in args.rops)}", f"--seeds {' '.join(map(str, args.seeds))}",
                          f"--duration {args.duration:g}", f"--volume {args.volume:g}"]
                         + [f"--set {x}" for x in args.settings])
    _write_atomic(args.out / "README.md", markdown(rows, jobs_by_point, failed, args_text, args.out))
    _write_atomic(args.out / "results.csv", pd.DataFrame(rows).to_csv(index=False))
    print(f"wrote {args.out / 'README.md'} and results.csv ({len(rows)} runs, {len(failed)} failed)", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

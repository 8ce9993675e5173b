"""``python -m ncl_sumo experiment NAME [options]``: the paper's evaluation (SPEC §8, paper §V).

Names:
    case1         100 % CAV; FCFS, Batch, CL, NCL, optimal; lane volume 100..500 veh/h (Fig. 6; F1-F5)
    interaction8  eight vehicles, one alone in its stream and first to arrive; Batch vs NCL, optimal (Fig. 7; F6)
    interaction8h the same eight as HVs (V1 aggressive, the others normal/conservative) vs the normal HVs
                  replaced by CAVs; NCL (Fig. 14; F18)
    case2         300 veh/h; NCL, Batch; ROP 1.0, 0.6, 0.2 with normal HVs (Figs. 8-10; F7-F10)
    case3a        ROP 0.6; HVs all normal / half aggressive / half conservative; NCL (Fig. 11; F11-F14)
    case3b        XXJH mix 13/41/46 % all HV vs the normal HVs replaced by CAVs; NCL (Figs. 12-13; F15-F17)
    all           every case above, in one sweep

Options:
    --seeds N          seeds 0..N-1 per point (default 10; --quick: 2)
    --duration S       simulated seconds per run (default 120; --quick: 40)
    --quick            few seeds, short runs: the preset CI runs end to end
    --workers K        parallel worker processes (default: number of cores)
    --scheduler ADDR   run on a Dask cluster (e.g. tcp://host:8786) instead of local processes;
                       needs the 'dask' extra and a filesystem shared with the workers
    --methods LIST     'sumo,follower' replaces each case's methods; 'ncl=follower,batch=sumo' lets
                       another method play a role (smoke tests; the report marks substitutes)
    --out DIR          case directory (default experiments/NAME, --quick: experiments/quick/NAME);
                       for 'all' the parent of the case directories (default experiments[/quick])
    --net FILE         SUMO net (default networks/xxjh.net.xml; interaction8, interaction8h need that net)
    --drivers FILE     driver-types JSON from 'calibrate' (default: paper Tables 1 and 3)
    --set KEY=VALUE    a controller setting for every run (repeatable; 'python -m ncl_sumo settings')
    --dry-run          check everything (net, drivers, settings, methods, --out), run nothing
    --report-only      no simulation: redraw figures and REPORT.md from the finished runs

A case directory holds ``experiment.json`` (the sweep's ``--set`` settings and their
fingerprint), ``results.csv`` (one row per run: parameters and every scalar metric),
``runs/<point>__<method>__s<seed>/`` (one run directory each), ``figures/*.png`` and
``REPORT.md`` (findings with 95 % CIs and verdicts, and the settings). Rerunning the same command
resumes: runs already finished are kept, the rest are run. A directory made with other settings
is refused (choose a new ``--out``). Everything is checked before the first run starts. Exit
code 0, 1 if some run failed, 2 on bad input.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from functools import partial
from pathlib import Path as FsPath

import pandas as pd

from ncl_sumo.cli_args import OneLineParser, _int, _path, add_set_option, default_net
from ncl_sumo.config import MAX_DURATION_S, STEP_S, DriverPopulation, Method
from ncl_sumo.errors import UserError
from ncl_sumo.experiments import figures, findings, report, results, sweep
from ncl_sumo.experiments.cases import (
    CASE_ORDER,
    CASES,
    DEFAULT_DURATION_S,
    MAX_SEEDS,
    QUICK_DURATION_S,
    QUICK_SEEDS,
    RunSpec,
    SweepPlan,
    parse_methods,
)
from ncl_sumo.settings import Settings, describe, parse_settings

DEFAULT_SEEDS = 10
EXPERIMENT_FILE = "experiment.json"
MAX_WORKERS = 256


def _duration(name: str):
    def conv(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a number, got {text!r}") from None
        if not STEP_S <= value <= MAX_DURATION_S:  # also rejects nan and inf
            raise argparse.ArgumentTypeError(f"{name} must be in [{STEP_S:g}, {MAX_DURATION_S:g}] s, got {text!r}")
        return value
    return conv


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m ncl_sumo experiment", description="Run the paper's experiments (SPEC §8): "
                      "sweeps over seeds, a results table, figures and REPORT.md. Names: " + ", ".join(CASE_ORDER) + ", all.")
    p.add_argument("name", choices=[*CASE_ORDER, "all"], help="which experiment")
    p.add_argument("--seeds", type=_int("--seeds", 1, MAX_SEEDS), default=None,
                   help=f"seeds per point, in [1, {MAX_SEEDS}] (default {DEFAULT_SEEDS}, --quick {QUICK_SEEDS})")
    p.add_argument("--duration", type=_duration("--duration"), default=None,
                   help=f"seconds per run, in [{STEP_S:g}, {MAX_DURATION_S:g}] (default {DEFAULT_DURATION_S:g}, "
                        f"--quick {QUICK_DURATION_S:g})")
    p.add_argument("--quick", action="store_true", help="few seeds, short runs (the CI preset)")
    p.add_argument("--workers", type=_int("--workers", 1, MAX_WORKERS), default=None,
                   help=f"local worker processes, in [1, {MAX_WORKERS}] (default: cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address; runs go to that cluster")
    p.add_argument("--methods", default=None, help="'sumo,follower' (replace) or 'ncl=follower,batch=sumo' (substitute)")
    p.add_argument("--out", type=_path("--out"), default=None, help="output directory (see module docs)")
    p.add_argument("--net", type=_path("--net"), default=None, help="SUMO net (default networks/xxjh.net.xml)")
    p.add_argument("--drivers", type=_path("--drivers"), default=None, help="driver-types JSON written by 'calibrate'")
    add_set_option(p)
    p.add_argument("--dry-run", action="store_true", help="check everything up front, run nothing")
    p.add_argument("--report-only", action="store_true", help="redraw figures and REPORT.md, run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def case_dirs(name: str, out: FsPath | None, quick: bool) -> tuple[dict[str, FsPath], FsPath]:
    """(case → directory, directory of the top REPORT.md)."""
    base = FsPath("experiments") / "quick" if quick else FsPath("experiments")
    if name == "all":
        root = out if out is not None else base
        return {c: root / c for c in CASE_ORDER}, root
    d = out if out is not None else base / name
    return {name: d}, d


def unavailable_methods(specs: list[RunSpec], net_file: FsPath, settings: Settings | None = None) -> set[Method]:
    """Methods whose controllers this build lacks (build_controllers raises UserError for them)."""
    from ncl_sumo.controllers.registry import build_controllers
    from ncl_sumo.scenario import load_scenario

    scenario, _ = load_scenario(net_file)
    missing = set()
    for method in sorted({s.method for s in specs}, key=lambda m: m.value):
        try:
            build_controllers(method, scenario, settings)
        except UserError:
            missing.add(method)
    return missing


def _is_experiment(d: FsPath) -> bool:
    return (d / EXPERIMENT_FILE).is_file() or (d / results.TABLE_NAME).is_file()


def read_experiment(d: FsPath) -> dict | None:
    """The case directory's experiment.json, or None (a directory made before it existed, or none)."""
    try:
        data = json.loads((FsPath(d) / EXPERIMENT_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise UserError(f"{FsPath(d) / EXPERIMENT_FILE}: unreadable ({exc}); choose a new --out") from None
    if not isinstance(data, dict):
        raise UserError(f"{FsPath(d) / EXPERIMENT_FILE}: not an experiment file; choose a new --out")
    return data


def check_out_dirs(dirs: dict[str, FsPath], top: FsPath, settings: Settings) -> None:
    """Every case directory can be written and, if it holds an experiment, was made with these settings."""
    for d in {*dirs.values(), top}:
        d = FsPath(d)
        for p in (d, *d.parents):
            if p.exists() or p.is_symlink():
                if not p.is_dir():
                    raise UserError(f"--out: {p} is a file, not a directory; choose a directory path")
                if not os.access(p, os.W_OK | os.X_OK):
                    raise UserError(f"--out: {p} is not writable; choose a writable directory")
                break
    for d in dirs.values():
        meta = read_experiment(d)
        if meta is not None and meta.get("settings_fingerprint") != settings.fingerprint():
            given = meta.get("settings") or []
            raise UserError(f"--out: {d} holds an experiment made with other settings "
                            f"({' '.join(given) if given else 'defaults'}; this sweep: "
                            f"{' '.join(settings.as_args()) or 'defaults'}); pass a new --out")


def write_experiment(d: FsPath, case: str, settings: Settings) -> None:
    d = FsPath(d)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / f".{EXPERIMENT_FILE}.tmp"
    tmp.write_text(json.dumps({"experiment": case, "settings": settings.as_args(),
                               "settings_fingerprint": settings.fingerprint()}, indent=1) + "\n")
    os.replace(tmp, d / EXPERIMENT_FILE)


def validate(specs: list[RunSpec], net: FsPath, drivers: FsPath | None, settings: Settings) -> set[Method]:
    """Everything a run would check, once, before any run starts; returns the methods this build lacks."""
    if drivers is not None:
        DriverPopulation.load(drivers)  # one clear message for a bad file, before the per-point checks
    seen = set()
    for s in specs:
        if (s.case, s.point) in seen:
            continue
        seen.add((s.case, s.point))
        try:
            s.config()  # RunConfig's checks: the point's HV types exist in the population, ...
        except UserError as exc:
            raise UserError(f"{s.case} point {s.point}: {exc}"
                            + ("" if drivers is None else f" (with --drivers {drivers})")) from None
    return unavailable_methods(specs, net, settings)


def settings_line(dirs: dict[str, FsPath], settings: Settings | None) -> str:
    """What the report says about the settings: this sweep's, or (--report-only) the directories' own."""
    if settings is not None:
        return describe(settings)
    found = set()
    for d in dirs.values():
        meta = read_experiment(d) if FsPath(d).is_dir() else None
        if meta is not None:
            found.add(" ".join(meta.get("settings") or []))
    if not found:
        return "not recorded (directory made before experiment.json: the defaults of its build)"
    if found == {""}:
        return describe(Settings())
    return "; ".join(f"`{f}`" if f else "defaults" for f in sorted(found))


def _load(path: FsPath) -> pd.DataFrame:
    return results.load(path) if path.is_file() else pd.DataFrame(columns=results.PARAM_COLUMNS)


def _executor_factory(args: argparse.Namespace):
    if args.scheduler:
        client, executor = sweep.dask_executor(args.scheduler)
        return client, (lambda: executor)
    return None, partial(sweep.local_executor, args.workers or os.cpu_count() or 1)


def _check_inputs(args: argparse.Namespace, dirs: dict[str, FsPath], top: FsPath) -> FsPath:
    """The options a sweep and a report both need (--report-only's own rules first); the net, resolved."""
    if args.report_only:
        if args.settings:
            raise UserError("--report-only takes the settings from the experiment directory; drop --set")
        if not any(_is_experiment(FsPath(d)) for d in dirs.values()):
            where = top if args.name == "all" else dirs[args.name]
            raise UserError(f"--report-only: {where} is not an experiment directory (no {EXPERIMENT_FILE} or "
                            f"{results.TABLE_NAME}); give the --out of a sweep")
    net = (args.net if args.net is not None else default_net()).resolve()
    if not net.is_file():
        raise UserError(f"--net: no such file {net}")
    if args.drivers is not None and not args.drivers.is_file():
        raise UserError(f"--drivers: no such file {args.drivers}" if not args.drivers.exists()
                        else f"--drivers: {args.drivers} is not a file")
    return net


def _run(args: argparse.Namespace, plan: SweepPlan, top: FsPath) -> tuple[set[Method], list[tuple[str, str]]] | None:
    """Check everything, then run the sweep: (methods this build lacks, failed runs); None after a dry run."""
    dirs, specs = plan.out_dirs, plan.specs()
    check_out_dirs(dirs, top, plan.settings)
    missing = validate(specs, plan.net_file, args.drivers, plan.settings)
    todo = [s for s in specs if s.method not in missing]
    sweep.pending(todo)  # a finished run of other parameters or settings: refused before anything starts
    if args.dry_run:
        print(f"ok: {len(todo)} run(s) in {', '.join(plan.cases)} would go to {top} (dry run: nothing run)")
        return None
    for c, d in dirs.items():
        write_experiment(d, c, plan.settings)
    for m in sorted(missing, key=lambda m: m.value):
        print(f"ncl_sumo: method {m.value} is not implemented in this build: its runs are skipped and the "
              "findings that need it are 'not measured'", file=sys.stderr)
    client, factory = _executor_factory(args)
    try:
        res = sweep.run_sweep(todo, dirs, factory, progress=not args.quiet)
    finally:
        if client is not None:
            client.close()
    print(f"ncl_sumo: {res.ran} run(s) done, {res.skipped} already finished, {len(res.failed)} failed",
          file=sys.stderr)
    return missing, [(f"{k}", e) for k, e in res.failed]


def _report(argv: list[str], args: argparse.Namespace, plan: SweepPlan, top: FsPath, missing: set[Method],
            failed: list[tuple[str, str]]) -> None:
    """Figures and REPORT.md per case (and over all cases), from the tables as they are."""
    names, dirs = plan.cases, plan.out_dirs
    tables = {c: _load(FsPath(d) / results.TABLE_NAME) for c, d in dirs.items()}
    figs = {c: figures.make_figures(c, tables[c], dirs[c]) for c in names}
    command = "python -m ncl_sumo experiment " + " ".join(argv)
    # the header describes the tables as they are (with --report-only they may differ from the options)
    done = [t for t in tables.values() if not t.empty]
    seeds = max((int(t["seed"].nunique()) for t in done), default=plan.seeds)
    seeds_min = min((int(t["seed"].nunique()) for t in done), default=seeds)
    duration = float(pd.concat([t["duration_s"] for t in done]).max()) if done else plan.duration_s
    ctx = dict(command=command, seeds=seeds, seeds_min=seeds_min, duration_s=duration, net_name=plan.net_file.name,
               unavailable=tuple(sorted(m.value for m in missing)), failed=tuple(failed),
               settings=settings_line(dirs, None if args.report_only else plan.settings))
    for c in names:
        fs = findings.evaluate({c: tables[c]}, CASES[c].findings)
        report.write(FsPath(dirs[c]) / "REPORT.md", fs, {c: tables[c]}, report.ReportContext(**ctx, figures=tuple(figs[c])))
    all_findings = findings.evaluate(tables, tuple(f for c in names for f in CASES[c].findings))
    if len(names) > 1:
        report.write(top / "REPORT.md", all_findings, tables,
                     report.ReportContext(**ctx, figures=tuple(p for c in names for p in figs[c])))
    for f in all_findings:
        print(f"  {f.fid:>4}  {f.verdict.value:<14} {f.ours}")
    print(f"report: {top / 'REPORT.md'}")


def main(argv: list[str]) -> int:
    """Options → checks → the sweep (unless --report-only; a dry run stops after the checks) → reports."""
    args = parser().parse_args(argv)
    names = CASE_ORDER if args.name == "all" else (args.name,)
    dirs, top = case_dirs(args.name, args.out, args.quick)
    net = _check_inputs(args, dirs, top)
    settings = parse_settings(args.settings)
    plan = SweepPlan(cases=tuple(names), seeds=args.seeds or (QUICK_SEEDS if args.quick else DEFAULT_SEEDS),
                     duration_s=args.duration or (QUICK_DURATION_S if args.quick else DEFAULT_DURATION_S),
                     net_file=net, out_dirs=dirs, methods=parse_methods(args.methods), drivers_file=args.drivers,
                     settings=settings)
    missing: set[Method] = set()
    failed: list[tuple[str, str]] = []
    if not args.report_only:
        ran = _run(args, plan, top)
        if ran is None:
            return 0
        missing, failed = ran
    _report(argv, args, plan, top, missing, failed)
    return 1 if failed else 0

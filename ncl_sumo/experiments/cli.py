"""``python -m ncl_sumo experiment NAME [options]``: the paper's evaluation (SPEC §8, paper §V).

Names:
    case1         100 % CAV; FCFS, Batch, CL, NCL; lane volume 100..500 veh/h (Fig. 6; F1-F5)
    interaction8  eight vehicles, one alone in its stream and first to arrive; Batch vs NCL (Fig. 7; F6)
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
    --net FILE         SUMO net (default networks/xxjh.net.xml; interaction8 needs that net)
    --drivers FILE     driver-types JSON from 'calibrate' (default: paper Tables 1 and 3)
    --report-only      no simulation: redraw figures and REPORT.md from the finished runs

A case directory holds ``results.csv`` (one row per run: parameters and every scalar metric),
``runs/<point>__<method>__s<seed>/`` (one run directory each), ``figures/*.png`` and
``REPORT.md`` (findings with 95 % CIs and verdicts). Rerunning the same command resumes: runs
already finished are kept, the rest are run. Exit code 0, 1 if some run failed, 2 on bad input.
"""
from __future__ import annotations

import argparse
import os
import sys
from functools import partial
from pathlib import Path as FsPath

import pandas as pd

from ncl_sumo.cli import OneLineParser, default_net
from ncl_sumo.config import Method
from ncl_sumo.errors import UserError
from ncl_sumo.experiments import figures, findings, report, results, sweep
from ncl_sumo.experiments.cases import (CASE_ORDER, CASES, DEFAULT_DURATION_S, QUICK_DURATION_S, QUICK_SEEDS, RunSpec,
                                        SweepPlan, parse_methods)

DEFAULT_SEEDS = 10


def _int(name: str, low: int):
    def conv(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a whole number, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{name} must be >= {low}, got {value}")
        return value
    return conv


def _positive(name: str):
    def conv(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a number, got {text!r}") from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {value:g}")
        return value
    return conv


def parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m ncl_sumo experiment", description="Run the paper's experiments (SPEC §8): "
                      "sweeps over seeds, a results table, figures and REPORT.md. Names: " + ", ".join(CASE_ORDER) + ", all.")
    p.add_argument("name", choices=[*CASE_ORDER, "all"], help="which experiment")
    p.add_argument("--seeds", type=_int("--seeds", 1), default=None, help=f"seeds per point (default {DEFAULT_SEEDS}, --quick {QUICK_SEEDS})")
    p.add_argument("--duration", type=_positive("--duration"), default=None,
                   help=f"seconds per run (default {DEFAULT_DURATION_S:g}, --quick {QUICK_DURATION_S:g})")
    p.add_argument("--quick", action="store_true", help="few seeds, short runs (the CI preset)")
    p.add_argument("--workers", type=_int("--workers", 1), default=None, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address; runs go to that cluster")
    p.add_argument("--methods", default=None, help="'sumo,follower' (replace) or 'ncl=follower,batch=sumo' (substitute)")
    p.add_argument("--out", type=FsPath, default=None, help="output directory (see module docs)")
    p.add_argument("--net", type=FsPath, default=None, help="SUMO net (default networks/xxjh.net.xml)")
    p.add_argument("--drivers", type=FsPath, default=None, help="driver-types JSON written by 'calibrate'")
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


def unavailable_methods(specs: list[RunSpec], net_file: FsPath) -> set[Method]:
    """Methods whose controllers this build lacks (build_controllers raises UserError for them)."""
    from ncl_sumo.controllers.registry import build_controllers
    from ncl_sumo.scenario import load_scenario

    scenario, _ = load_scenario(net_file)
    missing = set()
    for method in sorted({s.method for s in specs}, key=lambda m: m.value):
        try:
            build_controllers(method, scenario)
        except UserError:
            missing.add(method)
    return missing


def _load(path: FsPath) -> pd.DataFrame:
    return results.load(path) if path.is_file() else pd.DataFrame(columns=results.PARAM_COLUMNS)


def _executor_factory(args: argparse.Namespace):
    if args.scheduler:
        client, executor = sweep.dask_executor(args.scheduler)
        return client, (lambda: executor)
    return None, partial(sweep.local_executor, args.workers or os.cpu_count() or 1)


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    names = CASE_ORDER if args.name == "all" else (args.name,)
    dirs, top = case_dirs(args.name, args.out, args.quick)
    net = (args.net if args.net is not None else default_net()).resolve()
    if not net.is_file():
        raise UserError(f"--net: no such file {net}")
    if args.drivers is not None and not args.drivers.is_file():
        raise UserError(f"--drivers: no such file {args.drivers}")
    plan = SweepPlan(cases=tuple(names), seeds=args.seeds or (QUICK_SEEDS if args.quick else DEFAULT_SEEDS),
                     duration_s=args.duration or (QUICK_DURATION_S if args.quick else DEFAULT_DURATION_S),
                     net_file=net, out_dirs=dirs, methods=parse_methods(args.methods), drivers_file=args.drivers)
    specs = plan.specs()
    missing: set[Method] = set()
    failed: list[tuple[str, str]] = []
    if not args.report_only:
        missing = unavailable_methods(specs, net)
        for m in sorted(missing, key=lambda m: m.value):
            print(f"ncl_sumo: method {m.value} is not implemented in this build: its runs are skipped and the "
                  "findings that need it are 'not measured'", file=sys.stderr)
        todo = [s for s in specs if s.method not in missing]
        client, factory = _executor_factory(args)
        try:
            res = sweep.run_sweep(todo, dirs, factory, progress=not args.quiet)
        finally:
            if client is not None:
                client.close()
        failed = [(f"{k}", e) for k, e in res.failed]
        print(f"ncl_sumo: {res.ran} run(s) done, {res.skipped} already finished, {len(res.failed)} failed",
              file=sys.stderr)
    tables = {c: _load(FsPath(d) / results.TABLE_NAME) for c, d in dirs.items()}
    figs = {c: figures.make_figures(c, tables[c], dirs[c]) for c in names}
    command = "python -m ncl_sumo experiment " + " ".join(argv)
    # the header describes the tables as they are (with --report-only they may differ from the options)
    done = [t for t in tables.values() if not t.empty]
    seeds = max((int(t["seed"].nunique()) for t in done), default=plan.seeds)
    duration = float(pd.concat([t["duration_s"] for t in done]).max()) if done else plan.duration_s
    ctx = dict(command=command, seeds=seeds, duration_s=duration, net_name=net.name,
               unavailable=tuple(sorted(m.value for m in missing)), failed=tuple(failed))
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
    return 1 if failed else 0

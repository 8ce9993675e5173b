"""Run many simulations in parallel, resumably, into one results table per case.

Each run goes to a worker process (libsumo holds one simulation per process): locally a
``ProcessPoolExecutor`` with the ``spawn`` context and a fresh process per run, or a Dask
cluster through ``Client.get_executor()`` (both are ``concurrent.futures`` executors). Only the
worker imports libsumo. Dask workers are long-lived and run their tasks one after another;
a process-wide lock keeps two tasks of one multi-threaded worker from sharing libsumo.

Resuming: a run whose directory already holds ``metrics.json`` is not run again (run() builds
into a ``.partial`` directory and renames it only when finished, so a killed sweep leaves no
half run that looks finished). After every finished run the case's table is rewritten
atomically from all finished runs, in the sweep's fixed order, so an interrupted and resumed
sweep ends with the same table as an uninterrupted one.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import sys
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from ncl_sumo.errors import UserError
from ncl_sumo.experiments import results
from ncl_sumo.experiments.cases import RunSpec

_SUMO_LOCK = threading.Lock()


def run_one(spec: RunSpec) -> dict:
    """Worker: run one simulation into ``spec.run_dir``; returns its metrics."""
    cfg = spec.config()
    with _SUMO_LOCK:
        if spec.demand == "interaction8":
            from ncl_sumo.experiments.interaction8 import run_with_routes
            _, metrics = run_with_routes(cfg)
        else:
            from ncl_sumo.run import run
            _, metrics = run(cfg)
    return metrics


@dataclass
class SweepResult:
    tables: dict[str, FsPath]  # case → results.csv
    ran: int = 0
    skipped: int = 0  # already finished before this sweep
    failed: list[tuple[str, str]] = field(default_factory=list)  # (run key, one-line error)


def local_executor(workers: int) -> cf.Executor:
    """A process per run (``max_tasks_per_child=1``), spawned: no state leaks between runs."""
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                  max_tasks_per_child=1)


def dask_executor(address: str):
    """(client, executor) for the Dask scheduler at ``address``; needs the ``dask`` extra."""
    try:
        from distributed import Client
    except ImportError:
        raise UserError("--scheduler needs Dask: pip install 'ncl_sumo[dask]' (or 'dask[distributed]')") from None
    try:
        client = Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler: cannot reach a Dask scheduler at {address!r} ({exc})") from None
    return client, client.get_executor()


class _Tables:
    """Finished rows per case, written atomically after every change, in the sweep's order."""

    def __init__(self, specs: list[RunSpec], case_dirs: dict[str, FsPath]):
        self.order = {str(s.run_dir): i for i, s in enumerate(specs)}
        self.case_dirs = case_dirs
        self.rows: dict[str, dict[str, dict]] = {c: {} for c in case_dirs}
        self.paths = {c: FsPath(d) / results.TABLE_NAME for c, d in case_dirs.items()}

    def add(self, spec: RunSpec, metrics: dict) -> None:
        self.rows[spec.case][str(spec.run_dir)] = results.row(spec, metrics, self.case_dirs[spec.case])

    def write(self, case: str) -> None:
        rows = sorted(self.rows[case].items(), key=lambda kv: self.order[kv[0]])
        results.write_atomic(results.table([r for _, r in rows]), self.paths[case])


def pending(specs: list[RunSpec]) -> tuple[list[RunSpec], list[tuple[RunSpec, dict]]]:
    """(runs still to do, finished runs with their metrics); a finished run of other parameters is an error."""
    todo, done = [], []
    for spec in specs:
        metrics = results.read_metrics(spec.run_dir)
        if metrics is None:
            todo.append(spec)
            continue
        diff = results.matches(spec, metrics)
        if diff is not None:
            raise UserError(f"{spec.run_dir} holds a finished run with {diff}; use another --out for a different sweep")
        done.append((spec, metrics))
    return todo, done


def run_sweep(specs: list[RunSpec], case_dirs: dict[str, FsPath], executor_factory: Callable[[], cf.Executor],
              progress: bool = True) -> SweepResult:
    """Run every spec not yet finished; keep each case's table current after every run."""
    if len({str(s.run_dir) for s in specs}) != len(specs):
        raise UserError("two runs of this sweep share a run directory")  # pragma: no cover - cases.py prevents it
    tables = _Tables(specs, case_dirs)
    todo, done = pending(specs)
    for spec, metrics in done:
        tables.add(spec, metrics)
    for case in case_dirs:
        tables.write(case)
    out = SweepResult(tables=dict(tables.paths), skipped=len(done))
    if not todo:
        return out
    from tqdm import tqdm

    bar = tqdm(total=len(specs), initial=len(done), unit="run", desc="sweep", file=sys.stderr,
               disable=not (progress and sys.stderr.isatty()), dynamic_ncols=True)
    executor = executor_factory()
    clean = False
    try:
        futures = {executor.submit(run_one, spec): spec for spec in todo}
        for fut in cf.as_completed(futures):
            spec = futures[fut]
            try:
                metrics = fut.result()
            except Exception as exc:  # a crashed run must not stop the others
                msg = str(exc).splitlines()[0] if str(exc) else ""
                out.failed.append((f"{spec.case}/{spec.key}", f"{type(exc).__name__}: {msg}"))
                tqdm.write(f"run {spec.case}/{spec.key} failed: {type(exc).__name__}: {msg}", file=sys.stderr)
                if not isinstance(exc, UserError):
                    tqdm.write("".join(traceback.format_exception(exc)).rstrip(), file=sys.stderr)
            else:
                tables.add(spec, metrics)
                tables.write(spec.case)
                out.ran += 1
            bar.update(1)
        clean = True
    finally:
        bar.close()
        _shutdown(executor, wait=clean)
    return out


def _shutdown(executor: cf.Executor, wait: bool) -> None:
    """Wait for a finished sweep; on interruption drop queued runs (running ones end or abandon)."""
    if isinstance(executor, cf.ProcessPoolExecutor):
        executor.shutdown(wait=wait, cancel_futures=True)
    else:  # distributed's ClientExecutor: wait=False cancels its futures
        executor.shutdown(wait=wait)

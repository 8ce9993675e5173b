"""Run many simulations in parallel, resumably, into one results table per case.

Each run goes to a worker process (libsumo holds one simulation per process): locally a fresh
spawned process per run (:class:`~ncl_sumo.experiments.pool.ProcessPerCall`), or a Dask cluster
through ``Client.get_executor()`` (both are ``concurrent.futures`` executors). Only the worker
imports libsumo. Dask workers are long-lived and run their tasks one after another;
a process-wide lock keeps two tasks of one multi-threaded worker from sharing libsumo.

Resuming: a run whose directory already holds ``metrics.json`` is not run again (run() builds
into a ``.partial`` directory and renames it only when finished, so a killed sweep leaves no
half run that looks finished). After every finished run the case's table is rewritten
atomically from all finished runs, in the sweep's fixed order, so an interrupted and resumed
sweep ends with the same table as an uninterrupted one.
"""
from __future__ import annotations

import concurrent.futures as cf
import signal
import sys
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from ncl_sumo.errors import Terminated, UserError
from ncl_sumo.experiments import results
from ncl_sumo.experiments.cases import RunSpec
from ncl_sumo.experiments.pool import ProcessPerCall

_SUMO_LOCK = threading.Lock()


def run_one(spec: RunSpec) -> dict:
    """Worker: run one simulation into ``spec.run_dir``; returns its metrics."""
    cfg = spec.config()
    with _SUMO_LOCK:
        if spec.demand in ("interaction8", "interaction8h"):
            from ncl_sumo.experiments.interaction8 import run_with_routes
            _, metrics = run_with_routes(cfg, spec.demand)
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


def _raise_interrupt(signum, frame) -> None:
    raise Terminated  # a KeyboardInterrupt: the sweep stops its runs as on Ctrl-C


def local_executor(workers: int) -> cf.Executor:
    """``workers`` runs at a time, each in a fresh spawned process (see :mod:`.pool`)."""
    return ProcessPerCall(workers)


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
    on_term = signal.signal(signal.SIGTERM, _raise_interrupt) if threading.current_thread() is threading.main_thread() else None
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
        if on_term is not None:
            signal.signal(signal.SIGTERM, on_term)
        _shutdown(executor, finished=clean)
    return out


def _shutdown(executor: cf.Executor, finished: bool) -> None:
    """Wait for a finished sweep; on interruption cancel queued runs and stop running ones."""
    if isinstance(executor, ProcessPerCall):
        executor.shutdown(wait=True, cancel_futures=not finished)
    else:  # distributed's ClientExecutor: wait=False cancels its futures
        executor.shutdown(wait=finished)

"""A ``concurrent.futures`` executor that runs every call in a fresh process.

libsumo holds one simulation per process, and a fresh process per run also means no state
leaks from one run into the next. ``ProcessPoolExecutor(max_tasks_per_child=1)`` does the same
on paper, but on CPython 3.11 its interpreter exit hangs (joining its manager thread) once a
sweep was interrupted with Ctrl-C, so a killed sweep could not even exit. This executor is
deliberately small: ``max_workers`` threads each take the next call from a queue, start one
spawned process for it and wait for its answer or its death. Stopping (:meth:`shutdown` with
``cancel_futures=True``) cancels queued calls and sends SIGTERM to running ones, which the
child turns into ``KeyboardInterrupt`` so that ``run()`` removes its partial directory.

Processes come from a fork server that has imported the simulation's modules once
(:data:`PRELOAD`; ``spawn`` where there is no fork server): a spawned child spent 1.5–2.5 s of
every run importing numpy, pandas, scipy and libsumo again, a sixth of a 120 s Case 1 run. A
forked child is still a fresh process for the run — nothing of an earlier run is in the server,
which never starts a simulation — and libsumo is only started inside the child.

A parent that dies without stopping its children (SIGKILL, a crash) would leave them running
on: each child watches its parent and stops itself the same way (SIGTERM to itself) once it
has been orphaned — its own parent changed (a spawned child's parent is the sweep; a forked
one's the fork server, which exits with the sweep) or the sweep's pid is gone — and a child
whose parent is gone does not try to answer it (no BrokenPipeError traceback).
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import multiprocessing.connection
import os
import queue
import signal
import threading
import traceback
from collections.abc import Callable


class RemoteTraceback(Exception):
    """The child's formatted traceback, attached as ``__cause__`` of the exception it raised."""


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


ORPHAN_CHECK_S = 0.5  # how often a child looks whether its parent is still there


# What a fork server imports once for all runs (the modules of ``sweep.run_one``).
PRELOAD = ("ncl_sumo.experiments.sweep", "ncl_sumo.run", "ncl_sumo.experiments.interaction8")


def _orphaned(parent_pid: int, start_ppid: int) -> bool:
    if os.getppid() != start_ppid:
        return True  # re-parented: our parent (the sweep, or the fork server that exits with it) died
    try:
        os.kill(parent_pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass
    return False


def _watch_parent(parent_pid: int) -> None:
    """Daemon thread of a child: SIGTERM to itself once the sweep is gone."""
    start_ppid = os.getppid()
    stop = threading.Event()
    while not stop.wait(ORPHAN_CHECK_S):
        if _orphaned(parent_pid, start_ppid):
            os.kill(os.getpid(), signal.SIGTERM)
            return


def _context() -> multiprocessing.context.BaseContext:
    """The fork server with :data:`PRELOAD` where the platform has one, else ``spawn``."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def _send(conn, message) -> None:
    try:
        conn.send(message)
    except (BrokenPipeError, ConnectionError, EOFError, OSError):
        pass  # the parent is gone: nobody to answer


def _child(conn, fn: Callable, args: tuple, kwargs: dict, parent_pid: int | None = None) -> None:
    # Ctrl-C reaches the whole process group; only the parent acts on it, and stops children with SIGTERM.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    if parent_pid is not None:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="watch-parent").start()
    try:
        try:
            result = fn(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
            tb = "".join(traceback.format_exception(exc))
            try:
                conn.send((False, exc, tb))
            except (BrokenPipeError, ConnectionError, EOFError):
                pass
            except Exception:  # the exception itself does not pickle
                _send(conn, (False, RuntimeError(f"{type(exc).__name__}: {exc}"), tb))
        else:
            _send(conn, (True, result, ""))
        finally:
            try:
                conn.close()
            except OSError:
                pass
    except KeyboardInterrupt:  # a second SIGTERM while answering: leave quietly
        pass


class ProcessPerCall(cf.Executor):
    """Up to ``max_workers`` calls at a time, each in its own process (see the module docs)."""

    def __init__(self, max_workers: int):
        if max_workers < 1:
            raise ValueError("max_workers must be >= 1")
        self._ctx = _context()
        self._queue: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self._running: set = set()
        self._closed = False
        self._stopping = False  # shutdown(cancel_futures=True): start nothing more
        self._threads = [threading.Thread(target=self._work, daemon=True, name=f"ProcessPerCall-{i}")
                         for i in range(max_workers)]
        for t in self._threads:
            t.start()

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot schedule new calls after shutdown")
            fut: cf.Future = cf.Future()
            self._queue.put((fut, fn, args, kwargs))
        return fut

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            fut, fn, args, kwargs = item
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                self._call(fut, fn, args, kwargs)
            except BaseException as exc:  # noqa: BLE001 - e.g. the process could not start
                if not fut.done():
                    fut.set_exception(exc)

    def _call(self, fut: cf.Future, fn, args, kwargs) -> None:
        recv, send = self._ctx.Pipe(duplex=False)
        proc = self._ctx.Process(target=_child, args=(send, fn, args, kwargs, os.getpid()), daemon=False)
        with self._lock:
            if self._stopping:
                fut.set_exception(cf.CancelledError())
                return
            proc.start()
            self._running.add(proc)
        send.close()
        try:
            answer = None
            multiprocessing.connection.wait([recv, proc.sentinel])
            if recv.poll():
                try:
                    answer = recv.recv()
                except EOFError:
                    answer = None
            proc.join()
        finally:
            recv.close()
            with self._lock:
                self._running.discard(proc)
        if answer is None:
            fut.set_exception(RuntimeError(f"worker process died without an answer (exit code {proc.exitcode})"))
        elif answer[0]:
            fut.set_result(answer[1])
        else:
            exc = answer[1]
            exc.__cause__ = RemoteTraceback(answer[2])
            fut.set_exception(exc)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closed = True
            if cancel_futures:
                self._stopping = True
                while True:
                    try:
                        item = self._queue.get_nowait()
                    except queue.Empty:
                        break
                    if item is not None:
                        item[0].cancel()
                for proc in self._running:
                    proc.terminate()  # SIGTERM: the child unwinds (KeyboardInterrupt) and cleans up
            for _ in self._threads:
                self._queue.put(None)
        if wait:
            for t in self._threads:
                t.join()

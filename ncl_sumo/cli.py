"""Command line: ``python -m ncl_sumo [run options]`` and its sub-commands.

Bad input never shows a traceback: it is one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path as FsPath

from ncl_sumo.cli_args import OneLineParser, _float, _int, _path, add_set_option, default_net
from ncl_sumo.config import (
    MAX_DURATION_S,
    MAX_SEED,
    MAX_VOLUME_VEH_H,
    STEP_S,
    DriverPopulation,
    Method,
    RunConfig,
    mix_is_normalised,
    parse_hv_mix_shares,
)
from ncl_sumo.errors import Terminated, UserError

DEFAULT_METHOD = Method.NCL
SUBCOMMANDS = ("run", "calibrate", "experiment", "metrics", "settings", "import-map", "validate")


def run_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m ncl_sumo", description=(
        "Simulate an unsignalized intersection in SUMO with CAVs (NCL game, CL game, FCFS, Batch) and human drivers "
        "(non-cooperative game). Sub-commands: calibrate, experiment, metrics, settings (see 'python -m ncl_sumo SUB --help')."))
    p.add_argument("--net", type=_path("--net"), default=None, help="SUMO .net.xml (default networks/xxjh.net.xml)")
    p.add_argument("--method", default=DEFAULT_METHOD.value, metavar="METHOD",
                   help="CAV control: ncl (default), cl, fcfs, batch, optimal; sumo = SUMO drives everyone; "
                        "follower = loop scaffold (IDM path follower for every vehicle); or your own controller "
                        "class, package.module:ClassName or path/to/file.py:ClassName (protocol: "
                        "ncl_sumo/controllers/loader.py)")
    p.add_argument("--rop", type=_float("--rop", 0.0, 1.0), default=1.0,
                   help="rate of penetration: share of CAVs in [0, 1] (default 1)")
    p.add_argument("--volume", type=_float("--volume", 0.0, MAX_VOLUME_VEH_H), default=300.0,
                   help=f"veh/h per incoming lane, in [0, {MAX_VOLUME_VEH_H:g}] (default 300)")
    p.add_argument("--hv-mix", default="normal=1",
                   help="HV type shares, e.g. aggressive=0.13,normal=0.41,conservative=0.46 (normalised to sum 1, "
                        "with a note when they do not)")
    p.add_argument("--drivers", type=_path("--drivers"), default=None,
                   help="driver-types JSON written by 'calibrate' (default: paper Tables 1, 3)")
    p.add_argument("--duration", type=_float("--duration", STEP_S, MAX_DURATION_S), default=120.0,
                   help=f"simulated time [s], in [{STEP_S:g}, {MAX_DURATION_S:g}] (default 120)")
    p.add_argument("--seed", type=_int("--seed", 0, MAX_SEED), default=0,
                   help=f"random seed for demand and SUMO, in [0, {MAX_SEED}] (default 0)")
    add_set_option(p)
    p.add_argument("--out", type=_path("--out"), default=None,
                   help="run directory (default runs/<method>_rop<rop>_v<volume>_s<seed>)")
    p.add_argument("--overwrite", action="store_true", help="replace a finished run at --out (atomically)")
    p.add_argument("--dry-run", action="store_true", help="check the options, net, drivers and settings; run nothing")
    p.add_argument("--gui", action="store_true", help="open sumo-gui on the finished run's replay")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--demand", type=_path("--demand"), default=None, metavar="TRACKS.csv",
                   help="the recorded demand instead of Poisson arrivals: each car of an INTERACTION-layout "
                        "recording at its recorded time, position, speed and route (on a net from 'import-map'); "
                        "CAVs if --rop 1, else HVs of the type --drivers' calibration gave them")
    return p


def hv_mix_option(text: str) -> tuple[tuple[tuple[str, float], ...], tuple[tuple[str, float], ...] | None]:
    """(normalised mix, the shares as given if they did not sum to 1); says so on stderr."""
    given = parse_hv_mix_shares(text)
    total = sum(s for _, s in given)
    mix = tuple((n, s / total) for n, s in given)
    if mix_is_normalised(given):
        return mix, None
    print(f"ncl_sumo: note: --hv-mix shares sum to {total:g}, not 1; normalised to "
          + ",".join(f"{n}={s:.4g}" for n, s in mix), file=sys.stderr)
    return mix, given


def _config(args: argparse.Namespace) -> RunConfig:
    from ncl_sumo.controllers.loader import parse_method
    from ncl_sumo.settings import parse_settings

    method = parse_method(args.method, "--method")  # a user's class is loaded and checked here
    net = args.net if args.net is not None else default_net()
    out = args.out or FsPath("runs") / f"{method.slug}_rop{args.rop:g}_v{args.volume:g}_s{args.seed}"
    population = DriverPopulation.load(args.drivers) if args.drivers else DriverPopulation()
    settings = parse_settings(args.settings)
    mix, given = hv_mix_option(args.hv_mix)
    return RunConfig(net_file=net, out_dir=out, method=method, rop=args.rop, volume_veh_h=args.volume,
                     hv_mix=mix, duration_s=args.duration, seed=args.seed, population=population, gui=args.gui,
                     settings=settings, overwrite=args.overwrite, hv_mix_given=given)


def dry_run(cfg: RunConfig) -> str:
    """Everything a run checks before simulating (net, controllers with their settings, --out), nothing written."""
    from ncl_sumo import rundir
    from ncl_sumo.controllers.registry import build_controllers
    from ncl_sumo.scenario import load_scenario

    rundir.check_out(cfg.out_dir, cfg.overwrite)
    scenario, _ = load_scenario(cfg.net_file)
    build_controllers(cfg.method, scenario, cfg.settings)
    return (f"ok: {cfg.method.value} on {FsPath(cfg.net_file).name}, rop {cfg.rop:g}, {cfg.volume_veh_h:g} veh/h, "
            f"{cfg.duration_s:g} s, seed {cfg.seed} -> {cfg.out_dir} (dry run: nothing simulated)")


def _summary(run_dir: FsPath, m: dict) -> str:
    def f(x, nd=2):
        return "n/a" if x is None else f"{x:.{nd}f}" if isinstance(x, float) else str(x)
    rows = [
        ("method", m["method"]), ("ROP", f(m["rop"])), ("volume [veh/h/lane]", f(m["volume_veh_h"], 0)),
        ("vehicles departed / arrived", f"{m['vehicles_departed']} / {m['vehicles_arrived']}"),
        ("avg travel speed [m/s]", f(m["avg_travel_speed_mps"])), ("total delay [s]", f(m["total_delay_s"], 1)),
        ("SUMO timeLoss total [s]", f(m["sumo_timeloss_total_s"], 1)), ("min PET [s]", f(m["min_pet_s"])),
        ("PET classes s/g/sl/p", "/".join(str(m["pet_classes"][k]) for k in ("serious", "general", "slight", "potential"))),
        ("low-speed share", f(m["low_speed_share"])),
        ("collisions (ours / SUMO)", f"{m['collisions']} / {m.get('sumo_collisions', 'n/a')}"),
        ("deadlocks", str(m["deadlocks"])), ("fallbacks", str(m["fallbacks"])),
        ("decision ms p50 / p99", f"{f(m['decision_ms_p50'])} / {f(m['decision_ms_p99'])}"),
        ("wall time [s]", f(m["wall_time_s"])),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join([f"run directory: {run_dir}"] + [f"  {k:<{w}}  {v}" for k, v in rows])


def cmd_run(argv: list[str]) -> int:
    args = run_parser().parse_args(argv)
    cfg = _config(args)
    if args.demand is not None:  # the route file lives beside the run until run() adopts it
        from ncl_sumo.maps.recorded import recorded_demand_config
        cfg = recorded_demand_config(cfg, args.demand, args.drivers)
    if args.dry_run:
        print(dry_run(cfg))
        return 0
    from ncl_sumo.run import run

    bar = None
    progress = None
    if not args.quiet and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=cfg.steps, unit="frame", desc=f"{cfg.method.value} rop={cfg.rop:g}", leave=False)
        progress = lambda done, total: bar.update(1)  # noqa: E731
    elif not args.quiet:
        def progress(done: int, total: int) -> None:
            if done % max(1, total // 10) == 0:
                print(f"  {done}/{total} frames", file=sys.stderr, flush=True)
    try:
        run_dir, metrics = run(cfg, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    print(_summary(run_dir, metrics))
    if args.gui:
        import subprocess

        import sumolib
        subprocess.run([sumolib.checkBinary("sumo-gui"), "-c", str(run_dir / "replay.sumocfg")], check=False)
    return 0


def cmd_settings(argv: list[str]) -> int:
    p = OneLineParser(prog="python -m ncl_sumo settings",
                      description="List every --set key with its type, default, unit and meaning.")
    p.parse_args(argv)
    from ncl_sumo.settings import table
    print(table())
    return 0


def one_line(text: str) -> str:
    """``text`` with control characters (a newline or CR in a user's value) escaped: the message stays one line."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def _on_sigterm(signum, frame) -> None:
    raise Terminated


_STDERR_FD: int | None = None  # a copy of fd 2 as main() found it


def _same_file(a: int, b: int) -> bool:
    try:
        sa, sb = os.fstat(a), os.fstat(b)
    except OSError:
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _last_line(text: str) -> None:
    """The interrupt message, on the terminal's stderr even if an interrupted SUMO start left fd 2 on its log."""
    if _STDERR_FD is not None and not _same_file(_STDERR_FD, 2):
        try:
            os.write(_STDERR_FD, (text + "\n").encode())
            return
        except OSError:
            pass
    print(text, file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    global _STDERR_FD
    argv = list(sys.argv[1:] if argv is None else argv)
    # SIGTERM unwinds like Ctrl-C: the run in progress removes its partial directory
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if threading.current_thread() is threading.main_thread() else None
    saved = _STDERR_FD
    try:
        _STDERR_FD = os.dup(2)
    except OSError:
        _STDERR_FD = None
    try:
        return _main(argv)
    except BrokenPipeError:  # output piped into e.g. `head`, which stopped reading: not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if _STDERR_FD is not None:
            os.close(_STDERR_FD)
        _STDERR_FD = saved
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str]) -> int:
    try:
        if argv and argv[0] == "settings":
            return cmd_settings(argv[1:])
        if argv and argv[0] == "calibrate":
            from ncl_sumo.calibration.cli import main as calibrate_main
            return calibrate_main(argv[1:])
        if argv and argv[0] == "export-tracks":
            from ncl_sumo.calibration.export import main as export_main
            return export_main(argv[1:])
        if argv and argv[0] == "import-map":
            from ncl_sumo.maps.net_import import main as import_main
            return import_main(argv[1:])
        if argv and argv[0] == "validate":
            from ncl_sumo.maps.validate import main as validate_main
            return validate_main(argv[1:])
        if argv and argv[0] == "experiment":
            from ncl_sumo.experiments.cli import main as experiment_main
            return experiment_main(argv[1:])
        if argv and argv[0] == "metrics":
            from ncl_sumo.metrics.cli import main as metrics_main
            return metrics_main(argv[1:])
        if argv and argv[0] == "run":
            argv = argv[1:]
        return cmd_run(argv)
    except UserError as exc:
        print(f"ncl_sumo: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        how = "terminated" if isinstance(exc, Terminated) else "interrupted"
        _last_line(f"ncl_sumo: {how}; unfinished runs were removed")
        return 143 if isinstance(exc, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())

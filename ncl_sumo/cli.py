"""Command line: ``python -m ncl_sumo [run options]`` and its sub-commands.

Bad input never shows a traceback: it is one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path as FsPath

from ncl_sumo.config import DriverPopulation, Method, RunConfig, parse_hv_mix
from ncl_sumo.errors import UserError

DEFAULT_NET = FsPath("networks/xxjh.net.xml")
DEFAULT_METHOD = Method.NCL
SUBCOMMANDS = ("run", "calibrate", "experiment", "metrics")


def default_net() -> FsPath:
    """networks/xxjh.net.xml, relative to the working directory (the repository root)."""
    if not DEFAULT_NET.is_file():
        raise UserError(f"no --net given and {DEFAULT_NET} not found here; run from the repository root or pass --net FILE")
    return DEFAULT_NET


def _float(name: str):
    def conv(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} takes a number, got {text!r}") from None
    return conv


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (via :class:`UserError`), not a usage dump."""

    def error(self, message: str):  # type: ignore[override]
        raise UserError(f"{message} (see '{self.prog} --help')")


def run_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m ncl_sumo", description=(
        "Simulate an unsignalized intersection in SUMO with CAVs (NCL game, CL game, FCFS, Batch) and human drivers "
        "(non-cooperative game). Sub-commands: calibrate, experiment, metrics (see 'python -m ncl_sumo SUB --help')."))
    p.add_argument("--net", type=FsPath, default=None, help="SUMO .net.xml (default networks/xxjh.net.xml)")
    p.add_argument("--method", choices=[m.value for m in Method], default=DEFAULT_METHOD.value,
                   help="CAV control: ncl (default), cl, fcfs, batch; sumo = SUMO drives everyone; "
                        "follower = loop scaffold (IDM path follower for every vehicle)")
    p.add_argument("--rop", type=_float("--rop"), default=1.0, help="rate of penetration: share of CAVs in [0, 1] (default 1)")
    p.add_argument("--volume", type=_float("--volume"), default=300.0, help="veh/h per incoming lane (default 300)")
    p.add_argument("--hv-mix", default="normal=1", help="HV type shares, e.g. aggressive=0.13,normal=0.41,conservative=0.46")
    p.add_argument("--drivers", type=FsPath, default=None, help="driver-types JSON written by 'calibrate' (default: paper Tables 1, 3)")
    p.add_argument("--duration", type=_float("--duration"), default=120.0, help="simulated time [s] (default 120)")
    p.add_argument("--seed", type=int, default=0, help="random seed for demand and SUMO (default 0)")
    p.add_argument("--out", type=FsPath, default=None, help="run directory (default runs/<method>_rop<rop>_v<volume>_s<seed>)")
    p.add_argument("--gui", action="store_true", help="open sumo-gui on the finished run's replay")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _config(args: argparse.Namespace) -> RunConfig:
    net = args.net if args.net is not None else default_net()
    method = Method(args.method)
    out = args.out or FsPath("runs") / f"{method.value}_rop{args.rop:g}_v{args.volume:g}_s{args.seed}"
    population = DriverPopulation.load(args.drivers) if args.drivers else DriverPopulation()
    return RunConfig(net_file=net, out_dir=out, method=method, rop=args.rop, volume_veh_h=args.volume,
                     hv_mix=parse_hv_mix(args.hv_mix), duration_s=args.duration, seed=args.seed,
                     population=population, gui=args.gui)


def _summary(run_dir: FsPath, m: dict) -> str:
    def f(x, nd=2):
        return "n/a" if x is None else f"{x:.{nd}f}" if isinstance(x, float) else str(x)
    rows = [
        ("method", m["method"]), ("ROP", f(m["rop"])), ("volume [veh/h/lane]", f(m["volume_veh_h"], 0)),
        ("vehicles departed / arrived", f"{m['vehicles_departed']} / {m['vehicles_arrived']}"),
        ("avg travel speed [m/s]", f(m["avg_travel_speed_mps"])), ("total delay [s]", f(m["total_delay_s"], 1)),
        ("SUMO timeLoss total [s]", f(m["sumo_timeloss_total_s"], 1)), ("min PET [s]", f(m["min_pet_s"])),
        ("PET classes s/g/sl/p", "/".join(str(m["pet_classes"][k]) for k in ("serious", "general", "slight", "potential"))),
        ("low-speed share", f(m["low_speed_share"])), ("collisions (ours / SUMO)", f"{m['collisions']} / {m.get('sumo_collisions', 'n/a')}"),
        ("deadlocks", str(m["deadlocks"])), ("fallbacks", str(m["fallbacks"])),
        ("decision ms p50 / p99", f"{f(m['decision_ms_p50'])} / {f(m['decision_ms_p99'])}"), ("wall time [s]", f(m["wall_time_s"])),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join([f"run directory: {run_dir}"] + [f"  {k:<{w}}  {v}" for k, v in rows])


def cmd_run(argv: list[str]) -> int:
    args = run_parser().parse_args(argv)
    cfg = _config(args)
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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "calibrate":
            from ncl_sumo.calibration.cli import main as calibrate_main
            return calibrate_main(argv[1:])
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
        print(f"ncl_sumo: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ncl_sumo: interrupted; unfinished runs were removed", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

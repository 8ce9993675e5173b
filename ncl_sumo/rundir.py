"""The run directory (SPEC §9): SUMO configs for the run and its replay, atomic completion.

A run is built in a hidden sibling ``.<name>.partial`` and renamed to its final name only
when everything, ``metrics.json`` last, has been written, so an interrupted run never leaves a
directory that looks finished.

A finished run (its ``metrics.json``) is replaced only when asked (``--overwrite``), and then
without a moment in which neither exists: the old run is renamed aside to ``.<name>.old``, the
new one renamed in, then the old one deleted. A kill between the two renames leaves both
complete; the next :func:`prepare` at that name puts the old run back.
"""
from __future__ import annotations

import json
import os
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path as FsPath

from ncl_sumo.errors import UserError

RUN_FILES = frozenset({
    "run.sumocfg", "routes.rou.xml", "vtypes.add.xml", "net.net.xml", "fcd.xml", "tripinfo.xml", "ssm.xml",
    "collisions.xml", "trajectories.csv", "vehicles.csv", "allocations.csv", "metrics.json", "replay.sumocfg",
    "gui.settings.xml", "scenario.json", "sumo.log", "events.csv",
})


def _old(out_dir: FsPath) -> FsPath:
    return out_dir.parent / f".{out_dir.name}.old"


def recover(out_dir: FsPath) -> None:
    """Finish a replacement that a kill interrupted: put the old run back if the new one is not in place."""
    old = _old(out_dir)
    try:
        if old.is_dir() and not old.is_symlink():
            if out_dir.exists():
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(old, out_dir)
    except OSError:
        pass


def check_out(out_dir: FsPath, overwrite: bool = False) -> None:
    """Refuse an ``--out`` that is a file, holds other files, or is a finished run (unless ``overwrite``)."""
    out_dir = FsPath(out_dir)
    recover(out_dir)
    if out_dir.exists() or out_dir.is_symlink():
        if not out_dir.is_dir():
            raise UserError(f"--out: {out_dir} exists and is a file; choose a directory path")
        try:
            names = [p.name for p in out_dir.iterdir()]
        except OSError as exc:
            raise UserError(f"--out: cannot read {out_dir} ({exc.strerror}); choose another directory") from None
        foreign = [n for n in names if n not in RUN_FILES]
        if foreign:
            raise UserError(f"--out: {out_dir} exists and holds files that are not an ncl_sumo run ({foreign[0]}, ...); "
                            "choose a new directory")
        if "metrics.json" in names and not overwrite:
            raise UserError(f"--out: {out_dir} holds a finished run; pass --overwrite to replace it or choose another --out")
    for parent in out_dir.parents:
        if parent.exists():
            if not parent.is_dir():
                raise UserError(f"--out: {parent} is a file, so {out_dir} cannot be created; choose a directory path")
            break


def prepare(out_dir: FsPath, overwrite: bool = False) -> FsPath:
    """Create the partial directory for ``out_dir``; refuse to replace anything that is not a run,
    or a finished run unless ``overwrite``."""
    out_dir = FsPath(out_dir)
    check_out(out_dir, overwrite)
    partial = out_dir.parent / f".{out_dir.name}.partial"
    try:
        out_dir.parent.mkdir(parents=True, exist_ok=True)
        if partial.exists():
            shutil.rmtree(partial)
        partial.mkdir()
        probe = partial / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise UserError(f"--out: cannot write to {out_dir} ({exc.strerror}); choose a writable directory") from None
    return partial


def finalize(partial: FsPath, out_dir: FsPath, metrics: dict) -> None:
    """Write metrics.json and move the finished run into place."""
    tmp = partial / "metrics.json.tmp"
    tmp.write_text(json.dumps(metrics, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, partial / "metrics.json")
    out_dir = FsPath(out_dir)
    old = _old(out_dir)
    if out_dir.exists():
        if old.exists():
            shutil.rmtree(old)
        os.replace(out_dir, old)  # from here until the next rename both runs are complete
        os.replace(partial, out_dir)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(partial, out_dir)


def abandon(partial: FsPath) -> None:
    shutil.rmtree(partial, ignore_errors=True)


def write_config(file: FsPath, options: dict[str, str]) -> None:
    """A SUMO configuration file from ``{option: value}`` (paths relative to the file)."""
    root = ET.Element("configuration")
    for key, value in options.items():
        ET.SubElement(root, key, {"value": value})
    ET.indent(root)
    ET.ElementTree(root).write(file, encoding="unicode", xml_declaration=True)


def sumo_options(duration_s: float, seed: int, step_s: float) -> dict[str, str]:
    """Options of the controlled run; ``sumo -c run.sumocfg`` repeats its SUMO side."""
    return {
        "net-file": "net.net.xml",
        "route-files": "routes.rou.xml",
        "begin": "0",
        "end": f"{duration_s:g}",
        "step-length": f"{step_s:g}",
        "seed": str(seed),
        "fcd-output": "fcd.xml",
        "fcd-output.acceleration": "true",
        "tripinfo-output": "tripinfo.xml",
        "collision.action": "warn",
        "collision.check-junctions": "true",
        # count physical contact only, as our footprint check does (SUMO's default also flags gaps below minGap)
        "collision.mingap-factor": "0",
        "collision-output": "collisions.xml",
        "device.ssm.probability": "1",
        "device.ssm.measures": "TTC DRAC PET",
        "device.ssm.thresholds": "3 3 5",
        "device.ssm.range": "50",
        "device.ssm.extratime": "5",
        "device.ssm.file": "ssm.xml",
        "time-to-teleport": "-1",  # a stuck vehicle must show as a deadlock, not vanish
        "default.speeddev": "0",
        "no-step-log": "true",
        "duration-log.disable": "true",
    }


def write_replay(run_dir: FsPath, duration_s: float, step_s: float) -> None:
    """``sumo-gui -c replay.sumocfg`` replays fcd.xml with vehicles coloured by type."""
    write_config(run_dir / "replay.sumocfg", {
        "net-file": "net.net.xml",
        "additional-files": "vtypes.add.xml",
        "device.fcd-replay.files": "fcd.xml",
        # replayed vehicles must enter exactly when they did, not when SUMO finds it safe
        "insertion-checks": "none",
        "begin": "0",
        "end": f"{duration_s + 1:g}",
        "step-length": f"{step_s:g}",
        "gui-settings-file": "gui.settings.xml",
        "no-step-log": "true",
    })
    # Colour mode 0 = "given vehicle/type/route color": the vTypes carry one colour per driver type.
    (run_dir / "gui.settings.xml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        "<viewsettings>\n"
        '    <scheme name="ncl_sumo">\n'
        '        <vehicles vehicleMode="0" vehicleQuality="2" vehicle_minSize="1.00" vehicle_exaggeration="1.00"\n'
        '                  vehicleName_show="1" vehicleName_size="40.00"/>\n'
        "    </scheme>\n"
        '    <delay value="100"/>\n'
        "</viewsettings>\n")

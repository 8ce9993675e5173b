"""Rebuild the bundled networks from their plain-XML sources with netconvert.

    python tools/build_networks.py            # networks/xxjh.net.xml and networks/tjunction.net.xml

The sources in networks/src/ place the arm nodes at a distance ``ARM``; netconvert cuts the
junction area out of the edges, so a first build measures how much it cut and a second one
moves the arm nodes so that every approach and exit lane is exactly ``--arm-length`` long.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import sumolib

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "networks" / "src"
NETS = ("xxjh", "tjunction")


def _netconvert(name: str, arm_m: float, out: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        nod = Path(tmp) / f"{name}.nod.xml"
        nod.write_text((SRC / f"{name}.nod.xml").read_text().replace('"ARM"', f'"{arm_m:.3f}"').replace('"-ARM"', f'"{-arm_m:.3f}"'))
        cmd = [
            sumolib.checkBinary("netconvert"),
            "--node-files", str(nod),
            "--edge-files", str(SRC / f"{name}.edg.xml"),
            "--connection-files", str(SRC / f"{name}.con.xml"),
            "--no-turnarounds", "true",
            "--junctions.corner-detail", "8",
            "--output-file", str(out),
            "--no-warnings", "false",
        ]
        subprocess.run(cmd, check=True, capture_output=True, text=True)


def build(name: str, arm_length_m: float) -> Path:
    out = ROOT / "networks" / f"{name}.net.xml"
    trial = arm_length_m + 10.0
    _netconvert(name, trial, out)
    net = sumolib.net.readNet(str(out))
    cut = trial - min(e.getLength() for e in net.getEdges())
    _netconvert(name, arm_length_m + cut, out)
    lengths = [round(e.getLength(), 3) for e in sumolib.net.readNet(str(out)).getEdges()]
    if max(abs(x - arm_length_m) for x in lengths) > 0.05:
        sys.exit(f"{name}: edge lengths {lengths} are not {arm_length_m} m; check the sources")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--arm-length", type=float, default=40.0, help="approach and exit lane length [m]")
    args = ap.parse_args()
    for name in NETS:
        print(f"wrote {build(name, args.arm_length).relative_to(ROOT)}")


if __name__ == "__main__":
    main()

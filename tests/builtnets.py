"""Small SUMO nets built with netconvert inside a test (tmp_path), from plain XML written here.

``two_junction_net``: a west-east corridor with two four-arm junctions 80 m apart, J1
``priority`` and J2 ``allway_stop``, one lane per direction (3.2 m), 60 m side arms; area
ids of the two junctions both start at 0. With ``lanes=2`` every edge has two lanes, so that
SUMO's own drivers change lanes.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import sumolib

NODES = {"W": (-60, 0), "J1": (0, 0), "J2": (80, 0), "E": (140, 0),
         "N1": (0, 60), "S1": (0, -60), "N2": (80, 60), "S2": (80, -60)}
TYPES = {"J1": "priority", "J2": "allway_stop"}
LINKS = [("W", "J1", 2), ("J1", "J2", 2), ("J2", "E", 2), ("N1", "J1", 1), ("S1", "J1", 1),
         ("N2", "J2", 1), ("S2", "J2", 1)]


def two_junction_net(directory: Path, lanes: int = 1) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    nod = ["<nodes>"] + [f'  <node id="{n}" x="{x}" y="{y}" type="{TYPES.get(n, "priority")}"/>'
                         for n, (x, y) in NODES.items()] + ["</nodes>"]
    edg = ["<edges>"]
    for a, b, prio in LINKS:
        for f, t in ((a, b), (b, a)):
            edg.append(f'  <edge id="{f}{t}" from="{f}" to="{t}" numLanes="{lanes}" speed="13.89" priority="{prio}"/>')
    edg.append("</edges>")
    (directory / "n.nod.xml").write_text("\n".join(nod) + "\n")
    (directory / "n.edg.xml").write_text("\n".join(edg) + "\n")
    out = directory / f"corridor{lanes}.net.xml"
    subprocess.run([sumolib.checkBinary("netconvert"), "-n", str(directory / "n.nod.xml"),
                    "-e", str(directory / "n.edg.xml"), "-o", str(out), "--no-turnarounds",
                    "--default.lanewidth", "3.2", "--no-warnings"],
                   check=True, capture_output=True)
    return out

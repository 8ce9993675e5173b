"""Rebuild the bundled networks from their plain-XML sources with netconvert.

    python tools/build_networks.py                 # every bundled net (NETS)
    python tools/build_networks.py skewed corridor  # some of them

Each net ``<name>`` has ``networks/src/<name>.nod.xml``, ``.edg.xml`` and (optionally)
``.con.xml``. An *arm node* is a node with a single neighbour (the net's border); every other node
is a junction. netconvert cuts the junction areas out of the edges, so the arm edges come out
shorter than their node distance, and by a different amount per arm when the arms differ in
width or angle. A first build puts every arm node at ``--arm-length + 10`` m from its junction
(along the direction the source gives it; a source may write ``ARM``/``-ARM`` for a coordinate)
and measures each arm's cut; a second build moves each arm node so that every lane of its
approach and exit edges is exactly ``--arm-length`` long. Edges between two junctions (the
corridor's link) are not adjusted: their length is what netconvert leaves of the junction
distance in the source. Per net, what is fixed:

- ``xxjh``, ``tjunction``, ``skewed``, ``fourarm2lane``: every edge is an arm, every lane exactly
  ``--arm-length`` long;
- ``corridor``: the six border arms exactly ``--arm-length``; the link A–B is the 100 m between
  the junction centres minus both junction areas.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import sumolib

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "networks" / "src"
NETS = ("xxjh", "tjunction", "skewed", "fourarm2lane", "corridor", "yjunction", "fivearm")
TOLERANCE_M = 0.05


def _arms(nodes: ET.Element, edges: ET.Element) -> dict[str, tuple[str, float, float]]:
    """arm node id -> (its junction, unit direction from the junction)."""
    xy = {n.get("id"): (float(n.get("x")), float(n.get("y"))) for n in nodes.iter("node")}
    nbrs: dict[str, set[str]] = {k: set() for k in xy}
    for e in edges.iter("edge"):
        nbrs[e.get("from")].add(e.get("to"))
        nbrs[e.get("to")].add(e.get("from"))
    out = {}
    for nid, nb in nbrs.items():
        if len(nb) == 1:
            (j,) = nb
            dx, dy = xy[nid][0] - xy[j][0], xy[nid][1] - xy[j][1]
            d = math.hypot(dx, dy)
            out[nid] = (j, dx / d, dy / d)
    return out


def _read_sources(name: str, trial_m: float) -> tuple[ET.ElementTree, ET.Element]:
    text = (SRC / f"{name}.nod.xml").read_text().replace('"ARM"', f'"{trial_m:.3f}"').replace('"-ARM"', f'"{-trial_m:.3f}"')
    nod = ET.ElementTree(ET.fromstring(text))
    edg = ET.parse(SRC / f"{name}.edg.xml").getroot()
    return nod, edg


def _netconvert(name: str, arm_m: dict[str, float], out: Path) -> None:
    """Build ``name`` with each arm node at ``arm_m[node]`` from its junction."""
    nod, edg = _read_sources(name, 1.0)
    arms = _arms(nod.getroot(), edg)
    xy = {n.get("id"): n for n in nod.getroot().iter("node")}
    for nid, (j, ux, uy) in arms.items():
        jx, jy = float(xy[j].get("x")), float(xy[j].get("y"))
        xy[nid].set("x", f"{jx + ux * arm_m[nid]:.3f}")
        xy[nid].set("y", f"{jy + uy * arm_m[nid]:.3f}")
    with tempfile.TemporaryDirectory() as tmp:
        nod_file = Path(tmp) / f"{name}.nod.xml"
        nod.write(nod_file, encoding="unicode", xml_declaration=True)
        cmd = [
            sumolib.checkBinary("netconvert"),
            "--node-files", str(nod_file),
            "--edge-files", str(SRC / f"{name}.edg.xml"),
            "--no-turnarounds", "true",
            "--junctions.corner-detail", "8",
            "--output-file", str(out),
            "--no-warnings", "false",
        ]
        if (SRC / f"{name}.con.xml").is_file():
            cmd[5:5] = ["--connection-files", str(SRC / f"{name}.con.xml")]
        subprocess.run(cmd, check=True, capture_output=True, text=True)


def _arm_lane_lengths(net: sumolib.net.Net, arms: dict) -> dict[str, list[float]]:
    """arm node -> lengths of every lane of the edges to and from it."""
    out: dict[str, list[float]] = {a: [] for a in arms}
    for e in net.getEdges():
        for end in (e.getFromNode().getID(), e.getToNode().getID()):
            if end in out:
                out[end] += [ln.getLength() for ln in e.getLanes()]
    return out


def build(name: str, arm_length_m: float) -> Path:
    out = ROOT / "networks" / f"{name}.net.xml"
    nod, edg = _read_sources(name, 1.0)
    arms = _arms(nod.getroot(), edg)
    trial = arm_length_m + 10.0
    _netconvert(name, {a: trial for a in arms}, out)
    measured = _arm_lane_lengths(sumolib.net.readNet(str(out)), arms)
    _netconvert(name, {a: arm_length_m + trial - min(measured[a]) for a in arms}, out)
    lengths = _arm_lane_lengths(sumolib.net.readNet(str(out)), arms)
    bad = {a: [round(x, 3) for x in v] for a, v in lengths.items() if max(abs(x - arm_length_m) for x in v) > TOLERANCE_M}
    if bad:
        sys.exit(f"{name}: arm lane lengths {bad} are not {arm_length_m} m; check the sources")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("nets", nargs="*", default=list(NETS), help=f"nets to build (default: {' '.join(NETS)})")
    ap.add_argument("--arm-length", type=float, default=40.0, help="approach and exit lane length at the border [m]")
    args = ap.parse_args()
    unknown = [n for n in args.nets if not (SRC / f"{n}.nod.xml").is_file()]
    if unknown:
        print(f"error: no sources networks/src/{unknown[0]}.nod.xml; known nets: {' '.join(NETS)}", file=sys.stderr)
        sys.exit(2)
    for name in args.nets:
        print(f"wrote {build(name, args.arm_length).relative_to(ROOT)}")


if __name__ == "__main__":
    main()

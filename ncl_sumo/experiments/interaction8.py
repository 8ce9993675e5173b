"""The eight-vehicle interaction of paper Fig. 7, as a hand-written route file on the XXJH net.

One CAV (v0000) is alone in its stream (east → west) and the first to reach the junction; the
other seven come in two fuller, mutually compatible approaches (four north → south, three
south → north), both crossing the lone vehicle's path. FCFS-style Batch lets v0000 pass first;
the NCL game can instead give right of way to the fuller approaches (F6).

Vehicle ids follow departure order (v0000 departs first), which is how the paper numbers them.
Seed 0 is the exact schedule below; seed k > 0 delays each approach's start and stretches its
headways by a seeded random amount (v0000 stays first), so that several seeds give a CI.

:func:`run_with_routes` writes the route file and hands it to ``ncl_sumo.run.run`` as
``RunConfig.route_file``, the only difference to a normal run.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path as FsPath

import numpy as np
import sumolib

from ncl_sumo.config import RunConfig
from ncl_sumo.demand import route_choices, vtype_elements
from ncl_sumo.errors import UserError
from ncl_sumo.world import Scenario

# (from lane, to edge, departure times [s]) at seed 0; minimum same-lane headway 2.5 s keeps
# the insertion gap above SUMO's minGap at the CAV's departure speed (3.31 m/s).
LONE = ("E2C_0", "C2W", (0.0,))
PLATOONS = (
    ("N2C_0", "C2S", (0.5, 3.0, 5.5, 8.0)),
    ("S2C_0", "C2N", (1.0, 3.5, 6.0)),
)
HEADWAY_S = 2.5


def schedule(seed: int) -> list[tuple[float, str, str]]:
    """Sorted (depart time [s], from lane, to edge) of the eight vehicles for ``seed``."""
    rng = np.random.default_rng(seed)
    rows = [(LONE[2][0], LONE[0], LONE[1])]
    for lane, to_edge, times in PLATOONS:
        t = np.asarray(times, dtype=float)
        if seed > 0:
            start = t[0] + rng.uniform(0.0, 0.6)
            t = start + np.concatenate([[0.0], np.cumsum(np.diff(t) + rng.uniform(0.0, 0.6, size=t.size - 1))])
        rows.extend((round(float(x), 1), lane, to_edge) for x in t)
    return sorted(rows)


def write_routes(cfg: RunConfig, scenario: Scenario, net: sumolib.net.Net, out_file: FsPath) -> int:
    """Write the eight-vehicle route file (same signature as :func:`ncl_sumo.demand.generate_routes`)."""
    choices = {(c.from_lane, c.edges[1]): c for c in route_choices(scenario, net) if len(c.edges) > 1}
    vtype = cfg.population.cav
    root = ET.Element("routes")
    root.extend(vtype_elements(cfg))
    used = {}
    rows = schedule(cfg.seed)
    for _, lane, to_edge in rows:
        choice = choices.get((lane, to_edge))
        if choice is None:
            raise UserError(f"interaction8 needs the bundled XXJH net (a stream {lane} -> {to_edge}); "
                            f"{FsPath(cfg.net_file).name} has none")
        used[choice.route_id] = choice
    for c in used.values():
        ET.SubElement(root, "route", {"id": c.route_id, "edges": " ".join(c.edges)})
    for i, (t, lane, to_edge) in enumerate(rows):
        ET.SubElement(root, "vehicle", {
            "id": f"v{i:04d}", "type": vtype.name, "route": choices[(lane, to_edge)].route_id, "depart": f"{t:.1f}",
            "departLane": lane.rsplit("_", 1)[1], "departPos": "base", "departSpeed": f"{vtype.v0_mps:.2f}",
        })
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)
    return len(rows)


def run_with_routes(cfg: RunConfig) -> tuple[FsPath, dict]:
    """``ncl_sumo.run.run`` on the eight-vehicle routes instead of random demand."""
    from ncl_sumo.run import run
    from ncl_sumo.scenario import load_scenario

    scenario, net = load_scenario(cfg.net_file)
    out = FsPath(cfg.out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    route_file = out.parent / f".{out.name}.interaction8.rou.xml"
    write_routes(cfg, scenario, net, route_file)
    try:
        return run(replace(cfg, route_file=route_file))
    finally:
        route_file.unlink(missing_ok=True)

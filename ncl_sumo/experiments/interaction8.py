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

Case 3 of the paper (Fig. 14, case ``interaction8h``, demand ``"interaction8h"``) is the same
schedule with human drivers, V1 departing at :data:`LONE_DEPART_H_S` so that it meets the
platoons: V1 (the lone vehicle) is an **aggressive HV** and the seven vehicles of the two
approaches are normal and conservative HVs, fixed by :data:`HETERO_TYPES` per approach and
position in that approach's departure order: north → south normal, normal, conservative,
conservative; south → north normal, normal, conservative. So 4 of the 7 are normal and 3
conservative (the XXJH data has about as many of each, 41 % / 46 %). Why this assignment:

- per approach, not over the global departure order: the two approaches interleave, so
  alternating over the global order would make (seed 0) the north platoon all normal and the
  south one all conservative, and the seed jitter can swap the interleaving, changing one
  vehicle's type with the seed; per approach, each vehicle has the same type at every seed;
- normals first: a normal HV (or CAV) behind a conservative one (v* = 1.6 m/s) is stuck on the
  one-lane approach whatever the controller does (and, at 2.5 s headway, is inserted seconds
  late); alternating normal/conservative made those queued vehicles most of the total delay;
- the platoon leaders are normal: they are the vehicles that meet V1's stream first, so it is
  V1's counterparts that become CAVs.

The case has two points, told apart by their ROP (the only per-point value the route writer
reads; no random draw is involved): ``all-hv`` (ROP 0: every vehicle an HV of its type) and
``cav`` (ROP > 0: exactly the four normal HVs become CAVs; V1 stays an aggressive HV and the
conservative HVs stay). The points' ROP and HV mix state the realised shares (:func:`hetero_shares`),
and the mix names every HV type the routes use, so RunConfig checks that the driver population
has them (their vTypes are written and the HV controller knows them).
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
# Case 3 (Fig. 14): the HV type of V1 and of each approach's vehicles in its own departure order
LONE_TYPE = "aggressive"
HETERO_TYPES = {
    "N2C_0": ("normal", "normal", "conservative", "conservative"),
    "S2C_0": ("normal", "normal", "conservative"),
}
DEMANDS = ("interaction8", "interaction8h")
# Case 3: V1 (aggressive, departing at its v0 = 6.29 m/s) leaves 5 s after the others would have
# let it go first: departing at 0 s like Fig. 7's lone CAV, it cleared the junction at ~8 s, before
# the platoon leaders (3.31 m/s) reached it at ~12 s, so nobody interacted with it. At 5 s it
# reaches the junction as the platoon leaders do (it is then not the first to enter the net).
LONE_DEPART_H_S = 5.0


def schedule(seed: int, lone_depart_s: float | None = None) -> list[tuple[float, str, str]]:
    """Sorted (depart time [s], from lane, to edge) of the eight vehicles for ``seed``
    (``lone_depart_s``: the lone vehicle's departure instead of LONE's)."""
    rng = np.random.default_rng(seed)
    rows = [(LONE[2][0] if lone_depart_s is None else lone_depart_s, LONE[0], LONE[1])]
    for lane, to_edge, times in PLATOONS:
        t = np.asarray(times, dtype=float)
        if seed > 0:
            start = t[0] + rng.uniform(0.0, 0.6)
            t = start + np.concatenate([[0.0], np.cumsum(np.diff(t) + rng.uniform(0.0, 0.6, size=t.size - 1))])
        rows.extend((round(float(x), 1), lane, to_edge) for x in t)
    return sorted(rows)


def hetero_types(rows: list[tuple[float, str, str]], cav: bool) -> list[str]:
    """Case 3 (Fig. 14): the driver-type name per vehicle of ``schedule(seed)`` rows, in their order.

    ``cav=False``: all HVs (V1 aggressive, the others by :data:`HETERO_TYPES`); ``cav=True``:
    the normal HVs are the CAV type ``"cav"``, all others unchanged.
    """
    rank: dict[str, int] = {}
    out = []
    for _, lane, _ in rows:
        k = rank.get(lane, 0)
        rank[lane] = k + 1
        if lane == LONE[0]:
            name = LONE_TYPE
        elif lane in HETERO_TYPES and k < len(HETERO_TYPES[lane]):
            name = HETERO_TYPES[lane][k]
        else:  # pragma: no cover - schedule() gives each approach exactly its HETERO_TYPES count
            raise ValueError(f"interaction8h: no driver type for vehicle {k} of {lane}")
        out.append("cav" if cav and name == "normal" else name)
    return out


def hetero_shares(cav: bool) -> tuple[float, tuple[tuple[str, float], ...]]:
    """(ROP, HV mix) that the routes of Case 3 realise: the honest CasePoint values of a point."""
    names = hetero_types(schedule(0), cav)
    hv = [n for n in names if n != "cav"]
    order = [n for n in ("aggressive", "normal", "conservative") if n in hv]
    return (len(names) - len(hv)) / len(names), tuple((n, hv.count(n) / len(hv)) for n in order)


def write_routes(cfg: RunConfig, scenario: Scenario, net: sumolib.net.Net, out_file: FsPath,
                 demand: str = "interaction8") -> int:
    """Write the eight-vehicle route file (same signature as :func:`ncl_sumo.demand.generate_routes`).

    ``demand="interaction8"``: every vehicle is the CAV type (Fig. 7). ``"interaction8h"``: the
    heterogeneous HVs of Case 3 (Fig. 14), with the normal HVs replaced by CAVs when ``cfg.rop > 0``.
    """
    if demand not in DEMANDS:
        raise UserError(f"unknown eight-vehicle demand {demand!r}; choose from {', '.join(DEMANDS)}")
    choices = {(c.from_lane, c.edges[1]): c for c in route_choices(scenario, net) if len(c.edges) > 1}
    rows = schedule(cfg.seed, LONE_DEPART_H_S if demand == "interaction8h" else None)
    if demand == "interaction8":
        vtypes = [cfg.population.cav] * len(rows)
    else:
        names = hetero_types(rows, cav=cfg.rop > 0.0)
        mix = {n for n, _ in cfg.hv_mix}
        missing = sorted({n for n in names if n != "cav"} - mix)
        if missing:
            raise UserError(f"interaction8h: the routes use HV type(s) {', '.join(missing)} that the run's HV mix "
                            f"({', '.join(sorted(mix))}) does not name")
        vtypes = [cfg.population.cav if n == "cav" else cfg.population.hv(n) for n in names]
    root = ET.Element("routes")
    root.extend(vtype_elements(cfg))
    used = {}
    for _, lane, to_edge in rows:
        choice = choices.get((lane, to_edge))
        if choice is None:
            raise UserError(f"{demand} needs the bundled XXJH net (a stream {lane} -> {to_edge}); "
                            f"{FsPath(cfg.net_file).name} has none")
        used[choice.route_id] = choice
    for c in used.values():
        ET.SubElement(root, "route", {"id": c.route_id, "edges": " ".join(c.edges)})
    for i, ((t, lane, to_edge), vtype) in enumerate(zip(rows, vtypes)):
        ET.SubElement(root, "vehicle", {
            "id": f"v{i:04d}", "type": vtype.name, "route": choices[(lane, to_edge)].route_id, "depart": f"{t:.1f}",
            "departLane": lane.rsplit("_", 1)[1], "departPos": "base", "departSpeed": f"{vtype.v0_mps:.2f}",
        })
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)
    return len(rows)


def run_with_routes(cfg: RunConfig, demand: str = "interaction8") -> tuple[FsPath, dict]:
    """``ncl_sumo.run.run`` on the eight-vehicle routes (``demand``, see :func:`write_routes`) instead of random demand."""
    from ncl_sumo.run import run
    from ncl_sumo.scenario import load_scenario

    scenario, net = load_scenario(cfg.net_file)
    out = FsPath(cfg.out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    route_file = out.parent / f".{out.name}.{demand}.rou.xml"
    write_routes(cfg, scenario, net, route_file, demand)
    try:
        return run(replace(cfg, route_file=route_file))
    finally:
        route_file.unlink(missing_ok=True)

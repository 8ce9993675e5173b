"""Demand: vTypes and random arrivals per incoming lane (SPEC §1).

Each fringe incoming lane (one whose edge starts at the network's edge) receives a Poisson
stream of ``volume_veh_h`` vehicles per hour, split over the movements it feeds by turning
shares (equal unless given). Each vehicle is a CAV with probability ``rop``, otherwise an HV whose
type is drawn from the HV mix. Vehicles are written one by one (not as ``<flow>``) so that each
carries its own type and departure speed ``v0``; ids follow departure order (``v0000`` entered
first), which is what the paper's figures number vehicles by.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import sumolib

from ncl_sumo.config import STEP_S, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, DriverType, RunConfig
from ncl_sumo.world import Scenario


@dataclass(frozen=True)
class RouteChoice:
    route_id: str
    edges: tuple[str, ...]
    from_lane: str
    share: float


def _fringe_in(edge) -> bool:
    return len(edge.getFromNode().getIncoming()) == 0 or all(
        e.getFromNode() == edge.getToNode() for e in edge.getFromNode().getIncoming())


def route_choices(scenario: Scenario, net: sumolib.net.Net, turn_shares: dict[str, float] | None = None) -> list[RouteChoice]:
    """One route per (fringe lane, movement at its first controlled junction).

    Past the first junction a route continues along the straightest connection until it
    leaves the network, so nets with several junctions get through-routes too.
    """
    turn_shares = turn_shares or {}
    controlled = {j.junction_id: j for j in scenario.junctions}
    choices: list[RouteChoice] = []
    for junction in scenario.junctions:
        for st in junction.streams:
            edge = net.getLane(st.from_lane).getEdge()
            if not _fringe_in(edge):
                continue
            edges = [edge.getID(), net.getLane(st.to_lane).getEdge().getID()]
            seen = set(edges)
            while True:
                node_id = net.getEdge(edges[-1]).getToNode().getID()
                if node_id not in controlled:
                    break
                nxt = [s for s in controlled[node_id].streams if net.getLane(s.from_lane).getEdge().getID() == edges[-1]]
                if not nxt:
                    break
                nxt.sort(key=lambda s: (s.direction != "s", s.stream_id))
                e = net.getLane(nxt[0].to_lane).getEdge().getID()
                if e in seen:
                    break
                edges.append(e)
                seen.add(e)
            choices.append(RouteChoice(f"r{len(choices)}", tuple(edges), st.from_lane, turn_shares.get(st.stream_id, 1.0)))
    return choices


def vtype_elements(cfg: RunConfig) -> list[ET.Element]:
    types: list[DriverType] = [cfg.population.cav, *cfg.population.hv_types]
    out = []
    for t in types:
        out.append(ET.Element("vType", {
            "id": t.name, "maxSpeed": f"{t.vstar_mps:.3f}", "speedDev": "0", "sigma": "0",
            "length": f"{VEHICLE_LENGTH_M}", "width": f"{VEHICLE_WIDTH_M}", "minGap": "2.0",
            "accel": "2.0", "decel": "4.0", "emergencyDecel": "4.0",
            "color": ",".join(str(c) for c in t.color), "guiShape": "passenger",
        }))
    return out


def write_vtypes(cfg: RunConfig, out_file: FsPath) -> None:
    root = ET.Element("additional")
    root.extend(vtype_elements(cfg))
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)


def generate_routes(cfg: RunConfig, scenario: Scenario, net: sumolib.net.Net, out_file: FsPath) -> int:
    """Write the route file for ``cfg``; returns the number of vehicles.

    Each incoming lane draws from its own two random streams, both spawned from ``cfg.seed``
    and the lane's rank: one for its arrivals (gap, movement), one for its vehicles' types
    (two uniforms per vehicle: CAV if the first is below ``rop``, else the HV type at the
    second in the mix's cumulative shares). So a lane's first vehicles do not depend on how
    long the run is or on the other lanes (the first 60 s of a 300 s run are the 60 s run),
    and a vehicle keeps its arrival and movement when only ``rop`` or the mix changes.
    """
    choices = route_choices(scenario, net, dict(cfg.turn_shares))
    lanes = sorted({c.from_lane for c in choices})
    mix_names = [n for n, _ in cfg.hv_mix]
    mix_cdf = np.cumsum([s for _, s in cfg.hv_mix])
    mix_cdf = mix_cdf / mix_cdf[-1]
    streams = np.random.SeedSequence(cfg.seed).spawn(len(lanes))
    arrivals: list[tuple[float, str, RouteChoice, DriverType]] = []
    for lane, seq in zip(lanes, streams):
        arrival_seq, type_seq = seq.spawn(2)
        rng, type_rng = np.random.default_rng(arrival_seq), np.random.default_rng(type_seq)
        opts = [c for c in choices if c.from_lane == lane]
        p = np.array([c.share for c in opts])
        p = p / p.sum()
        t = 0.0
        while cfg.volume_veh_h > 0:
            t += rng.exponential(3600.0 / cfg.volume_veh_h)
            if t >= cfg.duration_s:
                break
            choice = opts[int(rng.choice(len(opts), p=p))]
            u_cav, u_type = type_rng.random(2)
            if u_cav < cfg.rop:
                vtype = cfg.population.cav
            else:
                vtype = cfg.population.hv(mix_names[min(int(np.searchsorted(mix_cdf, u_type, side="right")), len(mix_names) - 1)])
            arrivals.append((round(t / STEP_S) * STEP_S, lane, choice, vtype))
    arrivals.sort(key=lambda a: (a[0], a[1]))
    root = ET.Element("routes")
    root.extend(vtype_elements(cfg))
    for c in choices:
        ET.SubElement(root, "route", {"id": c.route_id, "edges": " ".join(c.edges)})
    for i, (t, lane, choice, vtype) in enumerate(arrivals):
        ET.SubElement(root, "vehicle", {
            "id": f"v{i:04d}", "type": vtype.name, "route": choice.route_id, "depart": f"{t:.1f}",
            "departLane": lane.rsplit("_", 1)[1], "departPos": "base", "departSpeed": f"{vtype.v0_mps:.2f}",
        })
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)
    return len(arrivals)


def adopt_routes(cfg: RunConfig, route_file: FsPath, out_file: FsPath) -> int:
    """Use a prepared route file (e.g. a hand-built interaction case) with this run's vTypes.

    Vehicles must name one of the configured types (``cav`` or an HV type); their ``vType``
    definitions are replaced by the configured ones so that v* and colours stay consistent.
    """
    from ncl_sumo.errors import UserError

    try:
        root = ET.parse(route_file).getroot()
    except (OSError, ET.ParseError) as exc:
        raise UserError(f"route file {route_file}: unreadable ({exc})") from None
    known = {cfg.population.cav.name, *(t.name for t in cfg.population.hv_types)}
    for v in root.iter("vehicle"):
        if v.get("type") not in known:
            raise UserError(f"route file {route_file}: vehicle {v.get('id')} has type {v.get('type')!r}; "
                            f"use one of {sorted(known)}")
    for vt in list(root.iter("vType")):
        root.remove(vt)
    for k, el in enumerate(vtype_elements(cfg)):
        root.insert(k, el)
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)
    return sum(1 for _ in root.iter("vehicle"))


def write_recorded_routes(cfg: RunConfig, cars: list[tuple[str, str, RouteChoice, float, float, float]],
                          out_file: FsPath) -> int:
    """The recorded demand as a route file: each car at its recorded time, position and speed on its route.

    ``cars``: (vehicle id, vType name, route, depart time [s], depart position of the front
    bumper on the route's first lane [m], depart speed [m/s]). The speed is capped at the type's
    v* (SUMO refuses a departure above the vType's maxSpeed); times are rounded to the step.
    """
    types = {t.name: t for t in (cfg.population.cav, *cfg.population.hv_types)}
    used = sorted({c[2].route_id for c in cars})
    by_id = {c[2].route_id: c[2] for c in cars}
    root = ET.Element("routes")
    root.extend(vtype_elements(cfg))
    for rid in used:
        ET.SubElement(root, "route", {"id": rid, "edges": " ".join(by_id[rid].edges)})
    for vid, vtype, choice, t, pos, v in sorted(cars, key=lambda c: (round(c[3] / STEP_S), c[0])):
        ET.SubElement(root, "vehicle", {
            "id": vid, "type": vtype, "route": choice.route_id, "depart": f"{round(t / STEP_S) * STEP_S:.1f}",
            "departLane": choice.from_lane.rsplit("_", 1)[1], "departPos": f"{max(pos, 0.0):.2f}",
            "departSpeed": f"{min(max(v, 0.0), types[vtype].vstar_mps):.2f}",
        })
    ET.indent(root)
    ET.ElementTree(root).write(out_file, encoding="unicode", xml_declaration=True)
    return len(cars)

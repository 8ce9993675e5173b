"""``python -m ncl_sumo import-map MAP.osm --out DIR``: a Lanelet2 map → a SUMO net (plain XML + netconvert).

How the map becomes a net (each step a pure function of :class:`LaneletMapData`):

1. **Junction lanelets.** A lanelet is *inside a junction* when a predecessor of it branches
   (≥ 2 successors), a successor of it merges (≥ 2 predecessors), or it overlaps another lanelet
   that is neither its predecessor nor its successor by more than ``overlap_m2``. Junction
   lanelets linked by succession or by overlap form one junction (one SUMO node).
2. **Edges.** The other lanelets chain into edges: A continues into B when B is A's only
   successor and A is B's only predecessor. An edge's shape is its chain's centre line, its one
   lane as wide as the lanelets' mean bound distance (``spreadType="center"``, so the lane runs
   on the centre line). An edge ends at the junction its last lanelet leads into, or at a dead
   end node.
3. **Connections.** Every sequence of junction lanelets from an edge's last lanelet to another
   edge's first is one connection, its centre line the internal lane's ``shape``.
4. **Junction type** from the regulatory elements of the junction's lanelets and of the edges
   entering it: ``all_way_stop`` (or a stop sign on every entry) → ``allway_stop``; a
   right-of-way element → ``priority`` (edges of ``right_of_way`` lanelets priority 3, of ``yield``
   lanelets 1, else 2); stop signs on some entries → ``priority_stop``; none →
   ``right_before_left``. A traffic light is refused (ncl_sumo coordinates unsignalized junctions).
5. **netconvert** with the map's coordinates kept (``--offset.disable-normalization``), so
   tracks recorded in the map's frame line up with the net.

What is not converted faithfully (written to ``import.json`` as notes when met): lanelets
side by side in one direction become parallel one-lane edges, not one multi-lane edge, so
lane changes between them are not possible; a lane that forks before the junction (a turn
pocket) joins the junction; a roundabout becomes one junction per entry/exit merge, linked by
ring edges; lanelets in a closed loop without a junction are dropped; areas, crosswalks and
speed limits are ignored (SUMO's default 13.89 m/s; ncl_sumo drives at each type's v*).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path as FsPath

import numpy as np

from ncl_sumo.errors import UserError
from ncl_sumo.maps.lanelet_map import INTERACTION_ORIGIN, Lanelet, LaneletMapData, read_lanelet_map

DEFAULT_SPEED_MPS = 13.89


@dataclass(frozen=True)
class ImportSettings:
    overlap_m2: float = 0.5  # smaller overlaps of lanelet polygons are drawing slivers at shared bounds
    corner_detail: int = 8  # netconvert's junction corner points
    max_connection_lanelets: int = 12  # a longer chain of junction lanelets is not one movement


@dataclass(frozen=True, eq=False)
class EdgePlan:
    edge_id: str
    lanelets: tuple[int, ...]
    shape_m: np.ndarray
    width_m: float
    from_node: str
    to_node: str
    priority: int = 2


@dataclass(frozen=True, eq=False)
class ConnectionPlan:
    from_edge: str
    to_edge: str
    lanelets: tuple[int, ...]
    shape_m: np.ndarray


@dataclass(frozen=True)
class NodePlan:
    node_id: str
    x_m: float
    y_m: float
    node_type: str
    lanelets: tuple[int, ...] = ()  # junction lanelets (empty for dead ends)


@dataclass(frozen=True, eq=False)
class NetPlan:
    nodes: tuple[NodePlan, ...]
    edges: tuple[EdgePlan, ...]
    connections: tuple[ConnectionPlan, ...]
    notes: tuple[str, ...]

    @property
    def junctions(self) -> tuple[NodePlan, ...]:
        return tuple(n for n in self.nodes if n.lanelets)


def _polygon(ll):
    from shapely.geometry import Polygon
    return Polygon(np.vstack([ll.left_m, ll.right_m[::-1]])).buffer(0)


def junction_lanelets(data: LaneletMapData, overlap_m2: float) -> tuple[set[int], list[tuple[int, int]]]:
    """(lanelets inside a junction, overlapping pairs) — step 1 of the module docstring."""
    from shapely.strtree import STRtree
    succ, pred = data.successors, data.predecessors()
    inside = {i for i in data.lanelets
              if any(len(succ[p]) >= 2 for p in pred[i]) or any(len(pred[s]) >= 2 for s in succ[i])}
    ids = list(data.lanelets)
    polys = [_polygon(data.lanelets[i]) for i in ids]
    tree = STRtree(polys)
    pairs = []
    for a, pa in enumerate(polys):
        for b in tree.query(pa):
            b = int(b)
            if b <= a:
                continue
            ia, ib = ids[a], ids[b]
            if ib in succ[ia] or ia in succ[ib]:
                continue
            if pa.intersection(polys[b]).area > overlap_m2:
                pairs.append((ia, ib))
                inside.update((ia, ib))
    return inside, pairs


def _concat(lines: list[np.ndarray]) -> np.ndarray:
    out = [lines[0]]
    for line in lines[1:]:
        out.append(line[1:] if np.hypot(*(line[0] - out[-1][-1])) < 1e-6 else line)
    return np.vstack(out)


def _components(members: set[int], links: list[tuple[int, int]]) -> dict[int, int]:
    parent = {i: i for i in members}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for a, b in links:
        if a in parent and b in parent:
            parent[find(a)] = find(b)
    roots = sorted({find(i) for i in members})
    rank = {r: k for k, r in enumerate(roots)}
    return {i: rank[find(i)] for i in members}


def _junction_type(regs: set[str], entry_regs: dict[str, set[str]], lanelets: tuple[int, ...]) -> str:
    if "traffic_light" in regs:
        raise UserError(f"map: the junction of lanelets {', '.join(map(str, lanelets[:4]))}… has a traffic light; "
                        "import-map converts unsignalized junctions only")
    if "all_way_stop" in regs or (entry_regs and all("stop_sign" in r for r in entry_regs.values())):
        return "allway_stop"
    if regs & {"right_of_way", "yield"}:
        return "priority"
    if "stop_sign" in regs:
        return "priority_stop"
    return "right_before_left"


@dataclass(frozen=True, eq=False)
class _Junctions:
    """Step 1's result with the lanelet graph: the junction lanelets and the junction each belongs to."""

    lanes: dict[int, Lanelet]
    succ: dict[int, tuple[int, ...]]
    pred: dict[int, tuple[int, ...]]
    inside: set[int]
    junction_of: dict[int, int]  # junction lanelet → junction index
    j_ids: list[str]


def _find_junctions(data: LaneletMapData, settings: ImportSettings) -> _Junctions:
    """Step 1: the junction lanelets, grouped into junctions (refused when there is none)."""
    succ, pred = data.successors, data.predecessors()
    inside, overlaps = junction_lanelets(data, settings.overlap_m2)
    if not inside:
        raise UserError(f"map {data.source}: no junction (no lanelet branches, merges or crosses another); "
                        "import-map needs an intersection")
    links = [(a, b) for a in inside for b in succ[a] if b in inside] + overlaps
    junction_of = _components(inside, links)
    j_ids = [f"J{k}" for k in range(max(junction_of.values()) + 1)]
    return _Junctions(data.lanelets, succ, pred, inside, junction_of, j_ids)


def _chains(jn: _Junctions) -> tuple[list[list[int]], list[int]]:
    """Step 2: the lanelets outside junctions chained; (chains, lanelets in none: closed loops)."""
    succ, pred, inside = jn.succ, jn.pred, jn.inside
    outside = [i for i in jn.lanes if i not in inside]

    def continues(a: int, b: int) -> bool:
        return b not in inside and succ[a] == (b,) and pred[b] == (a,)
    starts = [i for i in outside if not any(continues(p, i) for p in pred[i])]
    chains: list[list[int]] = []
    seen: set[int] = set()
    for s in starts:
        chain = [s]
        while len(succ[chain[-1]]) == 1 and continues(chain[-1], succ[chain[-1]][0]) and succ[chain[-1]][0] not in chain:
            chain.append(succ[chain[-1]][0])
        chains.append(chain)
        seen.update(chain)
    return chains, [i for i in outside if i not in seen]


def _end_node(jn: _Junctions, touched: list[int], point: np.ndarray, dead_end_id: str,
              ends: dict[str, list[np.ndarray]], nodes: list[NodePlan]) -> str:
    """The node at one end of an edge: the first junction it touches (``point`` joins its ends), else a new dead end."""
    if touched:
        node = jn.j_ids[touched[0]]
        ends[node].append(point)
        return node
    nodes.append(NodePlan(dead_end_id, float(point[0]), float(point[1]), "dead_end"))
    return dead_end_id


def _chain_width(jn: _Junctions, chain: list[int]) -> float:
    """The lanelets' mean bound distance, weighted by length [m]."""
    lengths = np.array([jn.lanes[i].length_m for i in chain])
    return float(np.average([jn.lanes[i].width_m for i in chain], weights=np.maximum(lengths, 1e-6)))


def _plan_edges(jn: _Junctions, chains: list[list[int]], nodes: list[NodePlan], ends: dict[str, list[np.ndarray]],
                notes: list[str]) -> list[EdgePlan]:
    """Step 2: one edge per chain (its dead-end nodes appended to ``nodes``, its junction ends to ``ends``)."""
    edges: list[EdgePlan] = []
    for chain in chains:
        eid = f"ll{chain[0]}"
        shape = _concat([jn.lanes[i].centre_m for i in chain])
        into = sorted({jn.junction_of[s] for s in jn.succ[chain[-1]] if s in jn.inside})
        outof = sorted({jn.junction_of[p] for p in jn.pred[chain[0]] if p in jn.inside})
        if len(into) > 1 or len(outof) > 1:
            notes.append(f"edge {eid} touches several junctions at one end; kept the first")
        to_node = _end_node(jn, into, shape[-1], f"{eid}_end", ends, nodes)
        from_node = _end_node(jn, outof, shape[0], f"{eid}_start", ends, nodes)
        if from_node == to_node:
            notes.append(f"edge {eid} leaves and re-enters junction {from_node}; dropped")
            continue
        edges.append(EdgePlan(eid, tuple(chain), shape, _chain_width(jn, chain), from_node, to_node))
    return edges


def _plan_connections(jn: _Junctions, edges: list[EdgePlan], max_lanelets: int) -> list[ConnectionPlan]:
    """Step 3: every sequence of junction lanelets from an edge's last lanelet to another edge's first."""
    first_of = {e.lanelets[0]: e.edge_id for e in edges}
    connections: list[ConnectionPlan] = []
    for e in edges:
        stack = [[s] for s in jn.succ[e.lanelets[-1]] if s in jn.inside]
        while stack:
            seq = stack.pop()
            for nxt in jn.succ[seq[-1]]:
                if nxt in jn.inside:
                    if nxt not in seq and len(seq) < max_lanelets:
                        stack.append(seq + [nxt])
                elif nxt in first_of:
                    connections.append(ConnectionPlan(e.edge_id, first_of[nxt], tuple(seq),
                                                      _concat([jn.lanes[i].centre_m for i in seq])))
    return connections


def _entry_regulations(jn: _Junctions, entering: list[EdgePlan], connections: list[ConnectionPlan]) -> dict[str, set[str]]:
    """Per edge entering a junction: the regulations of its lanelets and of its connections' lanelets."""
    return {e.edge_id: set().union(*(jn.lanes[i].regulations for i in e.lanelets),
                                   *(jn.lanes[i].regulations for c in connections if c.from_edge == e.edge_id
                                     for i in c.lanelets)) for e in entering}


def _entry_priority(regs: set[str], jtype: str) -> int:
    """Step 4's edge priority: 3 on a right-of-way entry, 1 on one that yields (or stops at a priority_stop), else 2."""
    if "right_of_way" in regs:
        return 3
    return 1 if ("yield" in regs or "stop_sign" in regs and jtype == "priority_stop") else 2


def _junction_nodes(jn: _Junctions, edges: list[EdgePlan], connections: list[ConnectionPlan],
                    ends: dict[str, list[np.ndarray]]) -> tuple[list[NodePlan], dict[str, int]]:
    """Step 4: (one node per junction, typed from the regulations; the priorities of the edges entering them)."""
    members: dict[str, list[int]] = {j: [] for j in jn.j_ids}
    for i, k in jn.junction_of.items():
        members[jn.j_ids[k]].append(i)
    nodes: list[NodePlan] = []
    prio: dict[str, int] = {}
    for j in jn.j_ids:
        entry_regs = _entry_regulations(jn, [e for e in edges if e.to_node == j], connections)
        regs = set().union(*(jn.lanes[i].regulations for i in members[j]), *entry_regs.values())
        jtype = _junction_type(regs, entry_regs, tuple(sorted(members[j])))
        for eid, r in entry_regs.items():
            prio[eid] = _entry_priority(r, jtype)
        xy = np.mean(ends[j], axis=0) if ends[j] else np.mean([jn.lanes[i].centre_m.mean(axis=0) for i in members[j]], axis=0)
        nodes.append(NodePlan(j, float(xy[0]), float(xy[1]), jtype, tuple(sorted(members[j]))))
    return nodes, prio


def plan_net(data: LaneletMapData, settings: ImportSettings = ImportSettings()) -> NetPlan:
    """Nodes, edges and connections of the net (module docstring, steps 1–4)."""
    jn = _find_junctions(data, settings)
    notes: list[str] = []
    chains, dropped = _chains(jn)
    if dropped:
        notes.append(f"lanelets in a closed loop without a junction dropped: {sorted(dropped)}")
    nodes: list[NodePlan] = []
    ends: dict[str, list[np.ndarray]] = {j: [] for j in jn.j_ids}
    edges = _plan_edges(jn, chains, nodes, ends, notes)
    connections = _plan_connections(jn, edges, settings.max_connection_lanelets)
    if not connections:
        raise UserError(f"map {data.source}: no movement leads through a junction from one lanelet chain to another")
    junction_nodes, prio = _junction_nodes(jn, edges, connections, ends)
    nodes += junction_nodes
    edges = [EdgePlan(e.edge_id, e.lanelets, e.shape_m, e.width_m, e.from_node, e.to_node, prio.get(e.edge_id, 2))
             for e in edges]
    if len(jn.j_ids) > 1:
        notes.append(f"{len(jn.j_ids)} junctions; every one is converted, each with its own type")
    used = {e.from_node for e in edges} | {e.to_node for e in edges}
    return NetPlan(tuple(n for n in nodes if n.node_id in used), tuple(edges), tuple(connections), tuple(notes))


def _shape(xy: np.ndarray) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in xy)


def write_plain_xml(plan: NetPlan, out_dir: FsPath, stem: str) -> tuple[FsPath, FsPath, FsPath]:
    """``<stem>.nod.xml``, ``.edg.xml``, ``.con.xml`` in ``out_dir``."""
    nod = ET.Element("nodes")
    for n in plan.nodes:
        ET.SubElement(nod, "node", {"id": n.node_id, "x": f"{n.x_m:.3f}", "y": f"{n.y_m:.3f}", "type": n.node_type})
    edg = ET.Element("edges")
    for e in plan.edges:
        ET.SubElement(edg, "edge", {"id": e.edge_id, "from": e.from_node, "to": e.to_node, "numLanes": "1",
                                    "speed": f"{DEFAULT_SPEED_MPS}", "priority": str(e.priority), "width": f"{e.width_m:.3f}",
                                    "spreadType": "center", "shape": _shape(e.shape_m)})
    con = ET.Element("connections")
    for c in plan.connections:
        ET.SubElement(con, "connection", {"from": c.from_edge, "to": c.to_edge, "fromLane": "0", "toLane": "0",
                                          "shape": _shape(c.shape_m)})
    files = []
    for root, kind in ((nod, "nod"), (edg, "edg"), (con, "con")):
        ET.indent(root)
        f = out_dir / f"{stem}.{kind}.xml"
        ET.ElementTree(root).write(f, encoding="unicode", xml_declaration=True)
        files.append(f)
    return files[0], files[1], files[2]


def run_netconvert(nod: FsPath, edg: FsPath, con: FsPath, out: FsPath, corner_detail: int = 8) -> None:
    import sumolib
    cmd = [sumolib.checkBinary("netconvert"), "--node-files", str(nod), "--edge-files", str(edg),
           "--connection-files", str(con), "--no-turnarounds", "true", "--offset.disable-normalization", "true",
           "--junctions.corner-detail", str(corner_detail), "--output-file", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = next((ln for ln in proc.stderr.splitlines() if "Error" in ln), proc.stderr.strip()[-200:])
        raise UserError(f"netconvert failed on the converted map: {msg}")


@dataclass(frozen=True)
class ImportResult:
    net_file: FsPath
    plain_files: tuple[FsPath, FsPath, FsPath]
    plan: NetPlan


def import_map(map_file: FsPath | str, out_dir: FsPath | str, origin_latlon: tuple[float, float] = INTERACTION_ORIGIN,
               settings: ImportSettings = ImportSettings()) -> ImportResult:
    """Convert ``map_file`` into ``out_dir/<stem>.net.xml`` with its plain XML and ``import.json``."""
    data = read_lanelet_map(map_file, origin_latlon)
    plan = plan_net(data, settings)
    out_dir = FsPath(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {out_dir}: cannot create it ({exc.strerror})") from None
    stem = FsPath(map_file).stem
    plain = write_plain_xml(plan, out_dir, stem)
    net = out_dir / f"{stem}.net.xml"
    run_netconvert(*plain, net, settings.corner_detail)
    summary = {"map": str(map_file), "origin_latlon": list(origin_latlon), "net": net.name,
               "junctions": [{"id": n.node_id, "type": n.node_type, "lanelets": list(n.lanelets)} for n in plan.junctions],
               "edges": [{"id": e.edge_id, "lanelets": list(e.lanelets), "width_m": round(e.width_m, 3),
                          "priority": e.priority} for e in plan.edges],
               "connections": [{"from": c.from_edge, "to": c.to_edge, "lanelets": list(c.lanelets)} for c in plan.connections],
               "settings": asdict(settings), "notes": list(plan.notes)}
    (out_dir / "import.json").write_text(json.dumps(summary, indent=1) + "\n")
    return ImportResult(net, plain, plan)


def parse_origin(text: str) -> tuple[float, float]:
    try:
        lat, lon = (float(x) for x in text.split(","))
    except ValueError:
        raise UserError(f"--origin must be LAT,LON in degrees (e.g. 0,0), got {text!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise UserError(f"--origin {text}: latitude must be in [-90, 90] and longitude in [-180, 180]")
    return lat, lon


def parser() -> argparse.ArgumentParser:
    from ncl_sumo.cli_args import OneLineParser
    p = OneLineParser(prog="python -m ncl_sumo import-map", description=(
        "Convert a Lanelet2 map (.osm) into a SUMO net (.net.xml plus its plain XML sources, built with netconvert)."))
    p.add_argument("map", type=FsPath, help="Lanelet2 .osm map")
    p.add_argument("--out", type=FsPath, required=True, help="output directory")
    p.add_argument("--origin", default="0,0",
                   help="projection origin LAT,LON [deg] (default 0,0: the INTERACTION dataset's convention)")
    return p


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    res = import_map(args.map, args.out, parse_origin(args.origin))
    kinds = ", ".join(f"{n.node_id} {n.node_type}" for n in res.plan.junctions)
    print(f"wrote {res.net_file} ({len(res.plan.edges)} edges, {len(res.plan.connections)} connections; junctions: {kinds})")
    for note in res.plan.notes:
        print(f"note: {note}")
    return 0

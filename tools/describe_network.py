"""Print the streams and the conflict matrix of SUMO nets, as ncl_sumo derives them.

    python tools/describe_network.py > networks/README.md              (every bundled net, one section each)
    python tools/describe_network.py networks/skewed.net.xml          (some nets)

Everything comes from ``ncl_sumo.scenario.load_scenario``: the same code the simulation uses.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ncl_sumo.errors import UserError  # noqa: E402
from ncl_sumo.scenario import _junction_connections, load_scenario  # noqa: E402


def _source_note(net_file: Path) -> str:
    """The leading comment of the net's node source (networks/src/<name>.nod.xml), if there is one."""
    src = ROOT / "networks" / "src" / f"{net_file.name.split('.')[0]}.nod.xml"
    m = re.search(r"<!--(.*?)-->", src.read_text(), re.S) if src.is_file() else None
    return " ".join(m.group(1).split()) if m else ""


def counts(net_file: Path) -> list[tuple[str, str, int, int, int, int]]:
    """(junction, type, streams, crossings, merges, diverges) per controlled junction."""
    scenario, net = load_scenario(net_file)
    return [(j.junction_id, net.getNode(j.junction_id).getType(), len(j.streams),
             sum(c.kind == "crossing" for c in j.conflicts), sum(c.kind == "merge" for c in j.conflicts),
             sum(1 for a in j.streams for b in j.streams if a.stream_id < b.stream_id and a.from_lane == b.from_lane))
            for j in scenario.junctions]


def describe(net_file: Path) -> str:
    scenario, net = load_scenario(net_file)
    out = [f"## {net_file.name}", ""]
    note = _source_note(net_file)
    if note:
        out += [f"*Source:* {note}", ""]
    for j in scenario.junctions:
        node = net.getNode(j.junction_id)
        conns = _junction_connections(node)
        idx = {st.stream_id: k for k, st in enumerate(j.streams)}
        out += [f"Junction `{j.junction_id}` (type `{node.getType()}`): {len(j.streams)} streams, "
                f"{sum(c.kind == 'crossing' for c in j.conflicts)} crossing conflicts, "
                f"{sum(c.kind == 'merge' for c in j.conflicts)} merges, "
                f"{sum(1 for a in j.streams for b in j.streams if a.stream_id < b.stream_id and a.from_lane == b.from_lane)}"
                " diverges.", "",
                "| # | stream (from lane → to lane) | direction | path [m] | junction s-range [m] |", "|---|---|---|---|---|"]
        for k, st in enumerate(j.streams):
            out.append(f"| {k} | `{st.from_lane}` → `{st.to_lane}` | {st.direction} | {st.path.length_m:.1f} | "
                       f"{st.junction_in_s_m:.1f}–{st.junction_out_s_m:.1f} |")
        out += ["", "Conflict matrix: `X` crossing, `M` merge, `D` diverge (same entry lane, no conflict area), "
                "`f` SUMO foes whose swept paths do not touch, `.` none.", "",
                "| | " + " | ".join(str(k) for k in range(len(j.streams))) + " |",
                "|---" * (len(j.streams) + 1) + "|"]
        cell = {}
        for c in j.conflicts:
            a, b = idx[c.stream_a], idx[c.stream_b]
            cell[(a, b)] = cell[(b, a)] = "X" if c.kind == "crossing" else "M"
        for a, sa in enumerate(j.streams):
            row = []
            for b, sb in enumerate(j.streams):
                if a == b:
                    row.append("–")
                elif (a, b) in cell:
                    row.append(cell[(a, b)])
                elif sa.from_lane == sb.from_lane:
                    row.append("D")
                elif node.areFoes(conns[a].getJunctionIndex(), conns[b].getJunctionIndex()):
                    row.append("f")
                else:
                    row.append(".")
            out.append(f"| **{a}** | " + " | ".join(row) + " |")
        out += ["", "Conflict areas (arc length on each stream's path):", "",
                "| area | kind | stream a | s-range a [m] | stream b | s-range b [m] |", "|---|---|---|---|---|---|"]
        for c in j.conflicts:
            out.append(f"| {c.area_id} | {c.kind} | {idx[c.stream_a]} | {c.s_in_a_m:.1f}–{c.s_out_a_m:.1f} | "
                       f"{idx[c.stream_b]} | {c.s_in_b_m:.1f}–{c.s_out_b_m:.1f} |")
        out.append("")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("nets", type=Path, nargs="*", help="nets to describe (default: every bundled net)")
    args = ap.parse_args()
    if not args.nets:
        sys.path.insert(0, str(ROOT / "tools"))
        from build_networks import NETS
        args.nets = [ROOT / "networks" / f"{n}.net.xml" for n in NETS]
    missing = [n for n in args.nets if not n.is_file()]
    if missing:
        print(f"error: no such net {missing[0]}", file=sys.stderr)
        sys.exit(2)
    shown = " ".join(str(n.resolve().relative_to(ROOT)) if n.resolve().is_relative_to(ROOT) else str(n) for n in args.nets)
    rows = [f"| [{n.name}](#{n.name.replace('.', '')}) | `{jid}` | {typ} | {ns} | {nx} | {nm} | {nd} |"
            for n in args.nets for jid, typ, ns, nx, nm, nd in counts(n)]
    sections = [describe(n) for n in args.nets]  # everything read before anything is printed
    print("# Bundled networks\n")
    print("Built from the plain-XML sources in `src/` by `python tools/build_networks.py` (every border approach and "
          "exit lane 40 m, lane width 3.2 m); this page by `python tools/describe_network.py > networks/README.md` "
          f"(nets: {shown}).\n")
    print("| net | junction | type | streams | crossings | merges | diverges |\n|---|---|---|---|---|---|---|")
    print("\n".join(rows) + "\n")
    print("Lengths and s-ranges are on the vehicles' expected paths: SUMO's lane centre lines with the corners of "
          "the internal lanes rounded (`ncl_sumo.geometry.SMOOTHING_M`), so a turn is ~0.2 m shorter than SUMO's "
          "lane lengths.\n")
    print("\n".join(sections))

if __name__ == "__main__":
    try:
        main()
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)

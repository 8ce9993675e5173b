"""``python -m ncl_sumo validate TRACKS.csv --map MAP.osm``: how close is the simulation to the recording?

1. The map is converted (:mod:`.net_import`) into ``OUT/net/``.
2. The recorded demand (:mod:`.recorded`) is simulated twice, each run in its own process:
   ``hv_game`` — every car an HV of its calibrated type (``--drivers``; ``--rop 0``) playing the
   non-cooperative game; ``sumo`` — SUMO's own drivers (``--method sumo``), same cars, same types.
   ``--runs DIR ...`` compares finished runs instead.
3. Recording and runs go through the same measurement: each track (a run's via ``export-tracks``)
   is matched to its route on the net and measured along the route's path (a simulated run only
   up to the recording's last time stamp: what the recording could have seen):

   - **travel time** [s]: from ``SEGMENT_M`` before the junction entry to ``SEGMENT_M`` past its
     exit, for tracks that cover both;
   - **speed profile** [m/s]: speed at ``PROFILE_M`` positions relative to the junction entry; the
     distance is the mean over positions of the per-position distance;
   - **PET** [s]: :func:`ncl_sumo.metrics.pet.pet_pairs` at the net's conflict areas (≤ 5 s);
   - **accepted gap** [s]: at each conflict area, from a car's entry to the next entry of a car
     of the other stream, ≤ ``GAP_WINDOW_S`` (the lag the first car accepted by going first);
   - **crossing order**: for every pair of cars at an area that both recording and run have,
     whether the same car went first; the distance is the share of pairs whose order flipped.

   Per metric the two-sample 1-Wasserstein distance and the Kolmogorov–Smirnov statistic
   (``scipy.stats``), and a figure. ``validate.md`` has the table and the figures.

A recorded car is identified in a run by its vehicle id (``t<track id>``) or, for a run that was
exported to make the recording, by its exported track id, so a run compared with its own
export gives distances of exactly zero.
"""
from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo.errors import UserError

SEGMENT_M = 15.0
PROFILE_M = np.arange(-20.0, 22.0, 2.0)
GAP_WINDOW_S = 10.0
METRICS = ("travel_time_s", "speed_profile_mps", "pet_s", "accepted_gap_s", "crossing_order")


@dataclass(frozen=True, eq=False)
class Measured:
    """What one data set (recording or run) shows, keyed by recorded track id where per car."""

    travel_time_s: pd.Series  # by track id
    speed_profile_mps: pd.DataFrame  # rows: track id, columns: PROFILE_M
    pet_s: np.ndarray
    accepted_gap_s: np.ndarray
    order: dict[tuple[int, str, str], str]  # (area index, car a, car b) with a < b -> the car that went first
    n_tracks: int


def measure(matched, scenario, id_of=lambda tid: tid) -> Measured:
    """:class:`Measured` of matched tracks (:func:`ncl_sumo.maps.recorded.match_tracks`)."""
    from ncl_sumo.maps.recorded import frenet_tables
    from ncl_sumo.metrics.pet import area_crossings, pet_pairs
    streams = {s.stream_id: s for j in scenario.junctions for s in j.streams}
    conflicts = [c for j in scenario.junctions for c in j.conflicts]
    travel, profile = {}, {}
    for m in matched:
        if not m.streams:
            continue
        sid, off = m.streams[0]
        st = streams[sid]
        s, t, v = m.s_m, m.track.t_s, m.track.speed_mps
        mono = np.maximum.accumulate(s)  # arc length as a function of time, for interpolation
        a, b = off + st.junction_in_s_m - SEGMENT_M, off + st.junction_out_s_m + SEGMENT_M
        tid = id_of(m.track.track_id)
        if mono[0] <= a and mono[-1] >= b:
            travel[tid] = float(np.interp(b, mono, t) - np.interp(a, mono, t))
        grid = off + st.junction_in_s_m + PROFILE_M
        row = np.interp(grid, mono, v)
        row[(grid < mono[0]) | (grid > mono[-1])] = np.nan
        profile[tid] = row
    traj, veh = frenet_tables(matched, id_of=id_of)
    pairs = pet_pairs(traj, veh, conflicts) if len(traj) else pd.DataFrame(columns=["pet_s", "first_id", "second_id"])
    cross = area_crossings(traj, veh, conflicts) if len(traj) else pd.DataFrame()
    gaps: list[float] = []
    order: dict[tuple[int, str, str], str] = {}
    if len(cross):
        keyed = cross.assign(_key=list(zip(cross["junction"], cross["area_id"])))
        for k, (_, grp) in enumerate(keyed.groupby("_key", sort=True)):
            sts = grp["stream"].unique()
            if len(sts) != 2:
                continue
            ent = {st: grp[grp["stream"] == st].sort_values("entry_s") for st in sts}
            for me, other in ((sts[0], sts[1]), (sts[1], sts[0])):
                e_other = ent[other]["entry_s"].to_numpy(float)
                for vid, e in zip(ent[me]["veh_id"], ent[me]["entry_s"].to_numpy(float)):
                    nxt = np.searchsorted(e_other, e, side="right")
                    if nxt < len(e_other) and e_other[nxt] - e <= GAP_WINDOW_S:
                        gaps.append(float(e_other[nxt] - e))
                    for ovid, oe in zip(ent[other]["veh_id"], e_other):
                        if abs(oe - e) <= GAP_WINDOW_S and str(vid) < str(ovid):
                            order[(k, str(vid), str(ovid))] = str(vid) if e < oe else str(ovid)
    prof = pd.DataFrame.from_dict(profile, orient="index", columns=list(PROFILE_M)) if profile else \
        pd.DataFrame(columns=list(PROFILE_M))
    return Measured(pd.Series(travel, dtype=float), prof, pairs["pet_s"].to_numpy(float), np.array(gaps), order,
                    len(matched))


def _two_sample(a: np.ndarray, b: np.ndarray) -> tuple[float | None, float | None, float | None]:
    from scipy.stats import ks_2samp, wasserstein_distance
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if not len(a) or not len(b):
        return None, None, None
    with warnings.catch_warnings():  # "exact calculation unsuccessful, switching to asymp": the answer is still right
        warnings.simplefilter("ignore", RuntimeWarning)
        ks = ks_2samp(a, b)
    return float(wasserstein_distance(a, b)), float(ks.statistic), float(ks.pvalue)


def compare(rec: Measured, sim: Measured) -> list[dict]:
    """One row per metric: sample sizes, means, Wasserstein, KS statistic and p-value."""
    rows = []
    for name, a, b in (("travel_time_s", rec.travel_time_s.to_numpy(), sim.travel_time_s.to_numpy()),
                       ("pet_s", rec.pet_s, sim.pet_s), ("accepted_gap_s", rec.accepted_gap_s, sim.accepted_gap_s)):
        w, d, p = _two_sample(a, b)
        rows.append({"metric": name, "n_recorded": int(np.isfinite(a).sum()), "n_simulated": int(np.isfinite(b).sum()),
                     "mean_recorded": _mean(a), "mean_simulated": _mean(b), "wasserstein": w, "ks": d, "ks_p": p})
    per = [_two_sample(rec.speed_profile_mps[c].to_numpy(float), sim.speed_profile_mps[c].to_numpy(float))
           for c in PROFILE_M if c in rec.speed_profile_mps and c in sim.speed_profile_mps]
    per = [x for x in per if x[0] is not None]
    ra, sa = rec.speed_profile_mps.to_numpy(float).ravel(), sim.speed_profile_mps.to_numpy(float).ravel()
    rows.append({"metric": "speed_profile_mps", "n_recorded": len(rec.speed_profile_mps),
                 "n_simulated": len(sim.speed_profile_mps), "mean_recorded": _mean(ra), "mean_simulated": _mean(sa),
                 "wasserstein": float(np.mean([x[0] for x in per])) if per else None,
                 "ks": float(np.mean([x[1] for x in per])) if per else None, "ks_p": None})
    common = sorted(set(rec.order) & set(sim.order))
    flipped = sum(rec.order[k] != sim.order[k] for k in common)
    rows.append({"metric": "crossing_order", "n_recorded": len(rec.order), "n_simulated": len(sim.order),
                 "mean_recorded": None, "mean_simulated": None,
                 "wasserstein": flipped / len(common) if common else None, "ks": None, "ks_p": None,
                 "pairs_compared": len(common), "pairs_flipped": int(flipped)})
    return rows


def _mean(x) -> float | None:
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if len(x) else None


def figures(rec: Measured, sims: dict[str, Measured], out: FsPath) -> list[FsPath]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    files = []
    for name, label, get in (("travel_time_s", "travel time [s]", lambda m: m.travel_time_s.to_numpy()),
                             ("pet_s", "PET [s]", lambda m: m.pet_s),
                             ("accepted_gap_s", "accepted gap [s]", lambda m: m.accepted_gap_s)):
        fig, ax = plt.subplots(figsize=(5, 3.4))
        for lab, m, style in [("recording", rec, "k-")] + [(k, v, "--") for k, v in sims.items()]:
            x = np.sort(np.asarray(get(m), float))
            if len(x):
                ax.step(x, np.arange(1, len(x) + 1) / len(x), style, where="post", label=f"{lab} (n={len(x)})")
        ax.set_xlabel(label)
        ax.set_ylabel("share ≤ x")
        ax.legend(fontsize=8)
        fig.tight_layout()
        files.append(out / f"{name}.png")
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for lab, m, style in [("recording", rec, "k-")] + [(k, v, "--") for k, v in sims.items()]:
        if len(m.speed_profile_mps):
            ax.plot(PROFILE_M, m.speed_profile_mps.mean(axis=0).to_numpy(float), style, label=lab)
    ax.axvline(0.0, color="grey", lw=0.5)
    ax.set_xlabel("position relative to the junction entry [m]")
    ax.set_ylabel("mean speed [m/s]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(out / "speed_profile_mps.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 3.4))
    labels, same = [], []
    for lab, m in sims.items():
        common = set(rec.order) & set(m.order)
        labels.append(lab)
        same.append(sum(rec.order[k] == m.order[k] for k in common) / len(common) if common else np.nan)
    ax.bar(labels, same, color="tab:blue")
    ax.set_ylim(0, 1)
    ax.set_ylabel("pairs crossing in the recorded order")
    fig.tight_layout()
    files.append(out / "crossing_order.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def _fmt(x, nd: int = 3) -> str:
    return "–" if x is None else f"{x:.{nd}f}" if isinstance(x, float) else str(x)


def report(tables: dict[str, list[dict]], header: list[str], figs: list[FsPath]) -> str:
    lines = ["# Validation against the recording", "", *header, ""]
    for lab, rows in tables.items():
        lines += [f"## {lab}", "", "| metric | n rec. | n sim. | mean rec. | mean sim. | Wasserstein | KS D | KS p |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            extra = f" ({r['pairs_flipped']} of {r['pairs_compared']} pairs flipped)" if r["metric"] == "crossing_order" else ""
            lines.append(f"| {r['metric']}{extra} | {r['n_recorded']} | {r['n_simulated']} | {_fmt(r['mean_recorded'])} | "
                         f"{_fmt(r['mean_simulated'])} | {_fmt(r['wasserstein'])} | {_fmt(r['ks'])} | {_fmt(r['ks_p'])} |")
        lines.append("")
    lines += ["Wasserstein: 1-Wasserstein distance in the metric's unit (speed profile: mean over the positions "
              f"{PROFILE_M[0]:g}…{PROFILE_M[-1]:g} m from the junction entry; crossing order: share of the pairs both "
              "have whose order flipped). KS: two-sample Kolmogorov–Smirnov statistic and p-value (scipy.stats).", ""]
    lines += [f"![{f.stem}]({f.name})" for f in figs]
    return "\n".join(lines) + "\n"


def _simulate(label: str, net: FsPath, tracks: FsPath, out: FsPath, method: str, drivers: FsPath | None,
              duration_s: float, seed: int) -> FsPath:
    cmd = [sys.executable, "-m", "ncl_sumo", "--net", str(net), "--demand", str(tracks), "--rop", "0",
           "--method", method, "--duration", f"{duration_s:.1f}", "--seed", str(seed), "--out", str(out),
           "--overwrite", "--quiet"]
    if drivers is not None:
        cmd += ["--drivers", str(drivers)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["no message"])[-1]
        raise UserError(f"the {label} run failed: {msg}")
    return out


def _run_matched(run_dir: FsPath, scenario, routes, recorded_ids: set[str], until_s: float):
    from ncl_sumo.calibration.export import run_tracks
    from ncl_sumo.calibration.loader import tracks_from_table
    from ncl_sumo.maps.recorded import match_tracks, vehicle_id
    table, truth = run_tracks(run_dir)
    table = table[table["timestamp_ms"] <= until_s * 1000.0 + 1.0]  # only what the recording could have seen
    buf = io.StringIO()  # as export-tracks writes it (4 decimals), so a run and its own export measure alike
    table.to_csv(buf, index=False, float_format="%.4f")
    buf.seek(0)
    tracks = tracks_from_table(pd.read_csv(buf))
    back = {vehicle_id(t): t for t in recorded_ids}
    veh_of = dict(zip(truth["track_id"].astype(str), truth["veh_id"].astype(str)))
    matched, _ = match_tracks(tracks, routes)
    return matched, lambda tid: back.get(veh_of.get(tid, ""), tid)


def validate(tracks_file: FsPath, map_file: FsPath, out_dir: FsPath, drivers: FsPath | None = None,
             origin_latlon: tuple[float, float] = (0.0, 0.0), runs: list[FsPath] | None = None, seed: int = 0,
             extra_s: float = 30.0) -> tuple[FsPath, dict[str, list[dict]]]:
    from ncl_sumo.calibration.loader import load_tracks
    from ncl_sumo.maps.net_import import import_map
    from ncl_sumo.maps.recorded import match_tracks, route_geometries
    from ncl_sumo.scenario import load_scenario
    out_dir = FsPath(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"--out {out_dir} is a file; give a directory")
    tracks = load_tracks([tracks_file])
    imported = import_map(map_file, out_dir / "net", origin_latlon)
    scenario, net = load_scenario(imported.net_file)
    routes = route_geometries(scenario, net)
    matched, skipped = match_tracks(tracks, routes)
    if not matched:
        raise UserError(f"no track of {tracks_file} follows a route of the map's net; is it the recording's map "
                        "(and --origin)?")
    rec = measure(matched, scenario)
    ids = {m.track.track_id for m in matched}
    t0 = min(float(t.t_s[0]) for t in tracks)
    span_s = max(float(t.t_s[-1]) for t in tracks) - t0
    until_s = span_s if not runs else np.inf  # a run made from the recording's demand starts at its t0
    if runs:
        run_dirs = {FsPath(r).name: FsPath(r) for r in runs}
    else:
        duration = span_s + extra_s
        run_dirs = {lab: _simulate(lab, imported.net_file, FsPath(tracks_file), out_dir / "runs" / lab, method, drivers,
                                   duration, seed)
                    for lab, method in (("hv_game", "ncl"), ("sumo", "sumo"))}
    sims, tables = {}, {}
    for lab, rd in run_dirs.items():
        m, id_of = _run_matched(rd, scenario, routes, ids, until_s)
        sims[lab] = measure(m, scenario, id_of)
        tables[lab] = compare(rec, sims[lab])
    figs = figures(rec, sims, out_dir)
    header = [f"Recording: `{tracks_file}` ({len(tracks)} tracks, {len(matched)} on a route of the net, "
              f"{len(skipped)} not)", f"Map: `{map_file}` → `{imported.net_file.name}` (junctions: "
              + ", ".join(f"{n.node_id} {n.node_type}" for n in imported.plan.junctions) + ")",
              f"Drivers: `{drivers}`" if drivers else "Drivers: the paper's types (Tables 1 and 3), each car the type "
              "whose v* is nearest its free speed",
              "Runs: " + ", ".join(f"{lab} = `{rd}`" for lab, rd in run_dirs.items())]
    (out_dir / "validate.md").write_text(report(tables, header, figs))
    (out_dir / "validate.json").write_text(json.dumps({"tables": tables, "skipped": skipped}, indent=1) + "\n")
    return out_dir / "validate.md", tables


def parser() -> argparse.ArgumentParser:
    from ncl_sumo.cli_args import OneLineParser, _path
    p = OneLineParser(prog="python -m ncl_sumo validate", description=(
        "Simulate a recording's cars on its Lanelet2 map with the HV game and with SUMO's drivers and compare both "
        "with the recording (travel times, speed profiles, PET, accepted gaps, crossing order); writes validate.md."))
    p.add_argument("tracks", type=_path("TRACKS"), help="recorded tracks, INTERACTION CSV layout")
    p.add_argument("--map", type=_path("--map"), required=True, help="the site's Lanelet2 .osm map")
    p.add_argument("--drivers", type=_path("--drivers"), default=None,
                   help="driver_types.json of 'calibrate' (its vehicles.csv gives each track's type)")
    p.add_argument("--origin", default="0,0", help="map projection origin LAT,LON (default 0,0, INTERACTION)")
    p.add_argument("--out", type=_path("--out"), default=FsPath("validate"), help="output directory (default validate/)")
    p.add_argument("--runs", type=_path("--runs"), nargs="+", default=None,
                   help="compare these finished run directories instead of simulating")
    p.add_argument("--seed", type=int, default=0, help="SUMO's seed (default 0)")
    return p


def main(argv: list[str]) -> int:
    from ncl_sumo.maps.net_import import parse_origin
    args = parser().parse_args(argv)
    md, tables = validate(args.tracks, args.map, args.out, args.drivers, parse_origin(args.origin), args.runs, args.seed)
    for lab, rows in tables.items():
        print(f"{lab}: " + ", ".join(f"{r['metric']} W={_fmt(r['wasserstein'])}" for r in rows))
    print(f"wrote {md}")
    return 0

"""Recorded tracks on a net: each track's route, its position along the route's path, its driver type.

A track takes the route (:func:`ncl_sumo.demand.route_choices`: one per fringe lane and movement)
whose path it follows most closely (smallest mean lateral offset of its front-bumper positions
over the part of the path it covers; a track that never reached the junction fits every route of
its lane equally and takes the first, marked ``ambiguous``); a track farther than ``max_offset_m`` on average from
every route, or covering less than ``min_cover_m`` of it, is left out with the reason. Times
are shifted so that the recording starts at 0 (``t0_s``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import sumolib

from ncl_sumo.calibration.loader import Track
from ncl_sumo.demand import RouteChoice, route_choices
from ncl_sumo.geometry import Path
from ncl_sumo.scenario import lanes_path
from ncl_sumo.world import Scenario

MAX_OFFSET_M = 1.5  # a mean lateral offset beyond this: the track did not drive that route
MIN_COVER_M = 5.0
AMBIGUOUS_M = 0.05  # routes that fit within this of the best are indistinguishable


@dataclass(frozen=True, eq=False)
class MatchedTrack:
    track: Track
    route: RouteChoice
    path: Path
    streams: tuple[tuple[str, float], ...]  # (stream id, s offset of its path on the route's path)
    s_m: np.ndarray
    d_m: np.ndarray
    first_lane_length_m: float
    ambiguous: bool = False  # another route fits as well (a track that never reached the junction)


@dataclass(frozen=True, eq=False)
class RouteGeometry:
    choice: RouteChoice
    path: Path
    streams: tuple[tuple[str, float], ...]
    first_lane_length_m: float


def route_geometries(scenario: Scenario, net: sumolib.net.Net) -> list[RouteGeometry]:
    from ncl_sumo.simulation import route_lanes  # read-only use of the loop's lane walk
    by_pair = {(st.from_lane, st.to_lane): st for j in scenario.junctions for st in j.streams}
    out = []
    for c in route_choices(scenario, net):
        lanes = route_lanes(net, c.edges, int(c.from_lane.rsplit("_", 1)[1]))
        path = lanes_path(net, lanes)
        real = [(k, ln) for k, ln in enumerate(lanes) if not ln.startswith(":")]
        streams = tuple((by_pair[(a, b)].stream_id, float(path.lane_start_s_m[k]))
                        for (k, a), (_, b) in zip(real, real[1:]) if (a, b) in by_pair)
        out.append(RouteGeometry(c, path, streams, float(net.getLane(lanes[0]).getLength())))
    return out


def match_tracks(tracks: list[Track], routes: list[RouteGeometry], max_offset_m: float = MAX_OFFSET_M,
                 min_cover_m: float = MIN_COVER_M) -> tuple[list[MatchedTrack], dict[str, str]]:
    """(matched tracks, {track id: why it was left out})."""
    matched, skipped = [], {}
    for tr in tracks:
        best = None
        errs = []
        for rg in routes:
            s, d = rg.path.to_frenet(tr.xy_m)
            on = (s > 0.5) & (s < rg.path.length_m - 0.5)
            if on.sum() < 2 or s[on].max() - s[on].min() < min_cover_m:
                continue
            err = float(np.mean(np.abs(d[on])))
            errs.append(err)
            if best is None or err < best[0]:
                best = (err, rg, s, d)
        if best is None or best[0] > max_offset_m:
            skipped[tr.track_id] = ("follows no route of the net" if best is None else
                                    f"{best[0]:.1f} m off the nearest route on average")
            continue
        _, rg, s, d = best
        ambiguous = sum(e <= best[0] + AMBIGUOUS_M for e in errs) > 1
        matched.append(MatchedTrack(tr, rg.choice, rg.path, rg.streams, s, d, rg.first_lane_length_m, ambiguous))
    return matched, skipped


def frenet_tables(matched: list[MatchedTrack], id_of=lambda tid: tid, vtype_of=lambda tid: "recorded",
                  t0_s: float = 0.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(trajectory table ``time_s, veh_id, vtype, s_m, d_m, speed_mps``, vehicles table
    ``veh_id, stream, s_offset_m, length_m``) in the layout of :mod:`ncl_sumo.metrics.pet`."""
    traj, veh = [], []
    for m in matched:
        vid = id_of(m.track.track_id)
        traj.append(pd.DataFrame({"time_s": m.track.t_s - t0_s, "veh_id": vid, "vtype": vtype_of(m.track.track_id),
                                  "s_m": m.s_m, "d_m": m.d_m, "speed_mps": m.track.speed_mps}))
        for sid, off in m.streams:
            veh.append({"veh_id": vid, "stream": sid, "s_offset_m": off, "length_m": m.track.length_m})
    cols = ["veh_id", "stream", "s_offset_m", "length_m"]
    if not traj:
        return pd.DataFrame(columns=["time_s", "veh_id", "vtype", "s_m", "d_m", "speed_mps"]), pd.DataFrame(columns=cols)
    return pd.concat(traj, ignore_index=True), pd.DataFrame(veh, columns=cols)


def track_types(tracks: list[Track], population, drivers_file=None) -> dict[str, str]:
    """Driver type name per track: the calibration's cluster (``vehicles.csv`` beside the drivers file,
    columns ``track_id, cluster``) when it names the track, else the HV type whose v* is nearest the
    track's free speed (95th percentile of its speed), the feature the calibration clusters on."""
    from pathlib import Path as FsPath
    assigned: dict[str, str] = {}
    if drivers_file is not None:
        f = FsPath(drivers_file).with_name("vehicles.csv")
        if f.is_file():
            try:
                tab = pd.read_csv(f, dtype={"track_id": str})
            except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError):
                tab = pd.DataFrame()
            if {"track_id", "cluster"} <= set(tab.columns):
                known = {t.name for t in population.hv_types}
                assigned = {str(k): str(v) for k, v in zip(tab["track_id"], tab["cluster"]) if str(v) in known}
    hv = list(population.hv_types)
    vstar = np.array([t.vstar_mps for t in hv])
    out = {}
    for tr in tracks:
        name = assigned.get(tr.track_id) or assigned.get(tr.track_id.split("~")[0])
        if name is None:
            name = hv[int(np.argmin(np.abs(vstar - np.percentile(tr.speed_mps, 95))))].name
        out[tr.track_id] = name
    return out


def vehicle_id(track_id: str) -> str:
    """The SUMO vehicle id of a recorded track (``t<id>``; ``:`` of multi-file ids and ``~`` of splits as ``_``)."""
    return "t" + track_id.replace(":", "_").replace("~", "_")


@dataclass(frozen=True)
class RecordedDemand:
    route_file: object  # FsPath
    matched: tuple[MatchedTrack, ...]
    skipped: dict[str, str]
    types: dict[str, str]
    t0_s: float
    last_depart_s: float


def recorded_demand(cfg, tracks_files, out_file, drivers_file=None) -> RecordedDemand:
    """Write the route file of the recorded demand of ``tracks_files`` on ``cfg.net_file``.

    A track is inserted at its first sample; one that starts past its route's first lane (inside
    the junction or beyond) is left out, with the reason in ``skipped``. Each car is a CAV with
    probability ``cfg.rop`` (drawn from ``cfg.seed`` in track order; all at 1, none at 0), else an
    HV of its type (:func:`track_types`).
    """
    from ncl_sumo.calibration.loader import load_tracks
    from ncl_sumo.demand import write_recorded_routes
    from ncl_sumo.errors import UserError
    from ncl_sumo.scenario import load_scenario
    tracks = load_tracks(tracks_files)
    scenario, net = load_scenario(cfg.net_file)
    matched, skipped = match_tracks(tracks, route_geometries(scenario, net))
    types = track_types(tracks, cfg.population, drivers_file)
    t0 = min(float(tr.t_s[0]) for tr in tracks)
    cars, kept = [], []
    u_cav = np.random.default_rng(cfg.seed).random(len(matched))
    for m, u in zip(matched, u_cav):
        if m.s_m[0] > m.first_lane_length_m - 0.5:
            skipped[m.track.track_id] = "starts inside the junction or past its route's first lane"
            continue
        vtype = cfg.population.cav.name if u < cfg.rop else types[m.track.track_id]
        cars.append((vehicle_id(m.track.track_id), vtype, m.route, float(m.track.t_s[0]) - t0, float(m.s_m[0]),
                     float(m.track.speed_mps[0])))
        kept.append(m)
    if not cars:
        raise UserError(f"none of the {len(tracks)} recorded tracks can be inserted on {cfg.net_file} "
                        f"(e.g. track {next(iter(skipped))}: {next(iter(skipped.values()))}); "
                        "is the map the recording's, with the same --origin?")
    write_recorded_routes(cfg, cars, out_file)
    return RecordedDemand(out_file, tuple(kept), skipped, types, t0, max(c[3] for c in cars))


def recorded_demand_config(cfg, tracks_file, drivers_file=None):
    """``cfg`` with the recorded demand of ``tracks_file`` as its route file (``--demand``); says on
    stderr how many tracks were left out and why (the first reason)."""
    import atexit
    import dataclasses
    import shutil
    import sys
    import tempfile
    from pathlib import Path as FsPath
    tmp = FsPath(tempfile.mkdtemp(prefix="ncl_sumo_demand_"))
    atexit.register(shutil.rmtree, tmp, True)
    dem = recorded_demand(cfg, [tracks_file], tmp / "recorded.rou.xml", drivers_file)
    if dem.skipped:
        tid, why = next(iter(dem.skipped.items()))
        print(f"ncl_sumo: note: {len(dem.skipped)} of {len(dem.skipped) + len(dem.matched)} recorded tracks left out "
              f"(e.g. track {tid}: {why})", file=sys.stderr)
    return dataclasses.replace(cfg, route_file=dem.route_file)

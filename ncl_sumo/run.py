"""One simulation run end to end: scenario → demand → loop → outputs → metrics.json."""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from ncl_sumo import __version__, rundir, settings
from ncl_sumo.config import STEP_S, RunConfig
from ncl_sumo.controllers.registry import build_controllers
from ncl_sumo.demand import adopt_routes, generate_routes, write_vtypes
from ncl_sumo.scenario import load_scenario
from ncl_sumo.simulation import LoopResult, run_loop
from ncl_sumo.sumo_io import relocate_output_header
from ncl_sumo.world import Scenario


def scenario_json(scenario: Scenario) -> dict:
    return {"net_file": scenario.net_file, "junctions": [{
        "junction_id": j.junction_id,
        "streams": [{"stream_id": s.stream_id, "from_lane": s.from_lane, "to_lane": s.to_lane, "via": list(s.via_lanes),
                     "direction": s.direction, "path_length_m": round(s.path.length_m, 3),
                     "junction_in_s_m": round(s.junction_in_s_m, 3), "junction_out_s_m": round(s.junction_out_s_m, 3)}
                    for s in j.streams],
        "conflicts": [{"area_id": c.area_id, "kind": c.kind, "stream_a": c.stream_a, "stream_b": c.stream_b,
                       "s_in_a_m": round(c.s_in_a_m, 3), "s_out_a_m": round(c.s_out_a_m, 3),
                       "s_in_b_m": round(c.s_in_b_m, 3), "s_out_b_m": round(c.s_out_b_m, 3),
                       "touching": c.touching} for c in j.conflicts],
    } for j in scenario.junctions]}


def _percentile(x: np.ndarray, q: float) -> float | None:
    return round(float(np.percentile(x, q)), 4) if x.size else None


def write_outputs(run_dir: FsPath, res: LoopResult) -> None:
    if res.trajectories is not None:  # else the loop streamed them to trajectories.csv
        res.trajectories.to_csv(run_dir / "trajectories.csv", index=False, float_format="%.4f")
    if run_dir.name.startswith(".") and run_dir.name.endswith(".partial"):  # SUMO's headers name the final run
        final = run_dir.parent / run_dir.name[1:-len(".partial")]
        for name in ("fcd.xml", "tripinfo.xml", "ssm.xml", "collisions.xml"):
            relocate_output_header(run_dir / name, run_dir, final)
    res.vehicles.to_csv(run_dir / "vehicles.csv", index=False, float_format="%.4f")
    pd.DataFrame(res.event_rows, columns=["time_s", "event", "count"]).to_csv(run_dir / "events.csv", index=False)
    rows = [{"time_s": round(t, 3), "junction": j, "stream": s, "level_k": k} for t, j, alloc in res.allocations
            for s, k in sorted(alloc.items())]
    pd.DataFrame(rows, columns=["time_s", "junction", "stream", "level_k"]).to_csv(run_dir / "allocations.csv", index=False)


def _optimal_bound(run_dir: FsPath, separation_s: float) -> float | None:
    """:func:`ncl_sumo.models.optimal.bound_from_run` [s], rounded; None if the run has no
    completed trip through a conflict area (nothing to bound)."""
    from ncl_sumo.models.optimal import InfeasibleSchedule, bound_from_run
    try:
        value = bound_from_run(run_dir, separation_s=separation_s)
    except InfeasibleSchedule:  # the relaxed programme has no infeasible input; never seen
        return None
    return round(float(value), 3) if np.isfinite(value) else None


def run(cfg: RunConfig, progress=None) -> tuple[FsPath, dict]:
    """Run one simulation into ``cfg.out_dir``; returns (run directory, metrics)."""
    from ncl_sumo.metrics.safety import blocking_spans
    from ncl_sumo.metrics.summary import compute_metrics

    t_start = time.perf_counter()
    rundir.check_out(cfg.out_dir, cfg.overwrite)  # before any work: a finished run is kept unless --overwrite
    scenario, net = load_scenario(cfg.net_file)
    cav_ctrl, hv_ctrl = build_controllers(cfg.method, scenario, cfg.settings)
    partial = rundir.prepare(cfg.out_dir, cfg.overwrite)
    try:
        shutil.copyfile(cfg.net_file, partial / "net.net.xml")
        if cfg.route_file is not None:
            n_veh = adopt_routes(cfg, cfg.route_file, partial / "routes.rou.xml")
        else:
            n_veh = generate_routes(cfg, scenario, net, partial / "routes.rou.xml")
        write_vtypes(cfg, partial / "vtypes.add.xml")
        rundir.write_config(partial / "run.sumocfg", rundir.sumo_options(cfg.duration_s, cfg.seed, STEP_S))
        rundir.write_replay(partial, cfg.duration_s, STEP_S)
        (partial / "scenario.json").write_text(json.dumps(scenario_json(scenario), indent=1) + "\n")
        res = run_loop(cfg, scenario, net, partial, cav_ctrl, hv_ctrl, progress=progress)
        write_outputs(partial, res)
        conflicts = [c for j in scenario.junctions for c in j.conflicts]
        spans = blocking_spans(conflicts, {s.stream_id: (s.junction_in_s_m, s.junction_out_s_m)
                                           for j in scenario.junctions for s in j.streams})
        data = compute_metrics(res.trajectory_metrics if res.trajectory_metrics is not None else res.trajectories,
                               res.vehicles, conflicts,
                               partial / "tripinfo.xml", partial / "ssm.xml", partial / "collisions.xml",
                               junction_spans=spans)
        metrics = {
            "method": cfg.method.value, "rop": cfg.rop, "volume_veh_h": cfg.volume_veh_h, "seed": cfg.seed,
            "duration_s": cfg.duration_s, "hv_mix": dict(cfg.hv_mix), "net": FsPath(cfg.net_file).name,
            "vehicles_generated": n_veh, **data,
            "fallbacks": int(res.events.get("fallback", 0)),
            "nash_not_converged": int(res.events.get("nash_not_converged", 0)),
            "events": {k: int(v) for k, v in sorted(res.events.items())},
            "wall_time_s": round(time.perf_counter() - t_start, 3),
            "loop_wall_time_s": round(res.wall_time_s, 3),
            "decision_ms_p50": _percentile(res.decision_ms, 50),
            "decision_ms_p99": _percentile(res.decision_ms, 99),
            "ncl_sumo_version": __version__,
            "settings": settings.record(cfg.settings, cfg.method.value),
        }
        separation = settings.effective_separation(cfg.method.value, cfg.settings)
        if cfg.rop == 1.0 and separation is not None:  # 100 % CAV: the minimum-delay bound of this demand
            metrics["optimal_delay_s"] = _optimal_bound(partial, separation)
        if cfg.hv_mix_given is not None:
            metrics["hv_mix_given"] = dict(cfg.hv_mix_given)  # the shares did not sum to 1; hv_mix is normalised
        rundir.finalize(partial, cfg.out_dir, metrics)
    except BaseException:
        rundir.abandon(partial)
        raise
    return FsPath(cfg.out_dir), metrics

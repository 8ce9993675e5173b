"""Calibration from trajectory data, end to end (SPEC §4; paper §III-A, B, D).

``calibrate(files, out_dir)``: load tracks → expected paths → interaction events (PET < 3 s)
→ K-means driver clusters of the vehicles in events (Table 1) → max-entropy IRL per cluster
(Table 3) → a driver-types file that ``DriverPopulation.load`` reads
(v0 = cluster mean speed, v* = cluster max speed, θ from IRL).

Outputs in ``out_dir``:

====================  =====================================================================
clusters.csv / .md    Table 1: cluster centres (8 features, raw units) and member counts
elbow.png             SSE against k with the chosen k
irl.csv / .md         Table 3: θ per cluster, decision points, vehicles, log-likelihood
driver_types.json     ``{"hv_types": [{"name", "v0_mps", "vstar_mps", "theta", "color"}]}``
events.csv            every interaction event (pair, kind, PET)
vehicles.csv          every clustered vehicle: its features and cluster
summary.json          counts, settings, timings, the elbow rule and the SSE curve
====================  =====================================================================

Everything is written to a temporary sibling directory first and moved into ``out_dir`` only
when all of it is there (``driver_types.json`` last), so a failed run leaves nothing that
looks complete.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path as FsPath
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from ncl_sumo.calibration import clustering
from ncl_sumo.calibration.demonstrations import DemoSettings, build_demonstrations
from ncl_sumo.calibration.events import PET_THRESHOLD_S, InteractionEvent, event_vehicles, find_events
from ncl_sumo.calibration.irl import DEFAULT_L2, Demonstrations, IrlResult, fit_theta
from ncl_sumo.calibration.loader import DEFAULT_AGENT_TYPES, load_tracks
from ncl_sumo.calibration.paths import expected_paths, find_movements
from ncl_sumo.config import AGGRESSIVE, CAV, CONSERVATIVE, NORMAL, DriverPopulation, DriverType
from ncl_sumo.errors import UserError

NAMED_COLORS = {t.name: t.color for t in (AGGRESSIVE, NORMAL, CONSERVATIVE)}
PALETTE = ((220, 40, 40), (240, 140, 30), (240, 200, 30), (120, 190, 60), (40, 170, 170), (60, 120, 230),
           (130, 80, 200), (200, 80, 160))
FINAL_FILE = "driver_types.json"


@dataclass(frozen=True)
class CalibrationSettings:
    """Options of :func:`calibrate` (defaults follow the paper and SPEC §4).

    Attributes:
        layout: input layout name (:mod:`.layouts`); agent_types: kept agent types.
        pet_threshold_s: interaction events have PET below this [s] (paper: 3 s).
        k_max: K-means is run for k = 1..k_max; k: force this k instead of the elbow.
        l2: λ of Eq. 9; irl_method: ``"lbfgs"`` or ``"gradient"`` (Algorithm 1).
        demo: decision points and candidate trajectories (horizon, Δt, feature scales).
        seed: K-means and Algorithm 1's initialisation.
    """

    layout: str = "interaction"
    agent_types: tuple[str, ...] | None = DEFAULT_AGENT_TYPES
    pet_threshold_s: float = PET_THRESHOLD_S
    k_max: int = clustering.K_MAX
    k: int | None = None
    l2: float = DEFAULT_L2
    irl_method: str = "lbfgs"
    demo: DemoSettings = field(default_factory=DemoSettings)
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.pet_threshold_s > 0.0:
            raise UserError(f"PET threshold must be > 0 s, got {self.pet_threshold_s}")
        if not 1 <= self.k_max <= 20:
            raise UserError(f"k_max must be in 1..20, got {self.k_max}")
        if self.k is not None and not 1 <= self.k <= self.k_max:
            raise UserError(f"k must be in 1..k_max={self.k_max}, got {self.k}")
        if not self.l2 >= 0.0:
            raise UserError(f"the L2 weight must be >= 0, got {self.l2}")
        if self.irl_method not in ("lbfgs", "gradient"):
            raise UserError(f"IRL method must be 'lbfgs' or 'gradient', got {self.irl_method!r}")


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    out_dir: FsPath
    population: DriverPopulation
    clusters: clustering.ClusterResult
    irl: dict[str, IrlResult]
    theta_source: dict[str, str]  # cluster name → "cluster" or "pooled" (no decision point of its own)
    n_tracks: int
    n_events: int
    timings_s: dict[str, float]


def calibrate(files: Sequence[FsPath | str] | FsPath | str, out_dir: FsPath | str, map_file: FsPath | str | None = None,
              settings: CalibrationSettings = CalibrationSettings(),
              log: Callable[[str], None] | None = None) -> CalibrationResult:
    """Calibrate driver types from trajectory CSVs; write the outputs listed in the module docstring.

    Args:
        files: one or more trajectory CSVs of one site (one coordinate frame).
        out_dir: output directory (created; existing files of the same names are replaced).
        map_file: optional Lanelet2 OSM map of the site; its lanes then give the expected paths.
        settings: see :class:`CalibrationSettings`.
        log: called with one line per stage (e.g. ``print``).
    Raises:
        UserError: bad input, or data without any interaction event.
    """
    say = log or (lambda _msg: None)
    files = [files] if isinstance(files, (str, FsPath)) else list(files)
    out_dir = FsPath(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"--out {out_dir} exists and is not a directory; choose another output path")
    timings: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] = round(now - clock, 3)
        clock = now

    tracks = load_tracks(files, settings.layout, settings.agent_types)
    say(f"calibrate: {len(tracks)} tracks from {len(files)} file(s)")
    lap("load_s")
    movements = find_movements(tracks)
    candidates = None
    if map_file is not None:
        from ncl_sumo.calibration.osm_map import lane_paths
        candidates = lane_paths(map_file)
    paths = expected_paths(tracks, candidates)
    say(f"calibrate: expected paths for {len(paths)} of {len(tracks)} tracks "
        f"({'map lanes' if candidates is not None else 'movement median paths'})")
    lap("paths_s")
    events = find_events(tracks, movements.movement_of, settings.pet_threshold_s)
    if not events:
        raise UserError(f"no interaction events (crossing or merging vehicles with PET < {settings.pet_threshold_s:g} s) "
                        f"among {len(tracks)} tracks; calibration needs recordings of a junction with conflicting traffic")
    by_id = {t.track_id: t for t in tracks}
    ids = event_vehicles(events)
    say(f"calibrate: {len(events)} interaction events, {len(ids)} vehicles")
    lap("events_s")
    result = clustering.cluster_drivers(clustering.feature_matrix([by_id[i] for i in ids]), ids,
                                        settings.k_max, settings.k, settings.seed)
    say(f"calibrate: k = {result.k} clusters ({', '.join(result.names)})")
    lap("clustering_s")

    vstar_of = {tid: float(result.centres[lab, 1]) for tid, lab in zip(result.track_ids, result.labels)}
    demos, demo_ids, _ = build_demonstrations(tracks, paths, list(result.track_ids), vstar_of, settings.demo)
    if demos.n_points == 0:
        raise UserError("no clustered vehicle has an expected path and a recording as long as the IRL horizon "
                        f"({settings.demo.horizon_s:g} s); use longer tracks or a map")
    lap("demonstrations_s")
    fits, sources = _fit_clusters(result, demos, demo_ids, settings)
    say("calibrate: θ " + "; ".join(f"{n} {np.round(fits[n].theta, 2).tolist()}" for n in result.names))
    lap("irl_s")

    population = DriverPopulation(hv_types=tuple(
        DriverType(name, float(result.centres[c, 0]), float(result.centres[c, 1]),
                   tuple(float(x) for x in fits[name].theta), _color(name, c))
        for c, name in enumerate(result.names)), cav=CAV)
    _publish(out_dir, lambda tmp: _write_outputs(tmp, result, fits, sources, demos, demo_ids, events,
                                                 population, settings, files, map_file, timings, len(tracks)))
    say(f"calibrate: wrote {out_dir}")
    return CalibrationResult(out_dir, population, result, fits, sources, len(tracks), len(events), timings)


def _fit_clusters(result: clustering.ClusterResult, demos: Demonstrations, demo_ids: np.ndarray,
                  settings: CalibrationSettings) -> tuple[dict[str, IrlResult], dict[str, str]]:
    """θ per cluster; a cluster without decision points gets the fit over all clusters ("pooled")."""
    rng = np.random.default_rng(settings.seed)
    fit = lambda d: fit_theta(d, settings.l2, settings.irl_method, rng=rng)  # noqa: E731
    pooled: IrlResult | None = None
    fits: dict[str, IrlResult] = {}
    sources: dict[str, str] = {}
    for c, name in enumerate(result.names):
        rows = np.isin(demo_ids, result.members(c))
        if rows.any():
            fits[name], sources[name] = fit(demos.subset(rows)), "cluster"
        else:
            pooled = pooled or fit(demos)
            fits[name], sources[name] = pooled, "pooled"
    return fits, sources


def _color(name: str, index: int) -> tuple[int, int, int]:
    return NAMED_COLORS.get(name, PALETTE[index % len(PALETTE)])


def irl_table(result: clustering.ClusterResult, fits: dict[str, IrlResult], sources: dict[str, str],
              demo_ids: np.ndarray) -> pd.DataFrame:
    """Table 3: θ per cluster, with how much data each fit had."""
    rows = []
    for c, name in enumerate(result.names):
        members = result.members(c)
        f = fits[name]
        rows.append({"cluster": name, "efficiency": f.theta[0], "comfort": f.theta[1], "safety": f.theta[2],
                     "vehicles": len(members), "decision_points": int(np.isin(demo_ids, members).sum()),
                     "mean_log_likelihood": f.mean_log_likelihood, "converged": f.converged,
                     "theta_source": sources[name]})
    return pd.DataFrame(rows)


def _write_outputs(tmp: FsPath, result: clustering.ClusterResult, fits: dict[str, IrlResult], sources: dict[str, str],
                   demos: Demonstrations, demo_ids: np.ndarray, events: Sequence[InteractionEvent],
                   population: DriverPopulation, settings: CalibrationSettings, files: Sequence[FsPath | str],
                   map_file: FsPath | str | None, timings: dict[str, float], n_tracks: int) -> None:
    table1 = clustering.cluster_table(result)
    table1.to_csv(tmp / "clusters.csv", index=False, float_format="%.4f")
    (tmp / "clusters.md").write_text("# Clustering centres (Table 1)\n\n" + clustering.table_markdown(table1))
    clustering.plot_elbow(result, tmp / "elbow.png")
    table3 = irl_table(result, fits, sources, demo_ids)
    table3.to_csv(tmp / "irl.csv", index=False, float_format="%.4f")
    (tmp / "irl.md").write_text("# IRL reward weights (Table 3)\n\n" + clustering.table_markdown(table3))
    pd.DataFrame([asdict(e) for e in events]).to_csv(tmp / "events.csv", index=False, float_format="%.4f")
    vehicles = pd.DataFrame(result.features, columns=list(clustering.FEATURE_NAMES))
    vehicles.insert(0, "cluster", [result.names[lab] for lab in result.labels])
    vehicles.insert(0, "track_id", list(result.track_ids))
    vehicles.to_csv(tmp / "vehicles.csv", index=False, float_format="%.4f")
    summary = {
        "inputs": [str(f) for f in files], "map": None if map_file is None else str(map_file),
        "tracks": n_tracks, "events": len(events), "clustered_vehicles": len(result.track_ids),
        "decision_points": demos.n_points, "k": result.k, "names": list(result.names),
        "elbow_rule": "max distance below the chord of the SSE curve (k and SSE scaled to [0, 1])",
        "sse": [round(float(x), 4) for x in result.sse],
        "settings": {"layout": settings.layout, "pet_threshold_s": settings.pet_threshold_s, "k_max": settings.k_max,
                     "k": settings.k, "l2": settings.l2, "irl_method": settings.irl_method,
                     "horizon_s": settings.demo.horizon_s, "decision_every_s": settings.demo.every_s,
                     "seed": settings.seed},
        "timings_s": timings,
    }
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    data = population.dump()
    for entry in data["hv_types"]:
        entry["theta_source"] = sources[entry["name"]]
    (tmp / FINAL_FILE).write_text(json.dumps(data, indent=2) + "\n")


def _publish(out_dir: FsPath, write: Callable[[FsPath], None]) -> None:
    """Run ``write`` into a fresh temporary sibling of ``out_dir``, then move its files in, FINAL_FILE last."""
    parent = out_dir.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = FsPath(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=parent))
    os.chmod(tmp, 0o755)  # mkdtemp makes it private; it becomes the output directory
    try:
        write(tmp)
        if not out_dir.exists():
            os.replace(tmp, out_dir)
            return
        # An older run's outputs: retire its completion marker first, so that an interruption
        # while the files are swapped never leaves a mix that looks complete.
        (out_dir / FINAL_FILE).unlink(missing_ok=True)
        names = sorted(p.name for p in tmp.iterdir())
        for name in sorted(names, key=lambda n: n == FINAL_FILE):
            os.replace(tmp / name, out_dir / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


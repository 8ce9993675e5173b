"""Calibration from trajectory data, end to end (SPEC §4; paper §III-A, B, D).

``calibrate(files, out_dir)``: load tracks → expected paths → interaction events (PET < 3 s)
→ K-means driver clusters of the vehicles in events (Table 1) → max-entropy IRL per cluster
(Table 3) → a driver-types file that ``DriverPopulation.load`` reads
(v0 = cluster mean speed, v* = cluster max speed, θ from IRL).

Outputs in ``out_dir``:

====================  =====================================================================
clusters.csv / .md    Table 1: cluster centres (8 statistics and the 5 style features K-means
                      used, raw units), member counts; .md adds the naming decision and the
                      bootstrap stability (adjusted Rand index)
elbow.png             SSE against k with the chosen k
irl.csv / .md         Table 3: θ per cluster with standard errors (observed information) and
                      95 % intervals over vehicles (bootstrap, at least the observed information's
                      and the vehicle-clustered sandwich's), whether each weight is identified,
                      mean log-likelihood vs a uniform choice, how often the recorded trajectory
                      ranks first vs chance, held-out log-likelihood (k-fold by vehicle)
driver_types.json     ``{"hv_types": [{"name", "v0_mps", "vstar_mps", "theta", "color",
                      "theta_source", "theta_interval", "theta_identified"}]}``
events.csv            every interaction event (pair, kind, PET)
vehicles.csv          every clustered vehicle: its features and cluster
summary.json          counts, settings, timings, frame gaps, the elbow rule and the SSE curve,
                      naming, stability, fit quality
====================  =====================================================================

The input files are taken in a canonical order (by content), so the results do not depend on
the order they are given in; summary.json lists which file has which track-id prefix.

Everything is written to a temporary sibling directory first and moved into ``out_dir`` only
when all of it is there (``driver_types.json`` last), so a failed run leaves nothing that
looks complete.
"""
from __future__ import annotations

import hashlib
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
from ncl_sumo.calibration.demonstrations import DemoSettings, build_demonstrations, game_demonstrations
from ncl_sumo.calibration.events import PET_THRESHOLD_S, InteractionEvent, event_vehicles, find_events
from ncl_sumo.calibration.irl import BOOTSTRAP_SAMPLES, DEFAULT_L2, Demonstrations, IrlQuality, IrlResult, assess, fit_theta
from ncl_sumo.calibration.loader import DEFAULT_AGENT_TYPES, MAX_GAP_S, Gap, Track, load_tracks
from ncl_sumo.calibration.paths import Movements, best_candidates, expected_paths, find_movements, map_movements
from ncl_sumo.config import AGGRESSIVE, CAV, CONSERVATIVE, NORMAL, DriverPopulation, DriverType
from ncl_sumo.errors import UserError
from ncl_sumo.geometry import Path

NAMED_COLORS = {t.name: t.color for t in (AGGRESSIVE, NORMAL, CONSERVATIVE)}
PALETTE = ((220, 40, 40), (240, 140, 30), (240, 200, 30), (120, 190, 60), (40, 170, 170), (60, 120, 230),
           (130, 80, 200), (200, 80, 160))
FINAL_FILE = "driver_types.json"
WEIGHTS = ("efficiency", "comfort", "safety")
SAFETY = 2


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
        game_passes: with ``demo.others = "game"``: fits in all; from the second on, every player
            around a decision point plays its best response under the θ the previous fit gave its
            type (:mod:`.game_view`), the first has them hold their observed actions. On the
            recovery run (seed 1, 180 s) θ_safety / T was 30 / 45 / 58 after one fit, 38 / 55 / 82
            after two, 38.1 / 56.0 / 82.8 after three and the same after four (truth 37 / 57 / 84).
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
    game_passes: int = 3

    def __post_init__(self) -> None:
        if not self.pet_threshold_s > 0.0:
            raise UserError(f"PET threshold must be > 0 s, got {self.pet_threshold_s}")
        if not 1 <= self.k_max <= 20:
            raise UserError(f"k_max must be in 1..20, got {self.k_max}")
        if self.k is not None and not 1 <= self.k <= self.k_max:
            raise UserError(f"k must be in 1..k_max={self.k_max}, got {self.k}")
        if not self.l2 >= 0.0:
            raise UserError(f"the L2 weight must be >= 0, got {self.l2}")
        if self.game_passes < 1:
            raise UserError(f"game_passes must be >= 1, got {self.game_passes}")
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
    quality: dict[str, IrlQuality] = field(default_factory=dict)
    stability_ari: np.ndarray = field(default_factory=lambda: np.zeros(0))
    naming: str = ""
    gaps: tuple[Gap, ...] = ()
    inputs: tuple[FsPath, ...] = ()  # in the canonical order (track-id prefix = position)


def canonical_order(files: Sequence[FsPath | str]) -> list[FsPath]:
    """Files sorted by their contents (SHA-1), then path: the given order does not matter."""
    def key(f: FsPath) -> tuple[str, str]:
        try:
            return hashlib.sha1(f.read_bytes()).hexdigest(), str(f)
        except OSError:
            return "", str(f)  # the loader reports it
    return sorted((FsPath(f) for f in files), key=key)


def calibrate(files: Sequence[FsPath | str] | FsPath | str, out_dir: FsPath | str, map_file: FsPath | str | None = None,
              settings: CalibrationSettings = CalibrationSettings(),
              log: Callable[[str], None] | None = None) -> CalibrationResult:
    """Calibrate driver types from trajectory CSVs; write the outputs listed in the module docstring.

    Args:
        files: one or more trajectory CSVs of one site (one coordinate frame), in any order.
        out_dir: output directory (created; existing files of the same names are replaced).
        map_file: optional Lanelet2 OSM map of the site; its lanes then give the expected paths
            and the movements.
        settings: see :class:`CalibrationSettings`.
        log: called with one line per stage (e.g. ``print``).
    Raises:
        UserError: bad input, or data without any interaction event.
    """
    say = log or (lambda _msg: None)
    files = [files] if isinstance(files, (str, FsPath)) else list(files)
    files = canonical_order(files)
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

    gaps: list[Gap] = []
    tracks = load_tracks(files, settings.layout, settings.agent_types, gaps=gaps)
    say(f"calibrate: {len(tracks)} tracks from {len(files)} file(s)")
    if gaps:
        say(f"calibrate: {len(gaps)} frame gap(s) over {MAX_GAP_S:g} s split tracks (longest "
            f"{max(g.to_s - g.from_s for g in gaps):.1f} s, track {max(gaps, key=lambda g: g.to_s - g.from_s).track_id}); "
            "listed in summary.json")
    lap("load_s")
    paths, movements = _paths_and_movements(tracks, map_file)
    known = sum(mv is not None for mv in movements.movement_of.values())
    say(f"calibrate: expected paths for {len(paths)} of {len(tracks)} tracks, movements for {known} "
        f"({'map lanes' if map_file is not None else 'movement median paths'})")
    lap("paths_s")
    events = find_events(tracks, movements.movement_of, settings.pet_threshold_s)
    if not events:
        raise UserError(f"no interaction events (crossing or merging vehicles with PET < {settings.pet_threshold_s:g} s) "
                        f"among {len(tracks)} tracks; calibration needs recordings of a junction with conflicting traffic")
    say(f"calibrate: {len(events)} interaction events, {len(event_vehicles(events))} vehicles")
    lap("events_s")
    result, ari = _cluster(tracks, events, movements, settings)
    say(f"calibrate: k = {result.k} clusters" + (f", bootstrap ARI {np.mean(ari):.2f} (min {np.min(ari):.2f})"
                                                 if len(ari) else ""))
    lap("clustering_s")

    vstar = np.maximum(result.centres[:, 1], 0.0)
    if not (vstar > 0.0).all():
        c = int(np.argmin(vstar))
        raise UserError(f"{', '.join(map(str, files))}: the vehicles of one cluster ({np.sum(result.labels == c)}) never "
                        "move (max speed 0 m/s); check the speed columns (vx, vy) of the input")
    vstar_of = {tid: float(vstar[lab]) for tid, lab in zip(result.track_ids, result.labels)}
    demos, demo_ids, fits, sources, quality = _demonstrations_and_fits(tracks, paths, result, vstar_of, movements,
                                                                       settings, lap)
    result, naming, (fits, sources, quality) = _name_types(result, vstar, fits, sources, quality)
    say(f"calibrate: names: {naming}")
    say("calibrate: θ " + "; ".join(f"{n} {np.round(fits[n].theta, 2).tolist()}" for n in result.names))

    population = DriverPopulation(hv_types=tuple(
        DriverType(name, float(min(result.centres[c, 0], vstar[c])), float(vstar[c]),
                   tuple(float(x) for x in fits[name].theta), _color(name, c))
        for c, name in enumerate(result.names)), cav=CAV)
    out = CalibrationResult(out_dir, population, result, fits, sources, len(tracks), len(events), timings, quality,
                            ari, naming, tuple(gaps), tuple(files))
    _publish(out_dir, lambda tmp: _write_outputs(tmp, out, demos, demo_ids, events, settings, map_file, movements))
    say(f"calibrate: wrote {out_dir}")
    return out



def _demonstrations_and_fits(tracks: Sequence[Track], paths: dict[str, Path], result: clustering.ClusterResult,
                             vstar_of: dict[str, float], movements: Movements, settings: CalibrationSettings,
                             lap: Callable[[str], None]) -> tuple:
    """Decision points and θ per cluster (with ``others="game"``: ``game_passes`` fits, the players'
    actions predicted from the previous one's θ)."""
    ids = list(result.track_ids)
    no_points = UserError("no clustered vehicle has an expected path and a recording as long as the IRL horizon "
                          f"({settings.demo.horizon_s:g} s); use longer tracks or a map")
    if settings.demo.others != "game":
        demos, demo_ids, _ = build_demonstrations(tracks, paths, ids, vstar_of, settings.demo)
        if demos.n_points == 0:
            raise no_points
        lap("demonstrations_s")
        out = _fit_clusters(result, demos, demo_ids, settings)
        lap("irl_s")
        return (demos, demo_ids, *out)
    try:
        guessed = {t.track_id for t in tracks if movements.movement_of.get(t.track_id) is None}
        game = game_demonstrations(tracks, paths, ids, vstar_of, settings.demo, movements.centre_xy_m, guessed)
    except ValueError:
        raise no_points from None
    demos, demo_ids, _ = game.demos(None)
    if demos.n_points == 0:
        raise UserError("every decision point of the clustered vehicles lies where the junction norm may bind "
                        "(ncl_sumo/calibration/game_view.py); use longer tracks or DemoSettings(others='recorded')")
    lap("demonstrations_s")
    for _ in range(settings.game_passes - 1):
        demos, demo_ids, _ = game.demos(_theta_of(result, demos, demo_ids, settings, [t.track_id for t in tracks]))
    out = _fit_clusters(result, demos, demo_ids, settings)
    lap("irl_s")
    return (demos, demo_ids, *out)


def _theta_of(result: clustering.ClusterResult, demos: Demonstrations, demo_ids: np.ndarray,
              settings: CalibrationSettings, all_ids: Sequence[str]) -> dict[str, np.ndarray]:
    """{track id: θ} for the next game pass: a clustered vehicle's cluster θ, every other vehicle
    the θ fitted on all decision points (its type is unknown)."""
    pooled = fit_theta(demos, settings.l2, "lbfgs").theta
    theta = {}
    for c in range(result.k):
        rows = np.isin(demo_ids, result.members(c))
        theta[c] = fit_theta(demos.subset(rows), settings.l2, "lbfgs").theta if rows.any() else pooled
    of = {t: theta[int(lab)] for t, lab in zip(result.track_ids, result.labels)}
    return {t: of.get(t, pooled) for t in all_ids}


def _paths_and_movements(tracks: Sequence[Track], map_file: FsPath | str | None) -> tuple[dict[str, Path], Movements]:
    """Expected paths and movements: from the map's lanes when there is a map, else from the tracks."""
    if map_file is None:
        return expected_paths(tracks), find_movements(tracks)
    from ncl_sumo.calibration.osm_map import lane_paths
    candidates = lane_paths(map_file)
    fitted = best_candidates(tracks, candidates)
    return {tid: candidates[i] for tid, i in fitted.items()}, map_movements(tracks, candidates, fitted)


def _cluster(tracks: Sequence[Track], events: Sequence[InteractionEvent], movements: Movements,
             settings: CalibrationSettings) -> tuple[clustering.ClusterResult, np.ndarray]:
    """K-means of the vehicles in events on their style features, and its bootstrap ARI."""
    by_id = {t.track_id: t for t in tracks}
    ids = event_vehicles(events)
    zones: dict[str, list[tuple[float, float]]] = {}
    for e in events:
        for v in (e.first, e.second):
            zones.setdefault(v, []).append((e.zone_x_m, e.zone_y_m))
    chosen = [by_id[i] for i in ids]
    style = clustering.style_matrix(chosen, movements.centre_xy_m, {k: np.array(v) for k, v in zones.items()}, tracks)
    result = clustering.cluster_drivers(clustering.feature_matrix(chosen), ids, settings.k_max, settings.k,
                                        settings.seed, style=style)
    return result, clustering.bootstrap_ari(result, seed=settings.seed)


def _name_types(result: clustering.ClusterResult, vstar: np.ndarray, fits: dict[str, IrlResult],
                sources: dict[str, str], quality: dict[str, IrlQuality]) -> tuple[clustering.ClusterResult, str, tuple]:
    """Style names when the orderings agree (:func:`.clustering.style_names`), applied to every per-type dict."""
    q = [quality.get(n) for n in result.names]
    interval = None if any(x is None for x in q) else (
        [x.interval_lo[SAFETY] for x in q], [x.interval_hi[SAFETY] for x in q])
    names, naming = clustering.style_names(vstar, result.style_centres[:, 1],
                                           [fits[n].theta[SAFETY] for n in result.names], interval,
                                           None if interval is None else [bool(x.identified[SAFETY]) for x in q])
    if names is None:
        return result, naming, (fits, sources, quality)
    rename = dict(zip(result.names, names))
    dicts = tuple({rename[k]: v for k, v in d.items()} for d in (fits, sources, quality))
    return result.renamed(names), naming, dicts


def _fit_clusters(result: clustering.ClusterResult, demos: Demonstrations, demo_ids: np.ndarray,
                  settings: CalibrationSettings) -> tuple[dict[str, IrlResult], dict[str, str], dict[str, IrlQuality]]:
    """θ and its quality per cluster; a cluster without decision points gets the fit over all clusters ("pooled")."""
    rng = np.random.default_rng(settings.seed)

    def fit(rows: np.ndarray) -> tuple[IrlResult, IrlQuality]:
        d = demos.subset(rows)
        r = fit_theta(d, settings.l2, settings.irl_method, rng=rng)
        return r, assess(d, demo_ids[rows], r, settings.l2, rng=np.random.default_rng(settings.seed))

    pooled: tuple[IrlResult, IrlQuality] | None = None
    fits: dict[str, IrlResult] = {}
    sources: dict[str, str] = {}
    quality: dict[str, IrlQuality] = {}
    for c, name in enumerate(result.names):
        rows = np.isin(demo_ids, result.members(c))
        if rows.any():
            (fits[name], quality[name]), sources[name] = fit(rows), "cluster"
        else:
            pooled = pooled or fit(np.ones(demos.n_points, bool))
            (fits[name], quality[name]), sources[name] = pooled, "pooled"
    return fits, sources, quality


def _color(name: str, index: int) -> tuple[int, int, int]:
    return NAMED_COLORS.get(name, PALETTE[index % len(PALETTE)])


def irl_table(result: clustering.ClusterResult, fits: dict[str, IrlResult], sources: dict[str, str],
              demo_ids: np.ndarray, quality: dict[str, IrlQuality] | None = None) -> pd.DataFrame:
    """Table 3: θ per cluster with its uncertainty, identification and fit quality (module docstring)."""
    rows = []
    for c, name in enumerate(result.names):
        members = result.members(c)
        f = fits[name]
        row = {"cluster": name, "efficiency": f.theta[0], "comfort": f.theta[1], "safety": f.theta[2],
               "vehicles": len(members), "decision_points": int(np.isin(demo_ids, members).sum())}
        q = (quality or {}).get(name)
        if q is not None:
            for i, w in enumerate(WEIGHTS):
                row[f"{w}_se"], row[f"{w}_se_cluster"] = q.se_observed[i], q.se_cluster[i]
                row[f"{w}_lo"], row[f"{w}_hi"] = q.interval_lo[i], q.interval_hi[i]
                row[f"{w}_identified"] = bool(q.identified[i])
            row.update({"mean_log_likelihood": q.mean_log_likelihood, "uniform_log_likelihood": q.uniform_log_likelihood,
                        "top1_rate": q.top1_rate, "chance_rate": q.chance_rate,
                        "heldout_log_likelihood": q.heldout_log_likelihood,
                        "heldout_uniform_log_likelihood": q.heldout_uniform_log_likelihood})
        else:
            row["mean_log_likelihood"] = f.mean_log_likelihood
        row.update({"converged": f.converged, "theta_source": sources[name]})
        rows.append(row)
    return pd.DataFrame(rows)


def irl_markdown(result: clustering.ClusterResult, fits: dict[str, IrlResult], sources: dict[str, str],
                 quality: dict[str, IrlQuality], settings: CalibrationSettings) -> str:
    """irl.md: θ with intervals and identification, then the fit quality per type."""
    lines = ["# IRL reward weights (Table 3)", "",
             f"Max-entropy IRL per type, L-BFGS-B, θ ≥ 0, λ = {settings.l2:g} per decision point on s·θ, s the spread of "
             "each feature within the candidate sets (the weights' scale depends neither on the amount of data nor on "
             "the features' units). Each weight: estimate, standard error from the observed information "
             "(decision points taken as independent) and the 95 % interval of a bootstrap over vehicles "
             f"({BOOTSTRAP_SAMPLES} resamples; the percentile interval, widened to θ ± t(n − 1)·sd of the resamples, "
             "to θ ± 1.96·se and to θ ± t(n − 1)·se of the sandwich clustered by vehicle (which does not take a "
             "vehicle's decision points as independent) where those are wider: with n vehicles each of these is a "
             "noisy or partial estimate). It is an interval for this recording's drivers and situations: in the "
             "closed-loop check the estimates of repeated simulations spread more than any of these sees "
             "(docs/calibration_recovery.md). "
             "**not identified** = the fit does not predict held-out vehicles better than a uniform choice, or "
             "the interval reaches 0, or its half-width exceeds the estimate; such a weight "
             "is a placeholder, not a measurement.", "",
             "Scale: max-entropy IRL assumes the driver picks candidate m with probability ∝ exp(θ·f_m), so θ is "
             "measured in units of the driver's choice noise: drivers who choose by exp(θ·f / T) give θ / T (the HV "
             "model's `hv.choice_temperature`; with T = 0, pure best responses, θ is not identified at all). Simulate "
             "with these θ at `hv.choice_temperature=1` to reproduce the recorded choice noise; the ratios between "
             "weights and between types do not depend on T.", "",
             "| type | vehicles | points | " + " | ".join(f"θ_{w} (se) [95 % interval]" for w in WEIGHTS) + " | source |",
             "|" + "---|" * (4 + len(WEIGHTS))]
    others = {"recorded": "the other vehicles move as recorded",
              "constant": "the other vehicles keep their speed and heading",
              "game": (f"as the HV game sees the decision (ncl_sumo/calibration/game_view.py): its players at their "
                       f"best responses under their type's θ ({settings.game_passes} fits), the no-contact rule, no "
                       "decision point where the junction norm may bind")}[settings.demo.others]
    lines[4:4] = [f"Candidates: the six actions of Table 2 held over {settings.demo.horizon_s:g} s; {others}.", ""]
    for name in result.names:
        q = quality[name]
        cells = []
        for i in range(len(WEIGHTS)):
            flag = "" if q.identified[i] else f" **not identified** ({q.why[i]})"
            cells.append(f"{fits[name].theta[i]:.2f} ({q.se_observed[i]:.2f}) [{q.interval_lo[i]:.2f}, "
                         f"{q.interval_hi[i]:.2f}]{flag}")
        lines.append(f"| {name} | {q.n_vehicles} | {q.n_points} | " + " | ".join(cells) + f" | {sources[name]} |")
    lines += ["", "## Fit quality", "",
              "Mean log-likelihood per decision point against a uniform choice among the same candidates; how often the "
              "recorded trajectory has the highest reward against chance (1/candidates); the same log-likelihood on "
              "held-out vehicles (k-fold by vehicle).", "",
              "| type | mean log-lik | uniform | top-1 rate | chance | held-out log-lik | held-out uniform | folds | "
              "better than uniform on held-out |", "|" + "---|" * 9]
    for name in result.names:
        q = quality[name]
        lines.append(f"| {name} | {q.mean_log_likelihood:.3f} | {q.uniform_log_likelihood:.3f} | {q.top1_rate:.2f} | "
                     f"{q.chance_rate:.2f} | {q.heldout_log_likelihood:.3f} | {q.heldout_uniform_log_likelihood:.3f} | "
                     f"{q.cv_folds} | {'yes' if q.predicts_better_than_uniform else 'no'} |")
    return "\n".join(lines) + "\n"


def clusters_markdown(res: CalibrationResult) -> str:
    table1 = clustering.cluster_table(res.clusters)
    ari = res.stability_ari
    stab = (f"Stability: adjusted Rand index of K-means (k = {res.clusters.k}) on {len(ari)} bootstrap resamples of the "
            f"vehicles against these clusters: mean {np.mean(ari):.2f}, 5th percentile {np.percentile(ari, 5):.2f}, "
            f"min {np.min(ari):.2f} (1 = the same partition; below about 0.6 the types are not stable)."
            if len(ari) else "Stability: not measured (k = 1 or fewer than 3 vehicles).")
    return ("# Clustering centres (Table 1)\n\n"
            f"K-means clustered the style features ({', '.join(clustering.STYLE_NAMES)}; see "
            "ncl_sumo/calibration/clustering.py); the speed and acceleration statistics over whole tracks describe "
            "the clusters and give v0 (mean speed) and v* (max speed).\n\n"
            f"Names: {res.naming}.\n\n{stab}\n\n" + clustering.table_markdown(table1))


def _write_outputs(tmp: FsPath, res: CalibrationResult, demos: Demonstrations, demo_ids: np.ndarray,
                   events: Sequence[InteractionEvent], settings: CalibrationSettings,
                   map_file: FsPath | str | None, movements: Movements) -> None:
    result, fits, sources, quality = res.clusters, res.irl, res.theta_source, res.quality
    table1 = clustering.cluster_table(result)
    table1.to_csv(tmp / "clusters.csv", index=False, float_format="%.4f")
    (tmp / "clusters.md").write_text(clusters_markdown(res))
    clustering.plot_elbow(result, tmp / "elbow.png")
    table3 = irl_table(result, fits, sources, demo_ids, quality)
    table3.to_csv(tmp / "irl.csv", index=False, float_format="%.4f")
    (tmp / "irl.md").write_text(irl_markdown(result, fits, sources, quality, settings))
    pd.DataFrame([asdict(e) for e in events]).to_csv(tmp / "events.csv", index=False, float_format="%.4f")
    vehicles = pd.DataFrame(result.features, columns=list(clustering.FEATURE_NAMES))
    if result.style is not None:
        for j, name in enumerate(result.style_names):
            vehicles[name] = result.style[:, j]
    vehicles.insert(0, "cluster", [result.names[lab] for lab in result.labels])
    vehicles.insert(0, "track_id", list(result.track_ids))
    vehicles.to_csv(tmp / "vehicles.csv", index=False, float_format="%.4f")
    ari = res.stability_ari
    summary = {
        "inputs": [{"file": str(f), "track_id_prefix": f"{i}:" if len(res.inputs) > 1 else ""}
                   for i, f in enumerate(res.inputs)],
        "map": None if map_file is None else str(map_file),
        "tracks": res.n_tracks, "events": len(events),
        "events_by_kind": {k: sum(e.kind == k for e in events) for k in ("crossing", "merge")},
        "movements_known": sum(mv is not None for mv in movements.movement_of.values()),
        "frame_gaps": {"max_gap_s": MAX_GAP_S, "split_tracks": len(res.gaps),
                       "gaps": [asdict(g) for g in res.gaps[:200]]},
        "clustered_vehicles": len(result.track_ids),
        "decision_points": demos.n_points, "k": result.k, "names": list(result.names), "naming": res.naming,
        "stability_ari": {"samples": len(ari), "mean": float(np.mean(ari)) if len(ari) else None,
                          "p5": float(np.percentile(ari, 5)) if len(ari) else None},
        "elbow_rule": "max distance below the chord of the SSE curve (k and SSE scaled to [0, 1])",
        "sse": [round(float(x), 4) for x in result.sse],
        "fit_quality": {n: {"mean_log_likelihood": q.mean_log_likelihood, "uniform_log_likelihood": q.uniform_log_likelihood,
                            "top1_rate": q.top1_rate, "chance_rate": q.chance_rate,
                            "heldout_log_likelihood": q.heldout_log_likelihood,
                            "heldout_uniform_log_likelihood": q.heldout_uniform_log_likelihood,
                            "identified": dict(zip(WEIGHTS, map(bool, q.identified))),
                            "why": dict(zip(WEIGHTS, q.why))} for n, q in quality.items()},
        "settings": {"layout": settings.layout, "pet_threshold_s": settings.pet_threshold_s, "k_max": settings.k_max,
                     "k": settings.k, "l2": settings.l2, "irl_method": settings.irl_method,
                     "horizon_s": settings.demo.horizon_s, "decision_every_s": settings.demo.every_s,
                     "others": settings.demo.others, "game_passes": settings.game_passes,
                     "seed": settings.seed},
        "timings_s": res.timings_s,
    }
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default) + "\n")
    data = res.population.dump()
    for entry in data["hv_types"]:
        name = entry["name"]
        q = quality[name]
        entry["theta_source"] = sources[name]
        entry["theta_interval"] = [[float(lo), float(hi)] for lo, hi in zip(q.interval_lo, q.interval_hi)]
        entry["theta_identified"] = dict(zip(WEIGHTS, map(bool, q.identified)))
    (tmp / FINAL_FILE).write_text(json.dumps(data, indent=2) + "\n")


def _json_default(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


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


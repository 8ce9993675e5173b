"""Figures like the paper's (Figs. 6-14), PNG through matplotlib's Agg canvas (no pyplot state).

Every function takes a case's results table and its directory (run directories are
``case_dir / run_dir``), writes one PNG and returns its path. Means carry 95 % t intervals over
seeds (bands or error bars); distributions (PET, per-vehicle speeds) pool all seeds' values.
A method that stands in for another is labelled "ROLE (run by METHOD)".
"""
from __future__ import annotations

import json
from pathlib import Path as FsPath

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from ncl_sumo.config import CAV, DEFAULT_HV_TYPES, VEHICLE_LENGTH_M, VEHICLE_WIDTH_M
from ncl_sumo.experiments.findings import DELAY, SPEED
from ncl_sumo.experiments.stats import by_seed, mean_ci
from ncl_sumo.metrics.efficiency import LOW_SPEED_MPS, completed_trips, speed_time_series

ROLE_COLORS = {"ncl": "#1b9e77", "cl": "#66a61e", "fcfs": "#d95f02", "batch": "#7570b3", "sumo": "#666666",
               "follower": "#a6761d"}
PET_CLASSES = (("serious", "#d7191c"), ("general", "#fdae61"), ("slight", "#abd9e9"), ("potential", "#2c7bb6"))
TYPE_COLORS = {t.name: tuple(c / 255 for c in t.color) for t in (CAV, *DEFAULT_HV_TYPES)}


def _new(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: FsPath) -> FsPath:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def roles(t: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(t["role"].astype(str)))


def label(t: pd.DataFrame, role: str) -> str:
    ran = sorted(set(t.loc[t["role"] == role, "method"].astype(str)))
    return role.upper() if ran == [role] else f"{role.upper()} (run by {', '.join(ran)})"


def _color(role: str) -> str:
    return ROLE_COLORS.get(role, "#333333")


def _run_dirs(t: pd.DataFrame, case_dir: FsPath, **where) -> list[FsPath]:
    sub = t
    for col, value in where.items():
        if isinstance(value, float):
            sub = sub[np.isclose(pd.to_numeric(sub[col], errors="coerce").to_numpy(float), value)]
        else:
            sub = sub[sub[col].astype(str) == str(value)]
    return [FsPath(case_dir) / d for d in sub["run_dir"].astype(str)]


def _pets(dirs: list[FsPath]) -> np.ndarray:
    vals: list[float] = []
    for d in dirs:
        f = d / "metrics.json"
        if f.is_file():
            vals.extend(p for p in json.loads(f.read_text()).get("pet_s", []) if p is not None)
    return np.asarray(vals, dtype=float)


def _trip_speeds(dirs: list[FsPath]) -> np.ndarray:
    parts = [completed_trips(pd.read_csv(d / "vehicles.csv"))["travel_speed_mps"].to_numpy(float)
             for d in dirs if (d / "vehicles.csv").is_file()]
    return np.concatenate(parts) if parts else np.zeros(0)


def _no_data(ax, what: str) -> None:
    ax.text(0.5, 0.5, f"no {what}", ha="center", va="center", transform=ax.transAxes, color="0.4")


def _bars(ax, t: pd.DataFrame, cat_col: str, cats: list, cat_labels: list[str], metric: str, scale: float = 1.0) -> None:
    """Grouped bars: mean over seeds ± 95 % CI, one colour per role."""
    rs = roles(t)
    w = 0.8 / max(len(rs), 1)
    for k, r in enumerate(rs):
        est = [mean_ci(by_seed(t, metric, role=r, **{cat_col: c})) for c in cats]
        m = np.array([e.mean for e in est]) * scale
        err = np.array([[e.mean - e.lo, e.hi - e.mean] if e.measured else [0.0, 0.0] for e in est]).T * scale
        x = np.arange(len(cats)) + (k - (len(rs) - 1) / 2) * w
        ax.bar(x, m, w, yerr=err, capsize=3, color=_color(r), label=label(t, r))
    ax.set_xticks(np.arange(len(cats)), cat_labels)


def _boxes(ax, data: dict[tuple[int, str], np.ndarray], n_cats: int, cat_labels: list[str], rs: list[str],
           labels: list[str]) -> None:
    w = 0.8 / max(len(rs), 1)
    any_box = False
    for k, r in enumerate(rs):
        pos = [c + (k - (len(rs) - 1) / 2) * w for c in range(n_cats)]
        vals = [(p, data.get((c, r), np.zeros(0))) for c, p in zip(range(n_cats), pos)]
        vals = [(p, v) for p, v in vals if v.size]
        if vals:
            any_box = True
            bp = ax.boxplot([v for _, v in vals], positions=[p for p, _ in vals], widths=w * 0.9, patch_artist=True,
                            manage_ticks=False)
            for patch in bp["boxes"]:
                patch.set_facecolor(_color(r))
                patch.set_alpha(0.6)
    ax.set_xticks(np.arange(n_cats), cat_labels)
    ax.set_xlim(-0.5, n_cats - 0.5)
    if any_box:
        ax.legend(handles=[Patch(facecolor=_color(r), alpha=0.6, label=lab) for r, lab in zip(rs, labels)], fontsize=8)
    else:
        _no_data(ax, "PET recorded")


def _ci_curve(ax, t: pd.DataFrame, x_col: str, metric: str) -> None:
    for r in roles(t):
        xs = sorted(pd.to_numeric(t.loc[t["role"] == r, x_col]).unique())
        est = [mean_ci(by_seed(t, metric, role=r, **{x_col: float(x)})) for x in xs]
        m = np.array([e.mean for e in est])
        ax.plot(xs, m, marker="o", color=_color(r), label=label(t, r))
        lo = np.array([e.lo if e.measured else e.mean for e in est])
        hi = np.array([e.hi if e.measured else e.mean for e in est])
        ax.fill_between(xs, lo, hi, color=_color(r), alpha=0.2, linewidth=0)


def case1_speed(t: pd.DataFrame, out: FsPath) -> FsPath:
    """Fig. 6: average travel speed vs lane volume per method, 95 % CI bands."""
    fig = _new(6.4, 4.2)
    ax = fig.add_subplot()
    _ci_curve(ax, t, "volume_veh_h", SPEED)
    ax.set(xlabel="lane volume [veh/h]", ylabel="average travel speed [m/s]",
           title=f"Case 1: 100 % CAV (mean, 95 % CI over {t['seed'].nunique()} seeds)")
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, out)


def _draw_net(ax, net_file: FsPath) -> None:
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=True)
    for edge in net.getEdges():
        for lane in edge.getLanes():
            xy = np.array(lane.getShape())
            ax.plot(xy[:, 0], xy[:, 1], color="0.85", lw=7, solid_capstyle="butt", zorder=0)


def _draw_vehicles(ax, frame: pd.DataFrame) -> None:
    for r in frame.itertuples(index=False):
        h = float(r.heading_rad)
        u, n = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
        corner = np.array([r.x_m, r.y_m]) - VEHICLE_LENGTH_M * u - VEHICLE_WIDTH_M / 2 * n  # rear right
        ax.add_patch(Rectangle(tuple(corner), VEHICLE_LENGTH_M, VEHICLE_WIDTH_M, angle=float(np.degrees(h)),
                               facecolor=TYPE_COLORS.get(str(r.vtype), (0.5, 0.5, 0.5)), edgecolor="k", lw=0.6, zorder=2))
        centre = np.array([r.x_m, r.y_m]) - VEHICLE_LENGTH_M / 2 * u
        ax.text(centre[0] + 2.2 * n[0], centre[1] + 2.2 * n[1], str(int(str(r.veh_id).lstrip("v")) + 1),
                fontsize=8, ha="center", va="center", zorder=3)


def interaction8(t: pd.DataFrame, case_dir: FsPath, out: FsPath, title: str = "Eight-vehicle interaction") -> FsPath:
    """Figs. 7/14: positions at three times (numbers = entry order, 1 = v0000; colour = type), speed over time.

    One row of snapshots per (point, method); the point is named only when the case has several.
    """
    points = list(dict.fromkeys(t["point"].astype(str)))
    panels = [(p, r) for p in points for r in roles(t[t["point"].astype(str) == p])]
    fig = _new(11.0, 3.3 * len(panels) + 3.0)
    grid = fig.add_gridspec(len(panels) + 1, 3)
    speed_ax = fig.add_subplot(grid[len(panels), :])
    seed = int(t["seed"].min())
    runs = []
    for i, (p, r) in enumerate(panels):
        name = label(t, r) if len(points) == 1 else f"{p}, {label(t, r)}"
        here = (t["point"].astype(str) == p) & (t["role"] == r) & (t["seed"] == seed)
        if not here.any():
            continue
        run = _run_dirs(t, case_dir, point=p, role=r, seed=seed)[0]
        runs.append(run)
        traj = pd.read_csv(run / "trajectories.csv")
        veh = pd.read_csv(run / "vehicles.csv").drop_duplicates("veh_id")
        delay = t.loc[here, DELAY].iloc[0]
        t0 = float(veh["depart_s"].max()) if len(veh) else 0.0
        frames = np.sort(traj["time_s"].unique()) if len(traj) else np.zeros(1)
        for j, want in enumerate((t0, t0 + 4.0, t0 + 8.0)):
            ax = fig.add_subplot(grid[i, j])
            ax.set_aspect("equal")
            _draw_net(ax, run / "net.net.xml")
            at = float(frames[np.argmin(np.abs(frames - want))])
            _draw_vehicles(ax, traj[np.isclose(traj["time_s"], at)])
            ax.set_title(f"{name}, T = {at:.1f} s", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
        ts = speed_time_series(traj, 1.0)
        color = _color(r) if len(points) == 1 else f"C{i}"
        speed_ax.plot(ts["t_s"], ts["mean_speed_mps"], color=color,
                      label=f"{name}: total delay {delay:.1f} s" if pd.notna(delay) else name)
    speed_ax.set(xlabel="simulation time [s]", ylabel="mean speed [m/s]",
                 title=f"Mean speed of the vehicles present (seed {seed})")
    speed_ax.legend()
    speed_ax.grid(alpha=0.3)
    present = sorted(set(t_ for run in runs for t_ in _vtypes(run)))
    fig.legend(handles=[Patch(facecolor=TYPE_COLORS.get(v, (0.5, 0.5, 0.5)), edgecolor="k", label=v) for v in present],
               loc="outside upper right", ncols=len(present) or 1, fontsize=8)
    fig.suptitle(f"{title}: numbers = entry order (1 = v0000), colour = driver type", fontsize=10,
                 x=0.02, ha="left")
    return _save(fig, out)


def _vtypes(run: FsPath) -> list[str]:
    f = run / "vehicles.csv"
    return pd.read_csv(f)["vtype"].astype(str).unique().tolist() if f.is_file() else []


def case2_speed_delay(t: pd.DataFrame, out: FsPath) -> FsPath:
    """Fig. 8: average travel speed and total delay per ROP and method."""
    rops = sorted(pd.to_numeric(t["rop"]).unique(), reverse=True)
    labels = [f"{r:.0%}" for r in rops]
    fig = _new(10.0, 4.0)
    for k, (metric, ylab) in enumerate(((SPEED, "average travel speed [m/s]"), (DELAY, "total delay [s]"))):
        ax = fig.add_subplot(1, 2, k + 1)
        _bars(ax, t, "rop", [float(r) for r in rops], labels, metric)
        ax.set(xlabel="ROP", ylabel=ylab)
        ax.grid(alpha=0.3, axis="y")
    ax.legend()
    fig.suptitle(f"Case 2: 300 veh/h (mean, 95 % CI over {t['seed'].nunique()} seeds)")
    return _save(fig, out)


def pet_boxes(t: pd.DataFrame, case_dir: FsPath, cat_col: str, cats: list, cat_labels: list[str], out: FsPath,
              title: str, ax=None) -> FsPath | None:
    """Figs. 9/13: PET box plots per category and method, all seeds pooled."""
    own = ax is None
    if own:
        fig = _new(6.4, 4.2)
        ax = fig.add_subplot()
    rs = roles(t)
    data = {(i, r): _pets(_run_dirs(t, case_dir, role=r, **{cat_col: c})) for i, c in enumerate(cats) for r in rs}
    _boxes(ax, data, len(cats), cat_labels, rs, [label(t, r) for r in rs])
    ax.set(ylabel="PET [s]", title=title)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, out) if own else None


def case2_conflicts(t: pd.DataFrame, out: FsPath) -> FsPath:
    """Fig. 10: composition of conflicts (PET classes, Qi et al.) per ROP and method."""
    rops = sorted(pd.to_numeric(t["rop"]).unique(), reverse=True)
    rs = roles(t)
    fig = _new(7.5, 4.2)
    ax = fig.add_subplot()
    ticks, names = [], []
    for i, rop in enumerate(rops):
        for k, r in enumerate(rs):
            x = i * (len(rs) + 1) + k
            sub = t[(t["role"] == r) & np.isclose(pd.to_numeric(t["rop"]), rop)]
            counts = np.array([pd.to_numeric(sub.get(f"pet_{c}", pd.Series(dtype=float))).fillna(0).sum()
                               for c, _ in PET_CLASSES])
            shares = counts / counts.sum() if counts.sum() else counts
            bottom = 0.0
            for (c, col), s in zip(PET_CLASSES, shares):
                ax.bar(x, s, 0.8, bottom=bottom, color=col, label=c if (i, k) == (0, 0) else None)
                bottom += s
            ticks.append(x)
            names.append(f"{label(t, r)}\n{rop:.0%}".replace(" (", "\n("))
    ax.set_xticks(ticks, names, fontsize=8)
    ax.set(ylabel="share of conflicts", ylim=(0, 1), title="Case 2: conflict composition by PET class (all seeds)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return _save(fig, out)


def case3(t: pd.DataFrame, case_dir: FsPath, points: list[str], out: FsPath, title: str) -> FsPath:
    """Figs. 11-13: per HV composition, speed distribution, delay, low-speed share, PET."""
    rs = roles(t)
    fig = _new(11.0, 7.5)
    ax = fig.add_subplot(2, 2, 1)
    w = 0.8 / max(len(rs), 1)
    drawn = False
    for k, r in enumerate(rs):
        for i, p in enumerate(points):
            v = _trip_speeds(_run_dirs(t, case_dir, role=r, point=p))
            if v.size >= 2:
                parts = ax.violinplot([v], positions=[i + (k - (len(rs) - 1) / 2) * w], widths=w * 0.9, showmeans=True)
                for body in parts["bodies"]:
                    body.set_facecolor(_color(r))
                for key in ("cmeans", "cbars", "cmins", "cmaxes"):
                    parts[key].set_color(_color(r))
                drawn = True
    ax.axhline(LOW_SPEED_MPS, color="0.4", ls="--", lw=0.8)
    ax.set_xticks(np.arange(len(points)), points)
    ax.set(ylabel="travel speed per vehicle [m/s]", title="speed distribution (completed trips, all seeds)")
    if not drawn:
        _no_data(ax, "completed trips")
    for n, (metric, ylab, scale) in enumerate(((DELAY, "total delay [s]", 1.0),
                                               ("low_speed_share", f"share below {LOW_SPEED_MPS} m/s [%]", 100.0))):
        ax = fig.add_subplot(2, 2, 2 + n)
        _bars(ax, t, "point", points, points, metric, scale)
        ax.set(ylabel=ylab)
        ax.grid(alpha=0.3, axis="y")
    ax.legend()
    pet_boxes(t, case_dir, "point", points, points, out, "PET (all seeds)", ax=fig.add_subplot(2, 2, 4))
    fig.suptitle(f"{title} (mean, 95 % CI over {t['seed'].nunique()} seeds)")
    return _save(fig, out)


def make_figures(case: str, t: pd.DataFrame, case_dir: FsPath) -> list[FsPath]:
    """All figures of one case into ``case_dir/figures``; none for an empty table."""
    if t.empty:
        return []
    fd = FsPath(case_dir) / "figures"
    points = list(dict.fromkeys(t["point"].astype(str)))
    if case == "case1":
        return [case1_speed(t, fd / "case1_speed_vs_volume.png")]
    if case == "interaction8":
        return [interaction8(t, case_dir, fd / "interaction8.png")]
    if case == "interaction8h":
        return [interaction8(t, case_dir, fd / "interaction8h.png", "Case 3 (Fig. 14)")]
    if case == "case2":
        rops = sorted(pd.to_numeric(t["rop"]).unique(), reverse=True)
        return [case2_speed_delay(t, fd / "case2_speed_delay.png"),
                pet_boxes(t, case_dir, "rop", [float(r) for r in rops], [f"{r:.0%}" for r in rops],
                          fd / "case2_pet_box.png", "Case 2: PET per ROP (all seeds)"),
                case2_conflicts(t, fd / "case2_conflict_classes.png")]
    if case in ("case3a", "case3b"):
        titles = {"case3a": "Case 3a: 60 % ROP, HV compositions", "case3b": "Case 3b: XXJH mix, all HV vs CAVs"}
        return [case3(t, case_dir, points, fd / f"{case}.png", titles[case])]
    return []

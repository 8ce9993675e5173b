"""REPORT.md: one row per finding F1–F18 — the paper's statement, our figure, the verdict; the
means per point; and, for the 100 % CAV runs, each method's distance to the optimum (its total
delay over its run's minimum-delay bound, :func:`optimum_table`).

The report states facts: numbers are means with 95 % t intervals over seeds (differences
paired by seed), the verdict follows the written criterion, and a method that stood in for
another is named next to every verdict it affects.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import pandas as pd

from ncl_sumo import __version__
from ncl_sumo.experiments.cases import CASES
from ncl_sumo.experiments.findings import CRITERIA, DELAY, SPEED, TOLERANCE, Finding, Verdict
from ncl_sumo.experiments.stats import NO_DATA, mean_ci


@dataclass(frozen=True)
class ReportContext:
    """What the sweep was: for the report's header."""

    command: str
    seeds: int
    duration_s: float
    net_name: str
    seeds_min: int | None = None  # fewest seeds of a case, when the cases differ
    unavailable: tuple[str, ...] = ()  # methods not in this build
    failed: tuple[tuple[str, str], ...] = ()  # (case/run, error)
    settings: str = ""  # the controller settings (--set), as ncl_sumo.settings.describe gives them
    figures: tuple[FsPath, ...] = field(default_factory=tuple)


def substitutes(t: pd.DataFrame | None) -> dict[str, str]:
    """role → method(s) for the roles that another method played."""
    if t is None or t.empty:
        return {}
    out = {}
    for role, g in t.groupby("role", sort=False):
        ran = sorted(set(g["method"].astype(str)))
        if ran != [str(role)]:
            out[str(role)] = ", ".join(ran)
    return out


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _runs_table(tables: dict[str, pd.DataFrame]) -> list[str]:
    lines = ["| case | runs | vehicles departed / run | completed trips | collisions (ours / SUMO) | deadlocks "
             "(gridlocks) | fallbacks |",
             "|---|---|---|---|---|---|---|"]
    for case, t in tables.items():
        if t.empty:
            lines.append(f"| {case} | 0 | | | | | |")
            continue

        def total(col: str) -> float:
            return float(pd.to_numeric(t[col], errors="coerce").fillna(0).sum()) if col in t.columns else 0.0

        dep, arr = total("vehicles_departed"), total("vehicles_arrived")
        share = f"{arr / dep:.0%}" if dep else "n/a"
        lines.append(f"| {case} | {len(t)} | {dep / len(t):.1f} | {share} | {total('collisions'):.0f} / "
                     f"{total('sumo_collisions'):.0f} | {total('deadlocks'):.0f} ({total('gridlocks'):.0f}) | "
                     f"{total('fallbacks'):.0f} |")
    return lines


def _means_table(case: str, t: pd.DataFrame) -> list[str]:
    """Mean [95 % CI] per point and method: the numbers behind the figures."""
    lines = [f"### {case}", "", "| point | method | seeds | speed [m/s] | total delay [s] | low-speed share | min PET [s] |",
             "|---|---|---|---|---|---|---|"]
    for (point, role), g in t.groupby(["point", "role"], sort=False):
        ran = ", ".join(sorted(set(g["method"].astype(str))))
        name = role.upper() if ran == role else f"{role.upper()} ({ran})"
        cells = [mean_ci(pd.to_numeric(g[c], errors="coerce")) if c in g.columns else NO_DATA
                 for c in (SPEED, DELAY, "low_speed_share", "min_pet_s")]
        lines.append(f"| {point} | {name} | {g['seed'].nunique()} | {cells[0].fmt(2)} | {cells[1].fmt(1)} | "
                     f"{cells[2].fmt(0, '%', scale=100)} | {cells[3].fmt(2)} |")
    return lines + [""]


OPTIMUM_HEADER = ["| case | point | method | runs | total delay [s] | bound [s] | delay / bound (95 % CI) | "
                  "runs with separation_relaxed |",
                  "|---|---|---|---|---|---|---|---|"]


def optimum_table(tables: dict[str, pd.DataFrame]) -> list[str]:
    """Distance to the optimum: per (case, point, method) of the 100 % CAV runs, total delay over
    the run's own minimum-delay bound (``optimal_delay_s``, :func:`ncl_sumo.models.optimal.bound_from_run`),
    mean and 95 % interval over seeds. A ratio of 1.25: 25 % more time lost than any schedule must.
    A run with ``separation_relaxed`` events kept less than the separation somewhere, so its bound
    is not a strict bound (counted in the last column). No rows (an empty list) without such runs."""
    rows = []
    for case, t in tables.items():
        if t.empty or "optimal_delay_s" not in t.columns:
            continue
        t = t[(pd.to_numeric(t["rop"], errors="coerce") == 1.0) & t["optimal_delay_s"].notna()]
        for (point, role), g in t.groupby(["point", "role"], sort=False):
            ran = ", ".join(sorted(set(g["method"].astype(str))))
            delay = pd.to_numeric(g["total_delay_s"], errors="coerce")
            bound = pd.to_numeric(g["optimal_delay_s"], errors="coerce")
            ratio = (delay / bound).where(bound > 0)
            relaxed = (pd.to_numeric(g["event_separation_relaxed"], errors="coerce").fillna(0) > 0).sum() \
                if "event_separation_relaxed" in g.columns else 0
            rows.append(f"| {case} | {point} | {role if ran == role else f'{role} ({ran})'} | {len(g)} | "
                        f"{delay.mean():.1f} | {bound.mean():.1f} | {mean_ci(ratio).fmt(2)} | {int(relaxed)} |")
    return OPTIMUM_HEADER + rows if rows else []


def _optimum_section(tables: dict[str, pd.DataFrame]) -> list[str]:
    rows = optimum_table(tables)
    if not rows:
        return []
    return ["## Distance to the optimum", "",
            "Each 100 % CAV run's total delay over the minimum-delay bound of its own demand (`optimal_delay_s` in "
            "metrics.json: the relaxed programme of `ncl_sumo/models/optimal.py` over the run's completed trips), "
            "mean and 95 % interval over seeds. 1.25 = 25 % more time lost than any schedule must.", "", *rows, ""]


def render(findings: list[Finding], tables: dict[str, pd.DataFrame], ctx: ReportContext, report_dir: FsPath) -> str:
    subs = {case: substitutes(t) for case, t in tables.items()}
    counts = {v: sum(f.verdict is v for f in findings) for v in Verdict}
    lines = [
        "# Reproduction report: the paper's findings (SPEC §8)",
        "",
        f"Generated by `{ctx.command}` (ncl_sumo {__version__}). Net `{ctx.net_name}`, {_seeds_text(ctx)} per point, "
        f"{ctx.duration_s:g} s per run. Numbers are means over seeds with 95 % t intervals "
        "in brackets; differences are paired by seed (same seed = same random arrivals).",
        "",
        f"**Settings:** {ctx.settings or 'not recorded'}.",
        "",
        f"**{counts[Verdict.HOLDS]} hold, {counts[Verdict.FAILS]} do not hold, "
        f"{counts[Verdict.NOT_MEASURED]} not measured** (of {len(findings)}).",
        "",
    ]
    sub_lines = [f"- {case}: " + "; ".join(f"{r.upper()} was run by `{m}`" for r, m in s.items())
                 for case, s in subs.items() if s]
    if sub_lines:
        lines += ["**Substitute methods** — these runs are not the paper's methods; the verdicts marked † are about "
                  "the substitutes, not about the methods named in the statement:", "", *sub_lines, ""]
    if ctx.unavailable:
        lines += [f"Methods not available in this build (their runs were skipped): "
                  f"{', '.join(m.upper() for m in ctx.unavailable)}.", ""]
    if ctx.failed:
        lines += [f"**{len(ctx.failed)} run(s) failed** and are missing from the tables:", ""]
        lines += [f"- `{k}`: {_cell(e)}" for k, e in ctx.failed[:20]]
        lines += ([f"- ... and {len(ctx.failed) - 20} more"] if len(ctx.failed) > 20 else []) + [""]
    lines += ["| F | case | the paper | ours | verdict |", "|---|---|---|---|---|"]
    for f in findings:
        mark = " †" if subs.get(f.case) and f.verdict is not Verdict.NOT_MEASURED else ""
        lines.append(f"| {f.fid} | {f.case} | {_cell(f.statement)} | {_cell(f.ours)} | **{f.verdict.value}**{mark} |")
    lines += ["", "## Criteria", "",
              "A verdict *holds* only if every comparison is significant in the paper's direction (95 % interval "
              "excluding zero) and quantitative claims are met within the stated tolerance "
              f"({', '.join(f'{k} ±{v:g}' for k, v in TOLERANCE.items())}); *not measured* means the case was not run, "
              "a method it names is missing, or fewer than two seeds gave data.", ""]
    lines += [f"- **{f.fid}** — {CRITERIA[f.fid]}" for f in findings]
    lines += ["", "## Runs", "", *_runs_table(tables), ""]
    for case in tables:
        lines.append(f"- **{case}** — {CASES[case].title}")
    lines += ["", "Speed, delay and low-speed share count completed trips only (SPEC §7); a run that ends with "
              "vehicles still in the study area leaves them out.", "", "## Means per point", ""]
    for case, t in tables.items():
        if not t.empty:
            lines += _means_table(case, t)
    lines += _optimum_section(tables)
    if ctx.figures:
        lines += ["## Figures", ""]
        for p in ctx.figures:
            rel = os.path.relpath(p, report_dir)
            lines += [f"![{p.stem}]({rel})", ""]
    return "\n".join(lines).rstrip() + "\n"


def write(path: FsPath, findings: list[Finding], tables: dict[str, pd.DataFrame], ctx: ReportContext) -> FsPath:
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(render(findings, tables, ctx, path.parent))
    os.replace(tmp, path)
    return path


def _seeds_text(ctx: ReportContext) -> str:
    """"10 seed(s) (0..9)", or "5–10 seeds (0..4 to 0..9, see each case)" when the cases differ."""
    lo = ctx.seeds if ctx.seeds_min is None else ctx.seeds_min
    if lo == ctx.seeds:
        return f"{ctx.seeds} seed(s) (0..{ctx.seeds - 1})"
    return f"{lo}–{ctx.seeds} seeds (0..{lo - 1} to 0..{ctx.seeds - 1}, see each case's table)"

"""The paper's findings F1–F18 (SPEC §8; F18 is Case 3, Fig. 14) as rules over the results tables.

Each rule reads one case's table (rows by ``role``, the method of the case definition) and
returns what we measured, with 95 % intervals over seeds, and a verdict:

- *holds*: every comparison the finding makes is significant in the paper's direction (the
  interval excludes zero), and a quantitative claim ("about half", "+0.3 m/s") is met within
  the tolerance stated in :data:`TOLERANCE`;
- *does not hold*: measured, but some part of that fails;
- *not measured*: the case was not run, a method it names is missing, or fewer than two seeds
  gave data (no interval).

The criteria are written out in :data:`CRITERIA` and copied into REPORT.md.
"""
from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ncl_sumo.experiments.stats import Estimate, by_seed, mean_ci, paired, ratio, relative_change, slope_by_seed

SPEED = "avg_travel_speed_mps"
DELAY = "total_delay_s"
# "about" in the paper, made explicit: |ours − paper| ≤ tolerance (point estimate)
TOLERANCE = {"F6": 0.15, "F12": 0.15, "F13": 0.20, "F15": 0.15, "F16": 0.15}


class Verdict(str, enum.Enum):
    HOLDS = "holds"
    FAILS = "does not hold"
    NOT_MEASURED = "not measured"


@dataclass(frozen=True)
class Finding:
    fid: str
    case: str
    statement: str
    ours: str
    verdict: Verdict


STATEMENTS = {
    "F1": ("case1", "Average travel speed falls as lane volume rises, for every method."),
    "F2": ("case1", "NCL and CL beat both reservation methods (FCFS, Batch) at every volume."),
    "F3": ("case1", "FCFS beats Batch below 200 veh/h."),
    "F4": ("case1", "FCFS falls steeply above 200 veh/h."),
    "F5": ("case1", "The NCL–CL gap narrows as volume rises."),
    "F6": ("interaction8", "NCL's total delay is about half of Batch's."),
    "F7": ("case2", "Speed rises and total delay falls as ROP rises."),
    "F8": ("case2", "NCL is better than Batch at every ROP (its worst average speed above Batch's best)."),
    "F9": ("case2", "PET is more spread and its minimum lower as ROP falls."),
    "F10": ("case2", "At 100 % ROP every conflict is slight or potential (PET ≥ 1.31 s)."),
    "F11": ("case3a", "Average speed is highest with all-normal HVs."),
    "F12": ("case3a", "The low-speed share (< 2.4 m/s) goes from about 22 % (all normal) to about 67 % (half conservative)."),
    "F13": ("case3a", "Total delay differs little across the three HV compositions."),
    "F14": ("case3a", "No collision and no deadlock."),
    "F15": ("case3b", "Replacing the normal HVs by CAVs raises average speed by about 0.3 m/s."),
    "F16": ("case3b", "... and cuts total delay by about 42.5 %."),
    "F17": ("case3b", "... and makes PET more concentrated, with a higher minimum."),
    "F18": ("interaction8h", "Replacing the normal HVs with CAVs lowers the total delay (Fig. 14)."),
}

CRITERIA = {
    "F1": "For each of FCFS, Batch, CL, NCL: the per-seed least-squares slope of speed over volume has a 95 % CI below 0.",
    "F2": "At every volume, each of NCL−FCFS, NCL−Batch, CL−FCFS, CL−Batch (speed, paired by seed) has a CI above 0.",
    "F3": "At every volume below 200 veh/h, FCFS−Batch speed (paired) has a CI above 0.",
    "F4": "FCFS's per-seed speed drop from 200 veh/h to the highest volume exceeds that of each of Batch, CL, NCL "
          "(difference of drops paired by seed, CI above 0).",
    "F5": "The NCL−CL speed gap (paired) is positive at the lowest volume and its per-seed slope over volume has a CI below 0.",
    "F6": "Per-seed ratio NCL/Batch of total delay: CI below 1 and mean within 0.5 ± 0.15.",
    "F7": "For NCL and for Batch: per-seed slope of speed over ROP has a CI above 0 and that of total delay a CI below 0.",
    "F8": "At every ROP, NCL−Batch speed has a CI above 0 and NCL−Batch delay a CI below 0 (paired); and NCL's lowest "
          "mean speed over ROP exceeds Batch's highest.",
    "F9": "For NCL and for Batch: per-seed slope over ROP of the PET interquartile range has a CI below 0 and that of "
          "the minimum PET a CI above 0.",
    "F10": "NCL at ROP 1: no PET below 1.31 s over all seeds (at least one PET recorded).",
    "F11": "NCL runs: all-normal − half-aggressive and all-normal − half-conservative speed (paired) both have CIs above 0.",
    "F12": "Half-conservative − all-normal low-speed share (paired) has a CI above 0; the means are within ±15 points "
           "of 22 % and 67 %.",
    "F13": "Per-seed ratio of total delay, half-aggressive/all-normal and half-conservative/all-normal: both 95 % CIs "
           "inside 1 ± 0.2 (an equivalence test: a wide interval is not evidence of a small difference).",
    "F14": "Over all Case 3a runs: zero collisions (ours, from footprints, and SUMO's) and zero deadlocks.",
    "F15": "xxjh-cav − xxjh-hv speed (paired): CI above 0 and mean within 0.3 ± 0.15 m/s.",
    "F16": "Per-seed relative change of total delay (xxjh-cav vs xxjh-hv): CI below 0 and mean within −42.5 % ± 15 points.",
    "F17": "xxjh-cav − xxjh-hv (paired): PET interquartile range CI below 0 and minimum PET CI above 0.",
    "F18": "cav − all-hv total delay (paired by seed): CI below 0. The mean travel speed of both points is "
           "reported, not judged (the paper: slightly lower at first, better later).",
}

Outcome = tuple[str, Verdict]


def _missing(t: pd.DataFrame | None, roles: tuple[str, ...]) -> str | None:
    if t is None or t.empty:
        return "case not run"
    have = set(t["role"].astype(str))
    miss = [r for r in roles if r not in have]
    return f"method(s) missing: {', '.join(r.upper() for r in miss)}" if miss else None


def _judge(text: str, ests: list[Estimate], ok: bool) -> Outcome:
    if not all(e.measured for e in ests):
        return f"{text} (fewer than 2 seeds with data)", Verdict.NOT_MEASURED
    return text, Verdict.HOLDS if ok else Verdict.FAILS


def _volumes(t: pd.DataFrame) -> list[float]:
    return sorted(pd.to_numeric(t["volume_veh_h"]).unique().tolist())


def _rops(t: pd.DataFrame) -> list[float]:
    return sorted(pd.to_numeric(t["rop"]).unique().tolist())


def f1(t):
    roles = ("fcfs", "batch", "cl", "ncl")
    if (m := _missing(t, roles)):
        return m, Verdict.NOT_MEASURED
    ests = {r: slope_by_seed(t, "volume_veh_h", SPEED, role=r) for r in roles}
    text = "; ".join(f"{r.upper()} {e.fmt(3, 'm/s per 100 veh/h', True, 100)}" for r, e in ests.items())
    return _judge("slope: " + text, list(ests.values()), all(e.below(0) for e in ests.values()))


def f2(t):
    if (m := _missing(t, ("fcfs", "batch", "cl", "ncl"))):
        return m, Verdict.NOT_MEASURED
    cmp = [(v, a, b, paired(by_seed(t, SPEED, role=a, volume_veh_h=v), by_seed(t, SPEED, role=b, volume_veh_h=v)))
           for v in _volumes(t) for a in ("ncl", "cl") for b in ("fcfs", "batch")]
    worst = min(cmp, key=lambda c: c[3].lo if c[3].measured else float("-inf"))
    n_ok = sum(c[3].above(0) for c in cmp)
    text = (f"{n_ok}/{len(cmp)} comparisons significant; smallest: {worst[1].upper()}−{worst[2].upper()} at "
            f"{worst[0]:g} veh/h {worst[3].fmt(2, 'm/s', True)}")
    return _judge(text, [c[3] for c in cmp], n_ok == len(cmp))


def f3(t):
    if (m := _missing(t, ("fcfs", "batch"))):
        return m, Verdict.NOT_MEASURED
    low = [v for v in _volumes(t) if v < 200]
    if not low:
        return "no volume below 200 veh/h in the sweep", Verdict.NOT_MEASURED
    ests = [(v, paired(by_seed(t, SPEED, role="fcfs", volume_veh_h=v), by_seed(t, SPEED, role="batch", volume_veh_h=v)))
            for v in low]
    text = "; ".join(f"FCFS−Batch at {v:g} veh/h {e.fmt(2, 'm/s', True)}" for v, e in ests)
    return _judge(text, [e for _, e in ests], all(e.above(0) for _, e in ests))


def f4(t):
    roles = ("fcfs", "batch", "cl", "ncl")
    if (m := _missing(t, roles)):
        return m, Verdict.NOT_MEASURED
    vols = _volumes(t)
    if 200.0 not in vols or vols[-1] <= 200.0:
        return "the sweep has no 200 veh/h point or nothing above it", Verdict.NOT_MEASURED
    drop = {r: by_seed(t, SPEED, role=r, volume_veh_h=200.0) - by_seed(t, SPEED, role=r, volume_veh_h=vols[-1])
            for r in roles}
    own = mean_ci(drop["fcfs"].dropna())
    ests = {r: paired(drop["fcfs"], drop[r]) for r in roles[1:]}
    text = (f"FCFS drop 200→{vols[-1]:g} veh/h {own.fmt(2, 'm/s')}; minus the drop of "
            + ", ".join(f"{r.upper()} {e.fmt(2, 'm/s', True)}" for r, e in ests.items()))
    return _judge(text, [own, *ests.values()], all(e.above(0) for e in ests.values()))


def f5(t):
    if (m := _missing(t, ("ncl", "cl"))):
        return m, Verdict.NOT_MEASURED
    vols = _volumes(t)
    gaps = {v: by_seed(t, SPEED, role="ncl", volume_veh_h=v) - by_seed(t, SPEED, role="cl", volume_veh_h=v) for v in vols}
    rows = pd.DataFrame([{"seed": s, "volume_veh_h": v, "gap": g} for v, ser in gaps.items() for s, g in ser.items()])
    slope = slope_by_seed(rows, "volume_veh_h", "gap") if not rows.empty else mean_ci([])
    first, last = mean_ci(gaps[vols[0]].dropna()), mean_ci(gaps[vols[-1]].dropna())
    text = (f"NCL−CL at {vols[0]:g} veh/h {first.fmt(2, 'm/s', True)}, at {vols[-1]:g} veh/h {last.fmt(2, 'm/s', True)}; "
            f"slope {slope.fmt(3, 'm/s per 100 veh/h', True, 100)}")
    return _judge(text, [first, last, slope], first.mean > 0 and slope.below(0))


def f6(t):
    if (m := _missing(t, ("batch", "ncl"))):
        return m, Verdict.NOT_MEASURED
    r = ratio(by_seed(t, DELAY, role="ncl"), by_seed(t, DELAY, role="batch"))
    nd, bd = mean_ci(by_seed(t, DELAY, role="ncl")), mean_ci(by_seed(t, DELAY, role="batch"))
    text = f"NCL/Batch total delay {r.fmt(2)} (NCL {nd.fmt(1, 's')}, Batch {bd.fmt(1, 's')})"
    return _judge(text, [r], r.below(1.0) and abs(r.mean - 0.5) <= TOLERANCE["F6"])


def f7(t):
    if (m := _missing(t, ("ncl", "batch"))):
        return m, Verdict.NOT_MEASURED
    parts, ests, ok = [], [], True
    for r in ("ncl", "batch"):
        sv, sd = slope_by_seed(t, "rop", SPEED, role=r), slope_by_seed(t, "rop", DELAY, role=r)
        parts.append(f"{r.upper()}: speed {sv.fmt(3, 'm/s', True, 0.1)}, delay {sd.fmt(1, 's', True, 0.1)} per +10 % ROP")
        ests += [sv, sd]
        ok &= sv.above(0) and sd.below(0)
    return _judge("; ".join(parts), ests, ok)


def f8(t):
    if (m := _missing(t, ("ncl", "batch"))):
        return m, Verdict.NOT_MEASURED
    ests, ok, rows = [], True, []
    for rop in _rops(t):
        ds = paired(by_seed(t, SPEED, role="ncl", rop=rop), by_seed(t, SPEED, role="batch", rop=rop))
        dd = paired(by_seed(t, DELAY, role="ncl", rop=rop), by_seed(t, DELAY, role="batch", rop=rop))
        ests += [ds, dd]
        ok &= ds.above(0) and dd.below(0)
        rows.append((rop, ds, dd))
    if not all(e.measured for e in ests):
        return "fewer than 2 seeds with data at some ROP", Verdict.NOT_MEASURED
    rop, ds, dd = min(rows, key=lambda r: r[1].lo)
    n_low = min(mean_ci(by_seed(t, SPEED, role="ncl", rop=r)).mean for r in _rops(t))
    b_high = max(mean_ci(by_seed(t, SPEED, role="batch", rop=r)).mean for r in _rops(t))
    ok &= n_low > b_high
    text = (f"NCL's lowest mean speed {n_low:.2f} m/s vs Batch's highest {b_high:.2f} m/s; weakest ROP "
            f"{rop:g}: speed NCL−Batch {ds.fmt(2, 'm/s', True)}, delay {dd.fmt(1, 's', True)}")
    return text, Verdict.HOLDS if ok else Verdict.FAILS


def f9(t):
    if (m := _missing(t, ("ncl", "batch"))):
        return m, Verdict.NOT_MEASURED
    parts, ests, ok = [], [], True
    for r in ("ncl", "batch"):
        si, sm = slope_by_seed(t, "rop", "pet_iqr_s", role=r), slope_by_seed(t, "rop", "min_pet_s", role=r)
        parts.append(f"{r.upper()}: PET IQR {si.fmt(3, 's', True, 0.1)}, min PET {sm.fmt(3, 's', True, 0.1)} per +10 % ROP")
        ests += [si, sm]
        ok &= si.below(0) and sm.above(0)
    return _judge("; ".join(parts), ests, ok)


def f10(t):
    if (m := _missing(t, ("ncl",))):
        return m, Verdict.NOT_MEASURED

    def counts(role: str) -> tuple[int, int, float]:
        sub = t[(t["role"] == role) & (pd.to_numeric(t["rop"]) == 1.0)]
        low = _finite(sub, "min_pet_s")
        return _sum(sub, "pet_n"), _sum(sub, "pet_serious") + _sum(sub, "pet_general"), min(low, default=float("nan"))

    n, bad, low = counts("ncl")
    if n == 0:
        return "no PET recorded at ROP 1 (no conflicting passages)", Verdict.NOT_MEASURED
    text = f"NCL at ROP 1: {bad} of {n} PETs below 1.31 s (minimum {low:.2f} s)"
    if "batch" in set(t["role"]):
        bn, bb, bl = counts("batch")
        text += f"; Batch: {bb} of {bn}" + (f" (minimum {bl:.2f} s)" if bn else "")
    return text, Verdict.HOLDS if bad == 0 else Verdict.FAILS


def _sum(sub: pd.DataFrame, col: str) -> int:
    return int(pd.to_numeric(sub[col], errors="coerce").fillna(0).sum()) if col in sub.columns else 0


def _finite(sub: pd.DataFrame, col: str) -> list[float]:
    if col not in sub.columns:
        return []
    x = pd.to_numeric(sub[col], errors="coerce")
    return [float(v) for v in x[np.isfinite(x)]]


def _ncl(t, points: tuple[str, ...]) -> str | None:
    if (m := _missing(t, ("ncl",))):
        return m
    have = set(t["point"].astype(str))
    miss = [p for p in points if p not in have]
    return f"point(s) missing: {', '.join(miss)}" if miss else None


A3 = ("all-normal", "half-aggressive", "half-conservative")
B3 = ("xxjh-hv", "xxjh-cav")


def f11(t):
    if (m := _ncl(t, A3)):
        return m, Verdict.NOT_MEASURED
    base = by_seed(t, SPEED, role="ncl", point="all-normal")
    ests = {p: paired(base, by_seed(t, SPEED, role="ncl", point=p)) for p in A3[1:]}
    text = "; ".join(f"all-normal − {p} {e.fmt(2, 'm/s', True)}" for p, e in ests.items())
    return _judge(text, list(ests.values()), all(e.above(0) for e in ests.values()))


def f12(t):
    if (m := _ncl(t, A3)):
        return m, Verdict.NOT_MEASURED
    n, c = (by_seed(t, "low_speed_share", role="ncl", point=p) for p in ("all-normal", "half-conservative"))
    d, en, ec = paired(c, n), mean_ci(n), mean_ci(c)
    tol = TOLERANCE["F12"]
    text = (f"all-normal {en.fmt(0, '%', scale=100)}, half-conservative {ec.fmt(0, '%', scale=100)}; "
            f"difference {d.fmt(0, 'points', True, 100)}")
    ok = d.above(0) and abs(en.mean - 0.22) <= tol and abs(ec.mean - 0.67) <= tol
    if d.above(0) and not ok:
        text += " (direction holds, level differs)"
    return _judge(text, [d, en, ec], ok)


def f13(t):
    if (m := _ncl(t, A3)):
        return m, Verdict.NOT_MEASURED
    base = by_seed(t, DELAY, role="ncl", point="all-normal")
    ests = {p: ratio(by_seed(t, DELAY, role="ncl", point=p), base) for p in A3[1:]}
    text = "; ".join(f"{p}/all-normal delay {e.fmt(2)}" for p, e in ests.items())
    tol = TOLERANCE["F13"]  # equivalence: the whole interval inside 1 ± tol, not just the mean
    return _judge(text, list(ests.values()), all(e.lo >= 1.0 - tol and e.hi <= 1.0 + tol for e in ests.values()))


def f14(t):
    if (m := _missing(t, ("ncl",))):
        return m, Verdict.NOT_MEASURED
    sub = t[t["role"] == "ncl"]
    c, sc, d = _sum(sub, "collisions"), _sum(sub, "sumo_collisions"), _sum(sub, "deadlocks")
    g = _sum(sub, "gridlocks")
    text = f"{len(sub)} runs: {c} collisions (ours), {sc} (SUMO), {d} deadlocks ({g} of them gridlocks)"
    return text, Verdict.HOLDS if c == sc == d == 0 else Verdict.FAILS


def f15(t):
    if (m := _ncl(t, B3)):
        return m, Verdict.NOT_MEASURED
    e = paired(by_seed(t, SPEED, role="ncl", point="xxjh-cav"), by_seed(t, SPEED, role="ncl", point="xxjh-hv"))
    return _judge(f"speed xxjh-cav − xxjh-hv {e.fmt(2, 'm/s', True)}", [e],
                  e.above(0) and abs(e.mean - 0.3) <= TOLERANCE["F15"])


def f16(t):
    if (m := _ncl(t, B3)):
        return m, Verdict.NOT_MEASURED
    e = relative_change(by_seed(t, DELAY, role="ncl", point="xxjh-cav"), by_seed(t, DELAY, role="ncl", point="xxjh-hv"))
    return _judge(f"total delay change {e.fmt(1, '%', True, 100)}", [e],
                  e.below(0) and abs(e.mean + 0.425) <= TOLERANCE["F16"])


def f17(t):
    if (m := _ncl(t, B3)):
        return m, Verdict.NOT_MEASURED
    iqr = paired(by_seed(t, "pet_iqr_s", role="ncl", point="xxjh-cav"), by_seed(t, "pet_iqr_s", role="ncl", point="xxjh-hv"))
    low = paired(by_seed(t, "min_pet_s", role="ncl", point="xxjh-cav"), by_seed(t, "min_pet_s", role="ncl", point="xxjh-hv"))
    text = f"xxjh-cav − xxjh-hv: PET IQR {iqr.fmt(2, 's', True)}, min PET {low.fmt(2, 's', True)}"
    return _judge(text, [iqr, low], iqr.below(0) and low.above(0))


H8 = ("all-hv", "cav")


def f18(t):
    if (m := _ncl(t, H8)):
        return m, Verdict.NOT_MEASURED
    hv_d, cav_d = (by_seed(t, DELAY, role="ncl", point=p) for p in H8)
    d = paired(cav_d, hv_d)
    hv_v, cav_v = (mean_ci(by_seed(t, SPEED, role="ncl", point=p)) for p in H8)
    text = (f"total delay cav − all-hv {d.fmt(1, 's', True)} (all-hv {mean_ci(hv_d).fmt(1, 's')}, "
            f"cav {mean_ci(cav_d).fmt(1, 's')}); speed all-hv {hv_v.fmt(2, 'm/s')}, cav {cav_v.fmt(2, 'm/s')}")
    return _judge(text, [d], d.below(0))


RULES: dict[str, Callable[[pd.DataFrame | None], Outcome]] = {
    "F1": f1, "F2": f2, "F3": f3, "F4": f4, "F5": f5, "F6": f6, "F7": f7, "F8": f8, "F9": f9, "F10": f10,
    "F11": f11, "F12": f12, "F13": f13, "F14": f14, "F15": f15, "F16": f16, "F17": f17, "F18": f18,
}


def evaluate(tables: dict[str, pd.DataFrame], fids: tuple[str, ...] = tuple(RULES)) -> list[Finding]:
    """Apply the rules ``fids`` to the case tables (case name → results table)."""
    out = []
    for fid in fids:
        case, statement = STATEMENTS[fid]
        ours, verdict = RULES[fid](tables.get(case))
        out.append(Finding(fid, case, statement, ours, verdict))
    return out

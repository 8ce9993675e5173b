"""Means and 95 % confidence intervals over seeds (Student t), paired by seed for differences.

The paper reports single runs; a reproduction runs every point over seeds (SPEC §8). Runs of
two methods (or two points) with the same seed see the same random arrivals, so differences
are taken per seed first and the interval is that of the per-seed differences. A trend over a
swept parameter (volume, ROP) is the per-seed least-squares slope, then the interval over seeds.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as sps

CONFIDENCE = 0.95


@dataclass(frozen=True)
class Estimate:
    """Mean over ``n`` seeds with its t-based 95 % interval [lo, hi] (NaN when n < 2)."""

    mean: float
    lo: float
    hi: float
    n: int

    @property
    def measured(self) -> bool:
        return self.n >= 2 and math.isfinite(self.lo)

    def above(self, x: float = 0.0) -> bool:
        """The whole interval lies above ``x`` (a significant increase)."""
        return self.measured and self.lo > x

    def below(self, x: float = 0.0) -> bool:
        return self.measured and self.hi < x

    def fmt(self, nd: int = 2, unit: str = "", signed: bool = False, scale: float = 1.0) -> str:
        if self.n == 0 or not math.isfinite(self.mean):
            return "n/a"
        f = f"{{:+.{nd}f}}" if signed else f"{{:.{nd}f}}"
        u = f" {unit}" if unit else ""
        if not self.measured:
            return f"{f.format(self.mean * scale)}{u} (n={self.n}, no CI)"
        return f"{f.format(self.mean * scale)} [{f.format(self.lo * scale)}, {f.format(self.hi * scale)}]{u}"


NO_DATA = Estimate(float("nan"), float("nan"), float("nan"), 0)


def mean_ci(values: Iterable[float], confidence: float = CONFIDENCE) -> Estimate:
    """Mean and t interval of the finite values; NaN bounds for fewer than two."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return NO_DATA
    m = float(x.mean())
    if x.size < 2:
        return Estimate(m, float("nan"), float("nan"), int(x.size))
    half = float(sps.t.ppf(0.5 + confidence / 2.0, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return Estimate(m, m - half, m + half, int(x.size))


def by_seed(table: pd.DataFrame, metric: str, **where) -> pd.Series:
    """``metric`` per seed for the rows matching ``where`` (column == value; floats compared with tolerance)."""
    if table.empty or metric not in table.columns:
        return pd.Series(dtype=float)
    mask = np.ones(len(table), dtype=bool)
    for col, value in where.items():
        if col not in table.columns:
            return pd.Series(dtype=float)
        if isinstance(value, float):
            mask &= np.isclose(pd.to_numeric(table[col], errors="coerce").to_numpy(float), value)
        else:
            mask &= (table[col].astype(str) == str(value)).to_numpy()
    sub = table[mask]
    return pd.to_numeric(sub[metric], errors="coerce").groupby(sub["seed"]).mean().dropna()


def paired(a: pd.Series, b: pd.Series, op: Callable[[pd.Series, pd.Series], pd.Series] = lambda x, y: x - y) -> Estimate:
    """Interval of ``op(a, b)`` over the seeds both series have (default a − b)."""
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1, join="inner").dropna()
    if both.empty:
        return NO_DATA
    vals = op(both["a"], both["b"]).replace([np.inf, -np.inf], np.nan)
    return mean_ci(vals.to_numpy(float))


def ratio(a: pd.Series, b: pd.Series) -> Estimate:
    """Per-seed a / b (seeds with b == 0 dropped)."""
    return paired(a, b.where(b != 0), lambda x, y: x / y)


def relative_change(new: pd.Series, base: pd.Series) -> Estimate:
    """Per-seed (new − base) / base."""
    return paired(new, base.where(base != 0), lambda x, y: (x - y) / y)


def slope_by_seed(table: pd.DataFrame, x_col: str, metric: str, **where) -> Estimate:
    """Per-seed least-squares slope of ``metric`` over ``x_col`` (≥ 2 distinct x per seed), then its interval."""
    if table.empty or metric not in table.columns or x_col not in table.columns:
        return NO_DATA
    sub = table
    for col, value in where.items():
        sub = sub[sub[col].astype(str) == str(value)]
    slopes = []
    for _, g in sub.groupby("seed"):
        x = pd.to_numeric(g[x_col], errors="coerce").to_numpy(float)
        y = pd.to_numeric(g[metric], errors="coerce").to_numpy(float)
        ok = np.isfinite(x) & np.isfinite(y)
        if np.unique(x[ok]).size >= 2:
            slopes.append(float(np.polyfit(x[ok], y[ok], 1)[0]))
    return mean_ci(slopes)

"""Confidence intervals and per-metric summaries of sweep records.

Intervals stay inside the quantity's range. Rates use the Wilson score interval (within [0, 1],
good coverage for small n and rates near 0 or 1). A summary mean uses the Student t interval for a
quantity that takes negative values, and for one that does not (distances, durations, energies) a
percentile bootstrap with a fixed seed, which stays inside the values' range and is reproducible.
Below MIN_N values no interval is given (NaN): two values say nothing about the spread. Missing
values (None, NaN) are dropped and the count of the values actually used is reported as `n`.
Formulas: docs/sweeps.md.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from scipy import stats as sstats

STATS = ("rate", "mean", "mean_boot", "median")
MIN_N = 3  # fewer values than this get no interval


class Estimate(NamedTuple):
    """A point estimate with its 95 % (or `level`) interval and the number of values behind it."""
    value: float
    lo: float
    hi: float
    n: int

    def as_dict(self) -> dict:
        """The summary cell format: {"value", "ci95": [lo, hi], "n"}."""
        return {"value": self.value, "ci95": [self.lo, self.hi], "n": self.n}


_NAN = float("nan")


def _z(level: float) -> float:
    return float(sstats.norm.ppf(0.5 + level / 2))


def wilson_ci(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion successes / n.

    centre = (p + z^2 / 2n) / (1 + z^2 / n), half = z sqrt(p (1 - p) / n + z^2 / 4n^2) / (1 + z^2 / n).
    Returns (lo, hi) in [0, 1]; (nan, nan) when n == 0. E.g. 68/100 -> (0.584, 0.763).
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"wilson_ci needs 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return _NAN, _NAN
    p, z2 = successes / n, z * z
    denom = 1 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _values(values: Iterable[Any]) -> np.ndarray:
    """Values as float64 with None and NaN dropped (infinities are kept: they are data)."""
    arr = np.array([_NAN if v is None else float(v) for v in values], np.float64)
    return arr[~np.isnan(arr)]


def rate_ci(values: Iterable[Any], level: float = 0.95) -> Estimate:
    """Success rate of bool (or 0/1) values with its Wilson interval; None and NaN are dropped."""
    x = _values(values)
    if np.any((x != 0) & (x != 1)):
        bad = sorted(set(x[(x != 0) & (x != 1)].tolist()))[:5]
        raise ValueError(f"rate_ci needs bool or 0/1 values, got {bad}")
    n, k = int(x.size), int(x.sum())
    lo, hi = wilson_ci(k, n, _z(level)) if n >= MIN_N else (_NAN, _NAN)
    return Estimate(k / n if n else _NAN, lo, hi, n)


def _bootstrap(x: np.ndarray, stat: Any, level: float, n_boot: int, seed: int) -> tuple[float, float]:
    """Percentile bootstrap interval of `stat` (a reducing numpy function) with a fixed seed."""
    rng = np.random.default_rng(seed)
    reps = stat(x[rng.integers(0, x.size, (n_boot, x.size))], axis=1)
    return float(np.quantile(reps, 0.5 - level / 2)), float(np.quantile(reps, 0.5 + level / 2))


def mean_ci(values: Iterable[Any], level: float = 0.95, method: str = "t", n_boot: int = 2000,
            seed: int = 0) -> Estimate:
    """Mean of `values` with a confidence interval; None and NaN are dropped first.

    Args: method: "t" (Student t: mean +- t_{n-1} s / sqrt(n)), "bootstrap" (percentile
      bootstrap of the mean, `n_boot` resamples drawn with `seed`, so the result is reproducible)
      or "auto" (bootstrap when no value is negative, so the interval never leaves [0, inf); else t).
    Returns: Estimate(value, lo, hi, n) with n the values used; value nan when n == 0 and the
      interval (nan, nan) when n < MIN_N.
    """
    if method not in ("t", "bootstrap", "auto"):
        raise ValueError(f"mean_ci method {method!r}; allowed: t, bootstrap, auto")
    x = _values(values)
    n = int(x.size)
    if n == 0:
        return Estimate(_NAN, _NAN, _NAN, 0)
    m = float(x.mean())
    if n < MIN_N:
        return Estimate(m, _NAN, _NAN, n)
    if method == "bootstrap" or (method == "auto" and not np.any(x < 0)):
        return Estimate(m, *_bootstrap(x, np.mean, level, n_boot, seed), n)
    half = float(sstats.t.ppf(0.5 + level / 2, n - 1)) * float(x.std(ddof=1)) / math.sqrt(n)
    return Estimate(m, m - half, m + half, n)


def median_ci(values: Iterable[Any], level: float = 0.95, n_boot: int = 2000, seed: int = 0) -> Estimate:
    """Median with a percentile-bootstrap interval (fixed seed); None and NaN are dropped first."""
    x = _values(values)
    n = int(x.size)
    if n == 0:
        return Estimate(_NAN, _NAN, _NAN, 0)
    m = float(np.median(x))
    if n < MIN_N:
        return Estimate(m, _NAN, _NAN, n)
    return Estimate(m, *_bootstrap(x, np.median, level, n_boot, seed), n)


@dataclasses.dataclass(frozen=True)
class Metric:
    """One summary metric: which statistic of which record field, over which records.

    stat: "rate" (Wilson, bool field), "mean" (mean_ci "auto": bootstrap for a quantity without
    negative values, else t), "mean_boot" (bootstrap mean) or "median" (bootstrap median).
    where: optional bool field; only records where it is true count (e.g. offset_mm only over
    trials with contact).
    """
    field: str
    stat: str = "mean"
    where: str | None = None

    def __post_init__(self) -> None:
        if self.stat not in STATS:
            raise ValueError(f"metric on {self.field!r}: stat {self.stat!r}; allowed: {', '.join(STATS)}")


def _as_metric(spec: Metric | tuple[str, str] | str) -> Metric:
    """Accept Metric, (stat, field) or a bare field name (mean)."""
    if isinstance(spec, Metric):
        return spec
    if isinstance(spec, str):
        return Metric(spec)
    stat, field = spec
    return Metric(field, stat)


def group_order(value: Any) -> tuple:
    """Sort key for group values of mixed types: numbers ascending, then strings, then None."""
    if value is None:
        return (2, "")
    if isinstance(value, (bool, int, float)):
        return (0, float(value))
    return (1, str(value))


def _selected(value: Any) -> bool:
    """A `where` field selects a record when it is true; None and NaN do not select."""
    return value is not None and value == value and bool(value)


def estimate(records: Sequence[Mapping], metric: Metric, level: float = 0.95) -> Estimate:
    """The `metric` of `records`; records lacking the field count as missing."""
    rows = [r for r in records if metric.where is None or _selected(r.get(metric.where))]
    values = [r.get(metric.field) for r in rows]
    if metric.stat == "rate":
        return rate_ci(values, level)
    if metric.stat == "median":
        return median_ci(values, level)
    return mean_ci(values, level, "bootstrap" if metric.stat == "mean_boot" else "auto")


def summarize(records: Sequence[Mapping], spec: Mapping[str, Metric | tuple[str, str] | str],
              by: str | None = None, level: float = 0.95) -> dict:
    """Summarize records metric by metric: {name: {"value", "ci95": [lo, hi], "n"}}.

    Args: spec: metric name -> Metric, (stat, field) or a field name (its mean), e.g.
      {"success_rate": ("rate", "success"), "offset_mm": Metric("offset_mm", "median")}.
      by: optional field to group by; then the result is {group value: {name: ...}} with groups in
      sorted order. level: interval level (the key stays "ci95" as the summary format is fixed).
    """
    metrics = {name: _as_metric(s) for name, s in spec.items()}
    if by is None:
        return {name: estimate(records, m, level).as_dict() for name, m in metrics.items()}
    groups = sorted({r.get(by) for r in records}, key=group_order)
    return {g: summarize([r for r in records if r.get(by) == g], metrics, None, level) for g in groups}

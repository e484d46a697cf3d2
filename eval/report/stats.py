"""Means and medians over scenes with an interval fit for the quantity, pooled rates, and
how a report shows them.

Means and medians (and the median of paired differences) get a percentile bootstrap 95 %
interval (resampling scenes with a fixed seed): the resampled means of values in [0, 100]
stay in [0, 100], so an interval of a percentage never leaves its range (a t-interval on 3
scenes gives "60 ± 68"). Proportions of judgements get
Wilson's score interval (:func:`eval.forced_choice.wilson_interval`). The bounds of every
metric are in :data:`BOUNDS`; intervals are clipped to them as well. A rate pooled over
scenes (catastrophes among all matched instances: sum of counts over sum of instances, not a
mean of per-scene shares) gets the same bootstrap, resampling scenes with their counts.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
CI_METHOD = ("95 % CI: percentile bootstrap over scenes (2000 resamples, seed 0), clipped to "
             "the metric's range; none when n = 1")
NOT_AVAILABLE = "n/a"


@dataclass(frozen=True)
class Summary:
    """An estimate over scenes, its 95 % interval [low, high] (NaN when n < 2) and n scenes.

    ``mean`` holds the estimate: the mean for :func:`summarise`, the median for
    :func:`summarise_median`, the pooled rate for :func:`pooled_rate` (``value`` names it
    neutrally)."""

    mean: float
    low: float
    high: float
    n: int

    @property
    def value(self) -> float:
        return self.mean

    @property
    def available(self) -> bool:
        return self.n > 0

    @property
    def has_interval(self) -> bool:
        return math.isfinite(self.low) and math.isfinite(self.high)

    @property
    def half_width(self) -> float:
        """Half the interval's width (NaN without one), for error bars."""
        return (self.high - self.low) / 2 if self.has_interval else math.nan


def finite(values: Iterable[float]) -> np.ndarray:
    return np.array([float(v) for v in values if v is not None and math.isfinite(float(v))])


def summarise(values: Iterable[float], bounds: tuple[float, float] | None = None,
              seed: int = BOOTSTRAP_SEED) -> Summary:
    """Mean and bootstrap 95 % interval of the finite ``values`` (NaN / None are not
    available), clipped to ``bounds`` (low, high) when given."""
    return _bootstrapped(finite(values), np.mean, bounds, seed)


def summarise_median(values: Iterable[float], bounds: tuple[float, float] | None = None,
                     seed: int = BOOTSTRAP_SEED) -> Summary:
    """Median and bootstrap 95 % interval of the finite ``values``; of paired differences,
    the median difference (not the difference of the medians)."""
    return _bootstrapped(finite(values), np.median, bounds, seed)


def _bootstrapped(data: np.ndarray, statistic, bounds: tuple[float, float] | None,
                  seed: int) -> Summary:
    n = len(data)
    if n == 0:
        return Summary(math.nan, math.nan, math.nan, 0)
    value = float(statistic(data))
    if n < 2:
        return Summary(value, math.nan, math.nan, 1)
    if float(np.ptp(data)) <= 1e-12 * max(1.0, abs(value)):  # equal up to rounding noise
        return Summary(value, value, value, n)
    rng = np.random.default_rng(seed)
    draws = statistic(data[rng.integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))], axis=1)
    return _clipped(value, draws, n, bounds)


def _clipped(value: float, draws: np.ndarray, n: int,
             bounds: tuple[float, float] | None) -> Summary:
    low, high = (float(q) for q in np.percentile(draws, [2.5, 97.5]))
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return Summary(value, min(low, value), max(high, value), n)


def pooled_rate(counts: Iterable[float], totals: Iterable[float],
                seed: int = BOOTSTRAP_SEED) -> Summary:
    """100 x sum(counts) / sum(totals) over the scenes (pairs of finite values with a
    positive total), with a bootstrap 95 % interval resampling scenes; n = scenes."""
    num, den = _counts(counts, totals)
    return _pooled(num[:, None], den[:, None], seed, (0.0, 100.0))


def paired_rate_difference(counts_a, totals_a, counts_b, totals_b,
                           seed: int = BOOTSTRAP_SEED) -> Summary:
    """Pooled rate of b minus pooled rate of a (percentage points) over the same scenes
    (given in the same order), the scenes resampled together."""
    num_a, den_a = np.asarray(counts_a, float), np.asarray(totals_a, float)
    num_b, den_b = np.asarray(counts_b, float), np.asarray(totals_b, float)
    keep = (np.isfinite(num_a) & np.isfinite(den_a) & np.isfinite(num_b) & np.isfinite(den_b)
            & (den_a > 0) & (den_b > 0))
    num = np.stack([num_a[keep], num_b[keep]], axis=1)  # (n, 2)
    den = np.stack([den_a[keep], den_b[keep]], axis=1)
    return _pooled(num, den, seed, None, difference=True)


def _counts(counts, totals) -> tuple[np.ndarray, np.ndarray]:
    num, den = np.asarray(list(counts), float), np.asarray(list(totals), float)
    keep = np.isfinite(num) & np.isfinite(den) & (den > 0)
    return num[keep], den[keep]


def _pooled(num: np.ndarray, den: np.ndarray, seed: int, bounds, difference: bool = False
            ) -> Summary:
    """num, den: (n scenes, k columns); the rate per column (or column 1 - column 0)."""
    n = len(num)
    if n == 0:
        return Summary(math.nan, math.nan, math.nan, 0)

    def rate(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # (..., n, k) -> (..., k)
        return 100.0 * a.sum(axis=-2) / np.maximum(b.sum(axis=-2), 1e-300)

    def stat(r: np.ndarray) -> np.ndarray:
        return r[..., 1] - r[..., 0] if difference else r[..., 0]

    value = float(stat(rate(num, den)))
    if n < 2:
        return Summary(value, math.nan, math.nan, 1)
    index = np.random.default_rng(seed).integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))
    draws = stat(rate(num[index], den[index]))
    if float(np.ptp(draws)) <= 1e-12 * max(1.0, abs(value)):
        return Summary(value, value, value, n)
    return _clipped(value, draws, n, bounds)


def number(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits (all integer digits when it is larger)."""
    if not math.isfinite(value):
        return NOT_AVAILABLE
    shown = f"{value:.{digits}g}"
    return f"{value:.0f}" if "e+" in shown else shown


def interval(summary: Summary) -> str:
    """``[low, high]`` or the empty string without an interval."""
    if not summary.has_interval:
        return ""
    return f"[{number(summary.low, 3)}, {number(summary.high, 3)}]"


def cell(summary: Summary, bold: bool = False, show_n: bool = True) -> str:
    """``mean [low, high] (n=k)``; ``n/a`` when no scene has a value."""
    if not summary.available:
        return NOT_AVAILABLE
    mean = number(summary.mean)
    mean = f"**{mean}**" if bold else mean
    spread = f" {interval(summary)}" if summary.has_interval else ""
    return f"{mean}{spread}" + (f" (n={summary.n})" if show_n else "")

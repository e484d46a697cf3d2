"""Means over scenes with an interval fit for the quantity, and how a report shows them.

Means get a percentile bootstrap 95 % interval (resampling scenes with a fixed seed): the
resampled means of values in [0, 100] stay in [0, 100], so an interval of a percentage never
leaves its range (a t-interval on 3 scenes gives "60 ± 68"). Proportions of judgements get
Wilson's score interval (:func:`eval.forced_choice.wilson_interval`). The bounds of every
metric are in :data:`BOUNDS`; intervals are clipped to them as well.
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
    """Mean of the finite values, its 95 % interval [low, high] (NaN when n < 2) and n."""

    mean: float
    low: float
    high: float
    n: int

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
    data = finite(values)
    n = len(data)
    if n == 0:
        return Summary(math.nan, math.nan, math.nan, 0)
    mean = float(data.mean())
    if n < 2:
        return Summary(mean, math.nan, math.nan, 1)
    if float(np.ptp(data)) <= 1e-12 * max(1.0, abs(mean)):  # equal up to rounding noise
        return Summary(mean, mean, mean, n)
    rng = np.random.default_rng(seed)
    means = data[rng.integers(0, n, size=(BOOTSTRAP_RESAMPLES, n))].mean(axis=1)
    low, high = (float(q) for q in np.percentile(means, [2.5, 97.5]))
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return Summary(mean, min(low, mean), max(high, mean), n)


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

"""Means over scenes with a Student-t 95 % confidence interval, and how a report shows them."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import stats

CI_METHOD = ("95 % CI: Student-t interval over scenes, mean ± t(0.975, n−1)·s/√n "
             "(no interval when n = 1)")
NOT_AVAILABLE = "n/a"


@dataclass(frozen=True)
class Summary:
    """Mean of the finite values, its t-interval half-width (NaN when n < 2) and n."""

    mean: float
    half_width: float
    n: int

    @property
    def available(self) -> bool:
        return self.n > 0

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def summarise(values: Iterable[float]) -> Summary:
    """Mean and t-interval of the finite ``values`` (NaN / None are not available)."""
    finite = np.array([float(v) for v in values if v is not None and math.isfinite(float(v))])
    n = len(finite)
    if n == 0:
        return Summary(math.nan, math.nan, 0)
    mean = float(finite.mean())
    if n < 2:
        return Summary(mean, math.nan, 1)
    if float(np.ptp(finite)) <= 1e-12 * max(1.0, abs(mean)):  # equal up to rounding noise
        return Summary(mean, 0.0, n)
    sem = float(finite.std(ddof=1)) / math.sqrt(n)
    return Summary(mean, float(stats.t.ppf(0.975, n - 1)) * sem, n)


def number(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits (all integer digits when it is larger)."""
    if not math.isfinite(value):
        return NOT_AVAILABLE
    shown = f"{value:.{digits}g}"
    return f"{value:.0f}" if "e+" in shown else shown


def cell(summary: Summary, bold: bool = False) -> str:
    """``mean ± half (n=k)``; ``n/a`` when no scene has a value."""
    if not summary.available:
        return NOT_AVAILABLE
    mean = number(summary.mean)
    mean = f"**{mean}**" if bold else mean
    spread = "" if math.isnan(summary.half_width) else f" ± {number(summary.half_width, 2)}"
    return f"{mean}{spread} (n={summary.n})"

"""Paired differences between two jobs beyond the mean: the median difference and the
difference of pooled catastrophe rates, and a word when the two ran on different scenes.

``Δ`` is always ``b − a`` over the scenes where both have a value: for a mean the mean
difference, for a median the median over scenes of the per-scene difference (not the
difference of the two medians), for a rate the pooled rate of b minus that of a (percentage
points). Every one carries a percentile bootstrap 95 % interval over those scenes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from eval.aggregate import Job, SweepTable
from eval.report.scene_sets import scene_set
from eval.report.stats import Summary, paired_rate_difference, summarise, summarise_median
from eval.report.tables import metric_values


@dataclass(frozen=True)
class Delta:
    title: str  # column heading, without the Δ
    metric: str  # per-scene value; for a rate the count of catastrophes
    statistic: str  # mean | median | rate
    total: str | None = None  # for a rate: the count of instances
    unit: str = ""


def family_deltas(family: str, noun: str) -> tuple[Delta, ...]:
    return (Delta(f"{noun} m, median", f"trans_err_{family}_m", "median", unit="m"),
            Delta(f"{noun} catastrophes", f"n_catastrophes_{family}", "rate",
                  f"n_matched_{family}", "pp"))


ROBUST_DELTAS = family_deltas("H", "people") + family_deltas("O", "objects")


def _values(sweep: SweepTable, job: Job, metric: str) -> pd.Series:
    series = metric_values(sweep, job.name, metric)
    return series[np.isfinite(series.to_numpy(dtype=float))]


def paired_delta(sweep: SweepTable, a: Job, b: Job, delta: Delta) -> Summary:
    """``b − a`` of ``delta`` over the scenes both jobs have (see the module docstring)."""
    va, vb = _values(sweep, a, delta.metric), _values(sweep, b, delta.metric)
    if delta.statistic != "rate":
        common = va.index.intersection(vb.index)
        diff = (vb[common] - va[common]).to_numpy(dtype=float)
        return (summarise if delta.statistic == "mean" else summarise_median)(diff)
    assert delta.total is not None
    ta, tb = _values(sweep, a, delta.total), _values(sweep, b, delta.total)
    common = [s for s in va.index.intersection(vb.index).intersection(ta.index)
              .intersection(tb.index) if ta[s] > 0 and tb[s] > 0]
    return paired_rate_difference(va[common], ta[common], vb[common], tb[common])


def scenes_note(sweep: SweepTable, a: Job, b: Job) -> str:
    """Empty when both ran the same scenes, else ``k common of m / n``."""
    sa, sb = scene_set(sweep, a), scene_set(sweep, b)
    if sa == sb:
        return ""
    return f"{len(sa & sb)} common of {len(sb)} / {len(sa)}"

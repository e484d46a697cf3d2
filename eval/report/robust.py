"""Verdicts a few catastrophes cannot carry: per-scene medians beside means, catastrophe
rates and depth errors relative to the true depth, for the people and the objects, and the
objects per category (metrics of :mod:`eval.metrics.catastrophes`).

Every column is paired like Table 1 (over the scenes where every row has a value; rows that
ran on different scene sets get a table per set). A mean or median carries a bootstrap 95 %
interval over scenes; a catastrophe rate is pooled — catastrophes among all the instances of
those scenes, not a mean of per-scene shares — with the scenes resampled with their counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from eval.aggregate import Job, SweepTable
from eval.metrics.catastrophes import (
    CATASTROPHE_H_M,
    CATASTROPHE_O_M,
    CATASTROPHE_O_REL,
    per_category,
)
from eval.report.scene_sets import groups_note, tables_per_scene_set
from eval.report.stats import (
    NOT_AVAILABLE,
    Summary,
    interval,
    number,
    pooled_rate,
    summarise,
    summarise_median,
)
from eval.report.tables import bounds, compared_jobs, paired, row_labels
from recon.categories import OBJECT_CATEGORIES


@dataclass(frozen=True)
class Column:
    title: str
    metric: str  # the per-scene value; for a rate, the count of catastrophes
    statistic: str  # mean | median | rate
    total: str | None = None  # for a rate: the count of instances


def family_columns(family: str, noun: str) -> tuple[Column, ...]:
    return (Column(f"{noun} m, mean", f"trans_err_{family}_m", "mean"),
            Column(f"{noun} m, median", f"trans_err_{family}_m", "median"),
            Column(f"{noun} catastrophes %", f"n_catastrophes_{family}", "rate",
                   f"n_matched_{family}"),
            Column(f"{noun} depth err %, mean", f"depth_rel_err_{family}", "mean"),
            Column(f"{noun} depth err %, median", f"depth_rel_err_{family}", "median"))


ROBUST_COLUMNS = family_columns("H", "people") + family_columns("O", "objects")


def category_columns(category: str) -> tuple[Column, ...]:
    def name(metric: str) -> str:
        return per_category(metric, category)

    return (Column("objects m, mean", name("trans_err_O_m"), "mean"),
            Column("objects m, median", name("trans_err_O_m"), "median"),
            Column("catastrophes %", name("n_catastrophes_O"), "rate", name("n_matched_O")),
            Column("depth err %, mean", name("depth_rel_err_O"), "mean"),
            Column("depth err %, median", name("depth_rel_err_O"), "median"))


def column_summaries(sweep: SweepTable, jobs: Sequence[Job], column: Column,
                     scenes: Sequence[str] | None) -> tuple[int, dict[str, Summary], dict]:
    """n paired scenes, each job's summary of ``column``, and for a rate each job's
    (catastrophes, instances) over those scenes."""
    if column.statistic != "rate":
        common, values = paired(sweep, jobs, column.metric, scenes)
        fn = summarise if column.statistic == "mean" else summarise_median
        return len(common), {k: fn(v, bounds(column.metric)) for k, v in values.items()}, {}
    assert column.total is not None
    counts, totals = _positive_totals(sweep, jobs, column, scenes)
    n = len(next(iter(totals.values()), []))
    summaries = {k: pooled_rate(counts[k], totals[k]) for k in counts}
    tallies = {k: (int(np.sum(counts[k])), int(np.sum(totals[k]))) for k in counts}
    return n, summaries, tallies


def _positive_totals(sweep, jobs, column, scenes):
    """Counts and totals over the scenes where every job has both and a total above 0."""
    common_c, counts = paired(sweep, jobs, column.metric, scenes)
    common_t, totals = paired(sweep, jobs, column.total, scenes)
    both = sorted(set(common_c) & set(common_t))
    index_c = {s: i for i, s in enumerate(common_c)}
    index_t = {s: i for i, s in enumerate(common_t)}
    keep = [s for s in both if all(totals[j.name][index_t[s]] > 0 for j in jobs)]
    return ({j.name: np.array([counts[j.name][index_c[s]] for s in keep]) for j in jobs},
            {j.name: np.array([totals[j.name][index_t[s]] for s in keep]) for j in jobs})


def _cell(summary: Summary, tally: tuple[int, int] | None, bold: bool) -> str:
    if not summary.available:
        return NOT_AVAILABLE
    value = number(summary.value)
    value = f"**{value}**" if bold else value
    spread = f" {interval(summary)}" if summary.has_interval else ""
    return value + spread + (f" ({tally[0]}/{tally[1]})" if tally else "")


def robust_table(sweep: SweepTable, columns: Sequence[Column], jobs: Sequence[Job],
                 scenes: Sequence[str] | None, labels: dict[str, str]) -> list[str]:
    """One paired table: ``jobs`` x ``columns`` over ``scenes``; the lowest value bold."""
    data = {c: column_summaries(sweep, jobs, c, scenes) for c in columns}
    lines = ["| method / ablation / τ | " + " | ".join(f"{c.title} ↓" for c in columns) + " |",
             "|---|" + "---:|" * len(columns),
             "| *n (paired scenes)* | " + " | ".join(str(data[c][0]) for c in columns) + " |"]
    for j in jobs:
        cells = []
        for c in columns:
            n, summaries, tallies = data[c]
            have = [s.value for s in summaries.values() if s.available]
            best = n > 0 and len(have) > 1 and np.isclose(summaries[j.name].value, min(have))
            cells.append(_cell(summaries[j.name], tallies.get(j.name), bool(best))
                         if n else NOT_AVAILABLE)
        lines.append(f"| {labels[j.name]} | " + " | ".join(cells) + " |")
    return lines


def grouped_tables(sweep: SweepTable, columns: Sequence[Column],
                   scenes: Sequence[str] | None = None) -> str:
    """The compared jobs' table of ``columns``, one per scene set."""
    jobs = compared_jobs(sweep)
    if not jobs:
        return "No job finished with results.\n"
    lines, groups = tables_per_scene_set(
        sweep, jobs, row_labels(jobs), scenes,
        lambda group_jobs, group_scenes, rows: robust_table(sweep, columns, group_jobs,
                                                            group_scenes, rows))
    if len(groups) > 1:
        lines += [groups_note(groups), ""]
    return "\n".join(lines)


ROBUST_NOTE = (
    "Means are carried by a few far-off instances; medians over scenes and catastrophe rates "
    "are not. *m*: centroid error per scene (the mean over the scene's people, or objects), "
    "then the mean or the median over scenes, each with a percentile bootstrap 95 % interval "
    "over scenes. *catastrophes*: people more than "
    f"{CATASTROPHE_H_M:g} m off; objects more than {CATASTROPHE_O_M:g} m or more than "
    f"{100 * CATASTROPHE_O_REL:g} % of their true depth off; pooled over the paired scenes "
    "(catastrophes / matched instances, in brackets), interval by resampling scenes. *depth "
    "err*: 100 |z_est − z_true| / z_true of each instance's centroid, averaged per scene. "
    "Lowest value per column in bold.")


def robust_section(sweep: SweepTable) -> str:
    t = sweep.table
    counted = t[t["metric"].isin(("n_matched_H", "n_matched_O"))]["value"]
    if not bool((counted.notna() & (counted > 0)).any()):  # photos: the rows exist, empty
        return ("No catastrophe counts in these jobs (`n_matched_H`, `n_catastrophes_O`, ...: "
                "jobs with ground truth, run with this code); Table 1 holds their means.\n")
    return grouped_tables(sweep, ROBUST_COLUMNS) + "\n" + ROBUST_NOTE + "\n"


def categories(sweep: SweepTable) -> list[str]:
    """The object categories some job has a per-category value of."""
    names = set(sweep.table["metric"])
    return [c for c in OBJECT_CATEGORIES if per_category("trans_err_O_m", c) in names]


def category_section(sweep: SweepTable) -> str:
    """One paired table per object category, over the scenes holding that category."""
    present = categories(sweep)
    if not present:
        return ("No per-category object errors in these jobs (metrics `trans_err_O_m[<category>]`"
                ": jobs with ground truth and objects, run with this code).\n")
    out = []
    for category in present:
        metric = per_category("n_matched_O", category)
        rows = sweep.table[(sweep.table["metric"] == metric) & (sweep.table["value"] > 0)]
        scenes = sorted(set(map(str, rows["scene"])))
        out += [f"### `{category}` ({len(scenes)} scene(s))", "",
                grouped_tables(sweep, category_columns(category), scenes)]
    out.append("Each block as the table above, over the objects of one category "
               "(`recon.categories`; the ground truth's category).")
    return "\n".join(out) + "\n"

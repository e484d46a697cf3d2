"""The rows of a comparison: jobs that compute the same thing are one row.

Jobs with the same :attr:`eval.aggregate.Job.identity` (resolved method, data and code; see
:mod:`eval.identity`) are merged into one row: the job with the most scenes stands for them,
its scenes the union of theirs, each scene's values taken from the first job (by most
scenes, then folder name) that has the scene. Where merged jobs disagree on a shared scene
(they should not: same config, same code), the disagreement is noted, never hidden.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd

from eval.aggregate import Job, SweepTable

AGREE_REL = 1e-6  # relative tolerance under which merged jobs' values agree


def _order(jobs: list[Job]) -> list[Job]:
    return sorted(jobs, key=lambda j: (-len(j.scene_names), j.name))


def duplicate_groups(sweep: SweepTable) -> list[list[Job]]:
    """Usable jobs sharing an identity, two or more to a group, the standing job first."""
    groups: dict[str, list[Job]] = {}
    for job in sweep.jobs:
        if job.usable and job.identity is not None:
            groups.setdefault(job.identity, []).append(job)
    return [_order(g) for g in groups.values() if len(g) > 1]


def merge_duplicates(sweep: SweepTable) -> SweepTable:
    """``sweep`` with each group of duplicate jobs as one job (see the module docstring);
    ``merged`` names the jobs behind each merged row, ``merge_notes`` any disagreement."""
    groups = duplicate_groups(sweep)
    if not groups:
        return sweep
    table = sweep.table
    frames, notes, merged, replaced = [], [], {}, {}
    absorbed = {j.name for g in groups for j in g[1:]}
    for group in groups:
        head = group[0]
        rows = table[table["job"].isin([j.name for j in group])].copy()
        rank = {j.name: k for k, j in enumerate(group)}
        rows["_rank"] = rows["job"].map(rank)
        rows = rows.sort_values(["_rank"], kind="stable")
        notes += _disagreements(rows, head)
        rows = rows.drop_duplicates(["scene", "metric"], keep="first").drop(columns="_rank")
        rows["job"] = head.name
        frames.append(rows)
        scenes: dict[str, object] = {}
        for job in group:
            for scene in job.scenes:
                held = scenes.get(scene.name)
                if held is None or (held.status != "ok" and scene.status == "ok"):
                    scenes[scene.name] = scene
        replaced[head.name] = replace(head, scenes=tuple(scenes[k] for k in sorted(scenes)))
        merged[head.name] = tuple(j.name for j in group)
    grouped = {j.name for g in groups for j in g}
    rest = table[~table["job"].isin(grouped)]
    new_table = pd.concat([rest, *frames], ignore_index=True)
    jobs = tuple(replaced.get(j.name, j) for j in sweep.jobs if j.name not in absorbed)
    return replace(sweep, table=new_table, jobs=jobs, merged=merged,
                   merge_notes=tuple(notes))


def _disagreements(rows: pd.DataFrame, head: Job) -> list[str]:
    """One note per job whose values on a shared scene differ from those kept."""
    kept = rows.drop_duplicates(["scene", "metric"], keep="first")
    ref = {(s, m): v for s, m, v in zip(kept["scene"], kept["metric"], kept["value"],
                                         strict=True)}
    notes = []
    for job, part in rows.groupby("job", sort=False):
        worst, count = 0.0, 0
        for s, m, v in zip(part["scene"], part["metric"], part["value"], strict=True):
            r = ref[(s, m)]
            if _differ(r, v):
                count += 1
                worst = max(worst, abs(float(v) - float(r)) if np.isfinite([r, v]).all()
                            else math.inf)
        if count:
            notes.append(f"job `{job}` differs from the kept values of its row "
                         f"`{head.label}` on {count} scene x metric value(s) (largest "
                         f"difference {worst:.3g}); the values of the first job holding each "
                         "scene are kept")
    return notes


def _differ(a: float, b: float) -> bool:
    fa, fb = float(a), float(b)
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) != math.isnan(fb)
    return not math.isclose(fa, fb, rel_tol=AGREE_REL, abs_tol=1e-12)


def merge_line(sweep: SweepTable, label: str, row_job: str) -> str | None:
    """``label``: merged from jobs a, b, c (n scenes in all); None for a row of one job."""
    names = sweep.merged.get(row_job)
    if not names:
        return None
    scenes = len(next(j for j in sweep.jobs if j.name == row_job).scene_names)
    return (f"`{label}`: one row for {len(names)} jobs with the same resolved method, data "
            f"and code (" + ", ".join(f"`{n}`" for n in names) + f"); {scenes} scenes in all")


SUMMARY_COLUMNS = ("row", "jobs", "method", "ablation", "tau", "seed", "scenes", "metric", "n",
                   "mean", "median")


def row_summary(sweep: SweepTable) -> pd.DataFrame:
    """One line per row (duplicate jobs merged) x metric: the number of scenes with a value,
    their mean and their median; ``jobs`` names the merged jobs, ``scenes`` how many the row
    ran. A metric with no value has n = 0 and empty mean and median."""
    rows = merge_duplicates(sweep)
    out = []
    for job in rows.jobs:
        if not job.usable:
            continue
        part = rows.table[rows.table["job"] == job.name]
        ran = len(job.scene_names | set(map(str, part["scene"])))
        names = ";".join(rows.merged.get(job.name, (job.name,)))
        for metric, values in part.groupby("metric", sort=False)["value"]:
            data = values.to_numpy(dtype=float)
            data = data[np.isfinite(data)]
            out.append((job.name, names, job.method, job.ablation, job.tau, job.seed, ran,
                        metric, len(data), float(data.mean()) if len(data) else math.nan,
                        float(np.median(data)) if len(data) else math.nan))
    return pd.DataFrame(out, columns=list(SUMMARY_COLUMNS))

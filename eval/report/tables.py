"""The report's tables: Table 1 (paired over common scenes, and per scene kind), timings
(cache hits apart), jobs and failures.

Every table is markdown text built from a :class:`eval.aggregate.SweepTable`; a metric
without any value is ``n/a``, never 0. Table 1 is paired: a column's means are all taken over
the scenes where every compared job has a value, so they compare (n in the table).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from eval.aggregate import Job, SweepTable
from eval.metrics import E_METRICS
from eval.report.scene_sets import groups_note, tables_per_scene_set
from eval.report.stats import CI_METHOD, NOT_AVAILABLE, Summary, cell, number, summarise
from eval.rows import merge_line
from recon.harness.layout import JobLayout

GT_METRICS: tuple[str, ...] = ("PCDR", "trans_err_m", "rot_err_deg", "rot_err_sym_deg",
                                "v2v_err_m")
TABLE_METRICS: tuple[str, ...] = E_METRICS + GT_METRICS
HIGHER_IS_BETTER = frozenset({"PCDR"})
UNITS = {"E_H-col": "%", "E_H-depth": "%", "E_HO-col": "%", "E_HO-depth": "%", "PCDR": "%",
         "trans_err_m": "m", "rot_err_deg": "deg", "rot_err_sym_deg": "deg",
         "v2v_err_m": "m"}


def usable_jobs(sweep: SweepTable) -> list[Job]:
    return [j for j in sweep.jobs if j.usable]


def compared_jobs(sweep: SweepTable) -> list[Job]:
    """The rows of Table 1: every usable ``full`` job (all usable jobs when none is)."""
    jobs = usable_jobs(sweep)
    full = [j for j in jobs if j.ablation in ("full", None)]
    return full or jobs


def row_labels(jobs: Sequence[Job]) -> dict[str, str]:
    """Job name -> ``method / ablation / τ`` (plus the seed or folder where that is ambiguous)."""
    labels = {j.name: j.label for j in jobs}
    for j in jobs:
        clash = [k for k in jobs if k.label == j.label]
        if len(clash) > 1:
            seeds = {k.seed for k in clash}
            labels[j.name] = (f"{j.label} / seed={j.seed}" if len(seeds) == len(clash)
                              else f"{j.label} ({j.name})")
    return labels


def job_metrics(sweep: SweepTable, job: str) -> pd.DataFrame:
    """The ``scene, metric, value`` rows of one job."""
    rows = sweep.table[sweep.table["job"] == job]
    return rows[["scene", "metric", "value"]].reset_index(drop=True)


def metric_values(sweep: SweepTable, job: str, metric: str) -> pd.Series:
    """Per-scene values of ``metric`` in ``job`` (index: scene; NaN where not available)."""
    rows = sweep.table[(sweep.table["job"] == job) & (sweep.table["metric"] == metric)]
    return pd.Series(rows["value"].to_numpy(dtype=float), index=rows["scene"].to_numpy())


def bounds(metric: str) -> tuple[float, float]:
    """The range a metric's values (and so its mean) lie in."""
    unit = UNITS.get(metric, "")
    return {"%": (0.0, 100.0), "deg": (0.0, 180.0)}.get(unit, (0.0, math.inf))


def paired(sweep: SweepTable, jobs: Sequence[Job], metric: str,
           scenes: Sequence[str] | None = None) -> tuple[list[str], dict[str, np.ndarray]]:
    """The scenes where every job in ``jobs`` has a finite ``metric`` (within ``scenes``
    when given), and each job's values on them in that order."""
    values = {j.name: metric_values(sweep, j.name, metric).dropna() for j in jobs}
    common: set[str] | None = None
    for series in values.values():
        have = set(series.index[np.isfinite(series.to_numpy())])
        common = have if common is None else common & have
    keep = sorted((common or set()) & set(scenes) if scenes is not None else (common or set()))
    return keep, {name: series[keep].to_numpy(dtype=float) for name, series in values.items()}


def paired_summaries(sweep: SweepTable, jobs: Sequence[Job], metric: str,
                     scenes: Sequence[str] | None = None) -> tuple[int, dict[str, Summary]]:
    common, values = paired(sweep, jobs, metric, scenes)
    return len(common), {name: summarise(v, bounds(metric)) for name, v in values.items()}


def best_rows(summaries: dict[str, Summary], metric: str) -> set[str]:
    """Rows holding the best mean of ``metric`` (ties all best); none when fewer than two
    rows have a value."""
    have = {k: s.mean for k, s in summaries.items() if s.available}
    if len(have) < 2:
        return set()
    target = (max if metric in HIGHER_IS_BETTER else min)(have.values())
    return {k for k, v in have.items() if math.isclose(v, target, rel_tol=1e-9, abs_tol=1e-12)}


def _header(first: str, metrics: Sequence[str]) -> list[str]:
    arrows = [f"{m} ({UNITS.get(m, '')}) {'↑' if m in HIGHER_IS_BETTER else '↓'}" for m in metrics]
    return [f"| {first} | " + " | ".join(arrows) + " |",
            "|---|" + "---:|" * len(metrics)]


def table1(sweep: SweepTable, metrics: Sequence[str] = TABLE_METRICS,
           scenes: Sequence[str] | None = None, note: bool = True, merges: bool = True
           ) -> str:
    """Jobs x metrics, paired: per column the mean and 95 % interval over the scenes where
    EVERY row has a value (n in the first row), the best mean in bold. Rows that ran on
    different scene sets get one such table per set (:mod:`eval.report.scene_sets`)."""
    jobs = compared_jobs(sweep)
    if not jobs:
        return "No job finished with results.\n"
    labels = row_labels(jobs)
    lines, groups = tables_per_scene_set(
        sweep, jobs, labels, scenes,
        lambda group_jobs, group_scenes, rows: paired_table(sweep, group_jobs, metrics,
                                                            group_scenes, rows))
    lines += merge_lines(sweep, jobs, labels) if merges else []
    if len(groups) > 1:
        lines += [groups_note(groups), ""]
    if note:
        lines += ["Paired: each column is taken over the same scenes for every row — those "
                  "where every row has a value (n in the first row) — so the means compare. "
                  f"Each cell: mean [{CI_METHOD}]. ↓ lower is better, ↑ higher is better; the "
                  "best mean per column is bold (when at least two rows have one). "
                  f"{NOT_AVAILABLE} = no scene where every row has a value (e.g. no candidate "
                  "pair, or no ground truth)."]
    return "\n".join(lines).rstrip("\n") + "\n"


def paired_table(sweep: SweepTable, jobs: list[Job], metrics: Sequence[str],
                 scenes: Sequence[str] | None, labels: dict[str, str]) -> list[str]:
    """The markdown lines of one paired table of ``jobs`` over ``scenes``."""
    columns = {m: paired_summaries(sweep, jobs, m, scenes) for m in metrics}
    best = {m: best_rows(columns[m][1], m) if columns[m][0] else set() for m in metrics}
    lines = _header("method / ablation / τ", metrics)
    lines.append("| *n (paired scenes)* | " + " | ".join(str(columns[m][0]) for m in metrics)
                 + " |")
    for j in jobs:
        cells = [cell(columns[m][1][j.name], j.name in best[m], show_n=False)
                 if columns[m][0] else NOT_AVAILABLE for m in metrics]
        lines.append(f"| {labels[j.name]} | " + " | ".join(cells) + " |")
    return lines


def merge_lines(sweep: SweepTable, jobs: Sequence[Job], labels: dict[str, str]) -> list[str]:
    """A line per row merged from duplicate jobs, and any disagreement between them."""
    out = [f"- {line}" for j in jobs if (line := merge_line(sweep, labels[j.name], j.name))]
    out += [f"- {note}" for note in sweep.merge_notes]
    return out + [""] if out else []


UNKNOWN_KIND = "unknown"


def kind_blocks(sweep: SweepTable, metrics: Sequence[str] = TABLE_METRICS) -> str:
    """Table 1 once per scene kind (hh, ho, mixed, occluded; ``unknown`` without ground
    truth to say), each paired over that kind's scenes."""
    scenes = sorted({s for s in sweep.table["scene"]})
    by_kind: dict[str, list[str]] = {}
    for scene in scenes:
        by_kind.setdefault(sweep.kinds.get(str(scene), UNKNOWN_KIND), []).append(str(scene))
    if not by_kind:
        return "No scene with results.\n"
    out = []
    for kind in sorted(by_kind, key=lambda k: (k == UNKNOWN_KIND, k)):
        members = by_kind[kind]
        out += [f"### Kind `{kind}` ({len(members)} scene(s))", "",
                table1(sweep, metrics, members, note=False, merges=False)]
    out.append("Each block as Table 1 (paired, bootstrap intervals), over the scenes of one kind "
               "(the ground truth's `meta.kind`).")
    return "\n".join(out) + "\n"


def job_table(sweep: SweepTable) -> str:
    """Every job folder with its identity, the code version that computed it and its status."""
    lines = ["| job folder | method | ablation | τ | seed | code | status | scenes ok |",
             "|---|---|---|---:|---:|---|---|---:|"]
    for j in sweep.jobs:
        ok = sum(s.status == "ok" for s in j.scenes)
        tau = NOT_AVAILABLE if j.tau is None else f"{j.tau:g}"
        seed = NOT_AVAILABLE if j.seed is None else str(j.seed)
        code = f"`{j.code_version}`" if j.code_version else NOT_AVAILABLE
        lines.append(f"| `{j.name}` | {j.method or NOT_AVAILABLE} | "
                     f"{j.ablation or NOT_AVAILABLE} | {tau} | {seed} | {code} | {j.status} | "
                     f"{ok}/{len(j.scenes)} |")
    return "\n".join(lines) + "\n"


def _stage_names(jobs: Sequence[Job]) -> list[str]:
    names: dict[str, None] = {}
    for j in jobs:
        for s in j.scenes:
            for stage in s.stages:
                names.setdefault(stage, None)
    return list(names)


def _seconds(values: Sequence[float]) -> str:
    return number(float(np.mean(values))) if values else NOT_AVAILABLE


def cached_stages(job: Job) -> dict[str, set[str]]:
    """Scene -> the stages of ``job`` served from the stage cache (``meta.cached`` in the
    scene's stages.json, see :mod:`recon.stage_cache`)."""
    layout = JobLayout(job.path)
    out: dict[str, set[str]] = {}
    for scene in job.scenes:
        try:
            records = json.loads(layout.stages(scene.name).read_text())
        except (OSError, ValueError):
            continue
        out[scene.name] = {str(r.get("name")) for r in records if isinstance(r, dict)
                           and isinstance(r.get("meta"), dict) and r["meta"].get("cached")}
    return out


def _stage_cell(ok: Sequence, stage: str, cached: dict[str, set[str]]) -> str:
    ran = [s.stages[stage] for s in ok if stage in s.stages and stage not in cached.get(s.name, ())]
    hits = sum(stage in s.stages and stage in cached.get(s.name, ()) for s in ok)
    text = _seconds(ran)
    return f"{text} ({hits} cached)" if hits else text


def timing_tables(sweep: SweepTable) -> str:
    """Per job (total, per scene, per stage) and per scene (over jobs), in seconds; stages
    served from the cache are counted apart and never averaged as stage time."""
    jobs = [j for j in sweep.jobs if j.scenes or j.seconds]
    if not jobs:
        return "No timings recorded.\n"
    labels = row_labels(jobs)
    stages = _stage_names(jobs)
    cached = {j.name: cached_stages(j) for j in jobs}
    head = ["job", "status", "job s", "scene s (mean)", *stages]
    lines = ["Per job: wall time of the job, mean per ok scene, and mean per stage over its ok "
             "scenes where the stage RAN (seconds). *(k cached)*: in k scenes the stage was "
             "served from the stage cache (its result reused, its time not a stage time), so "
             "those scenes are left out of that stage's mean; *n/a (k cached)* means it never "
             "ran. Scene times include cache look-ups.", "",
             "| " + " | ".join(head) + " |", "|---|---|" + "---:|" * (len(head) - 2)]
    for j in jobs:
        ok = [s for s in j.scenes if s.status == "ok"]
        per_stage = [_stage_cell(ok, st, cached[j.name]) for st in stages]
        total = NOT_AVAILABLE if j.seconds is None else number(j.seconds)
        cells = [labels[j.name], j.status, total, _seconds([s.seconds for s in ok]), *per_stage]
        lines.append("| " + " | ".join(cells) + " |")
    scenes: dict[str, list[tuple[float, str]]] = {}
    for j in jobs:
        for s in j.scenes:
            if s.status == "ok":
                scenes.setdefault(s.name, []).append((s.seconds, labels[j.name]))
    if not scenes:
        return "\n".join(lines + ["", "No scene finished ok."]) + "\n"
    lines += ["", "Per scene, over the jobs where it finished ok (seconds).", "",
              "| scene | jobs | mean s | max s | slowest job |", "|---|---:|---:|---:|---|"]
    for name in sorted(scenes):
        times = scenes[name]
        slow = max(times)
        lines.append(f"| {name} | {len(times)} | {_seconds([t for t, _ in times])} | "
                     f"{number(slow[0])} | {slow[1]} |")
    return "\n".join(lines) + "\n"


def failure_section(sweep: SweepTable, problems: Sequence[str] | None = None) -> str:
    """Failed jobs with their errors, failed scenes of the other jobs, and ``problems``
    (default: the sweep's unreadable files)."""
    problems = sweep.problems if problems is None else problems
    lines = []
    if sweep.failed:
        lines += ["| failed job | error |", "|---|---|"]
        lines += [f"| `{f.job}` | {_escape(f.error)} |" for f in sweep.failed]
    else:
        lines.append("No job failed.")
    scenes = [(j.name, s) for j in sweep.jobs if j.usable for s in j.scenes
              if s.status != "ok"]
    if scenes:
        lines += ["", "Failed scenes of jobs that went on:", "", "| job | scene | error |",
                  "|---|---|---|"]
        lines += [f"| `{job}` | {s.name} | {_escape(s.error or 'no error recorded')} |"
                  for job, s in scenes]
    if problems:
        lines += ["", "Files that could not be read (left out of the report):", ""]
        lines += [f"- {_escape(p)}" for p in problems]
    return "\n".join(lines) + "\n"


def _escape(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")

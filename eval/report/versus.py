"""Table 2: ``ours`` against each baseline (same τ and seed, ablation ``full``).

Per baseline: paired deltas of the ground-truth metrics (ours − baseline, over the scenes both
have a value), the AUTOMATIC forced choice of :mod:`eval.report.judge` (ground-truth errors
where ground truth exists), and — for each study folder given — the people's tally
(:func:`eval.forced_choice.tally` of the study's stored answers).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path

from eval.aggregate import Job, SweepTable
from eval.forced_choice import Comparison, Response, markdown_table, tally
from eval.metrics import E_METRICS
from eval.report.ablation import delta_cell
from eval.report.deltas import ROBUST_DELTAS, Delta, paired_delta, scenes_note
from eval.report.judge import check_basis, delta_values, judge_note, judge_pair, judged_cells
from eval.report.stats import NOT_AVAILABLE, Summary, summarise
from eval.report.tables import UNITS, usable_jobs
from recon.errors import ReconError

OURS = "ours"
DELTA_METRICS = ("PCDR", "trans_err_m", "v2v_err_m")
# Beyond the means: the objects' and people's mean errors, median differences, catastrophes.
VERSUS_DELTAS = (Delta("people m, mean", "trans_err_H_m", "mean", unit="m"),
                 Delta("objects m, mean", "trans_err_O_m", "mean", unit="m"), *ROBUST_DELTAS)


@dataclass(frozen=True)
class VersusRow:
    tau: float | None
    seed: int | None
    baseline: str
    reference_job: str
    job: str
    deltas: dict[str, Summary]  # metric -> paired (ours - baseline)
    comparisons: dict[str, Comparison]
    responses: tuple[Response, ...]
    skipped: tuple[str, ...]
    robust: dict[str, Summary] = field(default_factory=dict)  # Delta title -> ours − baseline
    scenes: str = ""  # empty when both ran the same scenes (deltas.scenes_note)
    e_deltas: dict[str, Summary] = field(default_factory=dict)  # E-metric -> ours − baseline


def versus_rows(sweep: SweepTable, basis: str, seed: int) -> tuple[list[VersusRow], list[str]]:
    """One row per baseline job with an ``ours`` job of the same τ and seed."""
    check_basis(basis)
    groups: dict[tuple, list[Job]] = {}
    for job in usable_jobs(sweep):
        if job.ablation in ("full", None):
            groups.setdefault((job.tau, job.seed), []).append(job)
    rows, notes = [], []
    rng = random.Random(seed)
    for (tau, job_seed), jobs in sorted(groups.items(), key=lambda kv: str(kv[0])):
        ours = [j for j in jobs if j.method == OURS]
        others = sorted((j for j in jobs if j.method != OURS), key=lambda j: str(j.method))
        if not ours:
            notes += [f"job `{j.name}` has no `{OURS}` job with τ={tau}, seed={job_seed}"
                      for j in others]
            continue
        for job in others:
            name = str(job.method)
            judged = judge_pair(sweep, ours[0], job, OURS, name, f"versus:tau={tau}", basis, rng)
            deltas = {m: summarise(-delta_values(sweep, ours[0], job, m)) for m in DELTA_METRICS}
            robust = {d.title: paired_delta(sweep, job, ours[0], d) for d in VERSUS_DELTAS}
            e_deltas = {m: summarise(-delta_values(sweep, ours[0], job, m)) for m in E_METRICS}
            rows.append(VersusRow(tau, job_seed, name, ours[0].name, job.name, deltas,
                                  judged.comparisons, judged.responses, judged.skipped, robust,
                                  scenes_note(sweep, job, ours[0]), e_deltas))
    return rows, notes


def versus_table(rows: list[VersusRow], basis: str, seed: int) -> str:
    if not rows:
        return f"No baseline job with an `{OURS}` job of the same τ and seed.\n"
    heads = [f"Δ {m} ({UNITS[m]})" for m in DELTA_METRICS]
    more = [f"Δ {d.title} ({d.unit})" for d in VERSUS_DELTAS] + ["scenes"]
    lines = ["| baseline | τ | " + " | ".join(heads) + f" | judge | AUTOMATIC proxy score "
             f"{OURS} (%) | Wilson 95 % | n (W/T/L) | sign p | " + " | ".join(more) + " |",
             "|---|---:|" + "---:|" * len(heads) + "---|---:|---|---:|---:|"
             + "---:|" * len(VERSUS_DELTAS) + "---|"]
    for r in rows:
        tau = NOT_AVAILABLE if r.tau is None else f"{r.tau:g}"
        deltas = " | ".join(delta_cell(r.deltas[m]) for m in DELTA_METRICS)
        robust = " | ".join(delta_cell(r.robust[d.title]) for d in VERSUS_DELTAS)
        for k, judge in enumerate(sorted(r.comparisons) or [None]):
            first = f"| {r.baseline} | {tau} | {deltas} |" if k == 0 else \
                "| | |" + " |" * len(heads)
            last = f" {robust} | {r.scenes or 'same'} |" if k == 0 else " |" * len(more)
            c = r.comparisons.get(judge) if judge else None
            lines.append(f"{first} {f'proxy:{judge}' if judge else NOT_AVAILABLE} | "
                         f"{judged_cells(c)} |{last}")
    skipped = sum(len(r.skipped) for r in rows)
    lines += ["", f"Δ = {OURS} − baseline, paired over the scenes where both have a value: mean "
              "[percentile bootstrap 95 % interval] (n). Negative Δ of an error = ours is "
              "better; positive Δ PCDR = ours is better. *median*: the median over scenes of "
              "the per-scene difference (not the difference of the medians), bootstrap "
              "interval over scenes; *catastrophes*: the difference of the pooled rates "
              "(Table 1b), in percentage points. *scenes*: `same` when both ran the same "
              "scenes, else `k common of ours' / the baseline's`.", "",
              judge_note(OURS, seed, basis, skipped)]
    return "\n".join(lines) + "\n" + e_metric_table(rows)


def e_metric_table(rows: list[VersusRow]) -> str:
    """The E-metrics as paired differences (ours − baseline, per scene where both have a
    value): on photos, without ground truth, what says whether ours is lower beyond noise."""
    if not any(r.e_deltas for r in rows):
        return ""
    lines = ["", f"E-metrics, paired: Δ = {OURS} − baseline per scene, mean [percentile "
             "bootstrap 95 % interval] (n scenes with both); negative = ours lower.", "",
             "| baseline | τ | " + " | ".join(f"Δ {m} (%)" for m in E_METRICS) + " |",
             "|---|---:|" + "---:|" * len(E_METRICS)]
    for r in rows:
        tau = NOT_AVAILABLE if r.tau is None else f"{r.tau:g}"
        cells = " | ".join(delta_cell(r.e_deltas[m]) if m in r.e_deltas else NOT_AVAILABLE
                           for m in E_METRICS)
        lines.append(f"| {r.baseline} | {tau} | {cells} |")
    return "\n".join(lines) + "\n"


def study_section(studies: tuple[str | Path, ...]) -> str:
    """The people's tally of each study folder (nothing stored yet: said so)."""
    from eval.study.export import study_reference, study_responses

    if not studies:
        return ("No user study given (`recon-report SWEEP --study STUDY_FOLDER` adds the "
                "people's tally here).\n")
    out = []
    for study in studies:
        try:
            responses, notes = study_responses(study)
        except ReconError as err:
            out += [f"Study `{study}`: {err}", ""]
            continue
        people = [r for r in responses if not r.automatic]
        if not people:
            out += [f"Study `{study}`: no answers stored yet.", ""]
            continue
        out.append(markdown_table(tally(people, reference=study_reference(study) or OURS),
                                  title=f"People: study `{Path(study).name}`"))
        out += [f"- {n}" for n in notes] + [""]
    return "\n".join(out) + "\n"

"""Table 3: each ablation against ``full`` (same method, τ and seed): paired metric deltas and
an AUTOMATIC forced-choice score from the proxy judge (:mod:`eval.report.judge`).

Ablations come in two blocks: the paper's (:data:`PAPER_ABLATIONS`) and extras. A job's block
is the ``ablation.group`` of its resolved config (``paper`` | ``extra``) when it has one, else
whether its name is in ``recon.config.PAPER_ABLATIONS`` (the ablation files of group
``paper``).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from eval.aggregate import Job, SweepTable
from eval.forced_choice import Comparison, Response
from eval.report.deltas import ROBUST_DELTAS, paired_delta, scenes_note
from eval.report.judge import AUTO, check_basis, delta_values, judge_note, judge_pair, judged_cells
from eval.report.stats import NOT_AVAILABLE, Summary, interval, number, summarise
from eval.report.tables import TABLE_METRICS, UNITS, usable_jobs
from recon.config import PAPER_ABLATIONS  # the ablation files whose group is "paper"

REFERENCE = "full"
GROUPS = (("paper", "the paper's ablations"), ("extra", "extra ablations"))


def ablation_group(job: Job) -> str:
    """``paper`` or ``extra``: the config's ``ablation.group``, else by name."""
    if job.group in ("paper", "extra"):
        return str(job.group)
    return "paper" if job.ablation in PAPER_ABLATIONS else "extra"


@dataclass(frozen=True)
class AblationRow:
    """One ablation job against the ``full`` job of the same method, τ and seed."""

    method: str | None
    tau: float | None
    ablation: str
    group: str
    reference_job: str
    job: str
    deltas: dict[str, Summary]  # metric -> paired (ablation - full) over common scenes
    comparisons: dict[str, Comparison]  # judge basis -> tally
    responses: tuple[Response, ...]
    skipped: tuple[str, ...]
    robust: dict[str, Summary] = field(default_factory=dict)  # Delta title -> ablation − full
    scenes: str = ""  # empty when both ran the same scenes (deltas.scenes_note)


def ablation_rows(sweep: SweepTable, basis: str = AUTO, seed: int = 0
                  ) -> tuple[list[AblationRow], list[str]]:
    """Rows of Table 3 and notes on jobs without a ``full`` reference."""
    check_basis(basis)
    groups: dict[tuple, list[Job]] = {}
    for job in usable_jobs(sweep):
        groups.setdefault((job.method, job.tau, job.seed), []).append(job)
    rows, notes = [], []
    rng = random.Random(seed)
    for (method, tau, job_seed), jobs in sorted(groups.items(), key=lambda kv: str(kv[0])):
        refs = [j for j in jobs if j.ablation == REFERENCE]
        others = [j for j in jobs if j.ablation != REFERENCE]
        if not refs:
            notes += [f"job `{j.name}` has no `{REFERENCE}` job with method {method}, τ={tau}, "
                      f"seed={job_seed} to compare with" for j in others]
            continue
        for job in others:
            rows.append(_row(sweep, refs[0], job, basis, rng))
    return rows, notes


def _row(sweep: SweepTable, ref: Job, job: Job, basis: str, rng: random.Random) -> AblationRow:
    deltas = {m: summarise(delta_values(sweep, ref, job, m)) for m in TABLE_METRICS}
    ablation = str(job.ablation)
    study = f"ablation:{job.method}:tau={job.tau}:seed={job.seed}"
    judged = judge_pair(sweep, ref, job, REFERENCE, ablation, study, basis, rng)
    robust = {d.title: paired_delta(sweep, ref, job, d) for d in ROBUST_DELTAS}
    return AblationRow(job.method, job.tau, ablation, ablation_group(job), ref.name, job.name,
                       deltas, judged.comparisons, judged.responses, judged.skipped, robust,
                       scenes_note(sweep, ref, job))


def delta_cell(summary: Summary) -> str:
    if not summary.available:
        return NOT_AVAILABLE
    sign = "+" if summary.mean > 0 else ""
    spread = f" {interval(summary)}" if summary.has_interval else ""
    return f"{sign}{number(summary.mean)}{spread} (n={summary.n})"


def _block(rows: list[AblationRow]) -> list[str]:
    heads = [f"Δ {m} ({UNITS[m]})" for m in TABLE_METRICS]
    more = [f"Δ {d.title} ({d.unit})" for d in ROBUST_DELTAS] + ["scenes"]
    lines = ["| method | τ | ablation | " + " | ".join(heads) + " | judge | AUTOMATIC proxy "
             f"score {REFERENCE} (%) | Wilson 95 % | n (W/T/L) | sign p | " + " | ".join(more)
             + " |",
             "|---|---:|---|" + "---:|" * len(heads) + "---|---:|---|---:|---:|"
             + "---:|" * len(ROBUST_DELTAS) + "---|"]
    for r in rows:
        deltas = " | ".join(delta_cell(r.deltas[m]) for m in TABLE_METRICS)
        robust = " | ".join(delta_cell(r.robust[d.title]) for d in ROBUST_DELTAS)
        tau = NOT_AVAILABLE if r.tau is None else f"{r.tau:g}"
        judges = sorted(r.comparisons) or [None]
        for k, basis in enumerate(judges):
            first = f"| {r.method} | {tau} | {r.ablation} | {deltas} |" if k == 0 else \
                "| | | |" + " |" * len(heads)
            last = f" {robust} | {r.scenes or 'same'} |" if k == 0 else " |" * len(more)
            judge = f"proxy:{basis}" if basis else NOT_AVAILABLE
            c = r.comparisons.get(basis) if basis else None
            lines.append(f"{first} {judge} | {judged_cells(c)} |{last}")
    return lines


def ablation_table(rows: list[AblationRow], basis: str, seed: int) -> str:
    """Markdown of Table 3: a block per group (paper, extra), then the notes."""
    if not rows:
        return f"No ablation job with a `{REFERENCE}` job of the same method, τ and seed.\n"
    lines = []
    for group, title in GROUPS:
        members = [r for r in rows if r.group == group]
        lines += [f"### Table 3{'a' if group == 'paper' else 'b'}: {title}", ""]
        lines += _block(members) if members else [f"No {title} in this sweep."]
        lines.append("")
    skipped = sum(len(r.skipped) for r in rows)
    lines += [f"Δ = ablation − {REFERENCE}, paired over the scenes where both jobs have a value: "
              "mean [percentile bootstrap 95 % interval] (n = such scenes). For the error "
              "metrics a positive Δ means the ablation is worse; for PCDR a negative Δ does. "
              "*median*: the median over scenes of the per-scene difference, bootstrap "
              "interval over scenes; *catastrophes*: the difference of the pooled rates "
              "(Table 1b), in percentage points. *scenes*: `same` when both ran the same "
              f"scenes, else `k common of the ablation's / {REFERENCE}'s`. "
              f"Blocks: `ablation.group` of the job's config, else the paper's list "
              f"({', '.join(PAPER_ABLATIONS)}); anything else is an extra.", "",
              judge_note(REFERENCE, seed, basis, skipped)]
    return "\n".join(lines) + "\n"


def all_responses(rows: list[AblationRow]) -> list[Response]:
    return [r for row in rows for r in row.responses]

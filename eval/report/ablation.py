"""Table 3: each ablation against ``full`` (same method, τ and seed): paired metric deltas and
an AUTOMATIC forced-choice score from the proxy judge of :mod:`eval.forced_choice`.

Per scene both jobs reconstructed, one trial shows ``full`` and the ablation on sides drawn
by a seeded generator; the proxy judge picks the side with the lower mean of the basis
metrics. The score for ``full`` = 100 (wins + ties/2) / n with Wilson's 95 % interval.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from eval.aggregate import Job, SweepTable
from eval.forced_choice import Comparison, ProxyTrial, Response, proxy_judge, tally
from eval.metrics import E_METRICS
from eval.report.stats import NOT_AVAILABLE, Summary, number, summarise
from eval.report.tables import TABLE_METRICS, UNITS, job_metrics, metric_values, usable_jobs
from recon.errors import input_error

REFERENCE = "full"
BASES: dict[str, tuple[str, ...]] = {
    "E-metrics": E_METRICS,  # all in %, so their mean is meaningful
    "ground-truth": ("trans_err_m", "v2v_err_m"),  # both in metres
}


@dataclass(frozen=True)
class AblationRow:
    """One ablation job against the ``full`` job of the same method, τ and seed."""

    method: str | None
    tau: float | None
    ablation: str
    reference_job: str
    job: str
    deltas: dict[str, Summary]  # metric -> paired (ablation - full) over common scenes
    comparison: Comparison | None  # None when no scene could be judged
    responses: tuple[Response, ...]
    skipped: tuple[str, ...]


def ablation_rows(sweep: SweepTable, basis: str = "E-metrics", seed: int = 0
                  ) -> tuple[list[AblationRow], list[str]]:
    """Rows of Table 3 and notes on jobs without a ``full`` reference."""
    if basis not in BASES:
        raise input_error("report options", "judge_basis", basis, f"one of {sorted(BASES)}")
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
    deltas = {}
    for metric in TABLE_METRICS:
        a, b = metric_values(sweep, ref.name, metric), metric_values(sweep, job.name, metric)
        common = a.index.intersection(b.index)
        deltas[metric] = summarise((b[common] - a[common]).to_numpy())
    ablation = str(job.ablation)
    tables = {REFERENCE: job_metrics(sweep, ref.name), ablation: job_metrics(sweep, job.name)}
    scenes = sorted(set(tables[REFERENCE]["scene"]) & set(tables[ablation]["scene"]))
    study = f"ablation:{job.method}:tau={job.tau}:seed={job.seed}"
    trials = []
    for scene in scenes:
        sides = [REFERENCE, ablation]
        rng.shuffle(sides)
        trials.append(ProxyTrial(study, f"{ablation}:{scene}", scene, sides[0], sides[1]))
    responses, skipped = proxy_judge(trials, tables, basis=basis, metric_names=BASES[basis])
    result = tally(responses, reference=REFERENCE)
    comparison = result.comparisons[0] if result.comparisons else None
    return AblationRow(job.method, job.tau, ablation, ref.name, job.name, deltas, comparison,
                       tuple(responses), tuple(skipped))


def _delta(summary: Summary) -> str:
    if not summary.available:
        return NOT_AVAILABLE
    sign = "+" if summary.mean > 0 else ""
    spread = "" if math.isnan(summary.half_width) else f" ± {number(summary.half_width, 2)}"
    return f"{sign}{number(summary.mean)}{spread} (n={summary.n})"


def ablation_table(rows: list[AblationRow], basis: str, seed: int) -> str:
    """Markdown of Table 3 (metric deltas, then the automatic forced-choice columns)."""
    if not rows:
        return f"No ablation job with a `{REFERENCE}` job of the same method, τ and seed.\n"
    heads = [f"Δ {m} ({UNITS[m]})" for m in TABLE_METRICS]
    lines = ["| method | τ | ablation | " + " | ".join(heads) + " | AUTOMATIC proxy score "
             f"{REFERENCE} (%) | Wilson 95 % | n (W/T/L) | sign p |",
             "|---|---:|---|" + "---:|" * len(heads) + "---:|---|---:|---:|"]
    for r in rows:
        deltas = " | ".join(_delta(r.deltas[m]) for m in TABLE_METRICS)
        c = r.comparison
        judged = (f"{c.score:.1f} | [{c.ci_low:.1f}, {c.ci_high:.1f}] | "
                  f"{c.n} ({c.wins}/{c.ties}/{c.losses}) | {c.sign_p:.3g}") if c else \
            f"{NOT_AVAILABLE} | {NOT_AVAILABLE} | 0 | {NOT_AVAILABLE}"
        tau = NOT_AVAILABLE if r.tau is None else f"{r.tau:g}"
        lines.append(f"| {r.method} | {tau} | {r.ablation} | {deltas} | {judged} |")
    skipped = sum(len(r.skipped) for r in rows)
    lines += ["", f"Δ = ablation − {REFERENCE}, paired over the scenes where both jobs have a "
              "value: mean ± t-interval half-width (n = such scenes). For the error metrics a "
              "positive Δ means the ablation is worse; for PCDR a negative Δ does.", "",
              f"**AUTOMATIC forced choice (proxy judge, not people).** One trial per scene both "
              f"jobs reconstructed; sides drawn with seed {seed}; the judge "
              f"(`proxy:{basis}`) prefers the side with the lower mean of "
              f"{', '.join(BASES[basis])}. Score for {REFERENCE} = 100 (wins + ties/2) / n "
              "(50 = no preference), Wilson 95 % interval with ties as half a win, exact sign "
              f"test with ties dropped. Trials the judge could not decide (no metric with values "
              f"on both sides) are left out: {skipped}."]
    return "\n".join(lines) + "\n"


def all_responses(rows: list[AblationRow]) -> list[Response]:
    return [r for row in rows for r in row.responses]

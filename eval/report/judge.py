"""The report's AUTOMATIC forced choice between two jobs, scene by scene (the proxy judge of
:mod:`eval.forced_choice`, not people).

Basis ``auto`` (the default): on a scene WITH ground truth the judge decides by the
ground-truth errors (translation and vertex-to-vertex error, both metres) and never by the
E-metrics — those are what the collision and depth terms minimise, so judging by them would
be circular; on a scene without ground truth it falls back to the E-metrics, and the two are
tallied as separate judges. ``ground-truth`` or ``E-metrics`` force one basis.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np

from eval.aggregate import Job, SweepTable
from eval.forced_choice import Comparison, ProxyTrial, Response, proxy_judge, tally
from eval.metrics import E_METRICS
from eval.report.tables import GT_METRICS, job_metrics, metric_values
from recon.errors import input_error

GROUND_TRUTH = "ground-truth"
E_BASIS = "E-metrics"
BASES: dict[str, tuple[str, ...]] = {
    E_BASIS: E_METRICS,  # all in %, so their mean is meaningful
    GROUND_TRUTH: ("trans_err_m", "v2v_err_m"),  # both in metres
}
AUTO = "auto"
CHOICES = (AUTO, *BASES)


@dataclass(frozen=True)
class Judged:
    """One pair of jobs judged: per judge basis the comparison (reference = A)."""

    comparisons: dict[str, Comparison]  # basis -> tally of A against B
    responses: tuple[Response, ...]
    skipped: tuple[str, ...]


def check_basis(basis: str) -> str:
    if basis not in CHOICES:
        raise input_error("report options", "judge", basis, f"one of {list(CHOICES)}")
    return basis


def ground_truth_scenes(sweep: SweepTable) -> set[str]:
    """Scenes with ground truth: a kind read from gt/scene.json, or a finite ground-truth
    error in some job."""
    table = sweep.table
    rows = table[table["metric"].isin(GT_METRICS) & np.isfinite(table["value"].astype(float))]
    return set(map(str, rows["scene"])) | set(sweep.kinds)


def judge_pair(sweep: SweepTable, a: Job, b: Job, label_a: str, label_b: str, study: str,
               basis: str, rng: random.Random) -> Judged:
    """One trial per scene both jobs reconstructed, sides drawn by ``rng``; judged on
    ``basis`` (see the module docstring)."""
    check_basis(basis)
    tables = {label_a: job_metrics(sweep, a.name), label_b: job_metrics(sweep, b.name)}
    scenes = sorted(set(map(str, tables[label_a]["scene"]))
                    & set(map(str, tables[label_b]["scene"])))
    with_gt = ground_truth_scenes(sweep)
    trials: dict[str, list[ProxyTrial]] = {}
    for scene in scenes:
        sides = [label_a, label_b]
        rng.shuffle(sides)
        use = basis if basis != AUTO else (GROUND_TRUTH if scene in with_gt else E_BASIS)
        trials.setdefault(use, []).append(ProxyTrial(study, f"{label_b}:{scene}", scene, *sides))
    responses, skipped, comparisons = [], [], {}
    for use, group in sorted(trials.items()):
        got, missed = proxy_judge(group, tables, basis=use, metric_names=BASES[use])
        responses += got
        skipped += missed
        result = tally(got, reference=label_a)
        if result.comparisons:
            comparisons[use] = result.comparisons[0]
    return Judged(comparisons, tuple(responses), tuple(skipped))


def judged_cells(c: Comparison | None) -> str:
    """``score | [low, high] | n (W/T/L) | sign p`` markdown cells."""
    if c is None:
        return "n/a | n/a | 0 | n/a"
    return (f"{c.score:.1f} | [{c.ci_low:.1f}, {c.ci_high:.1f}] | {c.n} "
            f"({c.wins}/{c.ties}/{c.losses}) | {c.sign_p:.3g}")


def judge_note(reference: str, seed: int, basis: str, skipped: int) -> str:
    rule = ("on scenes with ground truth the judge (`proxy:ground-truth`) prefers the side with "
            f"the lower mean of {', '.join(BASES[GROUND_TRUTH])}; on scenes without it "
            f"(`proxy:E-metrics`) the lower mean of {', '.join(E_METRICS)}. The E-metrics are "
            "never the basis where ground truth exists (the optimised terms lower them, so "
            "judging by them would be circular)") if basis == AUTO else (
            f"the judge (`proxy:{basis}`) prefers the side with the lower mean of "
            f"{', '.join(BASES[basis])}")
    return (f"**AUTOMATIC forced choice (proxy judge, not people).** One trial per scene both "
            f"jobs reconstructed; sides drawn with seed {seed}; {rule}. Score for {reference} "
            "= 100 (wins + ties/2) / n (50 = no preference), Wilson 95 % interval with ties as "
            "half a win (a proportion: it stays in [0, 100]), exact sign test with ties "
            "dropped. Trials the judge could not decide (no basis metric with values on both "
            f"sides) are left out: {skipped}.")


def delta_values(sweep: SweepTable, ref: Job, job: Job, metric: str) -> np.ndarray:
    """Paired ``job - ref`` of ``metric`` over the scenes where both have a finite value."""
    a, b = metric_values(sweep, ref.name, metric), metric_values(sweep, job.name, metric)
    common = a.index.intersection(b.index)
    diff = (b[common] - a[common]).to_numpy(dtype=float)
    return diff[np.isfinite(diff)] if len(diff) else np.zeros(0)

"""Per scene: where ours wins and where it loses, on the ground truth.

For every scene with ground truth, the people's and the objects' centroid errors (m; the mean
over the scene's instances) of each compared job (Table 1's rows), the best of each scene in
bold, and for ``ours`` the baselines it loses to by more than the tie (``TIE_M`` unless the
report is given another: ``recon-report --tie``) on that scene. Above the table, per baseline,
the scenes ours is better / tied / worse on. A mean over scenes can hide where a method
fails; this table cannot. A tie below a method's own noise (what a re-run at float-rounding
level moves a scene by) counts noise as wins and losses.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from eval.aggregate import Job, SweepTable
from eval.report.tables import compared_jobs, row_labels

TIE_M = 0.01  # default: differences up to 1 cm are ties
METRICS = (("trans_err_H_m", "people"), ("trans_err_O_m", "objects"))


def _values(sweep: SweepTable, job: Job, metric: str) -> dict[str, float]:
    t = sweep.table
    rows = t[(t["job"] == job.name) & (t["metric"] == metric)]
    return {str(s): float(v) for s, v in zip(rows["scene"], rows["value"], strict=True)
            if v is not None and np.isfinite(v)}


def _tally(ours: dict[str, float], other: dict[str, float], tie: float = TIE_M
           ) -> tuple[int, int, int]:
    d = [ours[s] - other[s] for s in ours if s in other]
    return (sum(x < -tie for x in d), sum(abs(x) <= tie for x in d), sum(x > tie for x in d))


def tie_label(tie: float) -> str:
    """'1 cm' for 0.01 m."""
    return f"{100 * tie:g} cm"


def per_scene_section(sweep: SweepTable, tie: float = TIE_M) -> str:
    jobs = compared_jobs(sweep)
    labels = row_labels(jobs)
    values = {(j.name, m): _values(sweep, j, m) for j in jobs for m, _ in METRICS}
    scenes = sorted({s for v in values.values() for s in v})
    if not scenes:
        return "No scene with ground truth: nothing to compare per scene.\n"
    ours = [j for j in jobs if j.method == "ours"]
    lines = []
    if len(ours) == 1:
        o = ours[0]
        for m, noun in METRICS:
            parts = []
            for j in jobs:
                if j is o:
                    continue
                better, tied, worse = _tally(values[(o.name, m)], values[(j.name, m)], tie)
                if better + tied + worse:
                    parts.append(f"{labels[j.name]}: {better} / {tied} / {worse}")
            if parts:
                lines.append(f"- {noun}: ours better / tied / worse ({tie_label(tie)} ties) "
                             "against "
                             + "; ".join(parts))
        lines.append("")
    head = [f"{labels[j.name]} {noun} m" for _, noun in METRICS for j in jobs]
    lines += ["| scene | " + " | ".join(head) + (" | ours loses to |" if len(ours) == 1
                                                 else " |"),
              "|---" + "|---:" * len(head) + ("|---|" if len(ours) == 1 else "|")]
    for scene in scenes:
        cells, losses = [], []
        for m, noun in METRICS:
            row = {j.name: values[(j.name, m)].get(scene) for j in jobs}
            present = [v for v in row.values() if v is not None]
            best = min(present) if present else None
            for j in jobs:
                v = row[j.name]
                text = "–" if v is None else f"{v:.3f}"
                cells.append(f"**{text}**" if v is not None and len(present) > 1
                             and v <= best + 1e-12 else text)
            if len(ours) == 1 and row[ours[0].name] is not None:
                mine = row[ours[0].name]
                beaten = [labels[j.name].split(" / ")[0] for j in jobs
                          if j is not ours[0] and row[j.name] is not None
                          and row[j.name] < mine - tie]
                if beaten:
                    losses.append(f"{noun}: {', '.join(beaten)}")
        tail = (" | " + ("; ".join(losses) or "–")) if len(ours) == 1 else ""
        lines.append(f"| {scene} | " + " | ".join(cells) + tail + " |")
    lines += ["", f"Centroid error per scene (the mean over its people, or its objects), m; "
              f"lowest per scene in bold; – where the scene has none. Rows: {len(scenes)} "
              "scenes with ground truth."]
    return "\n".join(lines) + "\n"


def has_ground_truth(sweep: SweepTable, jobs: Sequence[Job] | None = None) -> bool:
    jobs = compared_jobs(sweep) if jobs is None else jobs
    return any(_values(sweep, j, m) for j in jobs for m, _ in METRICS)

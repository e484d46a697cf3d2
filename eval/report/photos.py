"""Report parts for sweeps on photos without ground truth (the paper's COCO evaluation):
Table 1 once per object category (over the photos that hold one), and which of the paper's
Table 1 rows this sweep could not run and how a user adds them."""

from __future__ import annotations

import json

from eval.aggregate import SweepTable
from eval.report.tables import TABLE_METRICS, table1
from recon.categories import CATEGORIES
from recon.harness.layout import JobLayout

IMPORTED_ROWS = {
    "romp": "ROMP (Sun et al. 2021)",
    "bev": "BEV (Sun et al. 2022)",
}


def is_photo_sweep(sweep: SweepTable) -> bool:
    """True when the sweep's scenes are photos that recon-prepare wrote (their folders hold
    prepare.json) and none has a ground truth's kind."""
    if sweep.kinds:
        return False
    return any(j.data_root is not None and (j.data_root / s.name / "prepare.json").is_file()
               for j in sweep.jobs for s in j.scenes)


def photo_categories(sweep: SweepTable) -> dict[str, set[str]]:
    """scene -> the object categories its result holds (read from any job's result)."""
    out: dict[str, set[str]] = {}
    for job in sweep.jobs:
        layout = JobLayout(job.path)
        for scene in job.scenes:
            if scene.name in out:
                continue
            path = layout.result(scene.name) / "scene.json"
            try:
                doc = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            out[scene.name] = {str(i.get("category")) for i in doc.get("instances", [])
                               if i.get("kind") == "object" and i.get("category") in CATEGORIES}
    return out


def category_blocks(sweep: SweepTable) -> str:
    """Table 1 once per object category, paired over the photos holding that category."""
    held = photo_categories(sweep)
    scenes = {str(s) for s in sweep.table["scene"]}
    out = []
    for category in CATEGORIES:
        members = sorted(s for s in scenes if category in held.get(s, set()))
        if not members:
            continue
        out += [f"### Photos with a {category.replace('_', ' ')} ({len(members)})", "",
                table1(sweep, TABLE_METRICS, members, note=False, merges=False)]
    if not out:
        return "No photo holds an object of the eight categories.\n"
    out.append("Each block as Table 1 (paired, bootstrap intervals), over the photos whose "
               "reconstruction holds an object of that category; a photo with several "
               "categories is in several blocks.")
    return "\n".join(out) + "\n"


def missing_rows(sweep: SweepTable) -> str:
    """The paper's Table 1 rows (ROMP, BEV) this sweep lacks, and how to add them."""
    methods = {str(j.method) for j in sweep.jobs}
    absent = [name for key, name in IMPORTED_ROWS.items() if key not in methods]
    if not absent:
        return ""
    return ("The paper's Table 1 also has rows for " + " and ".join(absent) + ". They are not "
            "run here: their released weights cannot be fetched on this machine. A user who "
            "has run them adds each as a row of this report: `recon-import OUTPUT --format "
            "romp|bev --image PHOTO --out scored/romp/PHOTO --job SWEEP/romp` per photo (its "
            "people in its own camera, scored as they are), then `recon-report SWEEP` again "
            "(docs/inputs.md, \"Scoring other methods\"). Imported rows have no "
            "initialisation, so no relative metrics.\n")

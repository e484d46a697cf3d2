"""Imported scenes as a job folder (``recon.harness.layout``), so that ``recon-report`` puts
another method's scores in its tables beside ``recon-run``'s jobs.

Each imported photo becomes one scene of the job: ``scenes/<name>/result`` (and ``init``, the
same scene: an imported method has no initial stage of ours) with its ``metrics.json``
(``recon-eval``'s metrics, against the ground truth when given; no relative forms),
``metrics.csv`` over all its scenes, and ``status.json`` naming the method (``ablation``
"none").
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

from recon.errors import ReconError


def add_to_job(job: Path, name: str, scene_folder: Path, method: str,
               gt: Path | None = None) -> Path:
    """Add the imported scene ``scene_folder`` to the job folder ``job`` as scene ``name``
    (replacing a scene of that name); returns the job's status.json."""
    from eval.metrics import score_scene
    from recon.harness.layout import JobLayout
    from recon.harness.outputs import write_metrics_csv, write_scene_metrics
    from recon.harness.status import JobStatus, SceneStatus, final_state, read_status, write_status
    from recon.scene_io import read_scene
    from recon.stage_cache import method_code_version

    layout = JobLayout(job)
    status = read_status(layout.status)
    if status is not None and status.method != method:
        raise ReconError(f"{layout.status}: field 'method' is '{status.method}'; expected "
                         f"'{method}' (one job folder per imported method)")
    if layout.status.exists() and status is None:
        raise ReconError(f"{layout.status}: not a job status; expected a job folder written "
                         "by recon-import --job or recon-run")
    scene = read_scene(scene_folder, load_image=False)
    truth = read_scene(gt, load_image=False) if gt is not None else None
    metrics = score_scene(scene, gt=truth)
    for stage in ("init", "result"):
        target = layout.scene(name) / stage
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(scene_folder, target)
    write_scene_metrics(layout, name, metrics)
    layout.stages(name).write_text(json.dumps([]))
    now = datetime.now(UTC).isoformat(timespec="seconds")
    if status is None:
        status = JobStatus(status="ok", run_key=f"import-{method}",
                           code_version=method_code_version(), method=method,
                           ablation="none", started=now)
    status = status.with_scene(SceneStatus(name, "ok"))
    status = replace(status, status=final_state(status.scenes), finished=now)
    write_metrics_csv(layout, [s.name for s in status.scenes])
    write_status(layout.status, status)
    return layout.status

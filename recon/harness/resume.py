"""Deciding what a re-run can skip, from the status an earlier run left."""

from __future__ import annotations

from recon.harness.layout import JobLayout
from recon.harness.status import JobStatus


def job_is_done(previous: JobStatus | None, run_key: str) -> bool:
    """An earlier run of the same job (same run_key) finished ok."""
    return previous is not None and previous.status == "ok" and previous.run_key == run_key


def reusable_scenes(previous: JobStatus | None, run_key: str, layout: JobLayout) -> set[str]:
    """Scenes an earlier run of the same job finished ok and whose outputs are still there."""
    if previous is None or previous.run_key != run_key:
        return set()
    return {s.name for s in previous.scenes
            if s.status == "ok" and layout.scene_metrics(s.name).is_file()
            and (layout.result(s.name) / "scene.json").is_file()}

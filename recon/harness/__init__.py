"""The job harness: job folders, status.json, run keys, resume and failure isolation."""

from recon.harness.job import run_job, run_scene
from recon.harness.layout import JobLayout
from recon.harness.resume import job_is_done, reusable_scenes
from recon.harness.run_key import code_version, keyed_config, package_versions, run_key
from recon.harness.scenes import data_root, find_scenes
from recon.harness.status import JobStatus, SceneStatus, read_status, write_status

__all__ = [
    "JobLayout",
    "JobStatus",
    "SceneStatus",
    "code_version",
    "data_root",
    "find_scenes",
    "job_is_done",
    "keyed_config",
    "package_versions",
    "read_status",
    "reusable_scenes",
    "run_job",
    "run_key",
    "run_scene",
    "write_status",
]

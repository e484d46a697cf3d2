"""One job: every scene of the data through the pipeline, into one job folder.

A job never raises: a failing scene is recorded in ``status.json`` and the job goes on
with the next one; a failing job (bad config, no data) records why and returns, so a sweep
carries on. A job already done with the same ``run_key`` is skipped.
"""

from __future__ import annotations

import logging
import random
import time
import traceback
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from recon.cache import DiskCache
from recon.config import to_yaml, validate
from recon.errors import ReconError
from recon.harness.layout import JobLayout
from recon.harness.outputs import write_metrics_csv, write_scene_metrics, write_scene_outputs
from recon.harness.progress import progress
from recon.harness.resume import job_is_done, reusable_scenes
from recon.harness.run_key import code_version, package_versions, run_key
from recon.harness.scenes import find_scenes
from recon.harness.status import JobStatus, SceneStatus, final_state, read_status, write_status
from recon.track import make_tracker

log = logging.getLogger("recon.run")


@dataclass(frozen=True)
class JobContext:
    cfg: DictConfig
    layout: JobLayout
    tracker: Any  # a recon.track.Tracker
    cache: DiskCache
    device: Any  # torch.device


def _now() -> str:
    return datetime.now().astimezone().isoformat(timespec="seconds")


def _describe(err: BaseException) -> str:
    return str(err) if isinstance(err, ReconError) else f"{type(err).__name__}: {err}"


def _select(cfg: DictConfig, dotted: str) -> Any:
    node: Any = cfg
    for part in dotted.split("."):
        node = node.get(part) if hasattr(node, "get") else None
    return node


def resolve_device(name: str) -> Any:
    import torch

    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise ReconError("config: field 'optim.device' is 'cuda'; expected a machine with a "
                         "CUDA device (or optim.device=cpu|auto)")
    return torch.device(name)


def _configure_runtime(cfg: DictConfig) -> Any:
    import torch

    torch.set_num_threads(int(cfg.optim.threads))
    torch.manual_seed(int(cfg.optim.seed))
    random.seed(int(cfg.optim.seed))
    return resolve_device(str(cfg.optim.device))


def _recording_properties(cfg: DictConfig, key: str, code: str) -> dict[str, str]:
    return {"config": to_yaml(cfg), "run_key": key, "code_version": code,
            "method": str(cfg.method.name), "ablation": str(cfg.ablation.name),
            "iou_threshold": str(cfg.occlusion.iou_threshold)}


def run_job(cfg: DictConfig, job_dir: str | Path, overrides: tuple[str, ...] = ()) -> JobStatus:
    """Run (or skip, or resume) the job whose folder is ``job_dir``; never raises."""
    layout = JobLayout(Path(job_dir))
    start = time.perf_counter()
    code = code_version()
    try:
        key = run_key(cfg, code)
    except Exception as err:  # e.g. an interpolation that does not resolve
        status = JobStatus(status="failed", run_key="", code_version=code, started=_now(),
                           finished=_now(), error=f"config: {err}")
        log.error("job failed: %s", status.error)
        write_status(layout.status, status)
        return status
    previous = read_status(layout.status)
    if job_is_done(previous, key):
        log.info("skipped %s: done earlier with the same run_key %s", layout.root, key)
        assert previous is not None
        return previous
    if previous is not None and previous.run_key != key:
        log.info("redoing %s: its earlier run had run_key %s (config or code changed)",
                 layout.root, previous.run_key)
    status = JobStatus(
        status="running", run_key=key, code_version=code,
        method=_select(cfg, "method.name"), ablation=_select(cfg, "ablation.name"),
        iou_threshold=_select(cfg, "occlusion.iou_threshold"), started=_now(),
        versions=package_versions(), overrides=tuple(overrides))
    write_status(layout.status, status)
    try:
        status = _run_scenes(cfg, layout, status, previous)
    except Exception as err:  # the job's own failure: recorded, never raised
        log.error("job failed: %s", _describe(err))
        if not isinstance(err, ReconError):
            log.info("%s", traceback.format_exc())
        status = replace(status, status="failed", error=_describe(err))
    status = replace(status, finished=_now(), seconds=round(time.perf_counter() - start, 3))
    write_status(layout.status, status)
    _report(layout, status)
    return status


def _run_scenes(cfg: DictConfig, layout: JobLayout, status: JobStatus,
                previous: JobStatus | None) -> JobStatus:
    validate(cfg)
    device = _configure_runtime(cfg)
    folders = find_scenes(cfg)
    reuse = reusable_scenes(previous, status.run_key, layout)
    tracker = make_tracker(cfg.tracker, layout.recordings,
                           _recording_properties(cfg, status.run_key, status.code_version))
    cache = DiskCache(Path(str(cfg.cache.dir)).expanduser(), enabled=bool(cfg.cache.enabled))
    ctx = JobContext(cfg, layout, tracker, cache, device)
    log.info("job %s: %d scenes, method=%s ablation=%s tau=%s on %s", layout.root, len(folders),
             status.method, status.ablation, status.iou_threshold, device)
    reused = []
    for folder in progress(folders, desc="scenes"):
        if folder.name in reuse and previous is not None:
            scene = previous.scene(folder.name)
            assert scene is not None
            reused.append(folder.name)
        else:
            scene = run_scene(ctx, folder)
        status = status.with_scene(scene)
        write_status(layout.status, status)
    write_metrics_csv(layout, [f.name for f in folders])
    return replace(status, status=final_state(status.scenes), skipped_scenes=tuple(reused))


def run_scene(ctx: JobContext, folder: Path) -> SceneStatus:
    """One scene through the pipeline; a failure becomes a failed SceneStatus."""
    from eval.metrics.score import score_scene_cached
    from recon.pipeline import load_scene_input, reconstruct_scene

    name = folder.name
    start = time.perf_counter()
    try:
        inp = load_scene_input(folder, bool(ctx.cfg.data.assume_default_focal))
        ctx.tracker.start_scene(name, inp.camera, inp.image, {"scene_folder": str(folder)})
        outcome = reconstruct_scene(inp, ctx.cfg, tracker=ctx.tracker, cache=ctx.cache,
                                    device=ctx.device)
        write_scene_outputs(ctx.layout, name, inp.image, outcome.init, outcome.result,
                            outcome.stages)
        metrics = score_scene_cached(outcome.result, gt=inp.gt, init=outcome.init,
                                     cache=ctx.cache)
        write_scene_metrics(ctx.layout, name, metrics)
        ctx.tracker.log_metrics(metrics)
        ctx.tracker.end_scene()
    except Exception as err:  # a scene's failure: recorded, the job goes on
        _close_tracker(ctx.tracker)
        ctx.layout.scene_metrics(name).unlink(missing_ok=True)
        log.error("scene %s failed: %s", name, _describe(err))
        if not isinstance(err, ReconError):
            log.info("%s", traceback.format_exc())
        return SceneStatus(name, "failed", round(time.perf_counter() - start, 3),
                           error=_describe(err))
    stages = {s.name: round(float(s.seconds), 3) for s in outcome.stages}
    return SceneStatus(name, "ok", round(time.perf_counter() - start, 3), stages)


def _close_tracker(tracker: Any) -> None:
    close = getattr(tracker, "close", None)
    try:
        if close is not None:
            close()
    except Exception as err:  # a recording that cannot be closed must not hide the real error
        log.warning("could not close the recording: %s", err)


def _report(layout: JobLayout, status: JobStatus) -> None:
    """Log where everything went and how to replay it."""
    n = len(status.scenes)
    log.info("job %s: %d/%d scenes ok in %.1f s", status.status, status.n_ok, n, status.seconds)
    if status.error:
        log.info("  error:      %s", status.error)
    for scene in status.scenes:
        if scene.status != "ok":
            log.info("  scene %s failed: %s", scene.name, scene.error)
    log.info("  status:     %s", layout.status)
    if layout.metrics_csv.is_file():
        log.info("  metrics:    %s", layout.metrics_csv)
    if layout.scenes.is_dir():
        log.info("  scenes:     %s/<scene>/{init,result,stages.json}", layout.scenes)
    recordings = sorted(layout.recordings.glob("*.rrd")) if layout.recordings.is_dir() else []
    if recordings:
        log.info("  recordings: %s (%d files)", layout.recordings, len(recordings))
        log.info("  replay:     rerun %s", recordings[0])

"""A small sweep folder in the harness's layout, with known metric values (no tests of its
own). Files are written with the harness's own writers (status.json, scene outputs,
metrics.json -> metrics.csv) so the layout is the one ``recon-run -m`` leaves."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from recon.harness.layout import JobLayout
from recon.harness.outputs import write_metrics_csv, write_scene_metrics, write_scene_outputs
from recon.harness.status import JobStatus, SceneStatus, write_status
from recon.scene import Scene

SCENES = ("s0", "s1", "s2")
VERSIONS = {"recon-coherent": "0.1.0", "torch": "2.13.0+cpu", "numpy": "2.4.6"}
CODE = "0.1.0+toy"
FAILED_ERROR = "config: field 'occlusion.max_occluders' is -1; expected at least 0"
PARTIAL_ERROR = "s2/image.png: not a PNG image"
TASK = ["data.root=/data/toy", "ablation=full,no_depth,no_collision",
        "occlusion.iou_threshold=0.1,0.3"]

# Per job (ablation, tau): metric -> values over SCENES (None = not available).
METRICS: dict[tuple[str, float], dict[str, list[float | None]]] = {
    ("full", 0.3): {"E_H-col": [10.0, 20.0, 30.0], "E_H-depth": [5.0, 5.0, 5.0],
                    "E_HO-col": [None, None, None], "E_HO-depth": [2.0, None, 4.0],
                    "PCDR": [80.0, 90.0, 100.0], "trans_err_m": [0.1, 0.2, 0.3],
                    "rot_err_deg": [None, None, None], "v2v_err_m": [0.2, 0.2, 0.2]},
    ("no_depth", 0.3): {"E_H-col": [40.0, 50.0, 60.0], "E_H-depth": [15.0, 25.0, 35.0],
                        "E_HO-col": [None, None, None], "E_HO-depth": [6.0, None, 8.0],
                        "PCDR": [50.0, 60.0, 70.0], "trans_err_m": [0.4, 0.5, 0.6],
                        "rot_err_deg": [None, None, None], "v2v_err_m": [0.5, 0.5, 0.5]},
    ("full", 0.1): {"E_H-col": [12.0, 22.0, 32.0], "E_H-depth": [6.0, 6.0, 6.0],
                    "E_HO-col": [None, None, None], "E_HO-depth": [3.0, None, 3.0],
                    "PCDR": [70.0, 80.0, 90.0], "trans_err_m": [0.2, 0.2, 0.2],
                    "rot_err_deg": [None, None, None], "v2v_err_m": [0.3, 0.3, 0.3]},
    # partial: scene s2 failed, so it has no metrics
    ("no_depth", 0.1): {"E_H-col": [2.0, 4.0], "E_H-depth": [1.0, 1.0],
                        "E_HO-col": [None, None], "E_HO-depth": [1.0, None],
                        "PCDR": [90.0, 95.0], "trans_err_m": [0.1, 0.1],
                        "rot_err_deg": [None, None], "v2v_err_m": [0.1, 0.1]},
}
HISTORY = {"detect": {}, "humans": {"h_collision": [4.0, 2.0, 1.0], "total": [8.0, 4.0, 2.0]},
           "joint": {"total": [3.0, 2.0, 1.5, 1.0], "occ_sil": [0.0, 0.0, 0.0, 0.0]}}
STAGE_SECONDS = {"detect": 0.25, "humans": 0.5, "joint": 1.0}


def job_name(ablation: str, tau: float) -> str:
    return f"ablation={ablation},occlusion.iou_threshold={tau}"


@dataclass(frozen=True)
class Stage:
    name: str
    seconds: float
    history: dict[str, list[float]] = field(default_factory=dict)


def tiny_scene(shift: float) -> Scene:
    """A person-sized box and a bench-sized box over a 64 x 48 image."""
    from test_study_support import tiny_scene as boxes

    return boxes(shift, seed=0)


def write_config(folder: Path, ablation: str, tau: float, seed: int = 0) -> None:
    hydra = folder / ".hydra"
    hydra.mkdir(parents=True, exist_ok=True)
    config = {"data": {"root": "/data/toy", "limit": None}, "method": {"name": "ours"},
              "ablation": {"name": ablation}, "occlusion": {"iou_threshold": tau},
              "optim": {"seed": seed, "threads": 1}}
    overrides = ["data.root=/data/toy", f"ablation={ablation}",
                 f"occlusion.iou_threshold={tau}"]
    (hydra / "config.yaml").write_text(yaml.safe_dump(config))
    (hydra / "overrides.yaml").write_text(yaml.safe_dump(overrides))


def write_ok_job(root: Path, ablation: str, tau: float) -> Path:
    """A job whose scenes have the values in METRICS (a missing value: a failed scene)."""
    folder = root / job_name(ablation, tau)
    layout = JobLayout(folder)
    write_config(folder, ablation, tau)
    values = METRICS[(ablation, tau)]
    n_ok = len(next(iter(values.values())))
    scenes = []
    for k, name in enumerate(SCENES):
        if k >= n_ok:
            scenes.append(SceneStatus(name, "failed", 0.5, error=PARTIAL_ERROR))
            continue
        init, result = tiny_scene(0.0), tiny_scene(0.1 * (k + 1))
        stages = [Stage(s, STAGE_SECONDS[s], h) for s, h in HISTORY.items()]
        write_scene_outputs(layout, name, init.image, init, result, stages)
        write_scene_metrics(layout, name, {m: v[k] for m, v in values.items()})
        scenes.append(SceneStatus(name, "ok", 2.0 + k, dict(STAGE_SECONDS)))
    write_metrics_csv(layout, list(SCENES))
    state = "ok" if n_ok == len(SCENES) else "partial"
    overrides = ("data.root=/data/toy", f"ablation={ablation}", f"occlusion.iou_threshold={tau}")
    write_status(layout.status, JobStatus(
        state, f"key-{ablation}-{tau}", CODE, "ours", ablation, tau, None,
        "2026-12-01T10:00:00+00:00", "2026-12-01T10:01:00+00:00", 10.0 + 10 * tau,
        tuple(scenes), dict(VERSIONS), overrides))
    return folder


def write_failed_job(root: Path) -> Path:
    folder = root / job_name("no_collision", 0.3)
    write_config(folder, "no_collision", 0.3)
    write_status(JobLayout(folder).status, JobStatus(
        "failed", "key-failed", CODE, "ours", "no_collision", 0.3, FAILED_ERROR,
        seconds=0.5, versions=dict(VERSIONS)))
    return folder


def make_sweep(root: Path) -> Path:
    """``root/multirun/toy``: four ok/partial jobs, one failed job and multirun.yaml."""
    sweep = root / "multirun" / "toy"
    for ablation, tau in METRICS:
        write_ok_job(sweep, ablation, tau)
    write_failed_job(sweep)
    multirun = {"hydra": {"overrides": {"hydra": ["hydra.mode=MULTIRUN"], "task": TASK}},
                "name": "toy"}
    (sweep / "multirun.yaml").write_text(yaml.safe_dump(multirun))
    return sweep

"""Initial-vs-final pictures: per scene one PNG, rows = initialisation and result, columns =
the overlay on the input image and a side view (:func:`recon.render.scene_views`)."""

from __future__ import annotations

from pathlib import Path

from eval.aggregate import Job
from eval.report.plots import new_figure, ok_scenes, safe_name, save_figure
from recon.errors import ReconError
from recon.harness.layout import JobLayout
from recon.scene_io import read_scene

VIEWS = ("overlay", "side")
STATES = (("init", "initialisation"), ("result", "final"))


def picture_scenes(job: Job, limit: int) -> list[str]:
    """The first ``limit`` ok scenes of ``job`` (by name) that have both folders."""
    layout = JobLayout(job.path)
    have = [n for n in ok_scenes(job) if (layout.init(n) / "scene.json").is_file()
            and (layout.result(n) / "scene.json").is_file()]
    return have[:max(0, limit)]


def scene_picture(job: Job, scene: str, path: Path, size: int = 384) -> None:
    """Render ``scene``'s init and result of ``job`` side by side into ``path``.
    Raises :class:`ReconError` when a scene folder cannot be read."""
    from recon.render import scene_views

    layout = JobLayout(job.path)
    views = {}
    for state, _ in STATES:
        folder = layout.init(scene) if state == "init" else layout.result(scene)
        views[state] = scene_views(read_scene(folder), size=size)
    fig = new_figure((4.2 * len(VIEWS), 3.6 * len(STATES)))
    axes = fig.subplots(len(STATES), len(VIEWS), squeeze=False)
    for row, (state, title) in enumerate(STATES):
        for col, view in enumerate(VIEWS):
            ax = axes[row][col]
            ax.imshow(views[state][view])
            ax.set_title(f"{title}: {view}", fontsize=10)
            ax.axis("off")
    fig.suptitle(f"{scene} ({job.label})", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)


def scene_pictures(job: Job, scenes: list[str], folder: Path, prefix: str, size: int,
                   problems: list[str]) -> list[tuple[str, Path]]:
    """One PNG per scene under ``folder``; unreadable scenes are reported in ``problems``."""
    done = []
    for scene in scenes:
        path = folder / f"{prefix}{safe_name(scene)}.png"
        try:
            scene_picture(job, scene, path, size)
        except ReconError as err:
            problems.append(f"picture of scene {scene} of job {job.name} left out: {err}")
            continue
        done.append((scene, path))
    return done

"""Build a forced-choice study folder from pairs of runs.

Layout of ``STUDY/``::

    study.json            settings, seed, the runs compared (not served)
    key.json              hidden key: per trial the scene, the method on each side, the catch
                          kind (never served: the server sends only files under public/)
    responses.sqlite      answers, created by the server
    public/               the only folder the server sends files from
      index.html app.js style.css
      trials.json         trial ids and image paths, nothing that reveals a method, and the
                          practice trial (shown first, never stored)
      trials/<id>/input.png left.png right.png   (trials/practice/ for the practice trial)

Sides are balanced and shuffled with ``numpy.random.default_rng(seed)``; catch trials
(identical pair, or one side visibly broken) are added at ``catch_rate`` of the real trials.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path

import numpy as np

from eval.study import views
from eval.study.runs import Run
from recon.errors import ReconError
from recon.scene import Scene
from recon.scene_io import read_scene

STUDY_FORMAT = "recon-study/1"
PRACTICE_ID = "practice"
STATIC_FILES = ("index.html", "app.js", "style.css")
BROKEN_SCALE = 2.5  # a broken catch scales one instance about its centre ...
BROKEN_SHIFT = 0.6  # ... and moves it up by this share of its own height


@dataclass(frozen=True)
class BuildSettings:
    catch_rate: float = 0.1
    seed: int = 0
    size: int = 384  # long side of each rendered view, pixels
    scenes: tuple[str, ...] | None = None  # restrict to these scenes
    views: tuple[str, ...] = views.DEFAULT_VIEWS  # pictures per side, from recon.render


@dataclass(frozen=True)
class TrialSpec:
    """One trial before rendering: the scene, the run on each side, the catch kind."""

    scene: str
    left: Run
    right: Run
    catch: str = ""  # "", "identical", "broken-left", "broken-right"
    broken_instance: int | None = None  # index of the instance a broken catch breaks


def build_study(pairs: list[tuple[Run, Run]], out: str | Path,
                settings: BuildSettings = BuildSettings()) -> dict:
    """Render and write a study comparing each (A, B) pair of runs; returns study.json."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise ReconError(f"{out}: study folder exists and is not empty; choose a new folder "
                         "(an existing study's answers are never overwritten)")
    if not 0 <= settings.catch_rate <= 1:
        raise ReconError(f"--catch-rate is {settings.catch_rate}; expected a share in [0, 1]")
    if settings.size < 32:
        raise ReconError(f"--size is {settings.size}; expected at least 32 pixels")
    if not settings.views or any(v not in views.VIEW_NAMES for v in settings.views):
        raise ReconError(f"--views is {list(settings.views)}; expected some of "
                         f"{list(views.VIEW_NAMES)}")
    cache = _Cache(settings)
    trials, comparisons = plan_trials(pairs, settings, cache)

    public = out / "public"
    (public / "trials").mkdir(parents=True, exist_ok=True)
    _copy_static(public)
    manifest, key = [], {}
    practice = _render_trial(public, PRACTICE_ID, _practice_spec(trials), cache)
    for trial_id, spec in trials.items():
        manifest.append(_render_trial(public, trial_id, spec, cache))
        key[trial_id] = {"scene": spec.scene, "left": spec.left.label,
                         "right": spec.right.label, "left_run": str(spec.left.path),
                         "right_run": str(spec.right.path), "catch": spec.catch,
                         "broken_instance": spec.broken_instance}
    references = sorted({a.label for a, _ in pairs})
    study = {"format": STUDY_FORMAT, "id": out.resolve().name,
             "created": datetime.now(UTC).isoformat(timespec="seconds"),
             "seed": settings.seed, "catch_rate": settings.catch_rate, "size": settings.size,
             "views": list(settings.views),
             "reference": references[0] if len(references) == 1 else None,
             "comparisons": comparisons, "trials": len(trials),
             "catch_trials": sum(1 for s in trials.values() if s.catch)}
    _write_json(public / "trials.json", {"study": study["id"], "trials": manifest,
                                          "practice": practice})
    _write_json(out / "key.json", {"study": study["id"], "trials": key})
    _write_json(out / "study.json", study)
    return study


def plan_trials(pairs: list[tuple[Run, Run]], settings: BuildSettings,
                cache: _Cache | None = None) -> tuple[dict[str, TrialSpec], list[dict]]:
    """Trials by id (real and catch, shuffled) and one record per compared pair.

    Per pair, A is on the left in ceil(n/2) of its n scenes, which ones drawn by
    ``default_rng(seed)``; catch trials follow, then the ids are dealt in a random order.
    """
    cache = cache or _Cache(settings)
    rng = np.random.default_rng(settings.seed)
    real, comparisons = [], []
    for a, b in pairs:
        scenes = sorted(set(a.scenes) & set(b.scenes))
        if settings.scenes is not None:
            scenes = [s for s in scenes if s in settings.scenes]
        if not scenes:
            wanted = f" among {list(settings.scenes)}" if settings.scenes is not None else ""
            raise ReconError(f"no common scenes{wanted} between {a.path} ({len(a.scenes)} "
                             f"scenes) and {b.path} ({len(b.scenes)} scenes)")
        a_left = np.zeros(len(scenes), bool)
        a_left[: (len(scenes) + 1) // 2] = True
        rng.shuffle(a_left)
        real += [TrialSpec(s, a, b) if left else TrialSpec(s, b, a)
                 for s, left in zip(scenes, a_left, strict=True)]
        comparisons.append({"a": a.label, "a_run": str(a.path), "b": b.label,
                            "b_run": str(b.path), "scenes": scenes})
    specs = real + _catch_specs(real, settings.catch_rate, rng, cache)
    order = rng.permutation(len(specs))
    return {f"t{k + 1:04d}": specs[i] for k, i in enumerate(order)}, comparisons


def _practice_spec(trials: dict[str, TrialSpec]) -> TrialSpec:
    """The practice trial: the broken catch when there is one (an easy first choice), else
    the first real trial; its answer is never stored."""
    specs = list(trials.values())
    return next((t for t in specs if t.catch.startswith("broken")), specs[0])


def _catch_specs(real: list[TrialSpec], rate: float, rng: np.random.Generator,
                 cache: _Cache) -> list[TrialSpec]:
    """``round(rate * len(real))`` catch trials (at least one when rate > 0), alternating
    identical pairs and broken ones, each on a random real trial's scene and side."""
    count = max(1, round(rate * len(real))) if rate > 0 and real else 0
    out = []
    for k in range(count):
        base = real[int(rng.integers(len(real)))]
        run = base.left if rng.random() < 0.5 else base.right
        if k % 2 == 0:
            out.append(TrialSpec(base.scene, run, run, "identical"))
        else:
            side = "left" if rng.random() < 0.5 else "right"
            index = int(rng.integers(len(cache.scene(run, base.scene).instances)))
            out.append(TrialSpec(base.scene, run, run, f"broken-{side}", index))
    return out


class _Cache:
    """Scenes and rendered panels, so each reconstruction is read and drawn once."""

    def __init__(self, settings: BuildSettings) -> None:
        self.settings = settings
        self.scenes: dict[tuple[str, str], Scene] = {}
        self.drawn: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def scene(self, run: Run, scene: str) -> Scene:
        key = (str(run.path), scene)
        if key not in self.scenes:
            self.scenes[key] = read_scene(run.scene_folder(scene))
        return self.scenes[key]

    def panels(self, spec: TrialSpec) -> tuple[np.ndarray, np.ndarray]:
        """Both sides of a trial, framed together (see :func:`views.pair_panels`)."""
        key = (str(spec.left.path), str(spec.right.path), spec.scene, spec.catch,
               spec.broken_instance)
        if key not in self.drawn:
            sides = []
            for side, run in (("left", spec.left), ("right", spec.right)):
                picture = self.scene(run, spec.scene)
                if spec.catch == f"broken-{side}":
                    picture = broken_scene(picture, int(spec.broken_instance or 0))
                sides.append(picture)
            self.drawn[key] = views.pair_panels(sides[0], sides[1], self.settings.size,
                                                 self.settings.views)
        return self.drawn[key]


def _render_trial(public: Path, trial_id: str, spec: TrialSpec, cache: _Cache) -> dict:
    import cv2

    folder = public / "trials" / trial_id
    folder.mkdir(parents=True, exist_ok=True)
    scene = cache.scene(spec.left, spec.scene)
    image = scene.image if scene.image is not None else cache.scene(spec.right, spec.scene).image
    if image is None:
        raise ReconError(f"{spec.left.scene_folder(spec.scene)}: scene has no image.png; "
                         "expected the input image beside scene.json")
    cam = scene.camera.scaled_to(cache.settings.size)
    files = {"input": cv2.resize(image, (cam.width, cam.height), interpolation=cv2.INTER_AREA)}
    files["left"], files["right"] = cache.panels(spec)
    entry = {"id": trial_id}
    for name, rgb in files.items():
        cv2.imwrite(str(folder / f"{name}.png"), np.ascontiguousarray(rgb[..., ::-1]))
        entry[name] = f"trials/{trial_id}/{name}.png"
    return entry


def broken_scene(scene: Scene, index: int) -> Scene:
    """``scene`` with instance ``index`` scaled by BROKEN_SCALE about its centre and lifted
    by BROKEN_SHIFT of its height: an obviously wrong reconstruction for a catch trial."""
    instances = list(scene.instances)
    inst = instances[index]
    verts = np.asarray(inst.vertices, np.float64)
    centre = (verts.min(axis=0) + verts.max(axis=0)) / 2
    height = float(np.ptp(verts[:, 1]))
    moved = (verts - centre) * BROKEN_SCALE + centre - [0.0, BROKEN_SHIFT * height, 0.0]
    instances[index] = replace(inst, vertices=moved.astype(np.float32))
    return scene.with_instances(instances)


def _copy_static(public: Path) -> None:
    package = resources.files("eval.study")  # the page ships as package data beside this file
    for name in STATIC_FILES:
        with resources.as_file(package / name) as src:
            shutil.copyfile(src, public / name)


def _write_json(path: Path, doc: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)

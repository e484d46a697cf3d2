"""Render a drawn scene and write it as a benchmark scene folder.

Folder layout (one scene)::

    <scene>/image.png          the input image (shaded RGB)
    <scene>/gt/                the ground truth in recon-scene/1 (visible masks, meshes)
    <scene>/init/humans.json   the simulated per-person regressor output (recon-humans/1)
    <scene>/camera.json        the intrinsics, as EXIF would give them (synth-v2 and later)

Distractors (synth-v2 and later: objects of categories outside the eight) are in the image
but not in the ground truth's instances; ``gt/scene.json`` lists them under
``meta["distractors"]``.
"""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import torch

from recon.data import paint
from recon.data import templates as T
from recon.data.contact import GT_TOLERANCE, penetration_depth
from recon.data.synth import (
    SETTINGS,
    SYNTH_V1,
    ComposedScene,
    SynthSettings,
    compose_scene,
    regressor_outputs,
)
from recon.errors import ReconError
from recon.inputs.camera_json import write_camera
from recon.inputs.humans_json import write_humans
from recon.render import RenderSettings, render_meshes, shade
from recon.scene import Instance, Scene, mask_bbox
from recon.scene_io import write_scene

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RenderedScene:
    composed: ComposedScene
    image: np.ndarray  # (H, W, 3) uint8
    visible: np.ndarray  # (N, H, W) bool
    amodal: np.ndarray  # (N, H, W) bool


@lru_cache(maxsize=4)
def _skin(model) -> np.ndarray:
    with torch.no_grad():
        rest = model.articulate(model.rest_params(1), proxy=False)
    hands = torch.cat([model.part_vertices["left_hand"], model.part_vertices["right_hand"]])
    return paint.skin_faces(rest.vertices[0].cpu().numpy(), model.faces.cpu().numpy(),
                            hands.cpu().numpy(), rest.keypoints[0].cpu().numpy())


def render_composed(composed: ComposedScene, model, rng: np.random.Generator) -> RenderedScene:
    cam = composed.camera
    verts = [torch.as_tensor(a.vertices, dtype=torch.float32) for a in composed.actors]
    faces = [torch.tensor(a.faces, dtype=torch.int64) for a in composed.actors]
    with torch.no_grad():
        amodal = render_meshes(verts, faces, cam, settings=RenderSettings(), with_depth=False,
                               with_silhouette=False).coverage.cpu().numpy()
    skin = _skin(model)
    colours = [paint.face_colours(a.kind, a.category, a.meta.get("slot", 0), len(a.faces),
                                  skin if a.kind == "human" else None) for a in composed.actors]
    pitch = float(np.arctan2(composed.pitch[2, 1], composed.pitch[1, 1]))
    bg = paint.background(rng, cam, pitch)
    shaded = shade(verts, faces, cam, colours, background=bg, return_ids=True)
    visible = shaded.visible_masks(len(verts))
    image = paint.texture_noise(rng, shaded.image, shaded.instance)
    return RenderedScene(composed, image, visible, amodal)


def _acceptable(r: RenderedScene, settings: SynthSettings) -> str | None:
    """Why a rendered scene is rejected, or None when it is fine."""
    actors = r.composed.actors
    for k, a in enumerate(actors):
        if r.visible[k].sum() < settings.min_visible_pixels:
            return f"{a.id} barely visible ({int(r.visible[k].sum())} px)"
        inside = _inside_fraction(a, r.composed.camera)
        need = settings.min_inside_person if a.kind == "human" else settings.min_inside
        if inside < need:
            return f"{a.id} leaves the image ({inside:.0%} inside)"
    for i in range(len(actors)):
        for j in range(i + 1, len(actors)):
            depth = penetration_depth(actors[i].full_mesh, actors[j].full_mesh)
            if depth > GT_TOLERANCE:
                return f"{actors[i].id} and {actors[j].id} interpenetrate by {depth * 1000:.1f} mm"
    if r.composed.kind == "occluded":
        hidden = [1 - r.visible[k].sum() / max(1, r.amodal[k].sum())
                  for k, a in enumerate(actors)
                  if a.kind == "object" and not a.meta.get("distractor")]
        if max(hidden, default=0) <= settings.occluded_min_hidden:
            return f"no object is more than {settings.occluded_min_hidden:.0%} hidden"
    return None


def _inside_fraction(actor, camera) -> float:
    uv = camera.project(actor.vertices)
    ok = (uv[:, 0] >= 0) & (uv[:, 0] < camera.width) & (uv[:, 1] >= 0) & (uv[:, 1] < camera.height)
    return float(ok.mean())


def draw_scene(seed: int, kind: str, model, library,
               settings: SynthSettings = SYNTH_V1) -> RenderedScene:
    """Draw scenes from ``seed`` until one passes every check (deterministic)."""
    rng = np.random.default_rng(seed)
    reasons = []
    for _ in range(settings.max_attempts):
        try:
            composed = compose_scene(kind, rng, model, library, settings)
        except T.Reject as err:
            reasons.append(str(err))
            continue
        rendered = render_composed(composed, model, rng)
        why = _acceptable(rendered, settings)
        if why is None:
            return rendered
        reasons.append(why)
    raise ReconError(f"no acceptable '{kind}' scene from seed {seed} after "
                     f"{settings.max_attempts} draws; last reasons: {reasons[-3:]}")


def _object_pose(actor) -> dict:
    """Rotation, translation and scale taking the object's canonical mesh (its exemplar's
    frame: upright, centred) to this one."""
    canon = actor.meta["canonical"]
    target = actor.vertices
    ca, cb = canon.mean(0), target.mean(0)
    a, b = canon - ca, target - cb
    scale = float(np.sqrt((b ** 2).sum() / (a ** 2).sum()))
    u, _, vt = np.linalg.svd(b.T @ a)
    d = np.sign(np.linalg.det(u @ vt))
    rot = u @ np.diag([1, 1, d]) @ vt
    return {"rotation": rot.tolist(), "translation": (cb - scale * rot @ ca).tolist(),
            "scale": scale, "exemplar": actor.meta["exemplar"]}


def write_benchmark_scene(rendered: RenderedScene, folder: Path, model, seed: int,
                          settings: SynthSettings = SYNTH_V1) -> Path:
    """Write image.png, gt/, init/humans.json (and camera.json from synth-v2 on) for one rendered
    scene."""
    composed = rendered.composed
    cam = composed.camera
    instances, distractors = [], []
    amodal_boxes, visible_boxes = {}, {}
    for k, a in enumerate(composed.actors):
        meta: dict = {}
        if a.meta.get("distractor"):
            distractors.append({"id": a.id, "category": a.category,
                                "bbox": list(mask_bbox(rendered.visible[k]))})
            continue
        if a.kind == "human":
            rot = composed.pitch @ np.asarray(a.meta["rotation_level"])
            meta = {"pose": {b: list(v) for b, v in a.meta["pose"].items()},
                    "phenotype": a.meta["phenotype"], "rotation": rot.tolist(),
                    "translation": (composed.pitch @ np.asarray(a.meta["translation"])).tolist(),
                    "pose_name": a.meta["pose_name"], "slot": a.meta["slot"]}
        else:
            meta = _object_pose(a)
        amodal_boxes[a.id] = mask_bbox(rendered.amodal[k])
        visible_boxes[a.id] = mask_bbox(rendered.visible[k])
        instances.append(Instance(a.id, a.kind, a.category, a.vertices.astype(np.float32),
                                  a.faces.astype(np.int64), mask=rendered.visible[k],
                                  bbox=visible_boxes[a.id], score=1.0, meta=meta))
    meta = {"kind": composed.kind, "seed": seed, "templates": composed.templates,
            "generator": "recon-synth"}
    if settings.v2:
        meta.update(suite_version=f"synth-{settings.version}", distractors=distractors)
    if composed.support is not None:
        meta.update(composed.support)
    gt = Scene(cam, instances, image=rendered.image, meta=meta)
    if folder.exists():
        shutil.rmtree(folder)
    write_scene(gt, folder / "gt")
    shutil.copyfile(folder / "gt" / "image.png", folder / "image.png")
    humans = regressor_outputs(composed, model, np.random.default_rng(seed + 7919),
                               amodal_boxes, visible_boxes, settings)
    write_humans(folder / "init" / "humans.json", humans, cam.width, cam.height, model.name)
    if settings.v2:
        write_camera(folder / "camera.json", cam, "synthetic")
    return folder


def generate_suite(out: Path, seed: int, count: int, kind: str | None, model, library,
                   progress=None, version: str = "v2") -> list[Path]:
    """``count`` scenes of synth-``version``; scene k uses seed ``seed * 100003 + k`` and,
    without a fixed kind, cycles through the kinds. Generated with one torch thread, so the
    bytes do not depend on the caller's thread count."""

    if version not in SETTINGS:
        raise ReconError(f"unknown benchmark version '{version}'; expected one of "
                         + ", ".join(SETTINGS))
    settings = SETTINGS[version]
    out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # float reductions differ by thread count: bytes must not
    try:
        return _generate(out, seed, count, kind, model, library, progress, settings)
    finally:
        torch.set_num_threads(threads)


def _generate(out: Path, seed: int, count: int, kind: str | None, model, library, progress,
              settings: SynthSettings) -> list[Path]:
    from recon.data.synth import KINDS

    folders = []
    for k in range(count):
        scene_kind = kind or KINDS[k % len(KINDS)]
        scene_seed = seed * 100003 + k
        rendered = draw_scene(scene_seed, scene_kind, model, library, settings)
        folder = write_benchmark_scene(rendered, out / f"{k:03d}_{scene_kind}", model,
                                       scene_seed, settings)
        folders.append(folder)
        if progress is not None:
            progress(folder)
    return folders

"""The method end to end for one scene: detect, place people, fit objects, optimise.

    detections  -> people placed from the regressor output (depth f / sigma)
                -> stage 2: object 6-DoF fitting (occluder subsets, inpainting, L_occ-sil)
                -> initial scene = people as placed + objects as fitted (independent composition)
                -> ours' ground_first: standing people slid onto the fitted ground (if on)
                -> stage 1: human-human optimisation (if the method has it)
                -> stage 3: joint human-object optimisation (if the method has it)

Object fitting does not depend on the people, so it runs first and the initial scene is the
independent composition every method starts from. Stage results are shared between jobs
through the disk cache (``recon.stage_cache``).

The job (``recon.harness``) owns folders, metrics and recordings; this module only reads a
scene folder and returns scenes in the exchange format plus the stages' loss histories.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from recon.cache import DiskCache
from recon.errors import ReconError, input_error
from recon.inputs.humans_json import HumanInit, read_humans
from recon.optimize.common import StageRecord, Timer
from recon.optimize.humans import optimise_humans
from recon.optimize.joint import optimise_joint
from recon.optimize.peak_memory import PeakMemory
from recon.optimize.state import ObjectFit, Person
from recon.pipeline_parts import (
    build_people,
    choose_subsets,
    detect,
    fit_objects,
    grids_for_objects,
    grids_for_people,
    ground_first,
    stage_settings,
    to_scene,
)
from recon.scene import Camera, Scene
from recon.stage_cache import run_stage
from recon.track.extras_log import log_contacts, log_ground_plane

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SceneInput:
    name: str
    folder: Path
    image: np.ndarray  # (H, W, 3) uint8 RGB
    camera: Camera
    gt: Scene | None
    humans: list[HumanInit]
    body_model: str = "anny"  # the body model the humans file's parameters are for


@dataclass
class SceneOutcome:
    init: Scene
    result: Scene
    stages: list[StageRecord]
    object_fits: list[ObjectFit] = field(default_factory=list)  # stage 2's fits, as chosen


def load_scene_input(folder: str | Path, assume_default_focal: bool = False) -> SceneInput:
    """Read a scene folder (``image.png``, ``init/humans.json``, optional ``camera.json`` and
    ``gt/``).

    The camera comes from ``camera.json`` when the folder has one (a photo's EXIF intrinsics,
    or the benchmark's), else — and always with ``assume_default_focal`` — PHOSA's rule:
    f = the long image side, principal point at the centre. The ground truth is read for
    scoring only; the method never takes anything from it.
    """
    import cv2

    from recon.inputs.camera_json import read_camera
    from recon.scene_io import read_scene

    folder = Path(folder)
    image_path = folder / "image.png"
    if not image_path.is_file():
        raise ReconError(f"{image_path}: file not found; expected the scene's input image")
    bgr = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise input_error(image_path, "image", image_path.name, "a readable PNG/JPEG image")
    image = np.ascontiguousarray(bgr[..., ::-1])
    humans_path = folder / "init" / "humans.json"
    if not humans_path.is_file():
        raise ReconError(f"{humans_path}: file not found; a photo's scene folder is written by "
                         f"recon-prepare IMAGE --out {folder} (people from --humans FILE, or "
                         "fitted to their masks)")
    humans, header = read_humans(humans_path)
    gt = read_scene(folder / "gt", load_image=False) if (folder / "gt" / "scene.json").is_file() \
        else None
    camera_path = folder / "camera.json"
    if camera_path.is_file() and not assume_default_focal:
        camera, _ = read_camera(camera_path)
    else:
        camera = Camera.default(image.shape[1], image.shape[0])
    if (camera.height, camera.width) != image.shape[:2]:
        raise input_error(image_path, "image size", f"{image.shape[1]}x{image.shape[0]}",
                          f"{camera.width}x{camera.height} as the scene's camera says")
    size = header.get("image") or {}
    if size and (size.get("width"), size.get("height")) != (camera.width, camera.height):
        raise input_error(folder / "init" / "humans.json", "image", size,
                          f"width {camera.width} and height {camera.height} (the input image)")
    return SceneInput(folder.name, folder, image, camera, gt, humans,
                      str(header.get("body_model") or "anny"))


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def reconstruct_scene(inp: SceneInput, cfg, tracker=None, cache: DiskCache | None = None,
                      device: str | torch.device = "cpu") -> SceneOutcome:
    """Reconstruct one scene with the method and ablation that ``cfg`` selects."""
    from recon.bodies import load_body_model
    from recon.objects import load_library

    device = resolve_device(str(device))
    settings = stage_settings(cfg)
    model = load_body_model(cfg.body.model, device=device, **_body_kwargs(cfg))
    library = load_library()
    stages: list[StageRecord] = []

    with Timer() as t_detect, PeakMemory(device) as m_detect:
        detections = detect(inp, cfg)
    _log_detections(tracker, detections)
    stages.append(StageRecord("detect", t_detect.seconds, peak_mb=m_detect.peak_mb))

    with Timer() as t_place, PeakMemory(device) as m_place:
        people = build_people(inp, detections, model, device)
        person_grids = grids_for_people(people, cache)
    stages.append(StageRecord("place_humans", t_place.seconds, peak_mb=m_place.peak_mb))
    _log_meshes(tracker, people, [], with_faces=True)

    with Timer() as t_obj, PeakMemory(device) as m_obj:
        objects, obj_record = fit_objects(inp, detections, library, settings, cache, device,
                                          tracker, people)
    obj_record.seconds = t_obj.seconds
    obj_record.peak_mb = m_obj.peak_mb
    stages.append(obj_record)
    init = to_scene(inp, people, objects, model, stage="init", initial=True)

    if settings.ground_first is not None and people:
        stages.append(ground_first(people, objects, inp.camera, settings, cache))
    callback = _callback(tracker)
    if settings.humans_enabled and len(people) > 1:
        with PeakMemory(device) as m_humans:
            record = run_stage(
                "humans", lambda cb: optimise_humans(people, person_grids, inp.camera,
                                                     settings.humans, cb),
                people, [], inp.camera, settings.humans, cache, callback)
        record.peak_mb = m_humans.peak_mb
        stages.append(record)
    def run_joint(cb) -> StageRecord:
        object_grids = grids_for_objects(objects, cache)
        return run_stage(
            "joint", lambda c: optimise_joint(people, objects, person_grids, object_grids,
                                              inp.camera, settings.joint, c),
            people, objects, inp.camera, settings.joint, cache, cb)

    if settings.subset_energy is not None and objects:
        keep, at = settings.subset_energy
        stages.append(choose_subsets(people, objects, person_grids, inp.camera, settings,
                                     cache, device,
                                     (lambda: run_joint(None)) if at == "end" else None))
    if settings.joint_enabled and (people or objects):
        with PeakMemory(device) as m_joint:
            record = run_joint(callback)
        record.peak_mb = m_joint.peak_mb
        stages.append(record)
    result = to_scene(inp, people, objects, model, stage="result", initial=False)
    _log_meshes(tracker, people, objects, with_faces=False)
    _log_outcome(tracker, inp, init, stages)
    return SceneOutcome(init=init, result=result, stages=stages, object_fits=objects)


def _body_kwargs(cfg) -> dict:
    body = cfg.body
    if body.model == "smplx":
        return {"model_path": body.model_path}
    return {}


def _callback(tracker):
    """Losses on the stage's own timeline; meshes under ``stages/<stage>/`` so each stage
    (humans, joint) keeps its own entity paths."""
    if tracker is None:
        return None

    def on_iteration(stage: str, iteration: int, terms: dict[str, float],
                     meshes: dict[str, np.ndarray] | None) -> None:
        tracker.log_losses(stage, iteration, terms)
        for instance_id, vertices in (meshes or {}).items():
            group = "humans" if instance_id.startswith("h") else "objects"
            tracker.log_mesh(f"stages/{stage}/{group}/{instance_id}", vertices, None)

    return on_iteration


GHOST_RGBA = (150, 150, 150, 90)  # the initialisation, see-through beside the result
GROUND_TRUTH_RGBA = (120, 200, 90, 255)


def _log_outcome(tracker, inp: SceneInput, init: Scene, stages: list[StageRecord]) -> None:
    """Ground-truth meshes, the initialisation ghost, and the choices made on the way: the
    occluder subset and exemplar each object was fitted to, stages served from the cache,
    the occluder-order push and the depth-search factors."""
    if tracker is None:
        return
    for inst in (inp.gt.instances if inp.gt is not None else []):
        group = "humans" if inst.kind == "human" else "objects"
        tracker.log_static_mesh(f"ground_truth/{group}/{inst.id}", inst.vertices, inst.faces,
                                GROUND_TRUTH_RGBA)
    for inst in init.instances:
        group = "humans" if inst.kind == "human" else "objects"
        tracker.log_static_mesh(f"init/{group}/{inst.id}", inst.vertices, inst.faces,
                                GHOST_RGBA)
        if inst.kind != "human":
            subset = inst.meta.get("subset") or []
            people = inst.meta.get("occluders") or []
            occluders = (f"occluder subset {sorted(subset)} inpainted away" if subset
                         else "no occluder removed (the detected mask as is)")
            if people:
                occluders += f" (seen through {', '.join(people)}: behind them)"
            tracker.log_text(f"objects/{inst.id}", f"{inst.id} ({inst.category}): fitted with "
                             f"{occluders}; exemplar {inst.meta.get('exemplar')}, fit loss "
                             f"{float(inst.meta.get('fit_loss', float('nan'))):.4g}", static=True)
    for record in stages:
        meta = record.meta or {}
        if meta.get("cached"):
            tracker.log_text(f"stages/{record.name}/cache", f"stage {record.name} served from "
                             f"the stage cache (computed in {meta.get('computed_seconds', 0):.3g}"
                             " s when it ran); its meshes are replayed", static=True)
        if meta.get("occluder_push"):
            pushed = ", ".join(f"{k} x{float(v):.3g}" for k, v in meta["occluder_push"].items())
            tracker.log_text(f"stages/{record.name}/occluder_push",
                             f"occluder order before stage {record.name}: objects slid back "
                             f"behind the people they were seen through, depth factors "
                             f"{pushed}", static=True)
        if meta.get("depth_search"):
            chosen = ", ".join(f"{k} x{float(v):.3g}" for k, v in meta["depth_search"].items())
            tracker.log_text(f"stages/{record.name}/depth_search",
                             f"depth search before stage {record.name}: chosen depth factors "
                             f"{chosen}", static=True)
        if "ground_plane" in meta:
            log_ground_plane(tracker, record.name, meta["ground_plane"])
        if "contacts" in meta:
            log_contacts(tracker, record.name, meta["contacts"])


def _log_detections(tracker, detections) -> None:
    if tracker is None or not detections:
        return
    tracker.log_masks("camera/masks", [d.mask for d in detections],
                      [f"{d.category} {d.score:.2f}" for d in detections])


def _log_meshes(tracker, people: list[Person], objects: list[ObjectFit],
                with_faces: bool) -> None:
    if tracker is None:
        return
    with torch.no_grad():
        for p in people:
            tracker.log_mesh(f"humans/{p.id}", p.world("full").cpu().numpy(),
                             p.faces.cpu().numpy() if with_faces else None)
        for o in objects:
            tracker.log_mesh(f"objects/{o.id}", o.world().cpu().numpy(),
                             o.faces.cpu().numpy() if with_faces else None)

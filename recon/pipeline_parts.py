"""The steps ``recon.pipeline`` wires: detection, placing people from the regressor output,
fitting objects (PHOSA's pose search on each candidate target), SDF grids, and scenes in the
exchange format; the stage settings come from ``recon.stage_settings``."""

from __future__ import annotations

import logging

import numpy as np
import torch

from recon.cache import DiskCache, content_key
from recon.errors import ReconError
from recon.losses import SDFGrid, sdf_grid
from recon.optimize.common import StageRecord
from recon.optimize.objects import (
    Candidate,
    FitResult,
    ObjectStageSettings,
    choose_fit,
    fit_candidates,
    object_fit,
)
from recon.optimize.state import ObjectFit, Person
from recon.scene import Instance, Scene, mask_bbox
from recon.stage_settings import StageSettings, stage_settings

__all__ = ["StageSettings", "build_people", "detect", "fit_objects", "grids_for_objects",
           "grids_for_people", "match_people", "stage_settings", "to_scene"]

log = logging.getLogger(__name__)
_NOTES_SAID: set[str] = set()  # notes logged at INFO once already
SDF_RESOLUTION = 32
def inpainter_params(occ) -> dict:
    """The occlusion group's settings the chosen inpainter takes (the radius: OpenCV's)."""
    return {"radius": occ["radius"]} if occ["inpainter"] in ("telea", "ns") else {}


def detect(inp, cfg) -> list:
    """The scene's detections: the colour-key segmenter or a COCO results file (those
    scoring below the threshold and of other classes skipped, and counted in the log)."""
    from recon.inputs.prepare_record import scene_min_score
    from recon.perception import ColourKeySegmenter, load_coco_detections

    if cfg.data.detector == "coco":
        path = inp.folder / cfg.data.detections
        if not path.is_file():
            raise ReconError(f"{path}: file not found; data.detector=coco reads each scene's "
                             f"{cfg.data.detections} (recon-prepare writes it)")
        return load_coco_detections(path, inp.image.shape[:2],
                                    score_threshold=scene_min_score(
                                        inp.folder, cfg.data.get("min_score")))
    return ColourKeySegmenter().detect(inp.image)


def _box_iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def match_people(humans, detections) -> dict[str, int]:
    """Regressor outputs to person detections, greedily by box IoU (IoU > 0.1: heavily
    occluded people keep only part of their box)."""
    people = [k for k, d in enumerate(detections) if d.category == "person"]
    pairs = sorted(((_box_iou(h.bbox, detections[k].bbox), h.id, k)
                    for h in humans for k in people), reverse=True)
    out, used = {}, set()
    for iou, hid, k in pairs:
        if iou > 0.1 and hid not in out and k not in used:
            out[hid] = k
            used.add(k)
    return out


def build_people(inp, detections, model, device) -> list[Person]:
    """Pose each regressor output and place it at depth f / sigma; the people must be for
    the run's body model (anny bones and phenotypes, or SMPL / SMPL-X joints and betas)."""
    import roma

    from recon.bodies import BodyParams

    body_model = getattr(inp, "body_model", "anny")
    if inp.humans and body_model != model.name:
        raise ReconError(f"{inp.folder / 'init' / 'humans.json'}: field 'body_model' is "
                         f"'{body_model}' but the run uses body={model.name}; run with "
                         f"body={body_model}" + (" body.model_path=FILE"
                                                 if body_model == "smplx" else ""))
    matches = match_people(inp.humans, detections)
    defaults = model.rest_params(1).phenotype[0].tolist()  # anny 0.5, smplx betas 0
    people = []
    for h in inp.humans:
        names = model.phenotype_names
        phen = torch.tensor([[h.phenotype.get(n, d) for n, d in zip(names, defaults,
                                                                     strict=True)]],
                            dtype=torch.float32, device=device)
        pose = model.pose_from_dict({k: torch.tensor(v, dtype=torch.float32)
                                     for k, v in h.pose.items()})
        with torch.no_grad():
            body = model.articulate(BodyParams(pose=pose.to(device), phenotype=phen))
        R0 = roma.rotvec_to_rotmat(torch.tensor(h.rotation, dtype=torch.float32, device=device))
        t0 = torch.tensor(h.camera.translation(inp.camera.f), dtype=torch.float32, device=device)
        k = matches.get(h.id)
        if k is None:
            log.warning("%s: person %s has no matching detection; no mask for it", inp.name, h.id)
        people.append(Person(
            id=h.id, body_full=body.vertices[0], body_proxy=body.proxy_vertices[0],
            faces=model.faces, proxy_faces=model.proxy_faces, R0=R0, t0=t0,
            mask=None if k is None else detections[k].mask,
            part_ids=dict(model.proxy_part_vertices), detection=k))
    return people


def _grid(vertices: torch.Tensor, faces: torch.Tensor, cache: DiskCache | None) -> SDFGrid:
    def compute() -> dict[str, np.ndarray]:
        g = sdf_grid(vertices, faces, resolution=SDF_RESOLUTION)
        return {"phi": g.phi.cpu().numpy(), "lower": g.lower.cpu().numpy(),
                "upper": g.upper.cpu().numpy()}

    v = vertices.detach()
    if cache is None:
        data = compute()
    else:
        from recon.stage_cache import stage_code_version

        key = content_key(stage_code_version("sdf"), v.cpu().numpy(), faces.cpu().numpy(),
                          SDF_RESOLUTION)
        data = cache.get_or_compute("sdf", key, compute)
    as_t = {k: torch.as_tensor(a, dtype=v.dtype, device=v.device) for k, a in data.items()}
    return SDFGrid(as_t["phi"], as_t["lower"], as_t["upper"])


def grids_for_people(people: list[Person], cache) -> list[SDFGrid]:
    return [_grid(p.body_proxy, p.proxy_faces, cache) for p in people]


def grids_for_objects(objects: list[ObjectFit], cache) -> list[SDFGrid]:
    return [_grid(o.vertices, o.faces, cache) for o in objects]


def first_time(note: str) -> bool:
    """True the first time this process sees ``note``: a note that is the same for every
    object of every scene (e.g. the re-detector's) is logged at INFO once, then at DEBUG."""
    if note in _NOTES_SAID:
        return False
    _NOTES_SAID.add(note)
    return True


def _candidates(inp, detections, k, settings: StageSettings, cache, tracker) -> list[Candidate]:
    from recon.perception import make_inpainter, no_occlusion_indicator, refine_object_masks

    det = detections[k]
    others = np.zeros_like(det.mask)
    for j, d in enumerate(detections):
        if j != k:
            others |= d.mask
    if not settings.inpainting:
        eta = no_occlusion_indicator(det.mask, others) if settings.objects.use_eta else None
        return [Candidate((), det.mask, eta)]
    occ = settings.occlusion
    from recon.perception.redetect import redetector_for
    from recon.perception.refine import square_crop_box

    crop = square_crop_box(det.bbox, det.mask.shape, 0.3)
    redetect = redetector_for(settings.detector, det, crop)
    if redetect.note is not None:
        first = first_time(redetect.note)
        log.log(logging.INFO if first else logging.DEBUG, "%s: object %d: %s%s", inp.name, k,
                redetect.note, " (said once; every object alike)" if first else "")
        if tracker is not None:
            tracker.log_text(f"objects/obj{k}/redetection", redetect.note,
                             static=True)
    refinement = refine_object_masks(
        inp.image, detections, k, redetect.detector,
        make_inpainter(occ["inpainter"], **inpainter_params(occ)),
        iou_threshold=float(occ["iou_threshold"]), max_occluders=int(occ["max_occluders"]),
        dilate=int(occ["dilate"]), cache=cache, crop_expansion=0.3,
        reach=settings.objects.occluder_reach)
    out = []
    for n, sub in enumerate(refinement.subsets):
        if tracker is not None and n > 0:
            tracker.log_image(f"objects/obj{k}/subset_{n}/inpainted", sub.inpainted)
            if sub.refined_mask is not None:
                tracker.log_masks(f"objects/obj{k}/subset_{n}/mask", [sub.refined_mask],
                                  [det.category])
        if sub.ok:
            eta = sub.eta if settings.objects.use_eta else None
            out.append(Candidate(sub.subset, sub.refined_mask, eta, index=n))
        else:
            log.info("%s: object %d subset %s skipped: %s", inp.name, k, sub.subset,
                     sub.skip_reason)
            if tracker is not None:
                tracker.log_text(f"objects/obj{k}/subset_{n}/fit",
                                 f"subset {list(sub.subset)} skipped: {sub.skip_reason}",
                                 static=True)
    return out


def _cached_fits(det, exemplars, candidates: list[Candidate], camera, scale_mean: float,
                 settings: ObjectStageSettings, record: StageRecord,
                 cache: DiskCache | None, device) -> tuple[list[FitResult], int]:
    """Stage 2 for one object: every candidate's fit and the index of the one chosen by the
    subset rule; shared through the disk cache by every job whose inputs and object-stage
    settings are the same (e.g. ablations of the later stages)."""
    def compute() -> dict[str, np.ndarray]:
        fits = fit_candidates(det.category, exemplars, candidates, det.mask, camera,
                              scale_mean, settings, record, device)
        chosen = choose_fit(fits, settings.subset_rule)
        return {"candidate": np.array([candidates.index(f.candidate) for f in fits]),
                "exemplar": np.array([f.exemplar for f in fits]),
                "rotation": np.stack([f.rotation.cpu().numpy() for f in fits]),
                "uvl": np.stack([f.uvl.cpu().numpy() for f in fits]),
                "log_s": np.array([f.log_s for f in fits]),
                "loss": np.array([f.loss for f in fits]),
                "iou": np.array([f.iou for f in fits]),
                "chosen": np.array(next(i for i, f in enumerate(fits) if f is chosen))}

    if cache is None:
        data = compute()
    else:
        from recon.stage_cache import canonical, parts_key, stage_code_version

        parts = [stage_code_version("object_fits"), det.mask, camera.K,
                 [camera.width, camera.height], canonical(settings), scale_mean]
        for e in exemplars:  # arrays as top-level parts: their bytes are hashed
            parts += [e.name, e.vertices, e.faces, *parts_key(e.parts), canonical(e.contacts)]
        for c in candidates:
            parts += [list(c.subset), c.target, c.eta if c.eta is not None else "none"]
        hits = cache.hits
        data = cache.get_or_compute("object_fits", content_key(*parts), compute)
        if cache.hits > hits:
            record.meta["cached_fits"] = record.meta.get("cached_fits", 0) + 1
    fits = [FitResult(str(data["exemplar"][i]), candidates[int(data["candidate"][i])],
                      torch.as_tensor(data["rotation"][i], device=device),
                      torch.as_tensor(data["uvl"][i], device=device), float(data["log_s"][i]),
                      float(data["loss"][i]), float(data["iou"][i]))
            for i in range(len(data["loss"]))]
    return fits, int(data["chosen"])


def _log_fits(tracker, k: int, category: str, fits: list[FitResult], chosen: int, library,
              camera, scale_mean: float, scale_std: float, rule: str, device) -> None:
    """Every candidate's fitted pose (a mesh under ``subsets/obj<k>/subset_<n>``), its score
    and whether it won, as recording annotations."""
    for i, f in enumerate(fits):
        n = f.candidate.index
        won = i == chosen
        fit = object_fit(f"obj{k}", category, library.get(f.exemplar), f, f.candidate.target,
                         camera, scale_mean, scale_std, device)
        with torch.no_grad():
            tracker.log_static_mesh(f"subsets/obj{k}/subset_{n}", fit.world().cpu().numpy(),
                                    fit.faces.cpu().numpy(),
                                    CHOSEN_RGBA if won else CANDIDATE_RGBA)
        tracker.log_text(f"objects/obj{k}/subset_{n}/fit",
                         f"subset {list(f.candidate.subset)}: exemplar {f.exemplar}, "
                         f"L_occ-sil {f.loss:.4g}, soft IoU {f.iou:.3f}"
                         + (f" - chosen (rule '{rule}')" if won else ""), static=True)
    winner = fits[chosen]
    tracker.log_text(f"objects/obj{k}/chosen_subset",
                     f"obj{k}: subset_{winner.candidate.index} {list(winner.candidate.subset)} "
                     f"won by rule '{rule}' among {len(fits)} fitted candidates", static=True)


CHOSEN_RGBA = (230, 160, 40, 200)
CANDIDATE_RGBA = (120, 120, 200, 70)


def fit_objects(inp, detections, library, settings: StageSettings, cache, device, tracker,
                people: list[Person]) -> tuple[list[ObjectFit], StageRecord]:
    """Stage 2 for every object detection whose category has exemplars; each fit names the
    people (of ``people``) its chosen occluder subset removed (``ObjectFit.occluders``)."""
    person_of = {p.detection: p.id for p in people if p.detection is not None}
    record = StageRecord("objects")
    fits = []
    for k, det in enumerate(detections):
        if det.category == "person":
            continue
        if det.category not in library.categories:
            log.warning("%s: no exemplars for category '%s'; object skipped", inp.name,
                        det.category)
            continue
        prior = library.scale_prior(det.category)
        candidates = _candidates(inp, detections, k, settings, cache, tracker)
        if not candidates:
            raise ReconError(f"{inp.name}: object {k} ({det.category}) has no usable "
                             "target mask")
        exemplars = library.exemplars(det.category)[: settings.objects.exemplars]
        tried, chosen = _cached_fits(det, exemplars, candidates, inp.camera,
                                     float(prior.mean), settings.objects, record, cache,
                                     device)
        result = tried[chosen]
        if tracker is not None:
            _log_fits(tracker, k, det.category, tried, chosen, library, inp.camera,
                      float(prior.mean), float(prior.std), settings.objects.subset_rule,
                      device)
        fit = object_fit(f"obj{k}", det.category, library.get(result.exemplar), result,
                         det.mask, inp.camera, float(prior.mean), float(prior.std), device)
        fit.occluders = tuple(person_of[j] for j in fit.subset if j in person_of)
        if settings.subset_energy is not None:
            fit.alternatives = tuple(
                _alternative(f"obj{k}", det, library, f, inp.camera, prior, person_of, device)
                for f in alternatives(tried, chosen, settings.subset_energy[0],
                                      settings.objects.subset_rule))
        fits.append(fit)
        if tracker is not None:
            with torch.no_grad():
                tracker.log_mesh(f"objects/{fit.id}", fit.world().cpu().numpy(),
                                 fit.faces.cpu().numpy())
    return fits, record


def alternatives(tried: list[FitResult], chosen: int, keep: int, rule: str
                 ) -> list[FitResult]:
    """Ours' subset_energy: the fits after the chosen one among the ``keep`` best of
    ``tried`` by ``rule``, and the plain candidate's (no occluder removed) if not among them."""
    from functools import cmp_to_key

    from recon.optimize.subset_rule import better

    order = sorted(range(len(tried)), key=cmp_to_key(
        lambda a, b: -1 if better(tried[a], tried[b], rule) else
        (1 if better(tried[b], tried[a], rule) else a - b)))
    order.remove(chosen)
    out = order[: max(keep - 1, 0)]
    plain = next((i for i, f in enumerate(tried) if not f.candidate.subset), None)
    if plain is not None and plain != chosen and plain not in out:
        out.append(plain)
    return [tried[i] for i in out]


def _alternative(object_id: str, det, library, result: FitResult, camera, prior, person_of,
                 device) -> ObjectFit:
    fit = object_fit(object_id, det.category, library.get(result.exemplar), result, det.mask,
                     camera, float(prior.mean), float(prior.std), device)
    fit.occluders = tuple(person_of[j] for j in fit.subset if j in person_of)
    return fit


def choose_subsets(people: list[Person], objects: list[ObjectFit], person_grids, camera,
                   settings: StageSettings, cache: DiskCache | None, device,
                   run_joint=None) -> StageRecord:
    """Ours' subset_energy, in place on ``objects``: each object takes the fit of lowest joint
    energy among its own and its alternatives (``recon.optimize.subset_energy``), scored as
    the scene is or, with ``run_joint`` (the joint stage, in place), after it; the record's
    ``meta`` names each object's energies and choice."""
    from recon.optimize.collision_ramp import collision_factor
    from recon.optimize.common import Timer
    from recon.optimize.subset_energy import choose_by_energy, scene_energy

    joint = settings.joint
    # scored after the joint stage: its collision terms at their last weight
    factor = 1.0 if run_joint is None else collision_factor(
        joint.collision_ramp, joint.iterations - 1, joint.iterations)
    record = StageRecord("subset_energy")
    with Timer() as timer:
        record.meta["choices"] = choose_by_energy(
            people, objects,
            lambda: scene_energy(people, objects, lambda o: _grid(o.vertices, o.faces, cache),
                                 person_grids, camera, joint.loss, device, factor),
            run_joint)
    record.seconds = timer.seconds
    return record


def to_scene(inp, people: list[Person], objects: list[ObjectFit], model, stage: str,
             initial: bool) -> Scene:
    """The current state as a recon-scene/1 scene (visible masks from the detections)."""
    instances = []
    with torch.no_grad():
        for p in people:
            verts = p.world("full").cpu().numpy().astype(np.float32)
            R, T, s = p.similarity()
            instances.append(Instance(
                p.id, "human", "person", verts, p.faces.cpu().numpy(), mask=p.mask,
                bbox=mask_bbox(p.mask) if p.mask is not None else None,
                meta={"rotation": R.cpu().tolist(), "translation": T.cpu().tolist(),
                      "scale": float(s)}))
        for o in objects:
            instances.append(Instance(
                o.id, "object", o.category, o.world().cpu().numpy().astype(np.float32),
                o.faces.cpu().numpy(), mask=o.visible_mask, bbox=mask_bbox(o.visible_mask),
                meta={"rotation": o.pose.rotation().cpu().tolist(),
                      "translation": o.pose.translation().cpu().tolist(),
                      "scale": float(o.pose.log_s.exp()), "exemplar": o.exemplar,
                      "subset": list(o.subset), "occluders": list(o.occluders),
                      "fit_loss": o.loss}))
    return Scene(inp.camera, instances, image=inp.image,
                 meta={"stage": stage, "scene": inp.name, "initial": initial})


def ground_first(people: list[Person], objects: list[ObjectFit], camera, settings: StageSettings,
                 cache: DiskCache | None = None) -> StageRecord:
    """Ours' ground_first, in place on ``people``: the plane fitted to the regressed soles of
    the people judged standing, each inlier slid along its viewing rays onto it by its share
    of the residual (``recon.extras.ground_support.place_on_ground``, people only). People the
    image shows resting on an object (the contact decisions ours' joint stage makes, when it
    makes them) are not candidates. A placed person's ``scale_ref`` becomes its new scale, so
    the person-scale prior of the later stages holds it on the plane rather than pulling it
    back to the regressor's depth. The record's meta holds the plane, the decisions and the
    moves (``ground_plane``) for the recording. Shared through ``cache`` like the optimisation
    stages (``recon.stage_cache.run_stage``): the jobs of a sweep fit one plane per scene."""
    from recon.extras.contact_evidence import decide_contacts, supported_people
    from recon.extras.ground_support import place_on_ground
    from recon.optimize.common import Timer
    from recon.optimize.joint import ground_meta
    from recon.stage_cache import run_stage

    decision = settings.joint.contact_decision if settings.joint is not None else None

    def run(_callback) -> StageRecord:
        record = StageRecord("ground")
        with Timer() as timer:
            supported: set[int] = set()
            if decision is not None and people and objects:
                K = torch.as_tensor(camera.K, dtype=torch.float32, device=people[0].t0.device)
                supported = supported_people(decide_contacts(people, objects, K, *decision))
            placed_objects = objects if settings.ground_first.objects else []
            rec = place_on_ground(people, placed_objects, camera, settings.ground_first,
                                  supported)
        record.meta["ground_plane"] = ground_meta(rec)
        record.seconds = timer.seconds
        return record

    record = run_stage("ground", run, people, objects, camera,
                       (settings.ground_first, decision), cache, None)
    moved = record.meta["ground_plane"]["moved"]
    for p in people:  # the plane is evidence: the scale prior now holds people there
        if p.id in moved:
            p.scale_ref = float(torch.exp(p.log_s))
    return record

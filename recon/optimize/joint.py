"""Stage 3: joint optimisation of all people (translation, scale) and objects (R, t, s).

    L_joint = L_HOI + L_HHI
    L_HOI = w ho_collision + w ho_depth + w ho_interaction (+ fine, part to part)
            + w occ_sil (eq. 12 without the edge term) + w scale_prior
    L_HHI = w h_collision + w h_depth + w h_interaction

plus the people's reprojection anchor (see the human stage). The objects' silhouettes are
rendered in their own crops against the target each object was fitted to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from recon.losses import PlacedGrid, occlusion_aware_silhouette, scale_prior
from recon.optimize.common import (
    IterationCallback,
    StageRecord,
    Timer,
    loss_camera,
    observed_map,
    record_iteration,
    resample_mask,
    square_crop,
    weighted_total,
)
from recon.optimize.state import ObjectFit, Person
from recon.optimize.terms import (
    HAND_PARTS,
    SceneView,
    body_object_part_pairs,
    collision_terms,
    depth_terms,
    interaction_terms,
    keep_ids,
    reprojection_term,
    stack_centroids,
)
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox

DEFAULT_JOINT_WEIGHTS = {  # as conf/method/ours.yaml
    "h_collision": 10.0, "h_depth": 300.0, "h_interaction": 0.01,
    "ho_collision": 10.0, "ho_depth": 300.0, "ho_interaction": 0.05, "ho_interaction_fine": 0.2,
    "occ_sil": 10.0, "scale_prior": 0.1, "reprojection": 50.0,
}


@dataclass(frozen=True)
class JointStageSettings:
    iterations: int = 150
    lr_human: float = 0.01
    lr_pixels: float = 0.5
    lr_depth: float = 0.01
    lr_rotation: float = 0.01
    optimise_humans: tuple[str, ...] = ("translation", "scale")
    weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_JOINT_WEIGHTS))
    resolution: int = 160
    silhouette_resolution: int = 96
    use_eta: bool = True
    crop_expansion: float = 0.3
    grip_exclusion: bool = False
    log_every: int = 10


class _SilTargets:
    def __init__(self, objects: list[ObjectFit], camera: Camera, settings: JointStageSettings,
                 device):
        self.crops, self.targets, self.etas = [], [], []
        for obj in objects:
            boxes = [b for b in (mask_bbox(obj.target), mask_bbox(obj.visible_mask)) if b]
            crop = square_crop(boxes, settings.crop_expansion, camera,
                               settings.silhouette_resolution)
            self.crops.append(crop)
            self.targets.append(torch.as_tensor(resample_mask(obj.target, crop, camera),
                                                dtype=torch.float32, device=device))
            eta = resample_mask(obj.eta, crop, camera) if settings.use_eta else None
            self.etas.append(None if eta is None else
                             torch.as_tensor(eta, dtype=torch.float32, device=device))

    def loss(self, objects: list[ObjectFit], worlds: list[torch.Tensor]) -> torch.Tensor:
        total = None
        for k, obj in enumerate(objects):
            out = render_meshes([worlds[k]], obj.faces, self.crops[k], settings=RenderSettings(),
                                with_depth=False)
            eta = None if self.etas[k] is None else self.etas[k][None]
            term = occlusion_aware_silhouette(out.silhouette, self.targets[k][None], eta).mask
            total = term if total is None else total + term
        return total


def _parameters(people, objects, settings):
    names = {"rotation": "omega", "translation": "dt", "scale": "log_s"}
    human = []
    for p in people:
        for key in settings.optimise_humans:
            t = getattr(p, names[key])
            t.requires_grad_(True)
            human.append(t)
    rot, pix, dep, obj_scale = [], [], [], []
    for o in objects:
        o.pose.omega.requires_grad_(True)
        rot.append(o.pose.omega)
        uv, depth = o.pose.uvl[:2].clone(), o.pose.uvl[2:].clone()
        uv.requires_grad_(True)
        depth.requires_grad_(True)
        pix.append(uv)
        dep.append(depth)
        o.pose.log_s.requires_grad_(True)
        obj_scale.append(o.pose.log_s)
    groups = [{"params": human, "lr": settings.lr_human},
              {"params": rot, "lr": settings.lr_rotation},
              {"params": pix, "lr": settings.lr_pixels},
              {"params": dep + obj_scale, "lr": settings.lr_depth}]
    return [g for g in groups if g["params"]], pix, dep


def _ho_keep(people: list[Person], objects: list[ObjectFit]) -> list[torch.Tensor | None]:
    """Per instance, the vertex ids the human-object collision samples against held objects:
    people without their hands; held objects without their gripped parts; None for objects
    nobody holds (see ``SceneView.ho_vertices``)."""
    out: list[torch.Tensor | None] = []
    for p in people:
        drop = [p.part_ids[n] for n in HAND_PARTS if n in p.part_ids]
        out.append(keep_ids(len(p.body_proxy), drop, p.body_proxy.device))
    for o in objects:
        held = [o.part_ids[part] for part, body in o.contacts.items()
                if part in o.part_ids and set(body) & set(HAND_PARTS)]
        out.append(keep_ids(len(o.vertices), held, o.vertices.device) if held else None)
    return out


def _view(people, objects, person_grids, object_grids, ho_keep=None) -> tuple[SceneView, list]:
    kinds = ["human"] * len(people) + ["object"] * len(objects)
    cats = ["person"] * len(people) + [o.category for o in objects]
    coll, grids, rend, faces = [], [], [], []
    for p, g in zip(people, person_grids, strict=True):
        R, T, s = p.similarity()
        coll.append(p.world("proxy"))
        grids.append(PlacedGrid(g, R, T, s))
        rend.append(p.world("full"))
        faces.append(p.faces)
    obj_worlds = []
    for o, g in zip(objects, object_grids, strict=True):
        w = o.world()
        obj_worlds.append(w)
        coll.append(w)
        grids.append(PlacedGrid(g, o.pose.rotation(), o.pose.translation(),
                                torch.exp(o.pose.log_s)))
        rend.append(w)
        faces.append(o.faces)
    ho = None if ho_keep is None else [
        None if k is None else v[k] for v, k in zip(coll, ho_keep, strict=True)]
    return SceneView(kinds, cats, coll, grids, rend, faces, ho), obj_worlds


def _meshes(people: list[Person], objects: list[ObjectFit]) -> dict:
    out = {p.id: p.world("full").detach().cpu().numpy() for p in people}
    out.update({o.id: o.world().detach().cpu().numpy() for o in objects})
    return out


def optimise_joint(people: list[Person], objects: list[ObjectFit], person_grids, object_grids,
                   camera: Camera, settings: JointStageSettings,
                   callback: IterationCallback | None = None) -> StageRecord:
    """Run stage 3 in place on ``people`` and ``objects``; returns the loss history."""
    record = StageRecord("joint")
    if settings.iterations == 0 or not (people or objects):
        return record
    w = settings.weights
    device = (people[0].t0 if people else objects[0].vertices).device
    cam = loss_camera(camera, settings.resolution)
    masks = [p.mask for p in people] + [o.visible_mask for o in objects]
    observed = observed_map(masks, cam, device)
    sil = _SilTargets(objects, camera, settings, device) if objects else None
    n_h = len(people)
    part_pairs = body_object_part_pairs(
        ["human"] * n_h + ["object"] * len(objects),
        {h: p.part_ids for h, p in enumerate(people)},
        {n_h + k: o.part_ids for k, o in enumerate(objects)},
        {n_h + k: o.contacts for k, o in enumerate(objects)})
    with torch.no_grad():
        reference = stack_centroids([p.world("proxy") for p in people]) if people else None
    ho_keep = _ho_keep(people, objects) if settings.grip_exclusion else None
    groups, pix, dep = _parameters(people, objects, settings)
    optimiser = torch.optim.Adam(groups)
    params = [t for g in groups for t in g["params"]]
    with Timer() as timer:
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            for o, uv, d in zip(objects, pix, dep, strict=True):
                o.pose.uvl = torch.cat([uv, d])
            view, obj_worlds = _view(people, objects, person_grids, object_grids, ho_keep)
            terms = {}
            terms.update(collision_terms(view, w.get("h_collision", 0) > 0,
                                         w.get("ho_collision", 0) > 0))
            terms.update(depth_terms(view, observed, cam, w.get("h_depth", 0) > 0,
                                     w.get("ho_depth", 0) > 0))
            terms.update(interaction_terms(view, part_pairs, w.get("h_interaction", 0) > 0,
                                           w.get("ho_interaction", 0) > 0,
                                           w.get("ho_interaction_fine", 0) > 0))
            if objects and w.get("occ_sil", 0) > 0:
                terms["occ_sil"] = sil.loss(objects, obj_worlds)
            scales = [p.log_s.exp() for p in people] + [o.pose.log_s.exp() for o in objects]
            means = [1.0] * n_h + [o.scale_mean for o in objects]
            stds = [0.1] * n_h + [o.scale_std for o in objects]
            terms["scale_prior"] = scale_prior(torch.stack(scales),
                                               torch.tensor(means, device=device),
                                               torch.tensor(stds, device=device))
            if people:
                terms["reprojection"] = reprojection_term(
                    stack_centroids(view.collision_vertices[:n_h]), reference, camera)
            total = weighted_total(terms, w, "joint")
            total.backward()
            optimiser.step()
            record_iteration("joint", it, settings.iterations, settings.log_every, terms, total,
                             params, record, callback, lambda: _meshes(people, objects))
    for o, uv, d in zip(objects, pix, dep, strict=True):
        o.pose.uvl = torch.cat([uv, d]).detach()
        o.pose.omega = o.pose.omega.detach()
        o.pose.log_s = o.pose.log_s.detach()
    for p in params:
        p.requires_grad_(False)
    record.seconds = timer.seconds
    return record

"""Stage 3: joint optimisation of all people (translation, scale) and objects (R, t, s).

    L_joint = L_HOI + L_HHI
    L_HOI = w ho_collision + w ho_depth + w ho_interaction (+ fine, part to part)
            + w occ_sil (eq. 12 without the edge term) + w scale_prior
    L_HHI = w h_collision + w h_depth + w h_interaction

The objects' silhouettes are rendered in their own crops against the target each object was
fitted to. The depth-order terms are PHOSA's pixel sums over pairs in the paper's method.

Ours adds six extras here (each a setting, see JointStageSettings, switched by the method's
``extras`` and ablated one by one): the people's reprojection anchor (see the human stage), a
depth prior sum_i ((log z_i - log z_i0) / sigma_i)^2 that lets the instances whose depth is
least certain move most (people: a regressor's depth; objects: their category's size
spread), and four choices that make the depth order reachable:
- before any gradient step, a *depth search* slides each instance along its viewing rays
  (which leaves its projection unchanged) when that at least halves the depth-order terms and
  lowers the joint loss: gradient steps cannot carry one instance through another, since the
  collision term walls it off;
- the depth-order terms are normalised per pair, over the pair's contested pixels, so a small
  overlap (a racket over a face) counts as much as it does in E-depth;
- the collision weights grow geometrically over the iterations (continuation), so order is
  settled first and separation enforced last;
- *occluder order*: an object whose chosen occluder subset removed a person was seen through
  that person, so it lies behind them where they overlap; before the depth search, such an
  object slides back along its viewing rays (its projection unchanged) until it does.
An object's size is parametrised relative to its depth (log s = log_rel + l), so a depth step
alone slides it along its ray, as the people's scale about the camera centre does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
from recon.optimize.phosa import PhosaJointSettings, optimise_phosa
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


@dataclass(frozen=True)
class JointStageSettings:
    """The stage as ``recon.pipeline_parts.stage_settings`` reads it from the config.

    weights: the terms of L_joint plus ``reprojection`` (0: not computed); the extras are off
    at depth_normalisation "phosa" (the paper: PHOSA's pixel sums; ours: "pair"),
    collision_ramp 1 and depth_search 0.
    """

    iterations: int
    lr_human: float
    lr_rotation: float
    optimise_humans: tuple[str, ...]
    weights: dict[str, float]
    resolution: int
    use_eta: bool
    crop_expansion: float
    grip_exclusion: bool
    depth_normalisation: str  # "phosa", "pair" or "image": see recon.optimize.terms.depth_terms
    # continuation: the collision weights grow geometrically from w (first iteration) to
    # w * collision_ramp (last), so instances may first pass each other to reach the observed
    # depth order, then are pushed apart
    collision_ramp: float
    # before the gradient steps, try this many depths per instance along its viewing rays
    # within exp(+-depth_search_range) of where it is (0 or 1: off); see _search_depths
    depth_search: int
    depth_search_range: float
    depth_search_people: bool  # people take part in the search (else objects only)
    # people's log-depth uncertainty in the depth prior (weights["depth_prior"]; objects use
    # their category's relative size spread)
    people_depth_sigma: float
    log_every: int
    # before the depth search, each object slides back along its viewing rays until it lies
    # behind the people its chosen occluder subset removed (see _push_behind_occluders):
    # off when False; margin (m) beyond their visible surface, at the pixels' quantile
    occluder_order: bool = False
    occluder_margin: float = 0.0
    occluder_quantile: float = 0.9
    lr_pixels: float = 0.5  # objects' image position (pixels per step)
    lr_depth: float = 0.01  # objects' log depth and log relative size
    silhouette_resolution: int = 96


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
        # Size relative to depth: with log_s = log_rel + l, moving l alone slides the object
        # along its viewing ray without changing its projection (as people's scale does).
        log_rel = (o.pose.log_s - depth[0]).detach().clone()
        log_rel.requires_grad_(True)
        obj_scale.append(log_rel)
    groups = [{"params": human, "lr": settings.lr_human},
              {"params": rot, "lr": settings.lr_rotation},
              {"params": pix, "lr": settings.lr_pixels},
              {"params": dep + obj_scale, "lr": settings.lr_depth}]
    return [g for g in groups if g["params"]], pix, dep, obj_scale


def _ramped(weights: dict[str, float], settings: JointStageSettings, it: int
            ) -> dict[str, float]:
    if settings.collision_ramp == 1.0 or settings.iterations < 2:
        return weights
    factor = settings.collision_ramp ** (it / (settings.iterations - 1))
    return {k: v * factor if k in ("h_collision", "ho_collision") else v
            for k, v in weights.items()}


def _search_depths(people: list[Person], objects: list[ObjectFit], joint_terms,
                   settings: JointStageSettings) -> dict[str, float]:
    """Slide each instance along its viewing rays — people by their scale about the camera
    centre, objects by translation and scale times k — which leaves its projection unchanged, to
    one of ``depth_search`` candidates k, log-spaced over ``exp(+-depth_search_range)``; people
    then objects, one at a time, the others where they are. Gradient steps cannot take one
    instance through another — the collision term walls it off — so an initialisation that put
    a person or an object on the wrong side would otherwise stay there.

    The search is for depth order only: an instance moves only to a k whose weighted
    depth-order terms are at most half those where it is, and among those to the one with the
    lowest joint loss (first iteration's weights); when nothing is out of order, no k qualifies
    or none lowers the joint loss, it stays. Returns the chosen factor per instance id."""
    r = settings.depth_search_range
    factors = torch.exp(torch.linspace(-r, r, settings.depth_search)).tolist()
    weights = _ramped(settings.weights, settings, 0)
    depth_weights = {k: v for k, v in weights.items() if k in ("h_depth", "ho_depth")}
    chosen: dict[str, float] = {}

    def evaluate() -> tuple[float, float]:
        terms = joint_terms()
        total = float(weighted_total(terms, weights, "joint"))
        order = sum(float(terms[k]) * w for k, w in depth_weights.items() if k in terms)
        return total, order

    def person_slider(p: Person):
        log_s = p.log_s.clone()

        def slide(k: float) -> None:
            p.log_s = log_s + math.log(k)
        return slide

    def object_slider(o: ObjectFit):
        uvl, log_s = o.pose.uvl.clone(), o.pose.log_s.clone()
        step = torch.tensor([0.0, 0.0, 1.0], dtype=uvl.dtype, device=uvl.device)

        def slide(k: float) -> None:
            o.pose.uvl = uvl + math.log(k) * step
            o.pose.log_s = log_s + math.log(k)
        return slide

    movers = ([(p.id, person_slider(p)) for p in people]
              + [(o.id, object_slider(o)) for o in objects])
    with torch.no_grad():
        for instance_id, slide in movers:
            total_1, order_1 = evaluate()
            best = (total_1, 1.0)
            for k in factors if order_1 > 0 else ():  # nothing out of order: stay
                slide(k)
                total, order = evaluate()
                if order <= 0.5 * order_1 and total < best[0]:
                    best = (total, k)
            slide(best[1])
            chosen[instance_id] = best[1]
    return chosen


MAX_OCCLUDER_PUSH = 2.0  # an object moves at most this factor farther to get behind its occluders


def _push_behind_occluders(people: list[Person], objects: list[ObjectFit], camera: Camera,
                           cam: Camera, margin: float, quantile: float) -> dict[str, float]:
    """Slide each object whose chosen occluder subset removed people (``ObjectFit.occluders``)
    back along its viewing rays — translation and scale times k, which leaves its projection
    unchanged and scales its depth at every pixel by k — until it lies behind them.

    The removed people were in front of the object where they overlap it: on the pixels where
    a removed person is detected (visible mask), rendered, and the object renders too, the
    object's nearest surface should be at least ``margin`` metres behind the person's. k is
    the ``quantile`` over those pixels of (z_person + margin) / z_object (a quantile, not the
    maximum, so a few pixels of a limb's silhouette edge do not decide), at most
    MAX_OCCLUDER_PUSH; an object already behind (k <= 1) stays. An object never moves
    forward here: nothing the subset says puts it in front of anyone. ``camera``: the image's;
    ``cam``: the one rendered at. Returns k per object moved."""
    by_id = {p.id: p for p in people}
    moved: dict[str, float] = {}
    with torch.no_grad():
        for o in objects:
            front = [by_id[i] for i in o.occluders if i in by_id and by_id[i].mask is not None]
            if not front:
                continue
            out = render_meshes([o.world()] + [p.world("full") for p in front],
                                [o.faces] + [p.faces for p in front], cam,
                                with_silhouette=False)
            ratios = []
            for n, p in enumerate(front, start=1):
                seen = torch.as_tensor(resample_mask(p.mask, cam, camera),
                                       device=out.depth.device)
                both = seen & out.coverage[0] & out.coverage[n]
                if both.any():
                    ratios.append((out.depth[n][both] + margin) / out.depth[0][both])
            if not ratios:
                continue
            k = float(torch.quantile(torch.cat(ratios), quantile))
            if k <= 1.0:
                continue
            k = min(k, MAX_OCCLUDER_PUSH)
            o.pose.uvl = o.pose.uvl + torch.tensor([0.0, 0.0, math.log(k)],
                                                   dtype=o.pose.uvl.dtype,
                                                   device=o.pose.uvl.device)
            o.pose.log_s = o.pose.log_s + math.log(k)
            moved[o.id] = k
    return moved


def _log_depths(people: list[Person], objects: list[ObjectFit]) -> torch.Tensor:
    """(N,) log depth of each person's proxy centroid and each object's translation."""
    z = [torch.log(p.world("proxy")[:, 2].mean()) for p in people]
    z += [o.pose.uvl[2] for o in objects]
    return torch.stack(z)


def _set_poses(objects: list[ObjectFit], pix: list[torch.Tensor], dep: list[torch.Tensor],
               rel: list[torch.Tensor]) -> None:
    for o, uv, d, r in zip(objects, pix, dep, rel, strict=True):
        o.pose.uvl = torch.cat([uv, d])
        o.pose.log_s = r + d[0]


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
                   camera: Camera, settings: JointStageSettings | PhosaJointSettings,
                   callback: IterationCallback | None = None) -> StageRecord:
    """Run stage 3 in place on ``people`` and ``objects``; returns the loss history. PHOSA's
    settings run PHOSA's joint stage instead (``recon.optimize.phosa``)."""
    if isinstance(settings, PhosaJointSettings):
        return optimise_phosa(people, objects, camera, settings, callback)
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
    means = torch.tensor([1.0] * n_h + [o.scale_mean for o in objects], device=device)
    stds = torch.tensor([0.1] * n_h + [o.scale_std for o in objects], device=device)
    # depth uncertainty per instance (log depth): people as the regressor placed them, objects
    # their category's relative size spread (a silhouette fixes size / depth, not either)
    sigma = torch.tensor([settings.people_depth_sigma] * n_h
                         + [o.scale_std / o.scale_mean for o in objects], device=device)
    if settings.occluder_order and people and objects:
        # before the depth prior's anchor is taken: the pushed depth is the evidence
        record.meta["occluder_push"] = _push_behind_occluders(
            people, objects, camera, cam, settings.occluder_margin, settings.occluder_quantile)
    with torch.no_grad():
        log_z0 = _log_depths(people, objects) if (people or objects) else None

    def joint_terms() -> dict[str, torch.Tensor]:
        view, obj_worlds = _view(people, objects, person_grids, object_grids, ho_keep)
        terms = {}
        terms.update(collision_terms(view, w.get("h_collision", 0) > 0,
                                     w.get("ho_collision", 0) > 0))
        terms.update(depth_terms(view, observed, cam, w.get("h_depth", 0) > 0,
                                 w.get("ho_depth", 0) > 0,
                                 reduction=settings.depth_normalisation))
        terms.update(interaction_terms(view, part_pairs, w.get("h_interaction", 0) > 0,
                                       w.get("ho_interaction", 0) > 0,
                                       w.get("ho_interaction_fine", 0) > 0))
        if objects and w.get("occ_sil", 0) > 0:
            terms["occ_sil"] = sil.loss(objects, obj_worlds)
        scales = [p.log_s.exp() for p in people] + [o.pose.log_s.exp() for o in objects]
        terms["scale_prior"] = scale_prior(torch.stack(scales), means, stds)
        if w.get("depth_prior", 0) > 0:
            terms["depth_prior"] = (((_log_depths(people, objects) - log_z0) / sigma) ** 2).sum()
        if people and w.get("reprojection", 0) > 0:
            terms["reprojection"] = reprojection_term(
                stack_centroids(view.collision_vertices[:n_h]), reference, camera)
        return terms

    with Timer() as timer:
        if settings.depth_search > 1 and people and objects:
            record.meta["depth_search"] = _search_depths(
                people if settings.depth_search_people else [], objects, joint_terms, settings)
        groups, pix, dep, rel = _parameters(people, objects, settings)
        optimiser = torch.optim.Adam(groups)
        params = [t for g in groups for t in g["params"]]
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            _set_poses(objects, pix, dep, rel)
            terms = joint_terms()
            total = weighted_total(terms, _ramped(w, settings, it), "joint")
            total.backward()
            optimiser.step()
            record_iteration("joint", it, settings.iterations, settings.log_every, terms, total,
                             params, record, callback, lambda: _meshes(people, objects))
    with torch.no_grad():
        _set_poses(objects, pix, dep, rel)
    for o in objects:
        o.pose.uvl = o.pose.uvl.detach()
        o.pose.omega = o.pose.omega.detach()
        o.pose.log_s = o.pose.log_s.detach()
    for p in params:
        p.requires_grad_(False)
    record.seconds = timer.seconds
    return record

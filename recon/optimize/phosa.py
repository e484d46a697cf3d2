"""PHOSA's joint stage as released: Adam on objects' translation, 6-D rotation and intrinsic
scale and on people's intrinsic scale (about the camera centre: people slide along their
viewing rays; pose and image position stay), every term times its class's weight:

    L = w_sil sil + w_depth depth + w_inter inter + w_inter_part inter_part
        + w_scale scale + w_scale_person scale_person

- sil: per object, ``keep_ratio_silhouette`` on a crop of its box; mean over objects;
- depth: ``pairwise_ordinal_depth`` over every instance, people included, counted at PHOSA's
  640 px image; each pair weighted by its class row (below);
- inter / inter_part: partners by ``coarse_partners`` / ``part_pair_interacts``, decided every
  iteration without gradient; the centroids' MSE, mean over pairs;
- scale: sum over objects of (s - category mean)^2; scale_person: sum over people (s - 1)^2.

Class rows (``PhosaJointSettings.weights``): an object's terms use its category's row (else
``default``); an object-object depth pair the mean of the two rows; person-only terms the row
of the image's object class when it has exactly one, else ``default``. The terms are recorded
already weighted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import roma
import torch
from torch import Tensor

from recon.categories import CATEGORIES
from recon.losses import (
    PHOSA_IMAGE_SIZE,
    centroid_mse,
    coarse_partners,
    keep_ratio_silhouette,
    pairwise_ordinal_depth,
    part_pair_interacts,
)
from recon.optimize.common import (
    IterationCallback,
    StageRecord,
    Timer,
    loss_camera,
    observed_map,
    record_iteration,
    resample_mask,
    square_crop,
)
from recon.optimize.phosa_objects import matrix_to_rot6d, rot6d_to_matrix
from recon.optimize.state import ObjectFit, Person
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox


@dataclass(frozen=True)
class PhosaJointSettings:
    iterations: int
    lr: float
    weights: dict[str, dict[str, float]]  # class (or "default") -> term -> weight
    z_threshold: dict[str, float]  # class -> interaction z gap (m)
    resolution: int  # long side of the depth render
    silhouette_resolution: int
    max_gap: float
    crop_expansion: float
    log_every: int

    def row(self, category: str) -> dict[str, float]:
        return self.weights.get(category, self.weights["default"])


def _crop_target(k: int, masks: list[np.ndarray | None], camera: Camera, settings
                 ) -> tuple[Camera, Tensor]:
    own = masks[k]
    crop = square_crop([mask_bbox(own)], settings.crop_expansion, camera,
                       settings.silhouette_resolution)
    m = resample_mask(own, crop, camera)
    others = np.zeros_like(own)
    for j, mask in enumerate(masks):
        if j != k and mask is not None:
            others |= mask
    o = resample_mask(others, crop, camera) & ~m
    return crop, torch.as_tensor(np.where(m, 1.0, np.where(o, -1.0, 0.0)), dtype=torch.float32)


def depth_pair_weights(kinds: list[str], rows: list[dict[str, float]]) -> Tensor:
    """(N, N) depth weight per ordered pair: a pair with one object takes the object's row,
    two objects the mean of their rows, two people the person row (``rows`` per instance)."""
    n = len(kinds)
    w = torch.zeros(n, n)
    for i in range(n):
        for j in range(n):
            objs = [rows[k]["depth"] for k in (i, j) if kinds[k] == "object"]
            w[i, j] = sum(objs) / len(objs) if objs else rows[i]["depth"]
    return w


def _interaction(people_proxy, parts, obj_worlds, objects, rows, settings, K):
    cats = [o.category for o in objects]
    z_thr = [settings.z_threshold.get(c, math.inf) for c in cats]
    coarse = coarse_partners(people_proxy, parts, obj_worlds,
                             [CATEGORIES[c].body_parts for c in cats],
                             [CATEGORIES[c].bbox_expansion for c in cats], z_thr, K)
    inter = [rows[o]["inter"] * centroid_mse(people_proxy[p], obj_worlds[o]) for p, o in coarse]
    fine = []
    for body in parts:
        for o, obj in enumerate(objects):
            for part, body_parts in obj.contacts.items():
                if part not in obj.part_ids:
                    continue
                a = obj_worlds[o][obj.part_ids[part]]
                for name in body_parts:
                    if name in body and len(body[name]) and part_pair_interacts(
                            a, body[name], CATEGORIES[obj.category].part_bbox_expansion,
                            z_thr[o], K):
                        fine.append(rows[o]["inter_part"] * centroid_mse(body[name], a))
    return inter, fine


def optimise_phosa(people: list[Person], objects: list[ObjectFit], camera: Camera,
                   settings: PhosaJointSettings, callback: IterationCallback | None = None
                   ) -> StageRecord:
    """Run PHOSA's joint stage in place on ``people`` and ``objects``; the loss history."""
    record = StageRecord("joint")
    if settings.iterations == 0 or not (people or objects):
        return record
    device = (people[0].t0 if people else objects[0].vertices).device
    classes = {o.category for o in objects}
    person_row = settings.row(classes.pop()) if len(classes) == 1 else settings.weights["default"]
    rows = [settings.row(o.category) for o in objects]
    kinds = ["human"] * len(people) + ["object"] * len(objects)
    pair_w = depth_pair_weights(kinds, [person_row] * len(people) + rows).to(device)
    K = torch.as_tensor(camera.K, dtype=torch.float32, device=device)
    cam = loss_camera(camera, settings.resolution)
    area = (PHOSA_IMAGE_SIZE / max(cam.width, cam.height)) ** 2
    all_masks = [p.mask for p in people] + [o.visible_mask for o in objects]
    observed = observed_map(all_masks, cam, device)
    masks = observed[None] == torch.arange(len(kinds), device=device)[:, None, None]
    crops = [_crop_target(len(people) + k, all_masks, camera, settings) for k in
             range(len(objects))]
    with torch.no_grad():
        base_full = [p.world("full") for p in people]
        base_proxy = [p.world("proxy") for p in people]
        R0 = torch.stack([o.pose.rotation() for o in objects]) if objects else None
    s_p = torch.ones(len(people), device=device, requires_grad=True)
    params = [s_p]
    if objects:
        r6 = matrix_to_rot6d(R0).clone().requires_grad_(True)
        t = torch.stack([o.pose.translation() for o in objects]).detach().clone()
        t.requires_grad_(True)
        s_o = torch.stack([o.pose.log_s.exp() for o in objects]).detach().clone()
        s_o.requires_grad_(True)
        means = torch.tensor([o.scale_mean for o in objects], device=device)
        params += [r6, t, s_o]
    optimiser = torch.optim.Adam(params, lr=settings.lr)
    want_depth = len(kinds) > 1 and bool((pair_w > 0).any())

    def worlds():
        full = [s_p[k] * v for k, v in enumerate(base_full)]
        proxy = [s_p[k] * v for k, v in enumerate(base_proxy)]
        objs = []
        if objects:
            R = rot6d_to_matrix(r6)
            objs = [s_o[k] * o.vertices @ R[k].T + t[k] for k, o in enumerate(objects)]
        return full, proxy, objs

    def terms_now() -> dict[str, Tensor]:
        full, proxy, objs = worlds()
        zero = s_p.sum() * 0.0
        terms = {}
        if objects:
            sil = [rows[k]["sil"] * keep_ratio_silhouette(
                render_meshes([w], o.faces, crops[k][0], settings=RenderSettings(),
                              with_depth=False).silhouette, crops[k][1][None].to(device))[0]
                for k, (w, o) in enumerate(zip(objs, objects, strict=True))]
            terms["sil"] = torch.stack(sil).mean()
            terms["scale"] = (torch.tensor([r["scale"] for r in rows], device=device)
                              * (s_o - means) ** 2).sum()
        if people:
            terms["scale_person"] = person_row["scale_person"] * ((s_p - 1.0) ** 2).sum()
        if want_depth:
            out = render_meshes(full + objs, [p.faces for p in people] + [o.faces for o in
                                objects], cam, settings=RenderSettings(), with_depth=True)
            terms["depth"] = pairwise_ordinal_depth(out.depth, out.coverage, masks, None,
                                                    pair_w, settings.max_gap, area)
        if people and objects:
            parts = [{n: proxy[k][ids] for n, ids in p.part_ids.items()}
                     for k, p in enumerate(people)]
            inter, fine = _interaction(proxy, parts, objs, objects, rows, settings, K)
            terms["inter"] = torch.stack(inter).mean() if inter else zero
            terms["inter_part"] = torch.stack(fine).mean() if fine else zero
        return terms

    with Timer() as timer:
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            terms = terms_now()
            total = torch.stack(list(terms.values())).sum()
            total.backward()
            optimiser.step()
            record_iteration("joint", it, settings.iterations, settings.log_every, terms, total,
                             params, record, callback,
                             lambda: {i: w.detach().cpu().numpy() for i, w in zip(
                                 [p.id for p in people] + [o.id for o in objects],
                                 worlds()[0] + worlds()[2], strict=True)})
    _write_back(people, objects, s_p, r6 if objects else None, t if objects else None,
                s_o if objects else None)
    record.seconds = timer.seconds
    return record


def _write_back(people, objects, s_p, r6, t, s_o) -> None:
    with torch.no_grad():
        for k, p in enumerate(people):
            p.log_s = (p.log_s + torch.log(s_p[k])).detach()
        if not objects:
            return
        R = rot6d_to_matrix(r6)
        for k, o in enumerate(objects):
            f, cx, cy = o.pose.intrinsics
            o.pose.omega = roma.rotmat_to_rotvec(R[k] @ o.pose.R0.T).detach()
            o.pose.uvl = torch.stack([f * t[k, 0] / t[k, 2] + cx, f * t[k, 1] / t[k, 2] + cy,
                                      torch.log(t[k, 2])]).detach()
            o.pose.log_s = torch.log(s_o[k]).detach()

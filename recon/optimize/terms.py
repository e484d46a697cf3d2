"""The scene-level loss terms of the human and joint stages, as named tensors.

Instances are people and objects in one list; each contributes world vertices at collision
resolution (body proxy, exemplar mesh), a placed penetration grid, and — for the depth term —
its full mesh rendered at the loss resolution. Which pairs a term may penalise follows the
instance kinds (human-human, human-object).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from recon.categories import CATEGORIES
from recon.losses import (
    PHOSA_IMAGE_SIZE,
    BoxOverlap3D,
    PartPair,
    PlacedGrid,
    boxes_overlap,
    coarse_interaction,
    depth_order_loss,
    fine_interaction,
    kind_pair_mask,
    pair_collision,
    pairwise_ordinal_depth,
    scene_collision,
)
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera


@dataclass
class SceneView:
    """The instances of a stage at one iteration."""

    kinds: list[str]  # "human" | "object"
    categories: list[str]
    collision_vertices: list[Tensor]  # (V_k, 3) world, proxy resolution
    grids: list[PlacedGrid]
    render_vertices: list[Tensor]  # (V_k, 3) world, meshes to render for depth
    render_faces: list[Tensor]
    # For objects held in the hands (a contact part touches hands or palms): per instance the
    # collision vertices the human-object term samples for such an object — people without
    # their hands, the object without its held parts (handle, handlebar, keyboard), since a
    # grip encloses them. None for objects nobody holds (and when not given): all vertices.
    ho_vertices: list[Tensor | None] | None = None


HAND_PARTS = ("left_hand", "right_hand", "left_palm", "right_palm")


def keep_ids(count: int, drop: list[Tensor], device) -> Tensor:
    """(K,) ids of ``count`` vertices without those in ``drop``."""
    keep = torch.ones(count, dtype=torch.bool, device=device)
    for ids in drop:
        keep[ids.to(device)] = False
    return torch.nonzero(keep).squeeze(1)


def collision_terms(view: SceneView, want_h: bool, want_ho: bool) -> dict[str, Tensor]:
    out: dict[str, Tensor] = {}
    if want_h and view.kinds.count("human") > 1:
        mask = kind_pair_mask(view.kinds, "human", "human")
        out["h_collision"] = scene_collision(view.grids, view.collision_vertices, mask).total
    if want_ho and "human" in view.kinds and "object" in view.kinds:
        coll = view.collision_vertices
        grip = view.ho_vertices or [None] * len(coll)
        total = None
        for h, kind_h in enumerate(view.kinds):
            for o, kind_o in enumerate(view.kinds):
                if kind_h != "human" or kind_o != "object" or not boxes_overlap(coll[h], coll[o]):
                    continue
                held = grip[o] is not None
                v_h = grip[h] if held and grip[h] is not None else coll[h]
                v_o = grip[o] if held else coll[o]
                pair = (pair_collision(view.grids[h], v_o, view.grids[o].translation)
                        + pair_collision(view.grids[o], v_h, view.grids[h].translation))
                total = pair if total is None else total + pair
        out["ho_collision"] = total if total is not None else \
            view.collision_vertices[0].sum() * 0.0
    return out


def depth_terms(view: SceneView, observed: Tensor, camera: Camera, want_h: bool,
                want_ho: bool, max_gap: float | None = 2.0, reduction: str = "image"
                ) -> dict[str, Tensor]:
    """Render every instance's full mesh once; observed: (H, W) instance map at ``camera``;
    ``reduction``: "image" or "pair" (``recon.losses.depth_order_loss``), or "phosa" (PHOSA's
    pairwise form, pixel sums counted at its 640 px image: ``pairwise_ordinal_depth``)."""
    if not (want_h or want_ho) or len(view.kinds) < 2:
        return {}
    out_r = render_meshes(view.render_vertices, view.render_faces, camera,
                          settings=RenderSettings(), with_depth=True)
    out: dict[str, Tensor] = {}
    device = observed.device
    masks = area = None
    if reduction == "phosa":
        masks = observed[None] == torch.arange(len(view.kinds), device=device)[:, None, None]
        area = (PHOSA_IMAGE_SIZE / max(camera.width, camera.height)) ** 2

    def term(mask: Tensor) -> Tensor:
        if reduction == "phosa":
            return pairwise_ordinal_depth(out_r.depth, out_r.coverage, masks, mask,
                                          max_gap=max_gap, pixel_area=area)
        return depth_order_loss(out_r.depth, out_r.coverage, observed, mask, max_gap,
                                reduction)

    if want_h and view.kinds.count("human") > 1:
        out["h_depth"] = term(kind_pair_mask(view.kinds, "human", "human").to(device))
    if want_ho and "human" in view.kinds and "object" in view.kinds:
        mask = kind_pair_mask(view.kinds, "human", "object").to(device)
        out["ho_depth"] = term(mask | mask.T)
    return out


def interaction_terms(view: SceneView, part_pairs: Sequence[PartPair], want_h: bool,
                      want_ho: bool, want_fine: bool) -> dict[str, Tensor]:
    out: dict[str, Tensor] = {}
    n = len(view.kinds)
    humans = [k for k in range(n) if view.kinds[k] == "human"]
    objects = [k for k in range(n) if view.kinds[k] == "object"]
    if want_h and len(humans) > 1:
        pairs = [(a, b) for i, a in enumerate(humans) for b in humans[i + 1:]]
        out["h_interaction"] = coarse_interaction(view.collision_vertices, pairs)
    if want_ho and humans and objects:
        total = None
        for o in objects:
            expansion = CATEGORIES[view.categories[o]].bbox_expansion
            term = coarse_interaction(view.collision_vertices, [(h, o) for h in humans],
                                      BoxOverlap3D(expansion))
            total = term if total is None else total + term
        out["ho_interaction"] = total
    if want_fine and part_pairs:
        out["ho_interaction_fine"] = fine_interaction(view.collision_vertices, part_pairs,
                                                      BoxOverlap3D(0.5))
    return out


def reprojection_term(centroids: Tensor, reference: Tensor, camera: Camera) -> Tensor:
    """Mean squared image-plane shift (in units of the image's long side) of instance
    centroids from where the initialisation put them; centroids, reference: (N, 3)."""
    def project(p: Tensor) -> Tensor:
        return camera.f * p[:, :2] / p[:, 2:3]

    scale = float(max(camera.width, camera.height))
    return (((project(centroids) - project(reference)) / scale) ** 2).sum(-1).mean()


def body_object_part_pairs(kinds: list[str], human_parts: dict[int, dict[str, Tensor]],
                           object_parts: dict[int, dict[str, Tensor]],
                           contacts: dict[int, dict[str, tuple[str, ...]]]) -> list[PartPair]:
    """Every (person, body part) <-> (object, object part) pair the object's contact table
    names; the interaction test later keeps those that are close."""
    pairs = []
    for o, table in contacts.items():
        for part, body_parts in table.items():
            if part not in object_parts[o]:
                continue
            for h in range(len(kinds)):
                if kinds[h] != "human":
                    continue
                for bp in body_parts:
                    ids = human_parts[h].get(bp)
                    if ids is not None and len(ids) and len(object_parts[o][part]):
                        pairs.append(PartPair(h, ids, o, object_parts[o][part]))
    return pairs


def stack_centroids(vertices: list[Tensor]) -> Tensor:
    return torch.stack([v.mean(0) for v in vertices])

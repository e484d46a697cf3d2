"""Ours' near-person search (extra ``near_person``): an object fitted far behind a person
whose mask overlaps its box also tries that person's depth, at its own size.

A partly hidden object fitted to what is left of it looks smaller than it is, and a
silhouette fit explains a smaller silhouette at the object's prior size by distance: occluded
bicycles and motorcycles end 1.2-1.5x (and up to 18x) too far. Sliding along the viewing rays
(``recon.optimize.depth_search``) keeps that projection and so cannot undo it. Here each such
object also tries its translation moved along its ray to a few depths just behind the person
(``offsets`` metres behind the person's centroid), its rotation and size kept: there it renders
larger than its visible mask, which costs nothing where the person's mask (eta) hides it. The
candidate with the lowest joint loss wins; where none beats the object's place, it stays.
Before the joint steps, after the occluder order, objects one at a time.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import Tensor

from recon.optimize.occluder_order import MAX_OCCLUDER_PUSH
from recon.optimize.state import ObjectFit, Person
from recon.scene import mask_bbox

# an object comes at most this factor nearer (the occluder push's bound the other way): on a
# COCO photo (000000005586) a racket held by its player at 6.7 m was otherwise moved to 1.3 m,
# behind a spectator at 1 m whose mask its box overlapped; no synthetic move was over 2x
MAX_NEAR_FACTOR = MAX_OCCLUDER_PUSH


def _boxes_overlap(a: tuple[float, float, float, float] | None,
                   b: tuple[float, float, float, float] | None) -> bool:
    return a is not None and b is not None and a[0] < b[2] and b[0] < a[2] and \
        a[1] < b[3] and b[1] < a[3]


def near_people(o: ObjectFit, people: list[Person], min_gap: float) -> list[float]:
    """Centroid depths of the people whose visible masks' boxes overlap ``o``'s visible mask's
    box and who are nearer than ``o``'s centroid by more than ``min_gap`` of its depth."""
    with torch.no_grad():
        z_o = float(o.world().mean(0)[2])
        box = mask_bbox(o.visible_mask)
        out = []
        for p in people:
            if p.mask is None or not _boxes_overlap(box, mask_bbox(p.mask)):
                continue
            z_p = float(p.world("proxy").mean(0)[2])
            if z_p < z_o * (1.0 - min_gap):
                out.append(z_p)
    return out


def search_near_people(people: list[Person], objects: list[ObjectFit],
                       evaluate: Callable[[], tuple[float, float]], offsets: tuple[float, ...],
                       min_gap: float, min_move: float = 0.0,
                       keep_order: bool = False) -> dict[str, float]:
    """Move each object of ``objects`` in place to the depth (its centroid ``offsets`` metres
    behind a near person, :func:`near_people`) of lowest joint loss, or leave it;
    ``evaluate()``: the joint loss and its depth-order term of the instances where they are
    now. A candidate counts only if it brings the object at least ``min_move`` of its depth
    nearer (a nearer move is within the fit's own depth error) and at most MAX_NEAR_FACTOR
    times nearer, and, with ``keep_order``, if its depth-order term is no larger than at the
    object's place (the masks' order is evidence a move must not break). The translation's
    depth is multiplied by z / z_c (z_c the centroid's), which puts the centroid within the
    object's own offset from its translation of z. Returns, per object moved, that factor."""
    moved: dict[str, float] = {}
    with torch.no_grad():
        for o in objects:
            targets = [z + d for z in near_people(o, people, min_gap) for d in offsets]
            if not targets:
                continue
            z_c = float(o.world().mean(0)[2])
            uvl = o.pose.uvl.clone()
            best_loss, order_0 = evaluate()
            best_ratio = 1.0
            for z in targets:
                ratio = z / z_c  # the translation's depth times it: the centroid near z
                if ratio > 1.0 - min_move or ratio < 1.0 / MAX_NEAR_FACTOR:
                    continue
                o.pose.uvl = _along_ray(uvl, ratio)
                loss, order = evaluate()
                if loss < best_loss and not (keep_order and order > order_0):
                    best_loss, best_ratio = loss, ratio
            o.pose.uvl = _along_ray(uvl, best_ratio)
            if best_ratio != 1.0:
                moved[o.id] = best_ratio
    return moved


def _along_ray(uvl: Tensor, ratio: float) -> Tensor:
    """The translation ``uvl`` moved along its viewing ray to ``ratio`` times its depth (its
    pixel kept)."""
    return uvl + torch.tensor([0.0, 0.0, math.log(ratio)], dtype=uvl.dtype, device=uvl.device)

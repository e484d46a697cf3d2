"""Interaction: PHOSA's test of which instances interact and its loss, the one form every
method uses (coarse person-object, fine part-part, and the paper's person-person pairs).

A test decides pairs on every call, without gradient, from 2D boxes of projected vertices
grown about their centre by ``1 + expansion`` and from the gap between the sets' z ranges
(0 when they overlap):

- coarse (PHOSA): each person takes the object whose grown box has the largest summed IoU
  with the person's grown part boxes (the class's interacting parts), if that sum is > 0 and
  their z gap is below the class's threshold;
- fine (PHOSA): an (object part, body part) pair interacts when their grown boxes overlap
  (closed intervals) and their z gap is below the threshold;
- person-person (the paper's L_H-interaction, in PHOSA's coarse form): two people whose
  boxes overlap and whose z gap is below a threshold.

The loss of an interacting pair is PHOSA's: the mean over x, y, z of the squared difference
of the two vertex sets' centroids (``centroid_mse``); a stage averages it over pairs.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from recon.losses._checks import check_shape


def centroid_mse(a: Tensor, b: Tensor) -> Tensor:
    """() mean over x, y, z of (mean(a) - mean(b))^2 for vertex sets (Va, 3), (Vb, 3)."""
    return ((a.mean(0) - b.mean(0)) ** 2).mean()


def image_box(points: Tensor, K: Tensor, expansion: float = 0.0) -> Tensor:
    """(4,) x0, y0, x1, y1 of camera-frame points (V, 3) projected by K (3, 3), grown about its
    centre by 1 + expansion. No gradient."""
    check_shape("points", points, (None, 3))
    with torch.no_grad():
        uvw = points @ K.to(points.dtype).T
        uv = uvw[:, :2] / uvw[:, 2:].clamp(min=1e-9)
        lo, hi = uv.amin(0), uv.amax(0)
        centre, half = (lo + hi) / 2, (hi - lo) / 2 * (1 + expansion)
        return torch.cat([centre - half, centre + half])


def box_iou(a: Sequence[float] | Tensor, b: Sequence[float] | Tensor) -> float:
    """IoU of two (x0, y0, x1, y1) boxes; 0 when either is empty."""
    ix = max(0.0, float(min(a[2], b[2]) - max(a[0], b[0])))
    iy = max(0.0, float(min(a[3], b[3]) - max(a[1], b[1])))
    inter = ix * iy
    union = float((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1])) - inter
    return inter / union if union > 0 else 0.0


def boxes_touch(a: Tensor, b: Tensor) -> bool:
    """Closed-interval overlap of two (4,) boxes."""
    return bool(a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3])


def z_gap(a: Tensor, b: Tensor) -> float:
    """Gap between the z ranges of (Va, 3) and (Vb, 3); 0 when they overlap."""
    with torch.no_grad():
        za, zb = a[:, 2], b[:, 2]
        return float(torch.clamp(torch.maximum(za.min() - zb.max(), zb.min() - za.max()), min=0))


def coarse_partners(people: Sequence[Tensor], person_parts: Sequence[dict[str, Tensor]],
                    objects: Sequence[Tensor], body_parts: Sequence[Sequence[str]],
                    expansion: Sequence[float], z_threshold: Sequence[float], K: Tensor
                    ) -> list[tuple[int, int]]:
    """PHOSA's coarse pairs (person index, object index), at most one object per person.

    people: (V_p, 3) vertices; person_parts: per person {part: (K, 3) vertices}; objects:
    (V_o, 3); body_parts / expansion / z_threshold: per object, its class's person parts, box
    expansion and z gap threshold; K: (3, 3) full-image intrinsics.
    """
    pairs = []
    obj_boxes = [image_box(v, K, e) for v, e in zip(objects, expansion, strict=True)]
    for p, (verts, parts) in enumerate(zip(people, person_parts, strict=True)):
        best, best_iou = -1, 0.0
        for o, box in enumerate(obj_boxes):
            iou = sum(box_iou(box, image_box(parts[name], K, expansion[o]))
                      for name in body_parts[o] if name in parts and len(parts[name]))
            if iou > best_iou:
                best, best_iou = o, iou
        if best >= 0 and z_gap(verts, objects[best]) < z_threshold[best]:
            pairs.append((p, best))
    return pairs


def part_pair_interacts(a: Tensor, b: Tensor, expansion: float, z_threshold: float,
                        K: Tensor) -> bool:
    """The fine test for an object part (Ka, 3) and a body part (Kb, 3)."""
    return (boxes_touch(image_box(a, K, expansion), image_box(b, K, expansion))
            and z_gap(a, b) < z_threshold)


def person_partners(people: Sequence[Tensor], z_threshold: float, K: Tensor
                    ) -> list[tuple[int, int]]:
    """Person-person pairs (a < b) whose image boxes overlap (IoU > 0) and whose z gap is
    below ``z_threshold``; people: (V_k, 3) camera-frame vertices."""
    with torch.no_grad():
        boxes = [image_box(v, K).tolist() for v in people]
        z = [(float(lo), float(hi)) for lo, hi in
             (torch.aminmax(v[:, 2]) for v in people)]
    return [(a, b) for a in range(len(people)) for b in range(a + 1, len(people))
            if box_iou(boxes[a], boxes[b]) > 0
            and max(z[a][0] - z[b][1], z[b][0] - z[a][1], 0.0) < z_threshold]

"""PHOSA's silhouette, edge and interaction terms in the released form.

Targets follow PHOSA's convention: T = 1 on the object, 0 on background, -1 on pixels of
other instances (ignored: keep = [T >= 0], M = [T > 0]). With soft silhouettes S:

    sil (joint stage)     sum_p (keep * S - M)^2 / sum_p keep                  (a ratio)
    mask (pose search)    sum_p (keep * S - M)^2 * a                           (a sum)
    edge (pose search)    sum_p E(keep * S)(p) * DT_M(p) * a,  E(X) = maxpool_k(X) - X

``a`` is the area one rendered pixel stands for at PHOSA's crop size ((256 / r)^2 for an
r-pixel render), DT_M the distance to M's edge band, raised to a power, as
``recon.losses.edge_distance_transform`` gives it.

Interaction partners are decided on 2D boxes of projected vertices grown about their centre
by ``1 + expansion`` and on the gap between z ranges (0 when they overlap):
- coarse: each person takes the object whose grown box has the largest summed IoU with the
  person's grown part boxes, if that sum is > 0 and their z gap is below the class's
  threshold; the loss is the mean over pairs of the centroids' squared difference averaged
  over x, y, z;
- fine: an (object part, body part) pair interacts when their grown boxes overlap (closed
  intervals) and their z gap is below the threshold; the same MSE of part centroids.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape


def _split(target: Tensor, like: Tensor) -> tuple[Tensor, Tensor]:
    check_shape("target", target, tuple(like.shape))
    return (target >= 0).to(like.dtype), (target > 0).to(like.dtype)


def keep_ratio_silhouette(silhouette: Tensor, target: Tensor) -> Tensor:
    """(B,) sum (keep * S - M)^2 / sum keep; silhouette: (B, H, W), target: (B, H, W) in
    {-1, 0, 1}."""
    check_shape("silhouette", silhouette, (None, None, None))
    keep, ref = _split(target, silhouette)
    return ((keep * silhouette - ref) ** 2).sum((1, 2)) / keep.sum((1, 2)).clamp(min=1.0)


def masked_sum_silhouette(silhouette: Tensor, target: Tensor, pixel_area: float = 1.0
                          ) -> Tensor:
    """(B,) sum (keep * S - M)^2 * pixel_area; shapes as ``keep_ratio_silhouette``."""
    check_shape("silhouette", silhouette, (None, None, None))
    keep, ref = _split(target, silhouette)
    return ((keep * silhouette - ref) ** 2).sum((1, 2)) * pixel_area


def edge_chamfer_sum(silhouette: Tensor, target: Tensor, edge_dt: Tensor, kernel: int = 7,
                     pixel_area: float = 1.0) -> Tensor:
    """(B,) sum E(keep * S) * DT_M * pixel_area; edge_dt: (H, W) or (B, H, W)."""
    check_shape("silhouette", silhouette, (None, None, None))
    if kernel < 3 or kernel % 2 == 0:
        raise input_error(None, "kernel", kernel, "an odd int >= 3")
    keep, _ = _split(target, silhouette)
    s = keep * silhouette
    band = F.max_pool2d(s[:, None], kernel, stride=1, padding=kernel // 2)[:, 0] - s
    return (band * edge_dt.to(s.dtype)).sum((1, 2)) * pixel_area


def centroid_mse(a: Tensor, b: Tensor) -> Tensor:
    """() mean over x, y, z of (mean(a) - mean(b))^2 for vertex sets (Va, 3), (Vb, 3)."""
    return ((a.mean(0) - b.mean(0)) ** 2).mean()


def image_box(points: Tensor, K: Tensor, expansion: float = 0.0) -> Tensor:
    """(4,) x0, y0, x1, y1 of camera-frame points (V, 3) projected by K (3, 3), grown about its
    centre by 1 + expansion."""
    check_shape("points", points, (None, 3))
    with torch.no_grad():
        uvw = points @ K.to(points.dtype).T
        uv = uvw[:, :2] / uvw[:, 2:].clamp(min=1e-9)
        lo, hi = uv.amin(0), uv.amax(0)
        centre, half = (lo + hi) / 2, (hi - lo) / 2 * (1 + expansion)
        return torch.cat([centre - half, centre + half])


def box_iou(a: Tensor, b: Tensor) -> float:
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

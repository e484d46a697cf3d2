"""Which instances occlude an object (box IoU above a threshold), and the subsets of them
that the occlusion-aware fit tries to remove.

Ours' subset bound (``near_occluders``): an occluder can hide part of an object only along
the object's visible outline, so one whose mask stays more than ``reach`` pixels from the
object's visible mask (its box overlapping, its mask far) is no occluder of it; with M
occluders the fit tries 2^M subsets, so each one cut halves the searches."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from scipy.ndimage import distance_transform_edt

from recon.errors import input_error
from recon.perception.detection import Box


def box_iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x0, y0, x1, y1) boxes; 0.0 when the union is empty."""
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def find_occluders(boxes: Sequence[Box], index: int, iou_threshold: float = 0.3,
                   max_occluders: int = 4) -> list[tuple[int, float]]:
    """Candidate occluders of instance ``index``: the other instances whose boxes have IoU
    strictly greater than ``iou_threshold`` with its box (an IoU exactly at the threshold does
    not count), the most overlapping first (ties: lower index first), at most
    ``max_occluders`` of them.

    Returns a list of (instance index, IoU).
    """
    if not 0 <= index < len(boxes):
        raise input_error("occluders", "index", index, f"an instance index in [0, {len(boxes)})")
    if not 0.0 <= iou_threshold < 1.0:
        raise input_error("occluders", "iou_threshold", iou_threshold, "a number in [0, 1)")
    if max_occluders < 0:
        raise input_error("occluders", "max_occluders", max_occluders, "an integer >= 0")
    scored = [(j, box_iou(boxes[index], box)) for j, box in enumerate(boxes) if j != index]
    over = [(j, iou) for j, iou in scored if iou > iou_threshold]
    over.sort(key=lambda item: (-item[1], item[0]))
    return over[:max_occluders]


def occluder_subsets(occluders: Sequence[int]) -> list[tuple[int, ...]]:
    """All 2^M subsets of ``occluders`` in a fixed order: by size, then in the order of
    ``occluders`` (most overlapping first). The empty subset (nothing removed, the plain
    occluded mask) comes first and the full set last."""
    return [combo for size in range(len(occluders) + 1)
            for combo in itertools.combinations(tuple(occluders), size)]


def mask_gap(mask: np.ndarray, other: np.ndarray) -> float:
    """The Euclidean distance (pixels, between pixel centres) from ``mask`` to the nearest
    pixel of ``other`` (both (H, W) bool): 0 where they overlap, 1 where they touch side on;
    inf when either is empty. Computed on the window holding both."""
    if not mask.any() or not other.any():
        return float("inf")
    rows = np.flatnonzero(mask.any(1) | other.any(1))
    cols = np.flatnonzero(mask.any(0) | other.any(0))
    window = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    distance = distance_transform_edt(~other[window])
    return float(distance[mask[window]].min())


def near_occluders(masks: Sequence[np.ndarray], index: int,
                   occluders: Sequence[tuple[int, float]], reach: float
                   ) -> list[tuple[int, float]]:
    """The (instance, IoU) of ``occluders`` whose masks come within ``reach`` pixels of
    instance ``index``'s mask (``mask_gap`` <= reach), in their order."""
    if not reach >= 0:
        raise input_error("occluders", "reach", reach, "a distance in pixels >= 0")
    return [(j, iou) for j, iou in occluders if mask_gap(masks[j], masks[index]) <= reach]

"""Occlusion-aware mask refinement (§3.3): for one object, remove every subset of its
occluders by inpainting, re-detect, and keep the re-detected mask of the same object.

For object i with occluders O (other instances whose boxes have IoU > τ with i's box, at most
``max_occluders``), every subset S ⊆ O is tried, the empty one first. For S ≠ ∅ the union of
the masks in S, dilated by ``dilate`` pixels, is inpainted on a square crop around i (PHOSA's
crop: side max(w, h) · (1 + ``crop_expansion``) about the box centre, clipped to the image;
``crop_expansion=None`` uses the whole image), the detector runs on the inpainted crop, and
the refined mask is that of the new instance of i's category whose box has IoU closest to 1
with i's original box. When no instance of that category overlaps the original box the
subset is skipped, with the reason logged and recorded. Inpainted crops are cached on disk
by content (crop, inpainting mask, inpainter name and params), since objects and sweep jobs
share them.

η per subset: 0 on pixels of any other instance's (original) mask that the subset's target
mask does not claim, else 1; so removed-occluder pixels the refined mask claims become target
(η = 1) and the rest of the other instances' pixels stay ignored (η = 0).

Box IoU is a coarse occlusion test: a thin object crossed by an upright person has a box IoU
of only ~0.02-0.2 with them, below the default τ = 0.3.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from recon.cache import DiskCache, content_key
from recon.errors import input_error
from recon.perception.detection import Detection, Detector, check_rgb_image
from recon.perception.inpaint import Inpainter
from recon.perception.masks import dilate_mask, no_occlusion_indicator, union_masks
from recon.perception.occluders import (
    box_iou,
    find_occluders,
    near_occluders,
    occluder_subsets,
)

log = logging.getLogger(__name__)
CACHE_NAMESPACE = "inpaint"

CropBox = tuple[int, int, int, int]  # x0, y0, x1, y1 integer pixels, x1/y1 exclusive


@dataclass(frozen=True, eq=False)
class SubsetRefinement:
    """The outcome of removing one subset of occluders.

    ``subset``: indices (into the detections list) of the removed occluders, () for the plain
    case. ``inpainted``: (h, w, 3) uint8 crop (the original crop for the plain case).
    ``refined_mask`` and ``eta``: (H, W) bool in full-image pixels, None when skipped.
    ``match_iou``: box IoU of the matched re-detection with the original box (1.0 for the
    plain case). ``skip_reason``: why the subset gave no mask, else None.
    """

    subset: tuple[int, ...]
    inpainted: np.ndarray
    refined_mask: np.ndarray | None
    eta: np.ndarray | None
    match_iou: float | None
    skip_reason: str | None = None

    @property
    def ok(self) -> bool:
        return self.skip_reason is None


@dataclass(frozen=True, eq=False)
class ObjectRefinement:
    """All subsets tried for one object; ``subsets[0]`` is the plain (nothing removed) case."""

    object_index: int
    category: str
    occluders: tuple[int, ...]  # most overlapping first
    occluder_ious: tuple[float, ...]
    crop_box: CropBox
    subsets: tuple[SubsetRefinement, ...]

    def usable(self) -> list[SubsetRefinement]:
        return [s for s in self.subsets if s.ok]


def square_crop_box(bbox: Sequence[float], image_shape: tuple[int, int],
                    expansion: float | None) -> CropBox:
    """PHOSA's square crop around ``bbox`` (side max(w, h) · (1 + expansion)), clipped to an
    image of shape (H, W); the whole image when ``expansion`` is None."""
    h, w = image_shape
    if expansion is None:
        return 0, 0, w, h
    x0, y0, x1, y1 = bbox
    half = max(x1 - x0, y1 - y0) * (1.0 + expansion) / 2.0
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    return (max(int(np.floor(cx - half)), 0), max(int(np.floor(cy - half)), 0),
            min(int(np.ceil(cx + half)), w), min(int(np.ceil(cy + half)), h))


def _inpaint_cached(crop: np.ndarray, hole: np.ndarray, inpainter: Inpainter,
                    cache: DiskCache | None) -> np.ndarray:
    def compute() -> dict[str, np.ndarray]:
        return {"image": inpainter.inpaint(crop, hole)}

    if cache is None:
        return compute()["image"]
    from recon.stage_cache import stage_code_version

    key = content_key(stage_code_version("inpaint"), crop, hole, inpainter.name,
                      inpainter.params)
    return cache.get_or_compute(CACHE_NAMESPACE, key, compute)["image"]


def match_redetection(found: list[Detection], category: str, original_box: Sequence[float],
           crop: CropBox, full_shape: tuple[int, int]) -> tuple[Detection | None, float]:
    """The re-detection of ``category`` whose box (in full-image pixels) has the highest IoU
    with ``original_box``; (None, 0.0) when none overlaps it."""
    best, best_iou = None, 0.0
    for det in found:
        if det.category != category:
            continue
        full = det.shifted(crop[0], crop[1], full_shape)
        iou = box_iou(tuple(original_box), full.bbox)
        if iou > best_iou:
            best, best_iou = full, iou
    return best, best_iou


def refine_object_masks(image: np.ndarray, detections: Sequence[Detection], object_index: int,
                        detector: Detector, inpainter: Inpainter, iou_threshold: float = 0.3,
                        max_occluders: int = 4, dilate: int = 2,
                        cache: DiskCache | None = None,
                        crop_expansion: float | None = 0.3,
                        reach: float | None = None) -> ObjectRefinement:
    """Try every subset of object ``object_index``'s occluders (see the module docstring);
    with ``reach``, only occluders whose masks come within it (pixels) of the object's mask
    (``recon.perception.occluders.near_occluders``).

    ``image`` (H, W, 3) uint8 RGB; ``detections`` its instances, masks (H, W) bool.
    Returns an `ObjectRefinement` with 2^M subset results, M = number of occluders.
    """
    check_rgb_image(image)
    full_shape = image.shape[:2]
    if not 0 <= object_index < len(detections):
        raise input_error("refine", "object_index", object_index,
                          f"an index into the {len(detections)} detections")
    for k, det in enumerate(detections):
        if det.mask.shape != full_shape:
            raise input_error("refine", f"detections[{k}].mask", det.mask.shape,
                              f"the image's shape {full_shape}")
    if dilate < 0:
        raise input_error("refine", "dilate", dilate, "an integer >= 0")
    if crop_expansion is not None and not crop_expansion >= 0:
        raise input_error("refine", "crop_expansion", crop_expansion, "None or a number >= 0")
    target = detections[object_index]
    occluders = find_occluders([d.bbox for d in detections], object_index, iou_threshold,
                               max_occluders if reach is None else len(detections))
    if reach is not None:  # ours' subset bound: only occluders near the object's mask
        occluders = near_occluders([d.mask for d in detections], object_index, occluders,
                                   reach)[:max_occluders]
    occ_ids = tuple(j for j, _ in occluders)
    others = union_masks([d.mask for k, d in enumerate(detections) if k != object_index],
                         full_shape)
    crop = square_crop_box(target.bbox, full_shape, crop_expansion)
    window = (slice(crop[1], crop[3]), slice(crop[0], crop[2]))
    crop_image = image[window]
    results = [SubsetRefinement((), crop_image.copy(), target.mask.copy(),
                                no_occlusion_indicator(target.mask, others), 1.0)]
    for subset in occluder_subsets(occ_ids)[1:]:
        hole = dilate_mask(union_masks([detections[j].mask for j in subset], full_shape),
                           dilate)[window]
        inpainted = _inpaint_cached(crop_image, hole, inpainter, cache)
        match, iou = match_redetection(detector.detect(inpainted), target.category,
                                       target.bbox, crop, full_shape)
        if match is None:
            reason = (f"no '{target.category}' instance overlaps the original box after "
                      f"removing {list(subset)}")
            log.info("object %d: subset %s skipped: %s", object_index, subset, reason)
            results.append(SubsetRefinement(subset, inpainted, None, None, None, reason))
            continue
        results.append(SubsetRefinement(subset, inpainted, match.mask,
                                        no_occlusion_indicator(match.mask, others), iou))
    log.debug("object %d (%s): %d occluders, %d/%d subsets usable", object_index,
              target.category, len(occ_ids), sum(r.ok for r in results), len(results))
    return ObjectRefinement(object_index, target.category, occ_ids,
                            tuple(iou for _, iou in occluders), crop, tuple(results))

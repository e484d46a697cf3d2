"""Perception front end (§3.3): instance detection, occluders, occluder subsets,
inpainting, re-detection, and the masks the object fitter uses.

Detectors
    `Detector` is a protocol: ``detect(image (H, W, 3) uint8 RGB) -> list[Detection]`` with
    ``Detection(category, score, bbox=(x0, y0, x1, y1), mask=(H, W) bool)``; ``category`` is
    ``"person"`` or one of ``recon.categories.OBJECT_CATEGORIES``. Three implementations ship:
    `ColourKeySegmenter` (classical HSV colour keying for the synthetic benchmark's palette),
    `CocoResultsDetector` / `load_coco_detections` (precomputed COCO results JSON) and
    `BoxPromptedSegmenter` (GrabCut seeded by boxes and optionally prior masks: one mask per
    box, no weights; `recon.perception.box_prompted`).

Plugging in a learned detector (Mask R-CNN, PointRend, ...)
    Either implement the protocol: a class with ``detect(image)`` that runs the model on the
    RGB array (any size: re-detection runs on inpainted crops), maps its classes to our
    category names (by COCO id: ``recon.categories.coco_id_to_category()``), applies its score
    threshold and returns `Detection` objects with full-resolution bool masks. Or export the
    model's results in COCO results format (``[{"image_id", "category_id", "bbox": [x, y, w,
    h], "score", "segmentation": RLE}]``, as Detectron2's ``instances_to_coco_json`` writes)
    and read them with `load_coco_detections`; for re-detection on inpainted images the model
    must then run on those images too (``save_coco_detections`` writes the same format).

Inpainters
    `Inpainter` is a protocol (``name``, ``params``, ``inpaint(image, mask)``); ``make_inpainter``
    builds ``"telea"``, ``"ns"`` (OpenCV) and ``"biharmonic"`` (scikit-image). A learned
    inpainter plugs in by implementing the protocol (see `recon.perception.inpaint`).

Refinement
    ``refine_object_masks`` finds an object's occluders (box IoU > τ), tries all 2^M
    subsets on a crop around the object, and returns per subset the inpainted crop, the
    refined mask, the no-occlusion indicator η and the match IoU (`recon.perception.refine`).
    The chamfer term's edge distance transform of a refined mask comes from
    ``recon.losses.silhouette.edge_distance_transform``.
"""

from recon.perception.box_prompted import BoxPrompt, BoxPromptedSegmenter
from recon.perception.coco import CocoResultsDetector, load_coco_detections, save_coco_detections
from recon.perception.colour_key import ColourKeySegmenter, ColourKeySettings
from recon.perception.detection import Detection, Detector
from recon.perception.inpaint import (
    BiharmonicInpainter,
    Inpainter,
    OpenCVInpainter,
    make_inpainter,
)
from recon.perception.masks import no_occlusion_indicator
from recon.perception.occluders import box_iou, find_occluders, occluder_subsets
from recon.perception.refine import (
    ObjectRefinement,
    SubsetRefinement,
    refine_object_masks,
    square_crop_box,
)

__all__ = [
    "BiharmonicInpainter", "BoxPrompt", "BoxPromptedSegmenter", "CocoResultsDetector",
    "ColourKeySegmenter", "ColourKeySettings",
    "Detection", "Detector", "Inpainter", "ObjectRefinement", "OpenCVInpainter",
    "SubsetRefinement", "box_iou", "find_occluders",
    "load_coco_detections", "make_inpainter", "no_occlusion_indicator", "occluder_subsets",
    "refine_object_masks", "save_coco_detections", "square_crop_box",
]

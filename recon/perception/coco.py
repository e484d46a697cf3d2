"""Detections from a COCO results file (what Detectron2 / PointRend and most instance
segmenters write): a JSON list of ``{"image_id", "category_id", "bbox": [x, y, w, h],
"score", "segmentation": RLE}``.

Categories are mapped by COCO id (``recon.categories.coco_id_to_category``); detections of
other COCO classes (chairs, cups, ...) are skipped, since the method has no exemplar meshes
for them, and so are those scoring below the threshold (``data.min_score``); one logged
line counts both. Skipped entries need no mask. A file with no detections for the image, or
none kept, gives an empty list (logged), not an error.
"""

from __future__ import annotations

import json
import logging
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from recon.categories import CATEGORIES, COCO_PERSON_ID, PERSON, coco_id_to_category
from recon.config import DEFAULT_MIN_SCORE
from recon.errors import ReconError, input_error
from recon.perception.detection import Detection, check_rgb_image
from recon.scene import decode_mask, encode_mask

log = logging.getLogger(__name__)


def _read_entries(path: Path) -> list[Any]:
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ReconError(f"{path}: cannot read the detections file ({exc.strerror})") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ReconError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, list):
        raise input_error(path, "(top level)", type(data).__name__,
                          "a JSON list of COCO result entries")
    return data


def _select_image(entries: list[Any], path: Path, image_id: int | str | None) -> list[Any]:
    for k, e in enumerate(entries):
        if not isinstance(e, dict):
            raise input_error(path, f"[{k}]", type(e).__name__, "an object (COCO result entry)")
    ids = sorted({str(e.get("image_id")) for e in entries})
    if image_id is None:
        if len(ids) > 1:
            raise input_error(path, "image_id", None,
                              f"one of the file's image ids {ids[:10]} (it holds several)")
        return entries
    return [e for e in entries if str(e.get("image_id")) == str(image_id)]


def _parse_entry(entry: dict[str, Any], where: str, path: Path,
                 image_size: tuple[int, int], category: str) -> Detection:
    for field in ("bbox", "segmentation"):
        if field not in entry:
            raise input_error(path, f"{where}.{field}", None,
                              "present (instance segmentation results with RLE masks)")
    bbox = entry["bbox"]
    if not (isinstance(bbox, list) and len(bbox) == 4 and
            all(isinstance(v, int | float) for v in bbox) and bbox[2] >= 0 and bbox[3] >= 0):
        raise input_error(path, f"{where}.bbox", bbox, "[x, y, w, h] with w, h >= 0")
    rle = entry["segmentation"]
    if not (isinstance(rle, dict) and "size" in rle and "counts" in rle):
        raise input_error(path, f"{where}.segmentation", type(rle).__name__,
                          "a COCO RLE {'size': [h, w], 'counts': ...}")
    if [int(v) for v in rle["size"]] != list(image_size):
        raise input_error(path, f"{where}.segmentation.size", rle["size"],
                          f"the image size [h, w] = {list(image_size)} (results for another "
                          "image or resolution?)")
    try:
        mask = decode_mask(rle)
    except Exception as exc:  # pycocotools raises several types on corrupt counts
        raise input_error(path, f"{where}.segmentation.counts", "(undecodable)",
                          "valid COCO RLE counts") from exc
    x, y, w, h = (float(v) for v in bbox)
    return Detection(category, float(entry["score"]), (x, y, x + w, y + h), mask)


def load_coco_detections(path: str | Path, image_size: tuple[int, int],
                         image_id: int | str | None = None,
                         score_threshold: float = DEFAULT_MIN_SCORE) -> list[Detection]:
    """Read the detections of one image from a COCO results JSON file.

    ``image_size`` is (H, W) of the image the masks must match. ``image_id`` selects the
    image when the file holds several (required then). Returns Detections (masks (H, W)
    bool) in file order with score >= ``score_threshold`` and a known category; the others
    are counted in one logged line; an empty list when nothing remains.
    """
    path = Path(path)
    entries = _select_image(_read_entries(path), path, image_id)
    table = coco_id_to_category()
    detections, below, outside = [], 0, Counter()
    for k, entry in enumerate(entries):
        score = entry.get("score")
        if not isinstance(score, int | float) or isinstance(score, bool) or \
                not math.isfinite(score):
            raise input_error(path, f"[{k}].score", score, "a finite number")
        if "category_id" not in entry:
            raise input_error(path, f"[{k}].category_id", None, "present (a COCO category id)")
        cid = entry["category_id"]
        category = table.get(cid) if isinstance(cid, int) else None
        if score < score_threshold:
            below += 1
        elif category is None:
            outside[entry.get("category_name") or f"category_id {cid}"] += 1
        else:
            detections.append(_parse_entry(entry, f"[{k}]", path, tuple(image_size), category))
    if below or outside:
        log.warning("%s: %d detections kept; skipped %d scoring below %.2f and %d of classes "
                    "the method has no exemplars for (%s)", path, len(detections), below,
                    score_threshold, sum(outside.values()),
                    ", ".join(f"{n} x{c}" for n, c in sorted(outside.items())) or "none")
    if not detections:
        log.info("%s: no detections for image %r scoring %.2f or more", path, image_id,
                 score_threshold)
    return detections


def coco_category_id(category: str) -> int:
    return COCO_PERSON_ID if category == PERSON else CATEGORIES[category].coco_id


def save_coco_detections(path: str | Path, detections: Sequence[Detection],
                         image_id: int | str) -> None:
    """Write detections as a COCO results JSON file (the format ``load_coco_detections``
    reads), e.g. to record re-detections or hand results to other tools."""
    entries = []
    for det in detections:
        x0, y0, x1, y1 = det.bbox
        entries.append({"image_id": image_id, "category_id": coco_category_id(det.category),
                        "bbox": [x0, y0, x1 - x0, y1 - y0], "score": det.score,
                        "segmentation": encode_mask(det.mask)})
    Path(path).write_text(json.dumps(entries))


class CocoResultsDetector:
    """A `Detector` serving precomputed results of one image from a COCO results file.

    It answers only for an image of the file's size; re-detection on inpainted images needs
    a detector that runs (or results exported for those images), so use this for the initial
    detections of images segmented elsewhere.
    """

    def __init__(self, path: str | Path, image_id: int | str | None = None,
                 score_threshold: float = DEFAULT_MIN_SCORE):
        self.path = Path(path)
        self.image_id = image_id
        self.score_threshold = score_threshold

    def detect(self, image: np.ndarray) -> list[Detection]:
        check_rgb_image(image, str(self.path))
        return load_coco_detections(self.path, image.shape[:2], self.image_id,
                                    self.score_threshold)

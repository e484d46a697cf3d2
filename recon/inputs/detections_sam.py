"""Class-agnostic masks: SAM / SAM 2 automatic-mask-generator output and mask folders.

``sam-json``: the generator's records ``{"segmentation", "area", "bbox": [x, y, w, h],
"predicted_iou", "point_coords", "stability_score", "crop_box"}`` with ``segmentation`` a
COCO RLE (``output_mode="coco_rle"``, counts a string; what ``scripts/amg.py
--convert-to-rle`` writes), an uncompressed RLE (``"uncompressed_rle"``: column-major
counts, zeros first) or an (H, W) list of booleans. Score: ``predicted_iou``.
``sam-dir``: ``scripts/amg.py``'s folder, ``<id>.png`` (mask x 255) per row of
``metadata.csv``. ``masks``: any folder of mask PNGs (in natural name order); a pixel belongs
to the mask when it is brighter than half the file's maximum, so 0/1 and 0/255 masks both
read. A mask file named ``<class>[_<n>].png`` (``person_2.png``, ``tennis_racket.png``)
carries its class.

Labels (`label_masks`), one source: ``--labels FILE`` (a JSON list of class names in mask
order, ``null`` to drop a mask, or an object ``{mask id or file stem: name}``), or
``--boxes FILE`` (a detector's or the user's boxes): each box takes the unused mask whose
tight box has the highest IoU with it, at least ``MATCH_IOU``, greedily over all pairs,
best first; boxes left without a mask are returned for box-prompted segmentation, masks left
without a box are dropped (and counted).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.boxes import BoxEntry
from recon.inputs.coco_names import COCO91_OF_NAME, normalise_name, project_category
from recon.inputs.detections import (
    RawDetection,
    check_mask_size,
    check_rle_counts,
    finite,
    read_json,
    xywh_box,
)
from recon.scene import decode_mask, mask_bbox

MATCH_IOU = 0.5
UNLABELLED = ""


def _natural(name: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def _box_of(mask: np.ndarray, source: object, field: str):
    box = mask_bbox(mask)
    if box is None:
        raise input_error(source, field, "(empty mask)", "a mask with at least one pixel")
    return box


def _sam_mask(seg: Any, path: Path, k: int, image_shape: tuple[int, int]) -> np.ndarray:
    where = f"[{k}].segmentation"
    if isinstance(seg, dict) and "size" in seg and "counts" in seg:
        size = seg["size"]
        if not (isinstance(size, list) and len(size) == 2):
            raise input_error(path, f"{where}.size", size, "[h, w]")
        check_mask_size(tuple(int(v) for v in size), image_shape, path, f"{where}.size")
        check_rle_counts(seg, path, f"{where}.counts")
        try:
            return decode_mask(seg)
        except Exception as exc:  # pycocotools raises several types on corrupt counts
            raise input_error(path, f"{where}.counts", "(undecodable)", "valid RLE counts") \
                from exc
    if isinstance(seg, list):
        mask = np.asarray(seg)
        if mask.ndim == 2:
            check_mask_size(mask.shape, image_shape, path, where)
            return mask.astype(bool)
    raise input_error(path, where, type(seg).__name__, "an RLE {'size', 'counts'} or an "
                      "(H, W) list of booleans")


def read_sam_json(path: Path, image_shape: tuple[int, int]
                  ) -> tuple[list[RawDetection], dict[str, Any]]:
    records = read_json(path)
    if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
        raise input_error(path, "(top level)", type(records).__name__,
                          "a list of SAM mask records")
    found = []
    for k, r in enumerate(records):
        if "segmentation" not in r:
            raise input_error(path, f"[{k}].segmentation", None, "present (a SAM mask record)")
        mask = _sam_mask(r["segmentation"], path, k, image_shape)
        box = xywh_box(r["bbox"], path, f"[{k}].bbox") if "bbox" in r else \
            _box_of(mask, path, f"[{k}].segmentation")
        score = finite(r.get("predicted_iou", 1.0), path, f"[{k}].predicted_iou")
        found.append(RawDetection(UNLABELLED, score, box, mask, str(k)))
    return found, {}


def _png_mask(path: Path, image_shape: tuple[int, int]) -> np.ndarray:
    import cv2

    grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE | cv2.IMREAD_IGNORE_ORIENTATION)
    if grey is None:
        raise input_error(path, "mask", path.name, "a readable PNG mask")
    check_mask_size(grey.shape, image_shape, path, "size")
    mask = grey > grey.max() / 2.0
    if not mask.any():
        raise input_error(path, "mask", "(empty)", "a mask with at least one pixel")
    return mask


def read_sam_dir(path: Path, image_shape: tuple[int, int]
                 ) -> tuple[list[RawDetection], dict[str, Any]]:
    table = path / "metadata.csv"
    with table.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    found = []
    for k, row in enumerate(rows):
        if "id" not in row:
            raise input_error(table, "id", None, "SAM's metadata.csv columns (id, area, ...)")
        mask = _png_mask(path / f"{row['id']}.png", image_shape)
        try:
            score = float(row.get("predicted_iou") or 1.0)
        except ValueError:
            raise input_error(table, f"row {k + 1}.predicted_iou", row["predicted_iou"],
                              "a number") from None
        score = finite(score, table, f"row {k + 1}.predicted_iou")
        found.append(RawDetection(UNLABELLED, score, _box_of(mask, table, row["id"]), mask,
                                  str(row["id"])))
    return found, {}


def class_of_stem(stem: str) -> str | None:
    """``person_2`` -> ``person``; None when the stem names no COCO class."""
    name = normalise_name(re.sub(r"[_-]?\d+$", "", stem))
    return name if name in COCO91_OF_NAME or project_category(name) else None


def read_mask_dir(path: Path, image_shape: tuple[int, int]
                  ) -> tuple[list[RawDetection], dict[str, Any]]:
    files = sorted(path.glob("*.png"), key=lambda p: _natural(p.name))
    found = []
    for file in files:
        mask = _png_mask(file, image_shape)
        found.append(RawDetection(class_of_stem(file.stem) or UNLABELLED, 1.0,
                                  _box_of(mask, file, "mask"), mask, file.stem))
    return found, {}


def _read_labels(path: Path, dets: list[RawDetection]) -> list[str | None]:
    data = read_json(path)
    if isinstance(data, list):
        if len(data) != len(dets):
            raise input_error(path, "(length)", len(data),
                              f"one label per mask: {len(dets)} in mask order")
        labels = data
    elif isinstance(data, dict):
        unknown = sorted(set(data) - {d.source for d in dets})
        if unknown:
            raise input_error(path, "(keys)", unknown[:5],
                              f"mask ids / file stems, e.g. {[d.source for d in dets[:5]]}")
        labels = [data.get(d.source) for d in dets]
    else:
        raise input_error(path, "(top level)", type(data).__name__,
                          "a list of names in mask order or {mask id: name}")
    for k, name in enumerate(labels):
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise input_error(path, f"[{k}]", name, "a class name, or null to drop the mask")
    return labels


def _box_iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - ix * iy
    return ix * iy / union if union > 0 else 0.0


def label_masks(dets: list[RawDetection], labels: Path | None, boxes: list[BoxEntry] | None
                ) -> tuple[list[RawDetection], list[BoxEntry], dict[str, Any]]:
    """Labelled masks, the boxes no mask matched, and how labels were found."""
    if labels is not None and boxes is not None:
        raise ReconError("--labels and --boxes both label the masks; give one of them")
    if labels is not None:
        names = _read_labels(Path(labels), dets)
        kept = [d.labelled(n) for d, n in zip(dets, names, strict=True) if n is not None]
        return kept, [], {"labels": "labels file", "dropped_unlabelled": len(dets) - len(kept)}
    if boxes is not None:
        pairs = sorted(((_box_iou(b.bbox, d.bbox), i, j) for i, b in enumerate(boxes)
                        for j, d in enumerate(dets)), reverse=True)
        match: dict[int, int] = {}
        for iou, i, j in pairs:
            if iou >= MATCH_IOU and i not in match and j not in match.values():
                match[i] = j
        kept = [dets[match[i]].labelled(boxes[i].name, boxes[i].score) for i in sorted(match)]
        rest = [b for i, b in enumerate(boxes) if i not in match]
        return kept, rest, {"labels": f"boxes (box IoU >= {MATCH_IOU})",
                            "dropped_unlabelled": len(dets) - len(kept)}
    missing = [d.source for d in dets if d.name == UNLABELLED]
    if missing:
        raise ReconError(f"masks {missing[:5]} carry no class; label them with --labels FILE "
                         "(names in mask order) or --boxes FILE (matched by box IoU)")
    return dets, [], {"labels": "file names", "dropped_unlabelled": 0}

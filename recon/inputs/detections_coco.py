"""COCO results files: a JSON list of ``{"image_id", "category_id", "bbox": [x, y, w, h],
"score", "segmentation"}`` (Detectron2's ``instances_to_coco_json``, YOLO ``val``), or an
object ``{"annotations": [...], "categories": [{"id", "name"}]}``.

Which classes the ids mean is never guessed: names in the file decide (a ``categories``
table, or ``category_name`` on each entry as this project writes), else ``--coco-ids``
(``90``: COCO's ids 1-90, what Detectron2 with its built-in COCO metadata and YOLO ``val``
write; ``80``: a model's contiguous class index 0-79). Without either the file is refused,
with the ids that rule one scheme out named in the message.

A file of several images is cut to the photo's: entries whose ``image_id`` equals the
photo's file stem (as a string or an integer, e.g. ``38829`` for ``000000038829.jpg``) or
whose ``file_name`` is the photo's file name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.coco_names import NAME_OF_COCO91, SCHEMES, name_of_id, normalise_name
from recon.inputs.detections import (
    RawDetection,
    check_mask_size,
    check_rle_counts,
    finite,
    read_json,
    xywh_box,
)


def _entries(path: Path) -> tuple[list[dict[str, Any]], dict[int, str] | None]:
    data = read_json(path)
    table = None
    if isinstance(data, dict) and isinstance(data.get("annotations"), list):
        cats = data.get("categories")
        if not isinstance(cats, list) or not all(
                isinstance(c, dict) and isinstance(c.get("id"), int) and
                isinstance(c.get("name"), str) for c in cats):
            raise input_error(path, "categories", cats, "a list of {'id': int, 'name': str}")
        table = {c["id"]: normalise_name(c["name"]) for c in cats}
        data = data["annotations"]
    if not isinstance(data, list):
        raise input_error(path, "(top level)", type(data).__name__,
                          "a JSON list of COCO result entries")
    for k, e in enumerate(data):
        if not isinstance(e, dict):
            raise input_error(path, f"[{k}]", type(e).__name__, "an object (COCO result entry)")
    return data, table


def _for_image(entries: list[dict], path: Path, image_name: str | None) -> list[dict]:
    ids = {str(e.get("image_id")) for e in entries}
    if len(ids) <= 1:
        return entries
    stem = Path(image_name).stem if image_name else None
    names = {stem, str(int(stem)) if stem and stem.isdigit() else None}
    chosen = [e for e in entries if str(e.get("image_id")) in names or
              (image_name and Path(str(e.get("file_name", ""))).name == Path(image_name).name)]
    if not chosen:
        raise input_error(path, "image_id", sorted(ids)[:8],
                          f"entries of this photo: image_id '{stem}' (its file stem) or "
                          f"file_name '{image_name}'; the file holds {len(ids)} images")
    return chosen


def _scheme_hint(ids: set[int]) -> str:
    if any(i == 0 for i in ids):
        return "; id 0 exists only in the 80 scheme"
    if any(i > 79 or (i in range(1, 91) and i not in NAME_OF_COCO91) for i in ids):
        return "; ids above 79 or in COCO's gaps exist only in the 90 scheme"
    return ""


def _namer(entries: list[dict], path: Path, table: dict[int, str] | None,
           coco_ids: str | None) -> tuple[str, Any]:
    if coco_ids is not None and coco_ids not in SCHEMES:
        raise input_error("--coco-ids", "coco-ids", coco_ids, "90 or 80")
    if table is not None:
        return "names (categories table)", lambda e, k: table.get(e["category_id"]) or \
            _unknown(path, k, e["category_id"], "an id of the file's categories table")
    if entries and all(isinstance(e.get("category_name"), str) for e in entries):
        return "names (category_name)", lambda e, k: normalise_name(e["category_name"])
    if coco_ids is None:
        ids = {e.get("category_id") for e in entries if isinstance(e.get("category_id"), int)}
        raise ReconError(
            f"{path}: category ids {sorted(ids)[:12]} may be COCO's ids 1-90 or a model's "
            f"contiguous 0-79 and the file names no classes{_scheme_hint(ids)}; say which "
            "with --coco-ids 90 (Detectron2 with COCO metadata, YOLO val) or --coco-ids 80 "
            "(class indices)")
    return coco_ids, lambda e, k: name_of_id(e["category_id"], coco_ids, path,
                                             f"[{k}].category_id")


def _unknown(path: Path, k: int, value: Any, expected: str) -> str:
    raise input_error(path, f"[{k}].category_id", value, expected)


def _mask(seg: Any, path: Path, k: int, image_shape: tuple[int, int]) -> np.ndarray:
    from pycocotools import mask as coco_mask

    from recon.scene import decode_mask

    h, w = image_shape
    where = f"[{k}].segmentation"
    if isinstance(seg, list):  # polygons [[x0, y0, x1, y1, ...], ...], as COCO annotations
        polys = [p for p in seg if isinstance(p, list) and len(p) >= 6]
        if not polys or not all(np.isfinite(np.asarray(p, float)).all() for p in polys):
            raise input_error(path, where, "(polygons)", "RLE or polygons of >= 3 finite points")
        return coco_mask.decode(coco_mask.merge(coco_mask.frPyObjects(polys, h, w))).astype(bool)
    if not (isinstance(seg, dict) and "size" in seg and "counts" in seg):
        raise input_error(path, where, type(seg).__name__,
                          "a COCO RLE {'size': [h, w], 'counts': ...}")
    size = seg["size"]
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) for v in size)):
        raise input_error(path, f"{where}.size", size, "[h, w] integers")
    check_mask_size(tuple(size), image_shape, path, f"{where}.size")
    check_rle_counts(seg, path, f"{where}.counts")
    try:
        return decode_mask(seg)
    except Exception as exc:  # pycocotools raises several types on corrupt counts
        raise input_error(path, f"{where}.counts", "(undecodable)", "valid COCO RLE counts") \
            from exc


def read_coco(path: Path, image_shape: tuple[int, int], coco_ids: str | None,
              image_name: str | None) -> tuple[list[RawDetection], dict[str, Any]]:
    entries, table = _entries(path)
    entries = _for_image(entries, path, image_name)
    if not entries:
        return [], {"coco_ids": None, "image_id": None}
    scheme, name_of = _namer(entries, path, table, coco_ids)
    found = []
    for k, e in enumerate(entries):
        cid = e.get("category_id")
        if "category_name" not in e and (not isinstance(cid, int) or isinstance(cid, bool)):
            raise input_error(path, f"[{k}].category_id", cid, "an integer class id")
        score = finite(e.get("score"), path, f"[{k}].score", "a finite number")
        box = xywh_box(e.get("bbox"), path, f"[{k}].bbox")
        mask = _mask(e["segmentation"], path, k, image_shape) if "segmentation" in e else None
        found.append(RawDetection(name_of(e, k), score, box, mask, f"coco[{k}]"))
    image_ids = sorted({str(e.get("image_id")) for e in entries})
    return found, {"coco_ids": scheme, "image_id": image_ids[0] if image_ids else None}

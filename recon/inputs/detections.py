"""Detector and segmenter outputs for one photo, normalised to `RawDetection`s.

Formats (``--detections-format``; left out, it is read from the file, see `infer_format`):

- ``coco``: a COCO results JSON list (Detectron2 / PointRend ``coco_instances_results.json``,
  YOLO ``val save_json``, this project's ``detections.json``): ``{"image_id", "category_id",
  "bbox": [x, y, w, h], "score", "segmentation": RLE (optional)}``. Category ids are COCO's
  1-90 or a model's contiguous 0-79 (``--coco-ids 90|80``), or names given in the file
  (``category_name`` per entry, or a ``{"annotations": [...], "categories": [...]}`` object);
  `recon.inputs.detections_coco`.
- ``yolo-txt``: Ultralytics ``save_txt`` lines ``cls xc yc w h [conf]`` or ``cls x1 y1 ...
  xn yn [conf]`` (normalised); ``cls`` is COCO's 0-79 (``--coco-ids 80``, the default), COCO's
  1-90 (``--coco-ids 90``) or named by ``--labels``; ``yolo-json``: ``Results.summary()`` /
  ``to_json()`` rows; `recon.inputs.detections_yolo`.
- ``sam-json``: SAM's automatic mask generator records (RLE ``coco_rle`` or
  ``uncompressed_rle``); ``sam-dir``: SAM's ``scripts/amg.py`` folder (``0.png, 1.png, ...``
  and ``metadata.csv``); ``masks``: a folder of mask PNGs. These carry no class: labels come
  from ``--labels`` or ``--boxes`` (`recon.inputs.detections_sam`).

Every mask is (H, W) bool at the photo's resolution (EXIF orientation applied); a box-only
detection has ``mask=None`` (``recon-prepare`` segments it from its box).

A reading that finds no person, or nothing of the classes the method uses, is most often a
wrong class scheme (COCO's 1-90 ids read as 0-79, a labels file off by its gaps): it is
logged as a warning with the counts per class (`warn_unlikely_classes`).
"""

from __future__ import annotations

import json
import logging
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.coco_names import SCHEMES, coco91_id, normalise_name, project_category

log = logging.getLogger(__name__)
FORMATS = ("coco", "yolo-txt", "yolo-json", "sam-json", "sam-dir", "masks")
UNLABELLED_FORMATS = ("sam-json", "sam-dir", "masks")
Box = tuple[float, float, float, float]  # x0, y0, x1, y1 pixels


@dataclass(frozen=True, eq=False)
class RawDetection:
    """One instance as a file gave it.

    name: COCO class name (``normalise_name``) or the file's own name when COCO has none;
    score: confidence in [0, 1] (1.0 where the format has none); bbox: (x0, y0, x1, y1)
    pixels; mask: (H, W) bool or None; source: where in the file it came from.
    """

    name: str
    score: float
    bbox: Box
    mask: np.ndarray | None
    source: str

    @property
    def category(self) -> str | None:
        """The project's category, or None when the method has no use for this class."""
        return project_category(self.name)

    @property
    def coco_id(self) -> int | None:
        return coco91_id(self.name)

    def labelled(self, name: str, score: float | None = None) -> RawDetection:
        return RawDetection(normalise_name(name), self.score if score is None else score,
                            self.bbox, self.mask, self.source)


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ReconError(f"{path}: file not found; expected a detections file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: cannot read the detections file ({err})") from None
    except json.JSONDecodeError as err:
        raise ReconError(f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None


def finite(value: Any, source: object, field: str, expected: str = "a finite number") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not math.isfinite(value):
        raise input_error(source, field, value, expected)
    return float(value)


def xywh_box(value: Any, source: object, field: str) -> Box:
    """[x, y, w, h] (finite, w, h >= 0) -> (x0, y0, x1, y1)."""
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise input_error(source, field, value, "[x, y, w, h] in pixels")
    x, y, w, h = (finite(v, source, field, "[x, y, w, h] of finite numbers") for v in value)
    if w < 0 or h < 0:
        raise input_error(source, field, list(value), "[x, y, w, h] with w, h >= 0")
    return x, y, x + w, y + h


def xyxy_box(value: Any, source: object, field: str) -> Box:
    if not isinstance(value, list | tuple) or len(value) != 4:
        raise input_error(source, field, value, "[x0, y0, x1, y1] in pixels")
    x0, y0, x1, y1 = (finite(v, source, field, "[x0, y0, x1, y1] of finite numbers")
                      for v in value)
    if x1 <= x0 or y1 <= y0:
        raise input_error(source, field, list(value), "[x0, y0, x1, y1] with x0 < x1, y0 < y1")
    return x0, y0, x1, y1


def check_mask_size(size: tuple[int, int], image_shape: tuple[int, int], source: object,
                    field: str) -> None:
    """``size`` (h, w) of a mask must be the photo's (H, W); say why it may not be."""
    if tuple(size) == tuple(image_shape):
        return
    hint = ""
    if tuple(size) == tuple(image_shape)[::-1]:
        hint = " (made on the photo before its EXIF rotation?)"
    elif size[0] * image_shape[1] == size[1] * image_shape[0]:
        hint = " (made on a resized copy of the photo?)"
    raise input_error(source, field, list(size),
                      f"the photo's size [h, w] = {list(image_shape)}{hint}")


def check_rle_counts(rle: dict[str, Any], source: object, field: str) -> None:
    """Uncompressed RLE counts (a list) must be non-negative integers covering h * w pixels."""
    counts = rle["counts"]
    if isinstance(counts, list):
        h, w = (int(v) for v in rle["size"])
        ok = all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in counts)
        if not ok or sum(counts) != h * w:
            raise input_error(source, field, f"{len(counts)} runs", f"uncompressed RLE runs "
                              f"of non-negative integers summing to h * w = {h * w}")
    elif not isinstance(counts, str):
        raise input_error(source, field, type(counts).__name__,
                          "a compressed RLE string or a list of runs")


def infer_format(path: Path) -> str:
    """The format of ``path`` from its structure: a folder with ``metadata.csv`` is
    ``sam-dir``, another folder ``masks``, ``.txt`` ``yolo-txt``; a JSON list whose first
    entry has ``category_id`` is ``coco``, ``box`` ``yolo-json``, ``predicted_iou`` /
    ``stability_score`` ``sam-json``."""
    if path.is_dir():
        return "sam-dir" if (path / "metadata.csv").is_file() else "masks"
    if path.suffix.lower() == ".txt":
        return "yolo-txt"
    data = read_json(path)
    if isinstance(data, dict) and isinstance(data.get("annotations"), list):
        return "coco"
    first = data[0] if isinstance(data, list) and data and isinstance(data[0], dict) else None
    if first is not None:
        if "category_id" in first:
            return "coco"
        if "box" in first:
            return "yolo-json"
        if "predicted_iou" in first or "stability_score" in first:
            return "sam-json"
    raise input_error(path, "(structure)", type(data).__name__,
                      "a recognisable detections file; name its format with "
                      "--detections-format " + "|".join(FORMATS))


def read_detections(path: str | Path, fmt: str | None, image_shape: tuple[int, int], *,
                    coco_ids: str | None = None, image_name: str | None = None,
                    labels: Path | None = None) -> tuple[list[RawDetection], dict[str, Any]]:
    """The detections of ``path`` for a photo of shape (H, W) and what was read (for
    prepare.json). ``labels``: the names file of ``yolo-txt`` (``--labels``); the class-
    agnostic formats are labelled afterwards (`recon.inputs.detections_sam.label_masks`)."""
    from recon.inputs import detections_coco, detections_sam, detections_yolo

    path = Path(path)
    if not path.exists():
        raise ReconError(f"{path}: file not found; expected a detections file")
    if fmt is None:
        fmt = infer_format(path)
    elif fmt not in FORMATS:
        raise input_error("--detections-format", "format", fmt, "one of " + ", ".join(FORMATS))
    if coco_ids is not None and coco_ids not in SCHEMES:
        raise input_error("--coco-ids", "coco-ids", coco_ids, "90 or 80")
    if coco_ids is not None and labels is not None:
        raise ReconError(f"--coco-ids {coco_ids} and --labels {labels} both name the classes; "
                         "give one of them")
    if coco_ids is not None and fmt not in ("coco", "yolo-txt"):
        raise ReconError(f"--coco-ids {coco_ids} numbers the classes of coco and yolo-txt "
                         f"files; {path} is {fmt}, which "
                         + ("names its classes in the file" if fmt == "yolo-json" else
                            "has no classes (label its masks with --boxes or --labels)")
                         + "; drop --coco-ids")
    if fmt == "coco":
        found, info = detections_coco.read_coco(path, image_shape, coco_ids, image_name)
    elif fmt == "yolo-txt":
        found, info = detections_yolo.read_yolo_txt(path, image_shape, labels, coco_ids)
    elif fmt == "yolo-json":
        found, info = detections_yolo.read_yolo_json(path, image_shape)
    elif fmt == "sam-json":
        found, info = detections_sam.read_sam_json(path, image_shape)
    elif fmt == "sam-dir":
        found, info = detections_sam.read_sam_dir(path, image_shape)
    else:
        found, info = detections_sam.read_mask_dir(path, image_shape)
    if not found:
        raise ReconError(f"{path}: no detections for this photo in the {fmt} file; expected "
                         "at least one person or object")
    if fmt not in UNLABELLED_FORMATS:
        warn_unlikely_classes(found, f"{path} ({fmt}, classes: {_scheme_read(info)})")
    return found, {"file": str(path.resolve()), "format": fmt, **info}


def _scheme_read(info: dict[str, Any]) -> str:
    return str(info.get("class_names") or info.get("coco_ids") or "names in the file")


def warn_unlikely_classes(found: list[RawDetection], what: str) -> bool:
    """Log a warning, with the counts per class, when ``found`` holds no person or nothing
    of the classes the method uses: most often the classes were read in the wrong scheme.
    Returns whether it warned."""
    counts = Counter(d.name for d in found)
    people = counts.get("person", 0)
    used = sum(c for name, c in counts.items() if project_category(name) is not None)
    if people:
        return False
    shown = ", ".join(f"{n or '(no class)'} x{c}" for n, c in counts.most_common())
    log.warning("%s: %d people and %d detections of the person + 8 object classes among %d "
                "read (%s); if the photo shows people, the class ids are likely read in the "
                "wrong scheme: COCO's category ids 1-90 need --coco-ids 90 (0-79 is --coco-ids "
                "80), and a --labels file must name each index its detections use",
                what, people, used, len(found), shown)
    return True

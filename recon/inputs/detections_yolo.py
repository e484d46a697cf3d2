"""Ultralytics YOLO outputs (read from ultralytics 8.4's ``engine/results.py``).

``yolo-txt`` (``Results.save_txt`` / ``yolo predict save_txt=True``): one line per instance,
values normalised to [0, 1]::

    cls xc yc w h [conf]            detect: 5 or 6 numbers
    cls x1 y1 x2 y2 ... xn yn [conf]    segment: the polygon replaces the box, n >= 3:
                                        an odd count (>= 7) without conf, even (>= 8) with it

Track ids (``yolo track``) are not read: a single photo has none. ``cls`` is read as
``--coco-ids`` says: ``80`` (the default) COCO's contiguous 0-79, a COCO model's class index;
``90`` COCO's category ids 1-90 (COCO's own annotations converted to YOLO text keep them).
Another model's classes are named by ``--labels`` instead (`read_class_names`). A line
without ``conf`` gets score 1.0.

``yolo-json`` (``Results.summary()``, ``Results.to_json()``, older ``tojson()``): a list of
``{"name", "class", "confidence", "box": {"x1", "y1", "x2", "y2"}, "segments": {"x": [...],
"y": [...]}}``. Coordinates are pixels, or normalised (``normalize=True``) when every box
and polygon coordinate lies in [0, 1] — a sub-pixel box at the image corner being no
detection, that reading is unambiguous. Polygons are rasterised with ``cv2.fillPoly``.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.coco_names import COCO_NAMES, name_of_id, normalise_name
from recon.inputs.detections import RawDetection, finite, read_json

log = logging.getLogger(__name__)


def polygon_mask(xs: np.ndarray, ys: np.ndarray, image_shape: tuple[int, int]) -> np.ndarray:
    """(n,) pixel coordinates of a polygon -> (H, W) bool mask."""
    import cv2

    mask = np.zeros(image_shape, np.uint8)
    points = np.round(np.stack([xs, ys], axis=1)).astype(np.int32)[None]  # (1, n, 2)
    cv2.fillPoly(mask, points, 1)
    return mask.astype(bool)


def _polygon_box(xs: np.ndarray, ys: np.ndarray) -> tuple[float, float, float, float]:
    return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


def read_class_names(path: Path) -> dict[int, str | None]:
    """``--labels`` for yolo-txt: class index -> name, None for an index of no class.

    A JSON list names the indices 0, 1, ... in order; a JSON object ``{index: name}`` names
    the indices its keys say, gaps allowed (``{"1": "person", "2": "bicycle", "4": ...}`` for
    COCO's 1-90 ids); a text file names 0, 1, ... one a line, as ``model.names``. ``null``
    names no class: its detections are dropped and counted. A detection whose index the file
    does not name is an error."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: cannot read the labels file ({err})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        data = _name_lines(text, path)
    if isinstance(data, list):
        data = {str(k): name for k, name in enumerate(data)}
    if not isinstance(data, dict) or not data:
        raise input_error(path, "(top level)", type(data).__name__, "the model's class names: "
                          "a list, {index: name} or one a line")
    table: dict[int, str | None] = {}
    for key, name in data.items():
        if not key.strip().isdigit():
            raise input_error(path, "(keys)", key, "class indices 0, 1, 2, ...")
        if name is not None and (not isinstance(name, str) or not name.strip()):
            raise input_error(path, f"[{key}]", name, "a class name, or null for no class")
        table[int(key)] = None if name is None else normalise_name(name)
    return table


def _name_lines(text: str, path: Path) -> list[str]:
    lines = [line.strip() for line in text.rstrip().splitlines()]
    for k, line in enumerate(lines):
        if not line:
            raise input_error(path, f"line {k + 1}", line, "a class name (line k names class "
                              "index k - 1; a blank line would shift the classes after it)")
    return lines


def class_namer(labels: Path | None, coco_ids: str | None
                ) -> tuple[str, Callable[[int, Path, str], str | None]]:
    """What names yolo-txt's ``cls`` and the function ``(cls, file, field) -> name`` (None:
    no class): ``--labels`` when given, else COCO's ids as ``--coco-ids`` says (80 when
    left out)."""
    if labels is None and coco_ids is not None:
        return f"COCO {'1-90' if coco_ids == '90' else '0-79'} (--coco-ids {coco_ids})", \
            lambda cls, source, field: name_of_id(cls, coco_ids, source, field)
    if labels is None:
        def default(cls: int, source: Path, field: str) -> str:
            if cls >= len(COCO_NAMES):
                raise input_error(source, field, cls, "a COCO class index 0-79 (yolo-txt's "
                                  "default; --coco-ids 90 reads COCO's category ids 1-90, "
                                  "--labels names another model's classes)")
            return COCO_NAMES[cls]

        return "COCO 0-79", default
    table = read_class_names(labels)
    shown = _ranges(sorted(table))

    def name(cls: int, source: Path, field: str) -> str | None:
        if cls not in table:
            raise input_error(source, field, cls, f"a class index that {labels} names "
                              f"({shown}); add it there, null for no class")
        return table[cls]

    return "labels file", name


def _ranges(indices: list[int]) -> str:
    """[0, 1, 2, 5, 7, 8] -> '0-2, 5, 7-8'."""
    runs: list[list[int]] = []
    for i in indices:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def _txt_line(tokens: list[str], path: Path, line_no: int, namer: Callable,
              image_shape: tuple[int, int]) -> RawDetection | None:
    where = f"line {line_no}"
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise input_error(path, where, " ".join(tokens)[:60], "numbers") from None
    if not np.isfinite(values).all():
        raise input_error(path, where, " ".join(tokens)[:60], "finite numbers")
    cls = values[0]
    if cls != int(cls) or cls < 0:
        raise input_error(path, f"{where}.cls", tokens[0], "a class index 0, 1, 2, ...")
    name = namer(int(cls), path, f"{where}.cls")
    h, w = image_shape
    n = len(values)
    if n in (5, 6):
        xc, yc, bw, bh = values[1:5]
        score = values[5] if n == 6 else 1.0
        coords, box, mask = values[1:5], ((xc - bw / 2) * w, (yc - bh / 2) * h,
                                          (xc + bw / 2) * w, (yc + bh / 2) * h), None
    elif n >= 7:
        coords = values[1:] if n % 2 == 1 else values[1:-1]
        score = 1.0 if n % 2 == 1 else values[-1]
        xs, ys = np.asarray(coords[0::2]) * w, np.asarray(coords[1::2]) * h
        box, mask = _polygon_box(xs, ys), polygon_mask(xs, ys, image_shape)
    else:
        raise input_error(path, where, " ".join(tokens), "cls xc yc w h [conf] or cls x1 y1 "
                          "... xn yn [conf] (n >= 3)")
    if min(coords) < -0.01 or max(coords) > 1.01:
        raise input_error(path, where, " ".join(tokens)[:60],
                          "coordinates normalised to [0, 1] (save_txt's convention)")
    if name is None:
        return None
    return RawDetection(name, score, box, mask, f"yolo-txt line {line_no}")


def read_yolo_txt(path: Path, image_shape: tuple[int, int], labels: Path | None,
                  coco_ids: str | None = None) -> tuple[list[RawDetection], dict[str, Any]]:
    """The lines of ``path``, classes named by ``labels`` or ``coco_ids`` (`class_namer`);
    lines of an index the labels file calls null are dropped and counted."""
    what, namer = class_namer(labels, coco_ids)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: cannot read the detections file ({err})") from None
    read = [_txt_line(line.split(), path, k + 1, namer, image_shape)
            for k, line in enumerate(lines) if line.strip()]
    found = [d for d in read if d is not None]
    if len(found) < len(read):
        log.info("%s: %d of %d detections dropped: %s names their class null", path,
                 len(read) - len(found), len(read), labels)
    return found, {"class_names": what, "dropped_unlabelled": len(read) - len(found)}


def _coords(row: dict[str, Any], path: Path, k: int) -> tuple[list[float], np.ndarray,
                                                              np.ndarray]:
    box = row.get("box")
    if not isinstance(box, dict) or not all(key in box for key in ("x1", "y1", "x2", "y2")):
        raise input_error(path, f"[{k}].box", box, "{'x1', 'y1', 'x2', 'y2'}")
    xyxy = [finite(box[key], path, f"[{k}].box.{key}") for key in ("x1", "y1", "x2", "y2")]
    seg = row.get("segments") or {}
    if not isinstance(seg, dict):
        raise input_error(path, f"[{k}].segments", seg, "{'x': [...], 'y': [...]}")
    xs, ys = (np.asarray([finite(v, path, f"[{k}].segments.{a}") for v in seg.get(a, [])])
              for a in ("x", "y"))
    if len(xs) != len(ys):
        raise input_error(path, f"[{k}].segments", (len(xs), len(ys)), "as many x as y")
    return xyxy, xs, ys


def read_yolo_json(path: Path, image_shape: tuple[int, int]
                   ) -> tuple[list[RawDetection], dict[str, Any]]:
    rows = read_json(path)
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise input_error(path, "(top level)", type(rows).__name__,
                          "a list of Results.summary() rows")
    parsed = [_coords(r, path, k) for k, r in enumerate(rows)]
    flat = [v for xyxy, xs, ys in parsed for v in (*xyxy, *xs, *ys)]
    normalised = bool(flat) and min(flat) >= 0.0 and max(flat) <= 1.0
    h, w = image_shape
    sx, sy = (w, h) if normalised else (1.0, 1.0)
    found = []
    for k, (row, (xyxy, xs, ys)) in enumerate(zip(rows, parsed, strict=True)):
        name = row.get("name")
        if not isinstance(name, str):
            cls = row.get("class")
            if not isinstance(cls, int) or not 0 <= cls < len(COCO_NAMES):
                raise input_error(path, f"[{k}].name", name, "a class name (or a COCO class)")
            name = COCO_NAMES[cls]
        score = finite(row.get("confidence", 1.0), path, f"[{k}].confidence")
        box = (xyxy[0] * sx, xyxy[1] * sy, xyxy[2] * sx, xyxy[3] * sy)
        if not (box[0] < box[2] and box[1] < box[3]):
            raise input_error(path, f"[{k}].box", xyxy, "x1 < x2 and y1 < y2")
        mask = polygon_mask(xs * sx, ys * sy, image_shape) if len(xs) >= 3 else None
        found.append(RawDetection(normalise_name(name), score, box, mask, f"yolo-json[{k}]"))
    return found, {"normalised": normalised}

"""Ultralytics YOLO outputs (read from ultralytics 8.4's ``engine/results.py``).

``yolo-txt`` (``Results.save_txt`` / ``yolo predict save_txt=True``): one line per instance,
values normalised to [0, 1]::

    cls xc yc w h [conf]            detect: 5 or 6 numbers
    cls x1 y1 x2 y2 ... xn yn [conf]    segment: the polygon replaces the box, n >= 3:
                                        an odd count (>= 7) without conf, even (>= 8) with it

Track ids (``yolo track``) are not read: a single photo has none. ``cls`` is the model's
class index: COCO's contiguous 0-79 for COCO models, else name the classes with ``--labels``
(a JSON list in class order, a JSON object ``{index: name}``, or a text file with one name a
line, as ``model.names``). A line without ``conf`` gets score 1.0.

``yolo-json`` (``Results.summary()``, ``Results.to_json()``, older ``tojson()``): a list of
``{"name", "class", "confidence", "box": {"x1", "y1", "x2", "y2"}, "segments": {"x": [...],
"y": [...]}}``. Coordinates are pixels, or normalised (``normalize=True``) when every box
and polygon coordinate lies in [0, 1] — a sub-pixel box at the image corner being no
detection, that reading is unambiguous. Polygons are rasterised with ``cv2.fillPoly``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.inputs.coco_names import COCO_NAMES, normalise_name
from recon.inputs.detections import RawDetection, finite, read_json


def polygon_mask(xs: np.ndarray, ys: np.ndarray, image_shape: tuple[int, int]) -> np.ndarray:
    """(n,) pixel coordinates of a polygon -> (H, W) bool mask."""
    import cv2

    mask = np.zeros(image_shape, np.uint8)
    points = np.round(np.stack([xs, ys], axis=1)).astype(np.int32)[None]  # (1, n, 2)
    cv2.fillPoly(mask, points, 1)
    return mask.astype(bool)


def _polygon_box(xs: np.ndarray, ys: np.ndarray) -> tuple[float, float, float, float]:
    return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


def read_class_names(path: Path | None) -> tuple[str, ...]:
    """``--labels`` for yolo-txt: the model's class names in class order (COCO's by default)."""
    if path is None:
        return COCO_NAMES
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ReconError(f"{path}: cannot read the labels file ({err.strerror})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        data = [line.strip() for line in text.splitlines() if line.strip()]
    if isinstance(data, dict):
        try:
            data = [data[k] for k in sorted(data, key=int)]
        except (ValueError, TypeError):
            raise input_error(path, "(keys)", list(data)[:5], "class indices 0, 1, ...") \
                from None
    if not isinstance(data, list) or not data or not all(isinstance(n, str) for n in data):
        raise input_error(path, "(top level)", type(data).__name__,
                          "the model's class names: a list, {index: name} or one a line")
    return tuple(normalise_name(n) for n in data)


def _txt_line(tokens: list[str], path: Path, line_no: int, names: tuple[str, ...],
              image_shape: tuple[int, int]) -> RawDetection:
    where = f"line {line_no}"
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise input_error(path, where, " ".join(tokens)[:60], "numbers") from None
    if not np.isfinite(values).all():
        raise input_error(path, where, " ".join(tokens)[:60], "finite numbers")
    cls = values[0]
    if cls != int(cls) or not 0 <= cls < len(names):
        raise input_error(path, f"{where}.cls", tokens[0],
                          f"a class index 0-{len(names) - 1} (--labels names the classes)")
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
    return RawDetection(names[int(cls)], score, box, mask, f"yolo-txt line {line_no}")


def read_yolo_txt(path: Path, image_shape: tuple[int, int], labels: Path | None
                  ) -> tuple[list[RawDetection], dict[str, Any]]:
    names = read_class_names(labels)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: cannot read the detections file ({err})") from None
    found = [_txt_line(line.split(), path, k + 1, names, image_shape)
             for k, line in enumerate(lines) if line.strip()]
    return found, {"class_names": "labels file" if labels else "COCO 0-79"}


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

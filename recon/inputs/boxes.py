"""The boxes file (``--boxes``): what a user, or any detector, says is where, without masks::

    [{"category": "person", "bbox": [x0, y0, x1, y1]},
     {"category": "bench", "bbox": [...], "score": 0.8}]

``category``: a project category or any COCO class name (``tennis_racket`` or ``tennis
racket``); ``bbox``: pixels of the photo as shown (EXIF orientation applied), x1/y1
exclusive; ``score``: optional, 1.0 by default. Boxes are clipped to the photo; a box
entirely outside it is an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from recon.errors import input_error
from recon.inputs.coco_names import normalise_name
from recon.inputs.detections import Box, finite, read_json, xyxy_box


@dataclass(frozen=True)
class BoxEntry:
    name: str  # normalised (COCO spelling)
    bbox: Box
    score: float = 1.0


def read_boxes(path: str | Path, image_shape: tuple[int, int]) -> list[BoxEntry]:
    """The boxes of ``path`` clipped to an image of shape (H, W)."""
    path = Path(path)
    data = read_json(path)
    if not isinstance(data, list) or not data:
        raise input_error(path, "(top level)", data if not isinstance(data, list) else [],
                          "a non-empty list of {'category': ..., 'bbox': [x0, y0, x1, y1]}")
    h, w = image_shape
    out = []
    for k, entry in enumerate(data):
        if not isinstance(entry, dict):
            raise input_error(path, f"[{k}]", entry, "an object {'category', 'bbox'}")
        name = entry.get("category")
        if not isinstance(name, str) or not name.strip():
            raise input_error(path, f"[{k}].category", name, "a category name, e.g. 'person'")
        x0, y0, x1, y1 = xyxy_box(entry.get("bbox"), path, f"[{k}].bbox")
        clipped = (max(x0, 0.0), max(y0, 0.0), min(x1, float(w)), min(y1, float(h)))
        if clipped[2] - clipped[0] < 1 or clipped[3] - clipped[1] < 1:
            raise input_error(path, f"[{k}].bbox", entry["bbox"],
                              f"a box inside the {w}x{h} photo")
        score = finite(entry.get("score", 1.0), path, f"[{k}].score")
        out.append(BoxEntry(normalise_name(name), clipped, score))
    return out

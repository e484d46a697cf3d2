"""The camera file of a scene folder, ``camera.json`` (``recon-camera/1``).

A photograph's intrinsics as far as they are known: from EXIF, from the user, or PHOSA's rule
(f = the long image side, principal point at the centre)::

    {"format": "recon-camera/1", "width": 640, "height": 480,
     "f": 553.1, "cx": 320.0, "cy": 240.0,
     "source": "exif" | "option" | "default" | "synthetic"}

``f``, ``cx`` and ``cy`` are in pixels of the ``width`` x ``height`` image, OpenCV convention
(pixel centres at integer coordinates). ``source`` says where ``f`` came from; the benchmark
writes ``synthetic`` (the true intrinsics, what EXIF would give for a photo).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from recon.errors import ReconError, input_error
from recon.scene import Camera

FORMAT = "recon-camera/1"
SOURCES = ("exif", "option", "default", "synthetic")


def write_camera(path: str | Path, camera: Camera, source: str) -> Path:
    """Write ``camera`` to ``path``; ``source`` is one of :data:`SOURCES`."""
    if source not in SOURCES:
        raise input_error(path, "source", source, "one of " + ", ".join(SOURCES))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"format": FORMAT, "width": int(camera.width), "height": int(camera.height),
           "f": float(camera.f), "cx": float(camera.cx), "cy": float(camera.cy),
           "source": source}
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path


def read_camera(path: str | Path) -> tuple[Camera, str]:
    """The camera and where its focal length came from; a malformed file raises ReconError
    naming the file and the field."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ReconError(f"{path}: file not found; expected a {FORMAT} camera file") from None
    except json.JSONDecodeError as err:
        raise ReconError(f"{path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        value = doc.get("format") if isinstance(doc, dict) else doc
        raise input_error(path, "format", value, f"'{FORMAT}'")
    for key in ("width", "height"):
        value = doc.get(key)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise input_error(path, key, value, "a positive integer (pixels)")
    for key in ("f", "cx", "cy"):
        value = doc.get(key)
        if not isinstance(value, int | float) or isinstance(value, bool) \
                or not math.isfinite(value):
            raise input_error(path, key, value, "a finite number (pixels)")
    if doc["f"] <= 0:
        raise input_error(path, "f", doc["f"], "a positive focal length in pixels")
    source = doc.get("source", "default")
    if source not in SOURCES:
        raise input_error(path, "source", source, "one of " + ", ".join(SOURCES))
    camera = Camera(f=float(doc["f"]), cx=float(doc["cx"]), cy=float(doc["cy"]),
                    width=doc["width"], height=doc["height"])
    return camera, source

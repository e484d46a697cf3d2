"""A photograph as the method sees it: RGB pixels the right way up and a pinhole camera.

Orientation: the EXIF ``Orientation`` tag (0x0112) is applied (Pillow's ``exif_transpose``),
as Detectron2's ``read_image``, OpenCV's ``imread`` (used by Ultralytics and SAM's script)
and image viewers do, so detections made on the photo line up with ``image.png``.

Focal length, first that applies (``source`` in camera.json):

1. ``--focal PX`` given: that value (``option``); it overrides EXIF, which is logged;
2. EXIF ``FocalLength`` (mm) with ``FocalPlaneXResolution`` / ``FocalPlaneResolutionUnit``
   (sensor pixels per inch, cm, mm or um): ``f_px = f_mm * res_x / unit_mm``, times
   ``W_stored / PixelXDimension`` when the stored image was resized after capture
   (``exif``). The focal-plane resolution is along the sensor's x axis, i.e. the stored
   (un-rotated) image width; pixels are taken as square;
3. EXIF ``FocalLengthIn35mmFilm`` (mm): the 35 mm equivalent is defined over the frame
   diagonal (36 x 24 mm, 43.27 mm), so ``f_px = f35 * hypot(W, H) / hypot(36, 24)``
   (``exif``);
4. PHOSA's rule, f = the long image side (``default``).

The principal point is the image centre ((W - 1) / 2 would be the pixel-centre convention;
the project's cameras use W / 2 throughout, as ``Camera.default`` does).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.scene import Camera

log = logging.getLogger(__name__)

EXIF_IFD = 0x8769
TAG_ORIENTATION = 0x0112
TAG_FOCAL_LENGTH = 0x920A
TAG_FOCAL_35MM = 0xA405
TAG_FOCAL_PLANE_X_RES = 0xA20E
TAG_FOCAL_PLANE_UNIT = 0xA210
TAG_PIXEL_X_DIMENSION = 0xA002
UNIT_MM = {2: 25.4, 3: 10.0, 4: 1.0, 5: 0.001}  # FocalPlaneResolutionUnit: inch, cm, mm, um
FULL_FRAME_DIAGONAL_MM = math.hypot(36.0, 24.0)


@dataclass(frozen=True)
class Photo:
    """image: (H, W, 3) uint8 RGB, EXIF orientation applied; camera: its pinhole camera;
    focal_source: camera.json's ``source``; details: what was read, for prepare.json."""

    image: np.ndarray
    camera: Camera
    focal_source: str
    details: dict[str, Any] = field(default_factory=dict)


def _number(value: Any) -> float | None:
    """An EXIF rational / number as a finite positive float, else None."""
    try:
        number = float(value)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return number if math.isfinite(number) and number > 0 else None


def exif_focal_px(exif_ifd: dict[int, Any], stored_size: tuple[int, int],
                  oriented_size: tuple[int, int]) -> tuple[float, str] | None:
    """The focal length in pixels from EXIF tags (module docstring rules 2 and 3) and a note
    of how it was found; None when the tags do not give one.

    stored_size: (W, H) of the image as stored (before orientation); oriented_size: after.
    """
    focal_mm = _number(exif_ifd.get(TAG_FOCAL_LENGTH))
    res_x = _number(exif_ifd.get(TAG_FOCAL_PLANE_X_RES))
    unit = exif_ifd.get(TAG_FOCAL_PLANE_UNIT, 2)
    if focal_mm and res_x and unit in UNIT_MM:
        f_px = focal_mm * res_x / UNIT_MM[unit]
        pixel_x = _number(exif_ifd.get(TAG_PIXEL_X_DIMENSION))
        note = f"FocalLength {focal_mm:g} mm x FocalPlaneXResolution {res_x:g}/unit {unit}"
        if pixel_x and round(pixel_x) != stored_size[0]:
            f_px *= stored_size[0] / pixel_x
            note += f", resized from PixelXDimension {pixel_x:g} to {stored_size[0]} px"
        return f_px, note
    f35 = _number(exif_ifd.get(TAG_FOCAL_35MM))
    if f35:
        f_px = f35 * math.hypot(*oriented_size) / FULL_FRAME_DIAGONAL_MM
        return f_px, f"FocalLengthIn35mmFilm {f35:g} mm over the 43.27 mm diagonal"
    return None


def _to_rgb(img, path: Path) -> np.ndarray:
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):  # 16-bit grey PNG
        grey = np.asarray(img, dtype=np.float64)
        top = 65535.0 if grey.max() > 255 else 255.0
        grey = np.clip(np.round(grey / top * 255.0), 0, 255).astype(np.uint8)
        return np.repeat(grey[..., None], 3, axis=2)
    if img.mode != "RGB":
        img = img.convert("RGB")  # grey, palette, CMYK; alpha is dropped
    array = np.asarray(img, dtype=np.uint8)
    if array.ndim != 3 or array.shape[2] != 3 or 0 in array.shape:
        raise input_error(path, "image", array.shape, "an RGB, grey or palette image")
    return np.ascontiguousarray(array)


def load_photo(path: str | Path, focal: float | None = None) -> Photo:
    """Read a JPEG/PNG (any size), apply its EXIF orientation and choose its camera."""
    from PIL import Image, ImageOps, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a JPEG or PNG photograph")
    if focal is not None and not (math.isfinite(focal) and focal > 0):
        raise input_error("--focal", "focal", focal, "a positive focal length in pixels")
    try:
        with Image.open(path) as img:
            img.load()
            exif = img.getexif()
            stored = img.size
            oriented = ImageOps.exif_transpose(img)
            image = _to_rgb(oriented, path)
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, SyntaxError,
            ValueError) as err:
        raise input_error(path, "image", path.name, f"a readable JPEG or PNG image ({err})") \
            from None
    height, width = image.shape[:2]
    orientation = int(exif.get(TAG_ORIENTATION, 1) or 1)
    details: dict[str, Any] = {"path": str(path.resolve()), "width": width, "height": height,
                               "stored_size": list(stored), "exif_orientation": orientation}
    found = exif_focal_px(dict(exif.get_ifd(EXIF_IFD)), stored, (width, height))
    if found is not None:
        details["exif_focal_px"], details["exif_focal"] = round(found[0], 3), found[1]
    if focal is not None:
        f, source = float(focal), "option"
        if found is not None:
            log.info("%s: --focal %.1f px overrides the EXIF focal length %.1f px (%s)", path,
                     focal, found[0], found[1])
    elif found is not None:
        f, source = found[0], "exif"
    else:
        f, source = float(max(width, height)), "default"
    camera = Camera(f=f, cx=width / 2, cy=height / 2, width=width, height=height)
    log.info("%s: %dx%d, EXIF orientation %d, f = %.1f px (%s)", path.name, width, height,
             orientation, f, source)
    return Photo(image, camera, source, details)

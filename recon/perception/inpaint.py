"""Inpainters: fill a masked region of an RGB image from its surroundings.

The `Inpainter` protocol is the seam for learned inpainters (LaMa, EdgeConnect, ...): an
object with a ``name``, a JSON-able ``params`` mapping (both go into the disk-cache key, so
give every distinct model or setting a distinct value, e.g. a weights checksum) and
``inpaint(image, mask)`` returning an image of the same shape. Wrap the model's own
pre/post-processing (resizing, padding to a multiple of 8, float conversion) inside
``inpaint``; the caller only sees uint8 RGB in and out.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np

from recon.errors import input_error


@runtime_checkable
class Inpainter(Protocol):
    """Fills ``mask`` pixels of ``image``.

    ``inpaint(image (H, W, 3) uint8 RGB, mask (H, W) bool) -> (H, W, 3) uint8 RGB``; pixels
    outside the mask are returned unchanged.
    """

    @property
    def name(self) -> str: ...

    @property
    def params(self) -> dict[str, Any]: ...

    def inpaint(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray: ...


def _check_pair(image: np.ndarray, mask: np.ndarray) -> None:
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise input_error("inpaint", "image", (image.shape, str(image.dtype)),
                          "an (H, W, 3) uint8 RGB array")
    if mask.shape != image.shape[:2]:
        raise input_error("inpaint", "mask", mask.shape, f"shape {image.shape[:2]}")


class OpenCVInpainter:
    """``cv2.inpaint`` with the Telea (fast marching) or Navier–Stokes method."""

    METHODS = {"telea": cv2.INPAINT_TELEA, "ns": cv2.INPAINT_NS}

    def __init__(self, method: str = "telea", radius: float = 5.0):
        if method not in self.METHODS:
            raise input_error("inpainter", "method", method, f"one of {sorted(self.METHODS)}")
        if not radius > 0:
            raise input_error("inpainter", "radius", radius, "a positive number of pixels")
        self.method = method
        self.radius = float(radius)

    @property
    def name(self) -> str:
        return self.method

    @property
    def params(self) -> dict[str, Any]:
        return {"radius": self.radius}

    def inpaint(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray:
        _check_pair(image, mask)
        if not mask.any():
            return image.copy()
        # Channels are filled independently, so RGB order needs no conversion.
        return cv2.inpaint(np.ascontiguousarray(image), mask.astype(np.uint8),
                           self.radius, self.METHODS[self.method])


class BiharmonicInpainter:
    """scikit-image's biharmonic inpainting, solved only on the mask's bounding box plus
    ``margin`` pixels (the solve is a sparse system over the cropped pixels; on a whole
    image it takes seconds)."""

    def __init__(self, margin: int = 8):
        if margin < 1:
            raise input_error("inpainter", "margin", margin, "an integer >= 1")
        self.margin = int(margin)

    @property
    def name(self) -> str:
        return "biharmonic"

    @property
    def params(self) -> dict[str, Any]:
        return {"margin": self.margin}

    def inpaint(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray:
        from skimage.restoration import inpaint_biharmonic

        _check_pair(image, mask)
        out = image.copy()
        ys, xs = np.nonzero(mask)
        if len(xs) == 0:
            return out
        h, w = mask.shape
        y0, y1 = max(ys.min() - self.margin, 0), min(ys.max() + 1 + self.margin, h)
        x0, x1 = max(xs.min() - self.margin, 0), min(xs.max() + 1 + self.margin, w)
        crop = image[y0:y1, x0:x1].astype(np.float64) / 255.0
        filled = inpaint_biharmonic(crop, mask[y0:y1, x0:x1], channel_axis=-1)
        filled = np.clip(np.rint(filled * 255.0), 0, 255).astype(np.uint8)
        region = mask[y0:y1, x0:x1]
        out[y0:y1, x0:x1][region] = filled[region]
        return out


INPAINTER_NAMES = ("telea", "ns", "biharmonic", "exemplar")


def make_inpainter(name: str, **params: Any) -> Inpainter:
    """Build an inpainter by name: ``"telea"`` / ``"ns"`` (``radius``, default 5),
    ``"biharmonic"`` (``margin``, default 8) or ``"exemplar"`` (``patch``, ``search``; see
    ``recon.perception.inpaint_exemplar``)."""
    try:
        if name in OpenCVInpainter.METHODS:
            return OpenCVInpainter(name, **params)
        if name == "biharmonic":
            return BiharmonicInpainter(**params)
        if name == "exemplar":
            from recon.perception.inpaint_exemplar import ExemplarInpainter

            return ExemplarInpainter(**params)
    except TypeError as exc:  # an unknown keyword
        raise input_error("inpainter", "params", params, f"the parameters of '{name}'") from exc
    raise input_error("inpainter", "name", name, f"one of {list(INPAINTER_NAMES)}")

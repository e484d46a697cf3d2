"""The detection record and the `Detector` protocol every instance segmenter implements."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from recon.categories import OBJECT_CATEGORIES, PERSON
from recon.errors import input_error

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels (x1, y1 exclusive)
KNOWN_CATEGORIES: tuple[str, ...] = (PERSON, *OBJECT_CATEGORIES)


@dataclass(frozen=True, eq=False)
class Detection:
    """One detected instance.

    ``category`` is ``"person"`` or one of ``recon.categories.OBJECT_CATEGORIES``;
    ``bbox`` is (x0, y0, x1, y1) in pixels of the image it was detected on; ``mask`` is the
    (H, W) bool visible mask of that image.
    """

    category: str
    score: float
    bbox: Box
    mask: np.ndarray  # (H, W) bool

    def __post_init__(self) -> None:
        if self.category not in KNOWN_CATEGORIES:
            raise input_error("detection", "category", self.category,
                              f"one of {list(KNOWN_CATEGORIES)}")
        if not math.isfinite(float(self.score)):
            raise input_error("detection", "score", self.score, "a finite number")
        if len(self.bbox) != 4 or not self.bbox[0] <= self.bbox[2] or \
                not self.bbox[1] <= self.bbox[3]:
            raise input_error("detection", "bbox", self.bbox, "(x0, y0, x1, y1), x0<=x1, y0<=y1")
        if not isinstance(self.mask, np.ndarray) or self.mask.ndim != 2 or \
                self.mask.dtype != np.bool_:
            shown = getattr(self.mask, "shape", type(self.mask).__name__)
            raise input_error("detection", "mask", shown, "a 2-D bool numpy array")

    @property
    def is_person(self) -> bool:
        return self.category == PERSON

    def shifted(self, dx: int, dy: int, full_shape: tuple[int, int]) -> Detection:
        """This detection, made on a crop whose top-left corner is (dx, dy) of a larger image
        of shape ``full_shape`` (H, W), expressed in the larger image's pixels."""
        full = np.zeros(full_shape, dtype=bool)
        h, w = self.mask.shape
        full[dy:dy + h, dx:dx + w] = self.mask
        x0, y0, x1, y1 = self.bbox
        return Detection(self.category, self.score, (x0 + dx, y0 + dy, x1 + dx, y1 + dy), full)


@runtime_checkable
class Detector(Protocol):
    """Anything that finds people and objects in an RGB image.

    ``detect(image)`` takes an (H, W, 3) uint8 RGB image and returns its instances, each mask
    of shape (H, W). An implementation must accept any image size, because re-detection runs
    on inpainted crops.
    """

    def detect(self, image: np.ndarray) -> list[Detection]: ...


def check_rgb_image(image: object, source: str = "image") -> np.ndarray:
    """Return ``image`` if it is an (H, W, 3) uint8 array, else raise ReconError."""
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3 \
            or image.dtype != np.uint8 or image.shape[0] == 0 or image.shape[1] == 0:
        shown = (getattr(image, "shape", type(image).__name__), str(getattr(image, "dtype", "")))
        raise input_error(source, "image", shown, "an (H, W, 3) uint8 RGB array")
    return image

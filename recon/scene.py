"""Camera, instances and scenes, and the `recon-scene/1` exchange format.

Conventions (OpenCV): x right, y down, z forward, metres; pinhole camera with focal length
``f`` and principal point ``(cx, cy)`` in pixels. A scene folder holds ``scene.json``,
optionally ``image.png``, and ``meshes/<instance_id>.ply`` in camera coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from recon.errors import ReconError

FORMAT = "recon-scene/1"
Kind = Literal["human", "object"]


@dataclass(frozen=True)
class Camera:
    """Pinhole camera in the OpenCV convention; intrinsics in pixels of a width x height image."""

    f: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def default(cls, width: int = 640, height: int = 480) -> Camera:
        """PHOSA-style camera: focal length equal to the long image side, centred."""
        return cls(f=float(max(width, height)), cx=width / 2, cy=height / 2,
                   width=width, height=height)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the usual name
        return np.array([[self.f, 0, self.cx], [0, self.f, self.cy], [0, 0, 1]], dtype=np.float64)

    def scaled(self, factor: float) -> Camera:
        """The same camera for the image resized by ``factor`` (pixel-centre convention)."""
        w, h = round(self.width * factor), round(self.height * factor)
        sx, sy = w / self.width, h / self.height
        return Camera(f=self.f * sx, cx=(self.cx + 0.5) * sx - 0.5, cy=(self.cy + 0.5) * sy - 0.5,
                      width=w, height=h)

    def scaled_to(self, long_side: int) -> Camera:
        """The same camera for the image resized so its long side is ``long_side`` pixels."""
        return self.scaled(long_side / max(self.width, self.height))

    def crop(self, x0: float, y0: float, size: float, out_size: int) -> Camera:
        """Camera of the square crop [x0, x0+size) x [y0, y0+size) resampled to
        ``out_size`` pixels (PHOSA fits object silhouettes in such crops)."""
        s = out_size / size
        return Camera(f=self.f * s, cx=(self.cx + 0.5 - x0) * s - 0.5,
                      cy=(self.cy + 0.5 - y0) * s - 0.5, width=out_size, height=out_size)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points -> (N, 2) pixel coordinates."""
        z = points[:, 2:3]
        return np.concatenate([self.f * points[:, :1] / z + self.cx,
                               self.f * points[:, 1:2] / z + self.cy], axis=1)


@dataclass
class Instance:
    """One person or object: its mesh in camera coordinates and its visible mask."""

    id: str
    kind: Kind
    category: str
    vertices: np.ndarray  # (V, 3) float32, camera frame, metres
    faces: np.ndarray  # (F, 3) int64
    mask: np.ndarray | None = None  # (H, W) bool, the VISIBLE mask
    bbox: tuple[float, float, float, float] | None = None  # x0, y0, x1, y1 in pixels
    score: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass
class Scene:
    camera: Camera
    instances: list[Instance]
    image: np.ndarray | None = None  # (H, W, 3) uint8 RGB
    meta: dict[str, Any] = field(default_factory=dict)

    def humans(self) -> list[Instance]:
        return [i for i in self.instances if i.kind == "human"]

    def objects(self) -> list[Instance]:
        return [i for i in self.instances if i.kind == "object"]

    def get(self, instance_id: str) -> Instance:
        for inst in self.instances:
            if inst.id == instance_id:
                return inst
        raise ReconError(f"scene has no instance '{instance_id}'")

    def with_instances(self, instances: list[Instance]) -> Scene:
        return replace(self, instances=instances)


def mask_bbox(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Tight box [x0, y0, x1, y1) of a boolean mask, or None when it is empty."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)


def encode_mask(mask: np.ndarray) -> dict[str, Any]:
    """Boolean (H, W) mask -> COCO RLE with a JSON-ready ``counts`` string."""
    from pycocotools import mask as coco_mask

    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(rle["size"][0]), int(rle["size"][1])], "counts": rle["counts"].decode()}


def decode_mask(rle: dict[str, Any]) -> np.ndarray:
    """COCO RLE (compressed string or uncompressed list counts) -> boolean (H, W) mask."""
    from pycocotools import mask as coco_mask

    counts = rle["counts"]
    h, w = (int(v) for v in rle["size"])
    if isinstance(counts, list):
        rle = coco_mask.frPyObjects({"size": [h, w], "counts": counts}, h, w)
    else:
        rle = {"size": [h, w], "counts": counts.encode() if isinstance(counts, str) else counts}
    return coco_mask.decode(rle).astype(bool)

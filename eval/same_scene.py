"""Is a ground truth the truth of the scene being scored? `recon-eval --gt` refuses one that
is not, rather than scoring a reconstruction against another photo's people and objects.

- The image sizes must agree.
- Where both carry their image, the image decides: the two grey thumbnails
  (``THUMB`` x ``THUMB`` pixels, area-averaged) may differ by more than ``PIXEL_TOL`` grey
  levels in at most ``CHANGED_TOL`` of their pixels. Re-encoding (PNG, JPEG at the usual
  qualities) moves thumbnail pixels by a level or two; another scene moves many by tens.
  Instance counts may then differ: a method that missed or added an instance is scored, its
  unmatched instances taking no part in the ground-truth metrics.
- Where one of them has no image, the instance counts are what is left to tell: for each
  kind the scene holds (human, object) the ground truth must hold as many. A kind the scene
  has none of is not compared (a people-only method scored against people and objects).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from recon.errors import ReconError
from recon.scene import Scene

THUMB = 32
PIXEL_TOL = 12.0  # grey levels of 255
CHANGED_TOL = 0.02  # fraction of thumbnail pixels


def grey_thumbnail(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (THUMB, THUMB) float grey levels, area-averaged."""
    import cv2

    grey = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    return cv2.resize(grey, (THUMB, THUMB), interpolation=cv2.INTER_AREA).astype(np.float64)


def changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """Share of thumbnail pixels of images ``a`` and ``b`` (same size) differing by more than
    ``PIXEL_TOL`` grey levels."""
    return float((np.abs(grey_thumbnail(a) - grey_thumbnail(b)) > PIXEL_TOL).mean())


def check_same_scene(scene: Scene, gt: Scene, scene_name: str, gt_name: str) -> None:
    """Raise ReconError, naming both, when ``gt`` is not the ground truth of ``scene``."""
    size = (scene.camera.width, scene.camera.height)
    gt_size = (gt.camera.width, gt.camera.height)
    if size != gt_size:
        raise ReconError(f"ground truth {gt_name}: image size {gt_size[0]}x{gt_size[1]}; "
                         f"expected {size[0]}x{size[1]}, the size of {scene_name}: the ground "
                         "truth of another photo")
    if scene.image is not None and gt.image is not None:
        changed = changed_fraction(scene.image, gt.image)
        if changed > CHANGED_TOL:
            raise ReconError(
                f"ground truth {gt_name}: its image is not the image of {scene_name} "
                f"({100 * changed:.0f} % of a {THUMB}x{THUMB} grey thumbnail differ by more "
                f"than {PIXEL_TOL:g} levels; at most {100 * CHANGED_TOL:g} % expected): the "
                "ground truth of another photo")
        return
    ours = Counter(i.kind for i in scene.instances)
    theirs = Counter(i.kind for i in gt.instances)
    for kind, count in sorted(ours.items()):
        if theirs[kind] != count:
            raise ReconError(
                f"ground truth {gt_name}: {theirs[kind]} {kind} instances; expected {count}, "
                f"as {scene_name} holds (no image in both to compare): the ground truth of "
                "another scene")

"""Pictures of one reconstruction for a trial, drawn by the project renderer
(``recon.render.scene_views``) the same way for every method: the overlay on the input image
and a second viewpoint (the side view by default; the top view on request)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from recon.errors import ReconError
from recon.scene import Scene

VIEW_NAMES = ("overlay", "side", "top")
DEFAULT_VIEWS = ("overlay", "side")
GAP_PX = 4


def trial_panel(scene: Scene, size: int, views: Sequence[str] = DEFAULT_VIEWS) -> np.ndarray:
    """One side of a trial: the chosen views of ``scene`` next to each other, (H, W, 3)."""
    from recon.render import scene_views

    unknown = [v for v in views if v not in VIEW_NAMES]
    if unknown or not views:
        raise ReconError(f"views {list(views)}; expected some of {list(VIEW_NAMES)}")
    pictures = scene_views(scene, size=size)
    return hstack([pictures[name] for name in views])


def hstack(images: list[np.ndarray]) -> np.ndarray:
    """Images side by side, each resized to the tallest one's height, with a white gap."""
    import cv2

    height = max(im.shape[0] for im in images)
    parts = []
    for im in images:
        width = max(1, round(im.shape[1] * height / im.shape[0]))
        parts.append(cv2.resize(im, (width, height), interpolation=cv2.INTER_LINEAR)
                     if im.shape[0] != height else im)
        parts.append(np.full((height, GAP_PX, 3), 255, np.uint8))
    return np.ascontiguousarray(np.concatenate(parts[:-1], axis=1))

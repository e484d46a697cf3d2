"""Pictures of the two reconstructions of a trial, drawn by the project renderer the same way
for every method: the overlay on the input image and a second viewpoint (the side view by
default; the top view on request).

The side and top views of BOTH sides share one framing, fitted around the meshes of both
reconstructions, so depth and size compare between left and right (a reconstruction twice as
far away looks smaller, not equally framed). The framing holds the instances that matter
(``eval.framing``): an instance far from all the others is left out of those views.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from eval.framing import framed_instances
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


def pair_panels(left: Scene, right: Scene, size: int, views: Sequence[str] = DEFAULT_VIEWS
                ) -> tuple[np.ndarray, np.ndarray]:
    """Both sides of a trial, (H, W, 3) each; the side / top views share one framing."""
    from recon.render import scene_views
    from recon.render.shaded import shade
    from recon.render.views import SIDE, TOP, VIEW_BACKGROUND, default_colours, fit_view

    unknown = [v for v in views if v not in VIEW_NAMES]
    if unknown or not views:
        raise ReconError(f"views {list(views)}; expected some of {list(VIEW_NAMES)}")
    scenes = (left, right)
    pictures = [{"overlay": scene_views(sc, size=size)["overlay"]} for sc in scenes]
    framed = framed_instances({"left": left, "right": right})
    kept = (framed["left"], framed["right"])
    meshes = [[np.asarray(sc.instances[k].vertices, np.float32) for k in ks]
              for sc, ks in zip(scenes, kept, strict=True)]
    if not meshes[0] + meshes[1]:
        raise ReconError("neither side of the trial has a mesh to draw")
    for name, rotation in (("side", SIDE), ("top", TOP)):
        if name not in views:
            continue
        moved, camera = fit_view(meshes[0] + meshes[1], rotation, size)
        parts = (moved[:len(meshes[0])], moved[len(meshes[0]):])
        for k, sc in enumerate(scenes):
            colours = default_colours(sc)
            pictures[k][name] = shade(parts[k], [np.asarray(sc.instances[j].faces)
                                                 for j in kept[k]],
                                      camera, [colours[j] for j in kept[k]], supersample=2,
                                      background_colour=VIEW_BACKGROUND)
    return (hstack([pictures[0][v] for v in views]), hstack([pictures[1][v] for v in views]))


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

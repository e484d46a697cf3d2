"""Pictures of a whole scene for reports and the user study: the reconstruction over the
input image, and side and top views from cameras fitted around all meshes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from recon.categories import CATEGORIES, category_rgb, person_rgb
from recon.errors import input_error
from recon.render.shaded import DEFAULT_COLOUR, Colour, shade
from recon.scene import Camera, Scene

# World (input camera) -> view rotations, rows = view axes in input-camera coordinates.
# Side: the camera orbits 90 degrees about the vertical (y) axis to the scene's right (+x),
# looking back towards -x, so depth runs left to right. Top: it looks straight down (+y),
# with far away (+z) at the top of the picture.
SIDE = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
TOP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
VIEW_BACKGROUND = (235, 235, 235)


def fit_view(vertices: Sequence[np.ndarray], rotation: np.ndarray, size: int,
             margin: float = 0.08) -> tuple[list[np.ndarray], Camera]:
    """Turn the meshes by ``rotation`` (3, 3) about the centre of their joint bounding box
    and place a size x size camera (f = size) so that every vertex projects inside the
    picture, ``margin`` of it left free. Returns the moved (V_i, 3) arrays and the camera."""
    points = np.concatenate([np.asarray(v, dtype=np.float64) for v in vertices])
    centre = (points.min(0) + points.max(0)) / 2.0
    turned = (points - centre) @ rotation.T  # (N, 3)
    half = 0.5 * size * (1.0 - margin)
    # Distance so that |x| f / (z + d) <= half for every point (and everything in front).
    reach = np.abs(turned[:, :2]).max(1) * size / half - turned[:, 2]
    distance = max(float(reach.max()), float(-turned[:, 2].min()) + 1e-3, 1e-3)
    shifted = turned + np.array([0.0, 0.0, distance])
    u = size * shifted[:, 0] / shifted[:, 2]
    v = size * shifted[:, 1] / shifted[:, 2]
    camera = Camera(f=float(size), cx=(size - 1) / 2.0 - (u.min() + u.max()) / 2.0,
                    cy=(size - 1) / 2.0 - (v.min() + v.max()) / 2.0, width=size, height=size)
    moved = [((np.asarray(v, dtype=np.float64) - centre) @ rotation.T
              + np.array([0.0, 0.0, distance])).astype(np.float32) for v in vertices]
    return moved, camera


def default_colours(scene: Scene) -> list[Colour]:
    """Person slots' clothing colours for humans, the category palette for objects."""
    colours: list[Colour] = []
    person = 0
    for inst in scene.instances:
        if inst.kind == "human":
            colours.append(person_rgb(person))
            person += 1
        elif inst.category in CATEGORIES:
            colours.append(category_rgb(inst.category))
        else:
            colours.append(DEFAULT_COLOUR)
    return colours


def scene_views(scene: Scene, size: int = 512,
                colours: Sequence[Colour] | Mapping[str, Colour] | None = None,
                supersample: int = 2, overlay_alpha: float = 1.0) -> dict[str, np.ndarray]:
    """Pictures of ``scene``'s meshes, each (H, W, 3) uint8:

    "overlay": seen by the scene's camera scaled to a long side of ``size``, over the scene
    image (white where there is none); "side" and "top": size x size views from cameras
    fitted around all meshes (see :data:`SIDE`, :data:`TOP`).
    colours: per instance (in scene order, or by instance id) an RGB triple or (F_i, 3)
    per-face array; default :func:`default_colours`.
    """
    if size < 8:
        raise input_error("scene_views", "size", size, "at least 8 pixels")
    palette = _resolve_colours(scene, colours)
    vertices = [np.asarray(inst.vertices, dtype=np.float32) for inst in scene.instances]
    faces = [np.asarray(inst.faces, dtype=np.int64) for inst in scene.instances]
    camera = scene.camera.scaled_to(size)
    background = None
    if scene.image is not None:
        import cv2

        background = cv2.resize(np.ascontiguousarray(scene.image), (camera.width, camera.height),
                                interpolation=cv2.INTER_AREA)
    views = {"overlay": shade(vertices, faces, camera, palette, background=background,
                              alpha=overlay_alpha, supersample=supersample)}
    for name, rotation in (("side", SIDE), ("top", TOP)):
        if vertices:
            moved, view_camera = fit_view(vertices, rotation, size)
        else:
            moved, view_camera = [], Camera.default(size, size)
        views[name] = shade(moved, faces, view_camera, palette, supersample=supersample,
                            background_colour=VIEW_BACKGROUND)
    return views


def _resolve_colours(scene: Scene, colours: Sequence[Colour] | Mapping[str, Colour] | None,
                     ) -> list[Colour]:
    if colours is None:
        return default_colours(scene)
    if isinstance(colours, Mapping):
        defaults = default_colours(scene)
        return [colours.get(inst.id, d)
                for inst, d in zip(scene.instances, defaults, strict=True)]
    if len(colours) != len(scene.instances):
        raise input_error("scene_views", "colours", f"{len(colours)} entries",
                          f"one per instance ({len(scene.instances)})")
    return list(colours)

"""What the method logs while it reconstructs a scene, independent of where it goes.

The job opens a scene with :meth:`Tracker.start_scene`, the stages log into it, and the job
logs the metrics and closes it with :meth:`Tracker.end_scene`. ``start_scene`` and
``end_scene`` nest: when the pipeline opens the scene the job already opened (same name),
the call adds properties and only the outermost ``end_scene`` closes the recording.

Entity paths are relative to the scene:

- meshes (``log_mesh``) live in the 3D camera frame, e.g. ``humans/h0``, ``objects/o1``; a
  stage's meshes under ``stages/<stage>/...``; static ones (``log_static_mesh``) for the
  ground truth (``ground_truth/...``) and the initialisation ghost (``init/...``);
- text annotations (``log_text``) under ``annotations/``, e.g. the occluder subset an object
  was fitted to and the depth-search choices;
- 2D paths under ``camera/`` (e.g. ``camera/masks``) are drawn over the input image;
- other 2D paths (e.g. ``objects/o1/subset_3/inpainted``, ``objects/o1/subset_3/mask``) get a
  2D view per folder.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from recon.scene import Camera


class Tracker(Protocol):
    log_every: int  # stages log meshes only every log_every iterations

    def start_scene(self, scene_name: str, camera: Camera, image: np.ndarray,
                    properties: dict[str, Any]) -> None:
        """Open the recording of a scene: camera, input image and recording properties."""

    def log_masks(self, path: str, masks: list[np.ndarray], labels: list[str]) -> None:
        """Boolean (H, W) masks as one segmentation image with a label per mask."""

    def log_image(self, path: str, image: np.ndarray) -> None:
        """An (H, W, 3) uint8 RGB or (H, W) image, e.g. an inpainted input."""

    def log_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray | None,
                 colour: tuple[int, int, int] | None = None) -> None:
        """(V, 3) camera-frame vertices; (F, 3) faces the first time a path is logged."""

    def log_static_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray,
                        colour: tuple[int, ...] | None = None) -> None:
        """A (V, 3) / (F, 3) mesh without time; ``colour`` RGB or RGBA."""

    def log_text(self, path: str, text: str, static: bool = False) -> None:
        """A text annotation at ``annotations/<path>``."""

    def log_losses(self, stage: str, iteration: int, terms: dict[str, float]) -> None:
        """One value per loss term of ``stage`` at ``iteration``."""

    def log_metrics(self, metrics: dict[str, float | None]) -> None:
        """The scene's final metrics; None means not defined for this scene."""

    def end_scene(self) -> None:
        """Close the scene opened by the matching ``start_scene``."""


class NullTracker:
    """Logs nothing (``tracker=none``)."""

    def __init__(self, log_every: int = 10):
        self.log_every = log_every

    def start_scene(self, scene_name: str, camera: Camera, image: np.ndarray,
                    properties: dict[str, Any]) -> None:
        pass

    def log_masks(self, path: str, masks: list[np.ndarray], labels: list[str]) -> None:
        pass

    def log_image(self, path: str, image: np.ndarray) -> None:
        pass

    def log_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray | None,
                 colour: tuple[int, int, int] | None = None) -> None:
        pass

    def log_static_mesh(self, path: str, vertices: np.ndarray, faces: np.ndarray,
                        colour: tuple[int, ...] | None = None) -> None:
        pass

    def log_text(self, path: str, text: str, static: bool = False) -> None:
        pass

    def log_losses(self, stage: str, iteration: int, terms: dict[str, float]) -> None:
        pass

    def log_metrics(self, metrics: dict[str, float | None]) -> None:
        pass

    def end_scene(self) -> None:
        pass

    def close(self) -> None:
        pass

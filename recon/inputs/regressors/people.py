"""What every SMPL-family reader returns (:class:`SmplPeople`), the readers' file and field
checks, and the change of focal length between a regressor's camera and the scene's.

Frames: camera frame in the OpenCV convention (x right, y down, z forward, metres); SMPL
axis-angles in SMPL's native axes, the global orientation already including the flip to the
camera (as every regressor here writes it).
"""

from __future__ import annotations

import math
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from recon.errors import ReconError, input_error
from recon.scene import Camera


@dataclass(frozen=True)
class SmplPeople:
    """N people of an SMPL or SMPL-X regressor, normalised.

    global_orient: (N, 3) axis-angle; body_pose: (N, J - 1, 3) axis-angle of the joints after
    the pelvis in the model's joint order (SMPL: 23; SMPL-X: 54, hands as full poses with a
    flat mean); betas: (N, 10). ``pelvis``: (N, 3) camera-frame position of the rest-pose
    pelvis (the point the global orientation turns about), when the file gives it; otherwise
    ``transl``: (N, 3) smplx translation (pelvis = the model's rest pelvis of ``betas`` +
    transl). ``verts``: (N, V, 3) the regressor's own mesh in the camera frame, when saved.
    ``keypoints``: (N, 26, 3) camera-frame points in ``joint_sets.ANNY_TARGETS`` order with
    ``keypoint_valid`` (26,) bool; ``keypoints_2d``: (N, 26, 2) pixels when the file has them.
    ``camera``: the full-image camera the regressor's metric output assumes. ``notes``: what
    else each person's ``extra`` should record (a list: one value per person).
    """

    source: Path
    fmt: str
    model_type: str  # "smpl" or "smplx"
    camera: Camera
    global_orient: np.ndarray
    body_pose: np.ndarray
    betas: np.ndarray
    transl: np.ndarray | None = None
    pelvis: np.ndarray | None = None
    verts: np.ndarray | None = None
    keypoints: np.ndarray | None = None
    keypoint_valid: np.ndarray | None = None
    keypoints_2d: np.ndarray | None = None
    scores: np.ndarray | None = None
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.global_orient.shape[0])


def load_mapping(path: Path, what: str) -> dict[str, Any]:
    """A ``.npz`` (with ROMP's pickled ``results`` dict, or plain arrays) or ``.pkl`` file as
    a dict of arrays; ReconError naming the file when it is neither."""
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected {what}")
    try:
        if path.suffix == ".pkl":
            with open(path, "rb") as file:
                doc = pickle.load(file, encoding="latin1")
        else:
            with np.load(path, allow_pickle=True) as npz:
                doc = {k: npz[k] for k in npz.files}
            if set(doc) == {"results"}:
                doc = doc["results"][()]
    except (OSError, ValueError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile,
            ModuleNotFoundError, AttributeError) as err:
        raise ReconError(f"{path}: not readable as {what} ({type(err).__name__}: {err})"
                         ) from None
    if not isinstance(doc, dict):
        raise input_error(path, "<root>", type(doc).__name__, f"a dict of arrays ({what})")
    return doc


def array(path: Path, doc: dict[str, Any], key: str, tail: tuple[int, ...],
          required: bool = True, count: int | None = None) -> np.ndarray | None:
    """``doc[key]`` as float64 of shape (N, *tail) with finite values (-1 in ``tail``: any
    size); ``count`` fixes N."""
    if key not in doc or doc[key] is None:
        if required:
            raise input_error(path, key, None, f"an array of shape (N, {_dims(tail)})"
                              f" (keys present: {sorted(doc)[:12]})")
        return None
    try:
        value = np.asarray(doc[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise input_error(path, key, type(doc[key]).__name__, "a numeric array") from None
    if value.ndim == len(tail):  # a single person saved without the leading axis
        value = value[None]
    n = value.shape[0] if value.ndim else -1
    fits = value.ndim == len(tail) + 1 and all(
        t in (-1, d) for t, d in zip(tail, value.shape[1:], strict=True))  # -1: any size
    if not fits or (count is not None and n != count):
        want = f"({count if count is not None else 'N'}, {_dims(tail)})"
        raise input_error(path, f"{key} shape", tuple(value.shape), want)
    bad = np.argwhere(~np.isfinite(value))
    if len(bad):
        first = tuple(int(i) for i in bad[0])
        raise input_error(path, f"{key}{list(first)}", float(value[first]),
                          "finite numbers (NaN or infinity found)")
    return value


def _dims(tail: tuple[int, ...]) -> str:
    return ", ".join("V" if t == -1 else str(t) for t in tail)


def people_count(path: Path, value: np.ndarray, key: str) -> int:
    """N, which must be at least one."""
    if value.shape[0] == 0:
        raise input_error(path, key, "0 rows", "at least one person (the regressor found "
                          "nobody in this file)")
    return int(value.shape[0])


def scalar(path: Path, doc: dict[str, Any], key: str, default: float | None) -> float:
    value = doc.get(key, default)
    try:
        number = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        raise input_error(path, key, value, "a number") from None
    if not math.isfinite(number) or number <= 0:
        raise input_error(path, key, number, "a positive finite number")
    return number


def refocus(points: np.ndarray, old: Camera, new: Camera) -> np.ndarray:
    """(N, 3) camera-frame anchor points of N people under ``old`` -> the same people under
    ``new``: the anchor keeps its pixel and its depth scales by ``new.f / old.f`` (a metric
    body seen under a focal length f_new looks the same size at depth z f_new / f_old)."""
    z = points[:, 2] * new.f / old.f
    u = old.f * points[:, 0] / points[:, 2] + old.cx
    v = old.f * points[:, 1] / points[:, 2] + old.cy
    return np.stack([(u - new.cx) * z / new.f, (v - new.cy) * z / new.f, z], axis=1)


def check_image_size(path: Path, people_camera: Camera, camera: Camera) -> None:
    if (people_camera.width, people_camera.height) != (camera.width, camera.height):
        raise input_error(path, "image size", f"{people_camera.width}x{people_camera.height}",
                          f"{camera.width}x{camera.height}, the photo's size")

"""The per-person regressor output format, `recon-humans/1` (``init/humans.json``).

This is how a per-person regressor's output reaches the method — the synthetic benchmark
writes a simulated one, and a user can write a real regressor's output the same way::

    {"format": "recon-humans/1",
     "image": {"width": 640, "height": 480},
     "body_model": "anny",
     "humans": [{
        "id": "h0",                         # matched to detections by box IoU
        "bbox": [x0, y0, x1, y1],           # the person's box in pixels
        "score": 0.98,                      # optional
        "pose": {"upperarm01.L": [ax, ay, az], ...},   # per-bone axis-angle (radians)
        "phenotype": {"height": 0.5, ...},  # body-model shape parameters
        "rotation": [ax, ay, az],           # global orientation, camera frame, axis-angle
        "camera": {"sigma": s, "tx": tx, "ty": ty}}]}

``body_model`` says which body the parameters are for; the run's ``body`` must be the same:

- ``"anny"``: ``pose`` keys are anny bone names, ``phenotype`` keys anny's phenotypes
  (gender, age, muscle, weight, height, proportions; a missing one is 0.5);
- ``"smplx"``: ``pose`` keys are the SMPL joint names (``left_hip`` ... ``right_hand``) or
  SMPL-X's (``smplx.joint_names.JOINT_NAMES[:55]``) with the pelvis's rotation in
  ``rotation``, ``phenotype`` keys ``beta0`` ... ``beta9`` (a missing one is 0); run with
  ``body=smplx body.model_path=`` the same model file.

In both, each rotation is relative to the parent bone with its axis in body-frame axes at
rest (see ``recon.bodies``), and bones left out stay at rest. ``extra`` is free-form; the
regressor readers (``recon.inputs.regressors``) record there the file and format a person
came from and the focal length its metric output assumed (``f_assumed``). Files written
before ``body_model`` existed are anny files.

The weak-perspective camera is in pixels: a point x of the posed, rotated body (metres, body
origin) projects to ``u = sigma * (x_x + tx) + cx``, ``v = sigma * (x_y + ty) + cy``. Under
the pinhole camera of focal length f this is the body placed at translation
``(tx, ty, f / sigma)``: depth ``f / sigma``, as the method places each person.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recon.errors import ReconError, input_error

FORMAT = "recon-humans/1"


@dataclass(frozen=True)
class WeakPerspective:
    sigma: float  # pixels per metre
    tx: float  # metres
    ty: float  # metres

    def translation(self, f: float) -> tuple[float, float, float]:
        """The camera-frame translation that this weak-perspective camera implies."""
        return (self.tx, self.ty, f / self.sigma)


@dataclass(frozen=True)
class HumanInit:
    id: str
    bbox: tuple[float, float, float, float]
    pose: dict[str, tuple[float, float, float]]
    phenotype: dict[str, float]
    rotation: tuple[float, float, float]
    camera: WeakPerspective
    score: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def write_humans(path: str | Path, humans: list[HumanInit], width: int, height: int,
                 body_model: str = "anny") -> None:
    doc = {"format": FORMAT, "image": {"width": width, "height": height},
           "body_model": body_model, "humans": []}
    for h in humans:
        entry: dict[str, Any] = {
            "id": h.id, "bbox": [round(float(v), 3) for v in h.bbox],
            "pose": {k: [round(float(a), 6) for a in v] for k, v in h.pose.items()},
            "phenotype": {k: round(float(v), 6) for k, v in h.phenotype.items()},
            "rotation": [round(float(a), 6) for a in h.rotation],
            "camera": {"sigma": round(h.camera.sigma, 6), "tx": round(h.camera.tx, 6),
                       "ty": round(h.camera.ty, 6)}}
        if h.score is not None:
            entry["score"] = round(float(h.score), 4)
        if h.extra:
            entry["extra"] = h.extra
        doc["humans"].append(entry)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1))


def read_humans(path: str | Path) -> tuple[list[HumanInit], dict[str, Any]]:
    """Read and validate a humans file; returns the humans and the header (image, body_model)."""
    path = Path(path)
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected a {FORMAT} file of per-person "
                         "regressor outputs")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise input_error(path, "format", got, f"'{FORMAT}'")
    raw = doc.get("humans")
    if not isinstance(raw, list):
        raise input_error(path, "humans", raw, "a list")
    humans = [_read_human(path, k, entry) for k, entry in enumerate(raw)]
    header = {"image": doc.get("image"), "body_model": doc.get("body_model", "anny")}
    return humans, header


def _vector(path: Path, field_name: str, value: Any, n: int) -> tuple[float, ...]:
    ok = isinstance(value, list) and len(value) == n and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in value)
    if not ok:
        raise input_error(path, field_name, value, f"a list of {n} finite numbers")
    return tuple(float(v) for v in value)


def _read_human(path: Path, k: int, entry: Any) -> HumanInit:
    where = f"humans[{k}]"
    if not isinstance(entry, dict):
        raise input_error(path, where, entry, "an object")
    hid = entry.get("id")
    if not isinstance(hid, str) or not hid:
        raise input_error(path, f"{where}.id", hid, "a non-empty string")
    bbox = _vector(path, f"{where}.bbox", entry.get("bbox"), 4)
    if not (bbox[0] < bbox[2] and bbox[1] < bbox[3]):
        raise input_error(path, f"{where}.bbox", list(bbox), "x0 < x1 and y0 < y1")
    pose_raw = entry.get("pose", {})
    if not isinstance(pose_raw, dict):
        raise input_error(path, f"{where}.pose", pose_raw, "an object {bone: [ax, ay, az]}")
    pose = {bone: _vector(path, f"{where}.pose.{bone}", v, 3) for bone, v in pose_raw.items()}
    phen_raw = entry.get("phenotype", {})
    if not isinstance(phen_raw, dict):
        raise input_error(path, f"{where}.phenotype", phen_raw, "an object {name: value}")
    phenotype = {name: _vector(path, f"{where}.phenotype.{name}", [v], 1)[0]
                 for name, v in phen_raw.items()}
    rotation = _vector(path, f"{where}.rotation", entry.get("rotation", [0, 0, 0]), 3)
    cam = entry.get("camera")
    if not isinstance(cam, dict):
        raise input_error(path, f"{where}.camera", cam, "an object {sigma, tx, ty}")
    sigma, tx, ty = (_vector(path, f"{where}.camera.{key}", [cam.get(key)], 1)[0]
                     for key in ("sigma", "tx", "ty"))
    if sigma <= 0:
        raise input_error(path, f"{where}.camera.sigma", sigma, "a positive number (pixels "
                          "per metre)")
    score = entry.get("score")
    if score is not None:
        score = _vector(path, f"{where}.score", [score], 1)[0]
    return HumanInit(id=hid, bbox=bbox, pose=pose, phenotype=phenotype, rotation=rotation,
                     camera=WeakPerspective(sigma, tx, ty), score=score,
                     extra=entry.get("extra") or {})

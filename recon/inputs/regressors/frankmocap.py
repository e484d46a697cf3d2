"""FrankMocap BodyMocap (PHOSA's regressor; read at HEAD 15581a6) and EFT fits: SMPL with a
weak-perspective camera on a square crop of the image.

Camera (note §2.5): ``x = s X + t`` on the crop in [-1, 1], the crop of side c pixels centred
at C. For any pinhole camera (f, cx, cy) of the full image the exact translation is

    T = [tx / s + 2 (Cx - cx) / (c s),  ty / s + 2 (Cy - cy) / (c s),  2 f / (c s)]

(``verts_cam = SMPL(pose, betas) + T``), so these files take the scene's own camera and need
no change of focal length.

- FrankMocap ``--save_pred_pkl``: ``<stem>_prediction_result.pkl`` with ``smpl_type``
  ('smpl') and ``pred_output_list``, one dict per person: ``pred_body_pose`` (1, 72),
  ``pred_betas`` (1, 10), ``pred_camera`` [s, tx, ty], ``bbox_top_left`` (2,),
  ``bbox_scale_ratio`` (c = 224 / ratio, C = top_left + c / 2), and ``pred_joints_img``
  (49, 3) in image pixels (SPIN's 49: OpenPose BODY_25, then 24 extra; depth scaled as x:
  ``X = ((x - C) 2 / c - t) / s``, ``Z = 2 z / (c s)``).
- EFT JSON: ``{"data": [{"parm_pose": (24, 3, 3), "parm_shape": (10,), "parm_cam": [s, tx,
  ty], "bbox_scale": c / 200, "bbox_center": C}, ...]}``; it has no 3-D joints.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import roma
import torch

from recon.errors import ReconError, input_error
from recon.inputs.regressors.joint_sets import SPIN_44, to_anny_keypoints
from recon.inputs.regressors.people import SmplPeople, array, load_mapping, people_count
from recon.scene import Camera


def crop_translation(cam: np.ndarray, side: np.ndarray, centre: np.ndarray,
                     camera: Camera) -> np.ndarray:
    """(N, 3) [s, tx, ty], (N,) crop sides, (N, 2) crop centres -> (N, 3) translations."""
    s, t = cam[:, 0], cam[:, 1:]
    if (s <= 0).any():
        raise ReconError(f"camera scale s is {s.min():.4g}; expected a positive crop scale")
    pp = np.array([camera.cx, camera.cy])
    xy = t / s[:, None] + 2 * (centre - pp) / (side * s)[:, None]
    return np.concatenate([xy, (2 * camera.f / (side * s))[:, None]], axis=1)


def _stack(path: Path, entries: list, key: str) -> np.ndarray:
    """One (N, n) array of ``key`` over the per-person entries."""
    rows = []
    for k, entry in enumerate(entries):
        value = entry.get(key) if isinstance(entry, dict) else None
        if value is None:
            raise input_error(path, f"[{k}].{key}", None, "a number array for every person")
        try:
            rows.append(np.asarray(value, dtype=np.float64).reshape(-1))
        except (TypeError, ValueError):
            raise input_error(path, f"[{k}].{key}", type(value).__name__, "numbers") from None
    try:
        return np.stack(rows)
    except ValueError:
        raise input_error(path, key, [len(r) for r in rows],
                          "the same length for every person") from None


def read_frankmocap(path: Path, camera: Camera) -> SmplPeople:
    doc = load_mapping(path, "a FrankMocap _prediction_result.pkl")
    if doc.get("smpl_type", "smpl") != "smpl":
        raise input_error(path, "smpl_type", doc.get("smpl_type"), "'smpl'")
    entries = doc.get("pred_output_list")
    if not isinstance(entries, list):
        raise input_error(path, "pred_output_list", type(entries).__name__, "a list of dicts")
    entries = [e for e in entries if e]  # FrankMocap keeps None for failed boxes
    flat = {k: _stack(path, entries, k) if entries else np.zeros((0, 1))
            for k in ("pred_body_pose", "pred_betas", "pred_camera", "bbox_top_left",
                      "bbox_scale_ratio")}
    pose = array(path, flat, "pred_body_pose", (72,))
    n = people_count(path, pose, "pred_output_list")
    betas = array(path, flat, "pred_betas", (10,), count=n)
    cam = array(path, flat, "pred_camera", (3,), count=n)
    top_left = array(path, flat, "bbox_top_left", (2,), count=n)
    side = 224.0 / array(path, flat, "bbox_scale_ratio", (1,), count=n)[:, 0]
    centre = top_left + side[:, None] / 2
    transl = crop_translation(cam, side, centre, camera)
    keypoints = valid = None
    if all("pred_joints_img" in e for e in entries):
        img = array(path, {"pred_joints_img": np.stack([np.asarray(e["pred_joints_img"])
                                                        for e in entries])},
                    "pred_joints_img", (49, 3), count=n)
        xy = ((img[..., :2] - centre[:, None]) * 2 / side[:, None, None]
              - cam[:, None, 1:]) / cam[:, None, :1]
        z = img[..., 2:] * 2 / (side * cam[:, 0])[:, None, None]
        keypoints, valid = to_anny_keypoints(np.concatenate([xy, z], -1) + transl[:, None],
                                             SPIN_44)
    return SmplPeople(source=path, fmt="frankmocap", model_type="smpl", camera=camera,
                      global_orient=pose[:, :3], body_pose=pose[:, 3:].reshape(n, 23, 3),
                      betas=betas, transl=transl, keypoints=keypoints, keypoint_valid=valid)


def read_eft(path: Path, camera: Camera) -> SmplPeople:
    if not path.is_file():
        raise ReconError(f"{path}: file not found; expected an EFT fitting .json")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ReconError(f"{path}: not valid JSON ({err})") from None
    entries = doc.get("data") if isinstance(doc, dict) else doc
    if not isinstance(entries, list):
        raise input_error(path, "data", type(entries).__name__, "a list of fits")
    flat = {k: _stack(path, entries, k) if entries else np.zeros((0, 1))
            for k in ("parm_pose", "parm_shape", "parm_cam", "bbox_scale", "bbox_center")}
    flat["parm_pose"] = flat["parm_pose"].reshape(len(entries), -1, 3, 3) if entries \
        else np.zeros((0, 24, 3, 3))
    rotmat = array(path, flat, "parm_pose", (24, 3, 3))
    n = people_count(path, rotmat, "data")
    rotvec = roma.rotmat_to_rotvec(torch.as_tensor(rotmat)).numpy()
    cam = array(path, flat, "parm_cam", (3,), count=n)
    side = 200.0 * array(path, flat, "bbox_scale", (1,), count=n)[:, 0]
    centre = array(path, flat, "bbox_center", (2,), count=n)
    return SmplPeople(source=path, fmt="eft", model_type="smpl", camera=camera,
                      global_orient=rotvec[:, 0], body_pose=rotvec[:, 1:],
                      betas=array(path, flat, "parm_shape", (10,), count=n),
                      transl=crop_translation(cam, side, centre, camera))

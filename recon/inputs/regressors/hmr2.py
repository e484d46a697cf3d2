"""4D-Humans / HMR2.0 (read at HEAD 6ec7965) people.

HMR2's demo saves only pictures and meshes, so its people are read from an ``.npz`` the user
writes from the model output and the demo's full-image camera (N people, stacked)::

    np.savez("people.npz", global_orient=out["pred_smpl_params"]["global_orient"],
             body_pose=out["pred_smpl_params"]["body_pose"],
             betas=out["pred_smpl_params"]["betas"], pred_cam_t_full=pred_cam_t_full,
             focal_length=scaled_focal_length, pred_keypoints_3d=out["pred_keypoints_3d"])

``global_orient`` (N, 1, 3, 3) and ``body_pose`` (N, 23, 3, 3) rotation matrices, ``betas``
(N, 10), ``pred_cam_t_full`` (N, 3) the translation of the untranslated SMPL mesh
(``cam_crop_to_full``), ``focal_length`` the demo's 5000 / 256 max(W, H) pixels (assumed when
absent), principal point at the image centre; optional ``pred_keypoints_3d`` (N, 44, 3)
untranslated joints (OpenPose BODY_25, then SPIN's 19 extra joints), and ``scores`` (N,).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import roma
import torch

from recon.inputs.regressors.joint_sets import SPIN_44, to_anny_keypoints
from recon.inputs.regressors.people import SmplPeople, array, load_mapping, people_count, scalar
from recon.scene import Camera

HMR2_FOCAL, HMR2_CROP = 5000.0, 256.0


def _rotvec(matrices: np.ndarray) -> np.ndarray:
    return roma.rotmat_to_rotvec(torch.as_tensor(matrices)).numpy()


def read_hmr2(path: Path, width: int, height: int) -> SmplPeople:
    doc = load_mapping(path, "an HMR2 people .npz (global_orient, body_pose, betas, "
                             "pred_cam_t_full)")
    if doc.get("global_orient") is not None:
        doc["global_orient"] = np.reshape(doc["global_orient"], (-1, 3, 3))
    orient = array(path, doc, "global_orient", (3, 3))
    n = people_count(path, orient, "global_orient")
    body = array(path, doc, "body_pose", (23, 3, 3), count=n)
    betas = array(path, doc, "betas", (10,), count=n)
    cam_t = array(path, doc, "pred_cam_t_full", (3,), count=n)
    joints = array(path, doc, "pred_keypoints_3d", (44, 3), required=False, count=n)
    scores = array(path, doc, "scores", (), required=False, count=n)
    f = scalar(path, doc, "focal_length", HMR2_FOCAL / HMR2_CROP * max(width, height))
    keypoints = valid = None
    if joints is not None:
        keypoints, valid = to_anny_keypoints(joints + cam_t[:, None], SPIN_44)
    return SmplPeople(source=path, fmt="hmr2", model_type="smpl",
                      camera=Camera(f=f, cx=width / 2, cy=height / 2, width=width,
                                    height=height),
                      global_orient=_rotvec(orient), body_pose=_rotvec(body), betas=betas,
                      transl=cam_t, keypoints=keypoints, keypoint_valid=valid, scores=scores)

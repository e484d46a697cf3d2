"""ROMP and BEV (``simple_romp``, read at HEAD a8558ae, packages 1.1.4 / 2.0.2) result files.

Both CLIs save ``np.savez(<stem>.npz, results=outputs)``, a pickled dict of (N, ...) arrays:
``smpl_thetas`` (N, 72) axis-angle, ``smpl_betas`` (N, 10) (BEV: (N, 11), the last an age
offset of SMPL+A), ``cam_trans`` (N, 3) metres, and unless deleted ``joints`` (N, 71, 3)
(24 SMPL + 30 extra + 17 H36M), ``pj2d_org`` (N, 71, 2) pixels, ``verts`` (N, 6890, 3),
``center_confs`` (N, 1).

Camera: the image is padded to a centred square S = max(W, H) (top = (S - H) // 2,
left = (S - W) // 2) and seen with a 60 degree field of view: f = 443.4 / 512 S pixels,
principal point (S / 2 - left, S / 2 - top). ``verts + cam_trans`` and ``joints + cam_trans``
are the camera frame. ROMP's vertices are SMPL's with no translation, so smplx's ``transl``
is ``cam_trans``; BEV's are centred on the mid-point of joints 45 and 46 (its 2-D-dataset
hips), so its pelvis comes from the saved mesh or joints instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from recon.inputs.regressors.joint_sets import ROMP_71, to_anny_keypoints
from recon.inputs.regressors.people import SmplPeople, array, load_mapping, people_count
from recon.scene import Camera

ROMP_FOCAL_512 = 443.4  # pixels on the 512 x 512 network input (256 / tan 30 deg)
SMIL_AGE = 0.8  # BEV makes an infant (SMIL) above this age offset


def romp_camera(width: int, height: int) -> Camera:
    """The full-image camera of ROMP / BEV output (60 degrees over the padded square)."""
    side = max(width, height)
    top, left = (side - height) // 2, (side - width) // 2
    return Camera(f=ROMP_FOCAL_512 / 512 * side, cx=side / 2 - left, cy=side / 2 - top,
                  width=width, height=height)


def read_romp(path: Path, fmt: str, width: int, height: int) -> SmplPeople:
    """A ROMP (``fmt`` "romp") or BEV ("bev") results file, for an image of width x height."""
    doc = load_mapping(path, f"a {fmt.upper()} results .npz (np.savez(..., results=dict))")
    thetas = array(path, doc, "smpl_thetas", (72,))
    n = people_count(path, thetas, "smpl_thetas")
    betas_width = np.asarray(doc.get("smpl_betas", np.zeros((n, 10)))).shape[-1]
    betas = array(path, doc, "smpl_betas", (11 if fmt == "bev" and betas_width == 11 else 10,),
                  count=n)
    cam_trans = array(path, doc, "cam_trans", (3,), count=n)
    joints = array(path, doc, "joints", (71, 3), required=False, count=n)
    pj2d = array(path, doc, "pj2d_org", (71, 2), required=False, count=n)
    verts = array(path, doc, "verts", (-1, 3), required=False, count=n)  # SMPL: 6890
    scores = None
    if doc.get("center_confs") is not None:
        scores = array(path, {"center_confs": np.reshape(doc["center_confs"], (n, 1))},
                       "center_confs", (1,), count=n)[:, 0]
    keypoints = valid = pix = None
    if joints is not None:
        keypoints, valid = to_anny_keypoints(joints + cam_trans[:, None], ROMP_71)
    if pj2d is not None:
        pix, _ = to_anny_keypoints(pj2d, ROMP_71)
    notes = {}
    transl = pelvis = None
    if fmt == "romp":
        transl = cam_trans
    elif verts is None and joints is not None:
        pelvis = joints[:, 0] + cam_trans  # the SMPL pelvis regressed from the posed mesh
    if fmt == "bev" and betas.shape[1] == 11:
        notes["age_offset"] = [round(float(a), 4) for a in betas[:, 10]]
        if (betas[:, 10] > SMIL_AGE).any():
            notes["infant"] = [bool(a > SMIL_AGE) for a in betas[:, 10]]
    return SmplPeople(
        source=path, fmt=fmt, model_type="smpl", camera=romp_camera(width, height),
        global_orient=thetas[:, :3], body_pose=thetas[:, 3:].reshape(n, 23, 3),
        betas=betas[:, :10], transl=transl, pelvis=pelvis,
        verts=None if verts is None else verts + cam_trans[:, None],
        keypoints=keypoints, keypoint_valid=valid, keypoints_2d=pix, scores=scores,
        notes=notes)

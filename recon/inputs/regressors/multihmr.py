"""Multi-HMR (naver/multi-hmr, read at HEAD 651fb41) exports.

Multi-HMR's demo saves no parameter file, so its people are read from an ``.npz`` the user
writes next to the demo from the per-person dicts it returns (N people, stacked)::

    np.savez("people.npz", rotvec=..., shape=..., transl=..., transl_pelvis=..., K=K,
             scores=..., j3d=...)

- ``multihmr-smplx`` (SMPL-X checkpoints): ``rotvec`` (N, 53, 3) [0] global, [1:22] body,
  [22:37] left hand, [37:52] right hand, [52] jaw (hands flat-mean, as Multi-HMR's
  ``smplx.create(..., flat_hand_mean=True)``); ``shape`` (N, 10) betas; ``transl_pelvis``
  (N, 3) camera-frame pelvis (the global rotation turns about it); optional ``j3d``
  (N, 127, 3) camera-frame joints in ``smplx.joint_names.JOINT_NAMES`` order (for the anny
  fit without model files). Expressions are not carried over.
- ``multihmr-anny`` (``multiHMR_672_L_anny``): ``rotvec`` (N, 163, 3) or ``rotmat``
  (N, 163, 3, 3) per bone of anny's full-body rig (``anny.create_fullbody_model``, local-bone
  parameterisation, LBS), ``shape`` (N, 11) phenotypes in that model's label order (the
  first six are used: gender, age, muscle, weight, height, proportions), ``transl`` (N, 3)
  camera-frame position of the head bone: ``v = anny(...).vertices - head + transl``.
- ``K`` (3, 3): the full-image intrinsics the demo uses (60 degrees over the long side by
  default, principal point at the image centre); ``scores`` (N,) optional.

The anny export is converted to this project's anny rig: the shared bones keep their world
rotations (the root's becomes the global rotation), the phenotypes are copied, and a short
refinement on the exported body's 26 fit targets (``joint_sets.ANNY_TARGETS``) absorbs the
small differences between the two rigs' rest skeletons (up to ~2 cm).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import roma
import torch

from recon.bodies import BodyParams, load_body_model
from recon.bodies.transform import ANNY_TO_BODY
from recon.errors import input_error
from recon.inputs.humans_json import HumanInit
from recon.inputs.regressors.anny_fit import FitSettings, fit_anny
from recon.inputs.regressors.convert import _extra
from recon.inputs.regressors.humans import to_humans
from recon.inputs.regressors.joint_sets import (
    ANNY_KEYPOINTS,
    ANNY_TARGETS,
    HIP_JOINT_BONES,
    smplx_table,
    to_anny_keypoints,
)
from recon.inputs.regressors.people import SmplPeople, array, load_mapping, people_count, refocus
from recon.scene import Camera

ANNY_RIG_BONES = 163
REFINE = FitSettings(iterations=60, lr=0.01, lr_phenotype=0.01)
HAS_TARGET = torch.tensor([n != "head_top" for n in ANNY_TARGETS])  # the rigs' tops differ


def export_camera(path: Path, doc: dict, width: int, height: int) -> Camera:
    k = array(path, {"K": np.reshape(doc.get("K", np.zeros(0)), (-1, 3, 3))[:1]}, "K", (3, 3))
    return Camera(f=float(k[0, 0, 0]), cx=float(k[0, 0, 2]), cy=float(k[0, 1, 2]),
                  width=width, height=height)


def read_multihmr_smplx(path: Path, width: int, height: int) -> SmplPeople:
    doc = load_mapping(path, "a Multi-HMR SMPL-X export .npz (rotvec, shape, transl_pelvis, K)")
    rotvec = array(path, doc, "rotvec", (53, 3))
    n = people_count(path, rotvec, "rotvec")
    shape = array(path, doc, "shape", (10,), count=n)
    pelvis = array(path, {"transl_pelvis": np.reshape(doc.get("transl_pelvis"), (n, 3))
                          if doc.get("transl_pelvis") is not None else None},
                   "transl_pelvis", (3,), count=n)
    j3d = array(path, doc, "j3d", (127, 3), required=False, count=n)
    scores = array(path, doc, "scores", (), required=False, count=n)
    body = np.zeros((n, 54, 3))  # SMPL-X joints 1..54
    body[:, 0:21] = rotvec[:, 1:22]
    body[:, 21] = rotvec[:, 52]  # jaw; the eyes stay at rest
    body[:, 24:39], body[:, 39:54] = rotvec[:, 22:37], rotvec[:, 37:52]
    keypoints = valid = None
    if j3d is not None:
        keypoints, valid = to_anny_keypoints(j3d, smplx_table())
    return SmplPeople(source=path, fmt="multihmr-smplx", model_type="smplx",
                      camera=export_camera(path, doc, width, height),
                      global_orient=rotvec[:, 0], body_pose=body, betas=shape, pelvis=pelvis,
                      keypoints=keypoints, keypoint_valid=valid, scores=scores)


def _full_body_model(device):
    """Multi-HMR-Anny's body: anny's legacy full-body model (163 bones), LBS skinning."""
    import warnings

    import anny

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # kept for its legacy rig
        model = anny.create_fullbody_model(remove_unattached_vertices=False,
                                           all_phenotypes=True)
    model.set_skinning_method("lbs")
    return model.to(device=device, dtype=torch.float32)


def read_multihmr_anny(path: Path, camera: Camera, device="cpu") -> list[HumanInit]:
    """A Multi-HMR-Anny export as HumanInit of this project's anny, in ``camera``."""
    doc = load_mapping(path, "a Multi-HMR-Anny export .npz (rotvec or rotmat, shape, transl, K)")
    if doc.get("rotmat") is not None:
        rotmat = array(path, doc, "rotmat", (ANNY_RIG_BONES, 3, 3))
    else:
        rotmat = roma.rotvec_to_rotmat(torch.as_tensor(
            array(path, doc, "rotvec", (ANNY_RIG_BONES, 3)))).numpy()
    n = people_count(path, rotmat, "rotmat" if "rotmat" in doc else "rotvec")
    shape = array(path, doc, "shape", (11,), count=n)
    transl = array(path, doc, "transl", (3,), count=n)
    scores = array(path, doc, "scores", (), required=False, count=n)
    own = export_camera(path, doc, camera.width, camera.height)
    ours = load_body_model("anny", device=device)
    full = _full_body_model(ours.device)
    kw = dict(dtype=torch.float32, device=ours.device)
    names = list(full.bone_labels)
    for p in range(6):
        if full.phenotype_labels[p] not in ours.phenotype_names:
            raise input_error("anny", "phenotype", full.phenotype_labels[p], "a shared label")
    if (shape[:, :6] < 0).any() or (shape[:, :6] > 1).any():
        raise input_error(path, "shape", shape[:, :6].round(3).tolist(), "phenotypes in [0, 1]")
    transforms = torch.eye(4, **kw).repeat(n, ANNY_RIG_BONES, 1, 1)
    transforms[..., :3, :3] = torch.as_tensor(rotmat, **kw)
    phen = {full.phenotype_labels[p]: torch.as_tensor(shape[:, p], **kw) for p in range(6)}
    with torch.no_grad():
        out = full(pose_parameters=transforms, phenotype_kwargs=phen)
        head = out["bone_poses"][:, names.index("head"), :3, 3]  # (N, 3)
        offset = torch.as_tensor(transl, **kw) - head  # native -> camera frame
        import anny

        full_keys = anny.KeypointsRegressor.coco(full, labels=list(ANNY_KEYPOINTS))
        heads = out["bone_poses"][:, :, :3, 3] + offset[:, None]  # (N, 163, 3)
        hips = heads[:, [names.index(b) for b in HIP_JOINT_BONES]]
        keys = full_keys({"vertices": out["vertices"]}) + offset[:, None]  # (N, 23, 3)
        targets = torch.cat([keys, hips, torch.zeros_like(hips[:, :1])], dim=1)  # (N, 26, 3)
        start = _transfer(out, names, ours, heads, torch.as_tensor(shape[:, :6], **kw), kw)
    anchor = targets[:, 11:13].mean(1).double().cpu().numpy()
    shift = torch.as_tensor(refocus(anchor, own, camera) - anchor, **kw)
    start = BodyParams(pose=start.pose, phenotype=start.phenotype, rotation=start.rotation,
                       translation=start.translation + shift)
    fit = fit_anny(ours, targets + shift[:, None], HAS_TARGET,
                   camera, start=start, settings=REFINE)
    params = BodyParams(pose=fit.pose, phenotype=fit.phenotype, rotation=fit.rotation,
                        translation=fit.translation)
    people = SmplPeople(source=path, fmt="multihmr-anny", model_type="anny", camera=own,
                        global_orient=np.zeros((n, 3)), body_pose=np.zeros((n, 0, 3)),
                        betas=np.zeros((n, 0)))
    extra = [_extra(people, k, fit_rmse_m=fit.rmse_3d.cpu().numpy()) for k in range(n)]
    return to_humans(ours, params, camera, path, scores, extra)


def _transfer(out: dict, names: list[str], ours, heads: torch.Tensor, phenotype, kw
              ) -> BodyParams:
    """The exported bodies' world bone rotations on this project's rig (body frame)."""
    a = torch.tensor(ANNY_TO_BODY, **kw)
    delta = out["bone_poses"][..., :3, :3] @ out["rest_bone_poses"][..., :3, :3].transpose(
        -1, -2)  # (N, 163, 3, 3) world rotation of each bone from rest
    root = delta[:, 0]
    rotation = root @ a.T  # body frame -> camera
    index = [names.index(b) for b in ours.bone_names]
    local = a @ root.transpose(-1, -2)[:, None] @ delta[:, index] @ a.T  # (N, J, 3, 3)
    pose = torch.zeros(len(root), len(index), 3, **kw)
    for j, p in enumerate(ours.bone_parents):
        if p >= 0:
            pose[:, j] = roma.rotmat_to_rotvec(local[:, p].transpose(-1, -2) @ local[:, j])
    params = BodyParams(pose=pose, phenotype=phenotype, rotation=roma.rotmat_to_rotvec(rotation))
    body = ours(params, proxy=False)
    translation = (heads[:, index] - body.joints).mean(dim=1)  # (N, 3) least squares
    return BodyParams(pose=pose, phenotype=phenotype, rotation=params.rotation,
                      translation=translation)

"""SMPL-family people -> HumanInit: the same parameters on the user's SMPL / SMPL-X model
(body model "smplx"), or anny fitted to the regressor's keypoints (body model "anny").

Both keep the regressor's metric body and move it to the scene's camera with
``people.refocus``: the pelvis keeps its pixel and its depth scales by f_scene / f_assumed.

SMPL placement (note §2): smplx poses about the rest pelvis J0(betas), so a regressor's
``transl`` t puts the body-frame origin at J0 + t, and the global orientation R_go (native
SMPL axes) becomes the body-frame rotation R_go S, S = diag(1, -1, -1) the turn from SMPL's
native frame to the body frame; joint rotations change axes the same way.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import roma
import torch

from recon.bodies import BodyParams, load_body_model
from recon.bodies.transform import SMPL_TO_BODY, change_rotvec_frame
from recon.errors import input_error
from recon.inputs.humans_json import HumanInit
from recon.inputs.regressors.anny_fit import fit_anny
from recon.inputs.regressors.humans import to_humans
from recon.inputs.regressors.people import SmplPeople, refocus
from recon.scene import Camera

log = logging.getLogger(__name__)
VERIFY_TOL_M = 0.02  # RMS mismatch between the file's mesh and the user's model's


def _extra(people: SmplPeople, k: int, **more) -> dict:
    cam = people.camera
    return {"source": people.fmt, "file": str(people.source), "f_assumed": round(cam.f, 3),
            "principal_point_assumed": [round(cam.cx, 3), round(cam.cy, 3)],
            **{key: v[k] if isinstance(v, list) else v for key, v in people.notes.items()},
            **{key: (round(float(v[k]), 5) if v is not None else None)
               for key, v in more.items()}}


def smpl_humans(people: SmplPeople, smpl_model: str | Path, camera: Camera,
                device: str | torch.device = "cpu") -> list[HumanInit]:
    """The file's own SMPL / SMPL-X parameters on the user's model file, placed exactly."""
    model = load_body_model("smplx", device=device, model_path=smpl_model)
    if model.model_type != people.model_type:
        raise input_error(smpl_model, "model type", model.model_type.upper(),
                          f"an {people.model_type.upper()} model file (what {people.fmt} "
                          "regresses)")
    kw = dict(dtype=model.dtype, device=model.device)
    s = torch.tensor(SMPL_TO_BODY, **kw)
    native = torch.cat([torch.zeros(people.count, 1, 3, **kw),
                        torch.as_tensor(people.body_pose, **kw)], dim=1)  # (N, J, 3)
    if model.hand_pose_mean is not None:  # the file's hands are full poses (flat mean)
        native[:, 25:55] -= model.hand_pose_mean
    betas = torch.as_tensor(people.betas[:, : len(model.phenotype_names)], **kw)
    if betas.shape[1] < len(model.phenotype_names):
        betas = torch.nn.functional.pad(betas, (0, len(model.phenotype_names) - betas.shape[1]))
    rotation = roma.rotvec_to_rotmat(torch.as_tensor(people.global_orient, **kw)) @ s
    params = BodyParams(pose=change_rotvec_frame(native, s), phenotype=betas,
                        rotation=roma.rotmat_to_rotvec(rotation))
    origin = model.native_origin(betas)  # (N, 3)
    if people.pelvis is not None:
        pelvis = torch.as_tensor(people.pelvis, **kw)
    elif people.verts is not None:
        with torch.no_grad():
            mine = model(params, proxy=False).vertices  # (N, V, 3) origin at 0
        theirs = torch.as_tensor(people.verts, **kw)
        if theirs.shape != mine.shape:
            raise input_error(people.source, "verts shape", tuple(theirs.shape),
                              f"{tuple(mine.shape)}, the vertex count of {smpl_model}")
        pelvis = (theirs - mine).mean(dim=1)
        rms = ((theirs - mine - pelvis[:, None]) ** 2).sum(-1).mean(-1).sqrt()
        for k in np.flatnonzero(rms.cpu().numpy() > VERIFY_TOL_M):
            log.warning("%s: person %d: the file's mesh differs from %s by %.1f cm RMS; is it "
                        "the model the regressor used?", people.source, k, smpl_model,
                        100 * float(rms[k]))
    elif people.transl is not None:
        pelvis = origin + torch.as_tensor(people.transl, **kw)
    else:
        raise input_error(people.source, "verts / joints", None,
                          f"the mesh or joints {people.fmt} saves, to place each person")
    moved = refocus(pelvis.double().cpu().numpy(), people.camera, camera)
    params = BodyParams(pose=params.pose, phenotype=betas, rotation=params.rotation,
                        translation=torch.as_tensor(moved, **kw))
    extra = [_extra(people, k) for k in range(people.count)]
    return to_humans(model, params, camera, people.source, people.scores, extra)


def anny_humans(people: SmplPeople, camera: Camera, device: str | torch.device = "cpu"
                ) -> list[HumanInit]:
    """anny fitted to the file's keypoints (metric 3-D and their pixels), in the scene's
    camera; each HumanInit's ``extra`` records the fit's RMS residuals."""
    if people.keypoints is None:
        raise input_error(people.source, "3-D joints", None,
                          f"the joints {people.fmt} saves (e.g. ROMP/BEV 'joints'), or the "
                          "SMPL model file (--smpl-model) to use its parameters")
    valid = people.keypoint_valid
    hips = [11, 12] if valid[11] and valid[12] else list(np.flatnonzero(valid))
    anchor = people.keypoints[:, hips].mean(axis=1)  # (N, 3)
    targets = people.keypoints + (refocus(anchor, people.camera, camera) - anchor)[:, None]
    pix = people.keypoints_2d
    if pix is None:
        old = people.camera
        z = people.keypoints[..., 2:]
        pix = old.f * people.keypoints[..., :2] / z + np.array([old.cx, old.cy])
    model = load_body_model("anny", device=device)
    fit = fit_anny(model, torch.as_tensor(targets, dtype=model.dtype),
                   torch.as_tensor(valid), camera, torch.as_tensor(pix, dtype=model.dtype))
    params = BodyParams(pose=fit.pose, phenotype=fit.phenotype, rotation=fit.rotation,
                        translation=fit.translation)
    rmse3 = fit.rmse_3d.cpu().numpy()
    rmse2 = fit.rmse_2d.cpu().numpy() if fit.rmse_2d is not None else None
    extra = [_extra(people, k, fit_rmse_m=rmse3, fit_rmse_px=rmse2)
             for k in range(people.count)]
    return to_humans(model, params, camera, people.source, people.scores, extra)

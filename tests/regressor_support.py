"""Regressor output files written from the facts of each format (no third-party files), and
benchmark-like anny people to write into them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import roma
import torch

from recon.bodies import BodyParams, load_body_model, pose_preset
from recon.data.templates import PHENOTYPE_RANGES
from recon.inputs.regressors.anny_fit import target_points
from recon.inputs.regressors.joint_sets import (
    ROMP_71,
    ROMP_NAMES,
)
from recon.inputs.regressors.romp import romp_camera

# anny bone heads standing in for the ROMP joints that the reader does not use.
ROMP_BONES = {
    "Pelvis_SMPL": "root", "L_Hip_SMPL": "upperleg01.L", "R_Hip_SMPL": "upperleg01.R",
    "Spine_SMPL": "spine04", "Thorax_SMPL": "spine02", "Thorax_up_SMPL": "spine01",
    "L_Toe_SMPL": "toe1-1.L", "R_Toe_SMPL": "toe1-1.R", "Neck": "neck01",
    "L_Collar": "clavicle.L", "R_Collar": "clavicle.R", "Jaw": "head", "L_Hand": "finger3-1.L",
    "R_Hand": "finger3-1.R", "Neck_LSP": "neck02", "Head_top": "head", "Pelvis": "root",
    "Thorax_MPII": "spine01", "Spine_H36M": "spine03", "Jaw_H36M": "head", "Head": "head",
}  # fmt: skip


@dataclass
class Source:
    """N posed anny people in the camera frame and their parameters."""

    params: BodyParams
    vertices: torch.Tensor  # (N, V, 3)
    joints: torch.Tensor  # (N, J, 3)
    keypoints: torch.Tensor  # (N, 26, 3) the fit's targets (ANNY_TARGETS)


def benchmark_people(model, presets: list[str], depths: list[float], seed: int = 0,
                     xs: list[float] | None = None) -> Source:
    """People as the benchmark draws them: a preset pose with 0.05 rad noise per posed bone,
    phenotypes from the benchmark's ranges, turned by a yaw, at ``depths`` and side by side
    0.9 m apart (or at ``xs``)."""
    rng = np.random.default_rng(seed)
    poses, phens, rots, trans = [], [], [], []
    for k, (name, z) in enumerate(zip(presets, depths, strict=True)):
        pose = {b: tuple(float(a) + rng.normal(0, 0.05) for a in v)
                for b, v in pose_preset(name).items()}
        poses.append(model.pose_from_dict({b: torch.tensor(v) for b, v in pose.items()}))
        phen = {n: float(rng.uniform(*r)) for n, r in PHENOTYPE_RANGES.items()}
        phens.append([phen[n] for n in model.phenotype_names])
        rots.append([0.0, float(rng.uniform(-0.6, 0.6)), 0.0])
        x = xs[k] if xs is not None else (k - (len(presets) - 1) / 2) * 0.9
        trans.append([x, 0.3, z])
    params = BodyParams(pose=torch.cat(poses), phenotype=torch.tensor(phens),
                        rotation=torch.tensor(rots), translation=torch.tensor(trans))
    with torch.no_grad():
        body = model(params, proxy=False)
        keypoints = target_points(model)(body)
    return Source(params, body.vertices, body.joints, keypoints)


def romp_joints(model, source: Source) -> np.ndarray:
    """(N, 71, 3) camera-frame joints in ROMP's layout: the slots of the fit's targets from
    anny's keypoints and hip joints, the rest from anny bone heads (or a nearby keypoint)."""
    n = len(source.keypoints)
    out = np.zeros((n, 71, 3))
    keys = source.keypoints.double().numpy()
    joints = source.joints.double().numpy()
    for name, bone in ROMP_BONES.items():
        out[:, ROMP_NAMES.index(name)] = joints[:, model.bone_names.index(bone)]
    for i, slot in enumerate(ROMP_71):
        out[:, slot] = keys[:, i]
    for slot in range(71):  # hands, knuckles, H36M: the wrist or pelvis
        if not out[:, slot].any():
            out[:, slot] = keys[:, 9] if slot < 54 else joints[:, 0]
    return out


def write_romp(path, model, source: Source, width: int, height: int, fmt: str = "romp",
               verts: np.ndarray | None = None, thetas: np.ndarray | None = None,
               betas: np.ndarray | None = None, cam_trans: np.ndarray | None = None) -> None:
    """A ROMP / BEV ``results`` npz: camera-frame joints minus ``cam_trans`` (the pelvis by
    default), their pixels under ROMP's camera, SMPL parameters (zeros by default)."""
    camera = romp_camera(width, height)
    joints = romp_joints(model, source) if source is not None else None
    n = len(joints) if joints is not None else len(thetas)
    if cam_trans is None:
        cam_trans = source.params.translation.double().numpy()
    results = {
        "smpl_thetas": np.zeros((n, 72)) if thetas is None else thetas,
        "smpl_betas": np.zeros((n, 11 if fmt == "bev" else 10)) if betas is None else betas,
        "cam_trans": cam_trans, "center_confs": np.full((n, 1), 0.9),
        "cam": np.tile([1.0, 0.0, 0.0], (n, 1)),
    }
    if joints is not None:
        pix = camera.f * joints[..., :2] / joints[..., 2:] + [camera.cx, camera.cy]
        results |= {"joints": joints - cam_trans[:, None], "pj2d_org": pix}
    if verts is not None:
        results["verts"] = verts - cam_trans[:, None]
    np.savez(path, results=results)


def camera_facing_smpl(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(N, 72) SMPL poses whose global orientation turns SMPL's Y-up frame to the camera's
    y-down frame (a half-turn about x, then a yaw), small joint rotations; (N, 10) betas."""
    rng = np.random.default_rng(seed)
    thetas = np.zeros((n, 72))
    for k in range(n):
        yaw = roma.rotvec_to_rotmat(torch.tensor([0.0, rng.uniform(-0.5, 0.5), 0.0]))
        flip = roma.rotvec_to_rotmat(torch.tensor([math.pi, 0.0, 0.0]))
        thetas[k, :3] = roma.rotmat_to_rotvec(yaw @ flip).numpy()
        thetas[k, 3:] = rng.normal(0, 0.2, 69)
    return thetas, rng.normal(0, 1.0, (n, 10))


def placed(humans, body, camera, smpl_file=None):
    """(N, V, 3) the HumanInit bodies in ``camera``, as the method places them."""
    kw = {"model_path": smpl_file} if body == "smplx" else {}
    model = load_body_model(body, dtype=torch.float64, **kw)
    out = []
    for h in humans:
        params = BodyParams(
            pose=model.pose_from_dict({k: torch.tensor(v) for k, v in h.pose.items()}),
            phenotype=torch.tensor([[h.phenotype[n] for n in model.phenotype_names]],
                                   dtype=torch.float64),
            rotation=torch.tensor([h.rotation], dtype=torch.float64),
            translation=torch.tensor([h.camera.translation(camera.f)], dtype=torch.float64))
        out.append(model(params, proxy=False).vertices[0].numpy())
    return np.stack(out)


def pixel(camera, points):
    return camera.f * points[..., :2] / points[..., 2:] + [camera.cx, camera.cy]

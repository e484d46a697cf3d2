"""anny fitted to a regressor's 3-D keypoints: the path for SMPL-family output without the
user's SMPL model files.

Targets: the 26 points of ``joint_sets.ANNY_TARGETS`` (COCO-17, the feet, the hip joint
centres, the head top) in the scene's camera frame (metres), with a per-target validity mask, and
optionally their pixels.
Per person the fit chooses a start among the pose presets (each rigidly aligned to the
targets, Kabsch), then refines, batched over people with Adam,

    E = mean_k |K_k - T_k|^2 + w_2d mean_k (|pi(K_k) - t_k| z_k / f)^2
        + w_pose |theta|^2 + w_phen |phi - 0.5|^2

over the bones of :data:`FIT_BONES`, the phenotype (clamped to [0, 1]), the global rotation
and the translation; K are anny's points (its shipped keypoint regressor, the
``upperleg01`` bone heads and the head-top vertex), pi the pinhole
projection. The 2-D term is measured in metres at the keypoint's depth so that both terms
share one unit.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import roma
import torch

from recon.bodies import POSE_PRESETS, BodyParams, global_transform, pose_preset
from recon.inputs.regressors.joint_sets import ANNY_KEYPOINTS, HIP_JOINT_BONES
from recon.scene import Camera

FIT_BONES: tuple[str, ...] = (
    "spine05", "spine04", "spine03", "spine02", "spine01", "neck01", "head", "clavicle.L",
    "clavicle.R", "upperarm01.L", "upperarm01.R", "lowerarm01.L", "lowerarm01.R",
    "upperleg01.L", "upperleg01.R", "lowerleg01.L", "lowerleg01.R", "foot.L", "foot.R",
)  # fmt: skip


@dataclass(frozen=True)
class FitSettings:
    iterations: int = 150  # Adam steps, the learning rate decaying to 0 (cosine)
    lr: float = 0.08
    lr_phenotype: float = 0.1
    polish: int = 30  # then L-BFGS iterations (0: none)
    weight_2d: float = 1.0
    pose_prior: float = 1e-4
    phenotype_prior: float = 1e-4


@dataclass(frozen=True)
class AnnyFit:
    """Fitted anny parameters of N people (tensors on the model's device).

    pose: (N, J, 3) axis-angle in ``model.bone_names`` order (zero outside FIT_BONES);
    phenotype: (N, P); rotation: (N, 3) axis-angle; translation: (N, 3) camera frame;
    rmse_3d: (N,) metres, RMS over the keypoints weighted by ``valid``; rmse_2d: (N,)
    pixels, or None.
    """

    pose: torch.Tensor
    phenotype: torch.Tensor
    rotation: torch.Tensor
    translation: torch.Tensor
    rmse_3d: torch.Tensor
    rmse_2d: torch.Tensor | None


def _kabsch(source: torch.Tensor, target: torch.Tensor, weight: torch.Tensor
            ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Weighted rigid fits target ~ R source + t for (..., K, 3) point sets, weight (K,) or
    broadcastable to (..., K); returns R (..., 3, 3), t (..., 3) and the weighted RMS
    residual (...)."""
    w = (weight / weight.sum(-1, keepdim=True))[..., None]  # (..., K, 1)
    cs, ct = (source * w).sum(-2), (target * w).sum(-2)  # (..., 3)
    a, b = source - cs[..., None, :], target - ct[..., None, :]
    u, _, vh = torch.linalg.svd((b * w).transpose(-1, -2) @ a)  # (..., 3, 3)
    d = torch.sign(torch.linalg.det(u @ vh))
    fix = torch.diag_embed(torch.stack([torch.ones_like(d), torch.ones_like(d), d], -1))
    rot = u @ fix @ vh
    t = ct - (rot @ cs[..., None])[..., 0]
    residual = ((source @ rot.transpose(-1, -2) + t[..., None, :] - target) ** 2).sum(-1)
    return rot, t, ((residual * w[..., 0]).sum(-1)).sqrt()


@functools.cache
def head_top_vertex(model) -> int:
    """The full-mesh vertex at the top of the head: the highest of the average rest body."""
    with torch.no_grad():
        rest = model.articulate(BodyParams(), proxy=False)
    return int(rest.vertices[0, :, 1].argmin())


def target_points(model):
    """A callable: a PosedBody -> (B, 26, 3) its points in ANNY_TARGETS order."""
    regress = model.keypoint_regressor(list(ANNY_KEYPOINTS))
    hips = [model.bone_names.index(b) for b in HIP_JOINT_BONES]
    top = head_top_vertex(model)
    return lambda body: torch.cat([regress(body.vertices), body.joints[:, hips],
                                   body.vertices[:, top : top + 1]], dim=1)


@functools.cache
def _fast_points(model):
    """A callable (pose, phenotype) -> (B, 26, 3) body-frame targets, skinning only the
    vertices the keypoints need (``AnnyBody.keypoint_articulation``)."""
    articulate = model.keypoint_articulation(list(ANNY_KEYPOINTS), (head_top_vertex(model),))
    hips = [model.bone_names.index(b) for b in HIP_JOINT_BONES]

    def points(pose: torch.Tensor, phenotype: torch.Tensor) -> torch.Tensor:
        keys, joints = articulate(pose, phenotype)  # (B, 24, 3): keypoints, head top
        return torch.cat([keys[:, :-1], joints[:, hips], keys[:, -1:]], dim=1)

    return points


def _starts(model, points, targets: torch.Tensor, weight: torch.Tensor):
    """Per person the best preset (N, J, 3) with its rotation (N, 3, 3) and translation
    (``weight`` (N, K) per person)."""
    names = list(POSE_PRESETS)
    poses = torch.cat([model.pose_from_dict(pose_preset(n)) for n in names])  # (P, J, 3)
    with torch.no_grad():
        phen = torch.full((len(names), len(model.phenotype_names)), 0.5, device=poses.device,
                          dtype=poses.dtype)
        keys = points(poses, phen)  # (P, 26, 3)
        rot, t, err = _kabsch(keys[None].expand(len(targets), -1, -1, -1),
                              targets[:, None].expand(-1, len(names), -1, -1), weight[:, None])
    best = err.argmin(dim=1)  # (N,)
    rows = torch.arange(len(targets), device=targets.device)
    return poses[best], rot[rows, best], t[rows, best]


def fit_anny(model, targets: torch.Tensor, valid: torch.Tensor, camera: Camera,
             targets_2d: torch.Tensor | None = None, settings: FitSettings = FitSettings(),
             start: BodyParams | None = None) -> AnnyFit:
    """Fit N anny bodies to ``targets`` (N, 26, 3) camera-frame points (``valid`` (26,)
    bool says which count, or (N, 26) weights in [0, 1] per person, e.g. a detector's
    visibility; ``targets_2d`` (N, 26, 2) optional pixels under ``camera``). ``start``
    (pose, phenotype, rotation, translation of N people) replaces the preset search."""
    device, dtype = model.device, model.dtype
    targets = targets.to(device, dtype)
    n = len(targets)
    weight = valid.to(device, dtype).expand(n, -1)  # (N, 26)
    points = _fast_points(model)
    if start is None:
        pose0, rot0, trans0 = _starts(model, points, targets, weight)
        phen0 = torch.full((n, len(model.phenotype_names)), 0.5, device=device, dtype=dtype)
    else:
        pose0, phen0 = start.pose.to(device, dtype), start.phenotype.to(device, dtype)
        rot0, trans0 = roma.rotvec_to_rotmat(start.rotation.to(device, dtype)), start.translation
    index = torch.tensor([model.bone_names.index(b) for b in FIT_BONES], device=device)
    fixed = pose0.clone()
    fixed[:, index] = 0.0
    bones = pose0[:, index].clone().requires_grad_(True)  # (N, nb, 3)
    phen = phen0.clone().requires_grad_(True)
    rotvec = roma.rotmat_to_rotvec(rot0).clone().requires_grad_(True)
    trans = trans0.to(device, dtype).clone().requires_grad_(True)
    if targets_2d is not None:
        targets_2d = targets_2d.to(device, dtype)
    count = weight.sum(-1, keepdim=True)  # (N, 1): each person's mean counts once

    def evaluate() -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        pose = fixed.index_copy(1, index, bones)
        keys = global_transform(points(pose, phen), rotvec, trans)
        err3 = ((keys - targets) ** 2).sum(-1)  # (N, 26) m^2
        err2 = None
        if targets_2d is not None:
            z = keys[..., 2].clamp(min=1e-3)
            pix = camera.f * keys[..., :2] / z[..., None] + keys.new_tensor(
                [camera.cx, camera.cy])
            err2 = ((pix - targets_2d) ** 2).sum(-1)  # (N, 26) px^2
        return err3, err2, keys

    def objective() -> torch.Tensor:
        err3, err2, keys = evaluate()
        loss = (err3 * weight / count).sum()
        if err2 is not None:
            scale = (keys[..., 2].detach() / camera.f) ** 2  # px^2 -> m^2 at the depth
            loss = loss + settings.weight_2d * (err2 * scale * weight / count).sum()
        loss = loss + settings.pose_prior * (bones**2).sum() / n
        return loss + settings.phenotype_prior * ((phen - 0.5) ** 2).sum() / n

    optimiser = torch.optim.Adam([{"params": [bones, rotvec, trans]},
                                  {"params": [phen], "lr": settings.lr_phenotype}],
                                 lr=settings.lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, settings.iterations)
    for _ in range(settings.iterations):
        optimiser.zero_grad()
        objective().backward()
        optimiser.step()
        schedule.step()
        with torch.no_grad():
            phen.clamp_(0.0, 1.0)
    if settings.polish:
        polish = torch.optim.LBFGS([bones, phen, rotvec, trans], lr=1.0,
                                   max_iter=settings.polish, history_size=20,
                                   line_search_fn="strong_wolfe")

        def closure() -> torch.Tensor:
            polish.zero_grad()
            loss = objective()
            loss.backward()
            return loss

        polish.step(closure)
        with torch.no_grad():
            phen.clamp_(0.0, 1.0)
    with torch.no_grad():
        err3, err2, _ = evaluate()
        rmse3 = ((err3 * weight).sum(1) / count[:, 0]).sqrt()
        rmse2 = None if err2 is None else ((err2 * weight).sum(1) / count[:, 0]).sqrt()
        return AnnyFit(fixed.index_copy(1, index, bones), phen.clone(), rotvec.clone(),
                       trans.clone(), rmse3, rmse2)


def standing_height(model, phenotype: torch.Tensor) -> torch.Tensor:
    """(N,) height in metres of the rest-pose bodies of ``phenotype`` (N, P)."""
    with torch.no_grad():
        rest = model.articulate(BodyParams(phenotype=phenotype.to(model.device, model.dtype)),
                                proxy=False)
    y = rest.vertices[..., 1]
    return y.amax(dim=1) - y.amin(dim=1)

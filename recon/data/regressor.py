"""A simulated per-person regressor: what a network like HMR/BodyMocap would output.

Two calibrations. ``NOISE_V1`` (synth-v1) perturbs only the bones the pose preset sets and
fits its camera to the person's amodal box. ``NOISE_V2`` (synth-v2) is calibrated to published
3DPW errors of the regressors that systems like this one start from (millimetres, MPJPE after
root alignment / PA-MPJPE after Procrustes alignment):

- SPIN (Kolotouros et al., ICCV 2019): 96.9 / 59.2 — the class of FrankMocap's body module,
  PHOSA's regressor;
- ROMP, ResNet-50 (Sun et al., ICCV 2021): 91.3 / 54.9;
- HMR 2.0 (Goel et al., ICCV 2023): 70.0 / 44.5.

The v2 noise (every main bone of the body perturbed, plus the global orientation) is set so
the simulated errors sit in that band — about 90 mm MPJPE and 55 mm PA-MPJPE on the 17 COCO
keypoints (``python benchmarks/regressor_noise.py`` measures them). Its camera is fitted to the
person's *visible* box, as a detector gives it: an occluded or truncated person's box is cut,
so the fitted scale and depth are wrong by that much too. Body shape: regressors favour the
average body, so height regresses to the mean (``height_shrink``), other phenotype
parameters get Gaussian noise.

Error model (documented in the README and tested):

- pose: every posed bone's axis-angle gets Gaussian noise (``pose_noise`` rad per component);
- shape: the height parameter regresses towards the mean,
  ``h_pred = 0.5 + height_shrink * (h_true - 0.5) + N(0, shape_noise)``, the other phenotype
  parameters get ``N(0, shape_noise)`` (clipped to [0, 1]) — regressors favour average bodies;
- global orientation: the true camera-frame rotation composed with a random rotation of
  ``rotation_noise`` rad per axis;
- camera: the weak-perspective camera [sigma, tx, ty] is fitted so the PREDICTED body's
  vertical extent matches the person's 2D box height and its box centre matches the box centre.
  The implied depth ``f / sigma = z * predicted_extent / true_extent`` is therefore wrong by the
  ratio of predicted to true body size: a tall person comes out too close, a short one too far,
  and the relative depth of two people of different heights is off — as with real regressors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from recon.bodies import BodyParams
from recon.inputs.humans_json import HumanInit, WeakPerspective
from recon.scene import Camera

# The bones whose rotation a regressor of the SMPL kind estimates (anny names): legs, spine,
# arms, neck and head.
MAIN_BONES = tuple(
    [f"{b}.{s}" for s in ("L", "R") for b in ("pelvis", "upperleg01", "upperleg02",
                                               "lowerleg01", "lowerleg02", "foot", "clavicle",
                                               "shoulder01", "upperarm01", "upperarm02",
                                               "lowerarm01", "lowerarm02", "wrist")]
    + [f"spine0{k}" for k in range(1, 6)] + ["neck01", "neck02", "neck03", "head"])


@dataclass(frozen=True)
class RegressorNoise:
    pose_noise: float = 0.08  # rad per axis-angle component
    shape_noise: float = 0.05
    height_shrink: float = 0.3
    rotation_noise: float = 0.08  # rad per axis of the global orientation
    all_bones: bool = False  # perturb every MAIN_BONES bone, not only the preset's


NOISE_V1 = RegressorNoise()
NOISE_V2 = RegressorNoise(pose_noise=0.07, shape_noise=0.05, height_shrink=0.7,
                          rotation_noise=0.05, all_bones=True)


def _axis_angle(matrix: np.ndarray) -> np.ndarray:
    import roma

    return roma.rotmat_to_rotvec(torch.as_tensor(matrix, dtype=torch.float64)).numpy()


def _matrix(rotvec: np.ndarray) -> np.ndarray:
    import roma

    return roma.rotvec_to_rotmat(torch.as_tensor(rotvec, dtype=torch.float64)).numpy()


def simulate_regressor(model, rng: np.random.Generator, human_id: str,
                       pose: dict[str, tuple[float, float, float]], phenotype: dict[str, float],
                       rotation: np.ndarray, amodal_box: tuple[float, float, float, float],
                       visible_box: tuple[float, float, float, float], camera: Camera,
                       noise: RegressorNoise = RegressorNoise()) -> HumanInit:
    """Noisy body parameters and a weak-perspective camera fitted to ``amodal_box`` (the box
    the camera is fitted to: amodal in synth-v1, visible in synth-v2).

    rotation: (3, 3) true camera-frame global rotation of the body.
    """
    if noise.all_bones:
        pose = {**{b: (0.0, 0.0, 0.0) for b in MAIN_BONES if b not in pose}, **pose}
    pred_pose = {bone: tuple(float(a + rng.normal(0, noise.pose_noise)) for a in aa)
                 for bone, aa in pose.items()}
    pred_phen = {}
    for name, value in phenotype.items():
        if name == "height":
            guess = 0.5 + noise.height_shrink * (value - 0.5) + rng.normal(0, noise.shape_noise)
        else:
            guess = value + rng.normal(0, noise.shape_noise)
        pred_phen[name] = float(np.clip(guess, 0.0, 1.0))
    pred_rot = _matrix(rng.normal(0, noise.rotation_noise, 3)) @ rotation
    rotvec = _axis_angle(pred_rot)

    phen = torch.tensor([[pred_phen.get(n, 0.5) for n in model.phenotype_names]],
                        dtype=torch.float32, device=model.device)
    pose_t = model.pose_from_dict({k: torch.tensor(v, dtype=torch.float32)
                                   for k, v in pred_pose.items()})
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=pose_t, phenotype=phen), proxy=False)
    verts = body.vertices[0].cpu().numpy().astype(np.float64) @ pred_rot.T  # (V, 3)
    x0, y0, x1, y1 = amodal_box
    extent_y = verts[:, 1].max() - verts[:, 1].min()
    sigma = (y1 - y0) / extent_y
    mid_x = 0.5 * (verts[:, 0].max() + verts[:, 0].min())
    mid_y = 0.5 * (verts[:, 1].max() + verts[:, 1].min())
    tx = (0.5 * (x0 + x1) - camera.cx) / sigma - mid_x
    ty = (0.5 * (y0 + y1) - camera.cy) / sigma - mid_y
    return HumanInit(id=human_id, bbox=tuple(float(v) for v in visible_box), pose=pred_pose,
                     phenotype=pred_phen, rotation=tuple(float(v) for v in rotvec),
                     camera=WeakPerspective(float(sigma), float(tx), float(ty)), score=1.0)

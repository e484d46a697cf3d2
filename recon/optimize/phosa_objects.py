"""PHOSA's object pose search: many random rotations, each refined on the object's mask.

Per object, ``hypotheses`` rotations drawn uniformly on SO(3) (seeded), each with the
translation at which the rotated mesh's projected box matches the mask's box, then
``iterations`` Adam steps (lr ``lr``) on a 6-D rotation and the translation, in batches of
``batch``, on

    L = mask + edge_weight * edge + offscreen_weight * offscreen          (per hypothesis)

with the PHOSA target (1 object, 0 background, -1 other instances: ignored), the mask and
edge terms as pixel sums counted at a ``reference_resolution`` crop (``recon.losses.phosa``),
the off-screen penalty on the full image (``recon.losses.offscreen_penalty``). The
hypothesis with the lowest loss at its last step wins. The size stays the category's prior
mean (an intrinsic scale the joint stage refines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import roma
import torch
from torch import Tensor

from recon.losses import (
    edge_chamfer_sum,
    edge_distance_transform,
    masked_sum_silhouette,
    offscreen_penalty,
)
from recon.optimize.common import StageRecord, resample_mask, square_crop
from recon.optimize.objects import Candidate, FitResult
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox


@dataclass(frozen=True)
class PhosaObjectSettings:
    hypotheses: int
    batch: int
    iterations: int
    lr: float
    edge_weight: float
    offscreen_weight: float
    edge_kernel: int  # at the reference crop
    edge_power: float
    reference_resolution: int
    resolution: int
    crop_expansion: float
    seed: int


def random_rotations(count: int, seed: int, dtype=torch.float32) -> Tensor:
    """(count, 3, 3) uniform on SO(3): normalised Gaussian quaternions (seeded)."""
    gen = torch.Generator().manual_seed(seed)
    q = torch.randn(count, 4, generator=gen, dtype=torch.float64)
    return roma.unitquat_to_rotmat(q / q.norm(dim=1, keepdim=True)).to(dtype)


def rot6d_to_matrix(x: Tensor) -> Tensor:
    """(..., 6) first two columns -> (..., 3, 3) by Gram-Schmidt."""
    return roma.special_gramschmidt(x.reshape(*x.shape[:-1], 2, 3).transpose(-1, -2))


def matrix_to_rot6d(R: Tensor) -> Tensor:
    """(..., 3, 3) -> (..., 6): its first two columns."""
    return R[..., :, :2].transpose(-1, -2).reshape(*R.shape[:-2], 6)


def box_translation(rotated: Tensor, box: tuple[float, float, float, float],
                    camera: Camera, steps: int = 20) -> Tensor:
    """(B, 3) translations that put each rotated mesh (B, V, 3) where its projected box has
    the diagonal and the centre of ``box`` (x0, y0, x1, y1 in pixels), as PHOSA initialises
    its hypotheses: a fixed-point iteration on the projected box (depth from the ratio of
    diagonals, x, y from the centres' offset)."""
    x0, y0, x1, y1 = box
    diag = math.hypot(x1 - x0, y1 - y0)
    centre = torch.tensor([0.5 * (x0 + x1) - 0.5, 0.5 * (y0 + y1) - 0.5], dtype=rotated.dtype,
                          device=rotated.device)
    offset = (rotated.amin(1) + rotated.amax(1)) / 2  # (B, 3) the mesh's box centre
    ext = rotated.amax(1) - rotated.amin(1)
    z = camera.f * ext[:, :2].norm(dim=1) / max(diag, 1.0) - offset[:, 2]  # (B,)
    xy = torch.zeros(len(rotated), 2, dtype=rotated.dtype, device=rotated.device)
    pp = torch.tensor([camera.cx, camera.cy], dtype=rotated.dtype, device=rotated.device)
    for _ in range(steps):
        t = torch.cat([xy, z[:, None]], dim=1)
        p = rotated + t[:, None]  # (B, V, 3)
        uv = camera.f * p[..., :2] / p[..., 2:].clamp(min=1e-3) + pp
        lo, hi = uv.amin(1), uv.amax(1)
        ratio = (hi - lo).norm(dim=1) / max(diag, 1.0)
        depth = z + offset[:, 2]
        z = depth * ratio - offset[:, 2]
        xy = xy + (centre - (lo + hi) / 2) * (z + offset[:, 2])[:, None] / camera.f
    return torch.cat([xy, z[:, None]], dim=1)


class _Crop:
    """The PHOSA target, edge distances and pixel area at the rendered crop."""

    def __init__(self, own: np.ndarray, others: np.ndarray, camera: Camera,
                 settings: PhosaObjectSettings, device):
        box = mask_bbox(own)
        self.camera = square_crop([box], settings.crop_expansion, camera, settings.resolution)
        m = resample_mask(own, self.camera, camera)
        o = resample_mask(others, self.camera, camera) & ~m
        target = np.where(m, 1.0, np.where(o, -1.0, 0.0)).astype(np.float32)
        self.target = torch.as_tensor(target, device=device)
        ratio = settings.reference_resolution / settings.resolution
        k = max(3, 2 * round((settings.edge_kernel / ratio - 1) / 2) + 1)
        self.kernel = k
        dt = edge_distance_transform(m, kernel=k, power=1.0, device=device)
        self.dt = (dt * ratio) ** settings.edge_power  # distances in reference pixels
        self.area = ratio ** 2
        self.box = box


def _losses(world: Tensor, faces: Tensor, crop: _Crop, full: Camera,
            settings: PhosaObjectSettings) -> Tensor:
    out = render_meshes(world, faces, crop.camera, settings=RenderSettings(), with_depth=False)
    b = world.shape[0]
    target = crop.target.expand(b, -1, -1)
    loss = masked_sum_silhouette(out.silhouette, target, crop.area)
    if settings.edge_weight > 0:
        loss = loss + settings.edge_weight * edge_chamfer_sum(
            out.silhouette, target, crop.dt, crop.kernel, crop.area)
    K = torch.as_tensor(full.K, dtype=world.dtype, device=world.device)
    off = offscreen_penalty(world, K, full.width, full.height, reduction="none")
    return loss + settings.offscreen_weight * off  # (B,)


def phosa_fit(exemplar, own: np.ndarray, others: np.ndarray, camera: Camera,
              scale_mean: float, settings: PhosaObjectSettings, record: StageRecord,
              device) -> FitResult:
    """The best of ``settings.hypotheses`` refined random rotations of one exemplar for the
    object with visible mask ``own`` (others: the union of the other instances' masks)."""
    v = torch.tensor(np.asarray(exemplar.vertices), dtype=torch.float32, device=device)
    faces = torch.tensor(np.asarray(exemplar.faces), dtype=torch.int64, device=device)
    v = v * scale_mean
    crop = _Crop(own, others, camera, settings, device)
    rotations = random_rotations(settings.hypotheses, settings.seed).to(device)
    best = (math.inf, None, None)
    for start in range(0, settings.hypotheses, settings.batch):
        R0 = rotations[start:start + settings.batch]
        with torch.no_grad():
            t0 = box_translation(torch.einsum("bij,vj->bvi", R0, v), crop.box, camera)
        r6 = matrix_to_rot6d(R0).clone().requires_grad_(True)
        t = t0.clone().requires_grad_(True)
        opt = torch.optim.Adam([r6, t], lr=settings.lr)
        for _ in range(settings.iterations):
            opt.zero_grad(set_to_none=True)
            R = rot6d_to_matrix(r6)
            world = torch.einsum("bij,vj->bvi", R, v) + t[:, None]
            loss = _losses(world, faces, crop, camera, settings)
            last = (loss.detach().clone(), R.detach().clone(), t.detach().clone())
            loss.sum().backward()
            opt.step()
        k = int(torch.argmin(last[0]))
        if float(last[0][k]) < best[0]:
            best = (float(last[0][k]), last[1][k], last[2][k])
    loss, R, t = best
    record.add({"fit_loss": loss})
    uvl = torch.stack([camera.f * t[0] / t[2] + camera.cx, camera.f * t[1] / t[2] + camera.cy,
                       torch.log(t[2])])
    return FitResult(exemplar.name, Candidate((), own, None), R, uvl, math.log(scale_mean),
                     loss)

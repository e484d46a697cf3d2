"""PHOSA's object pose search, the one every method uses: many random rotations, each
refined on the object's target mask.

Per target, ``hypotheses`` rotations drawn uniformly on SO(3) (seeded), each with the
translation at which the rotated mesh's projected box matches the target's box, then
``iterations`` Adam steps (lr ``lr``) on a 6-D rotation and the translation, in batches of
``batch``, on

    L = mask + edge_weight * edge + offscreen_weight * offscreen          (per hypothesis)

    mask  sum_p (keep * S - M)^2 * a,   edge  sum_p E(keep * S) * DT_M * a

with M the target, keep the pixels that count (PHOSA: those of no other instance, i.e. the
no-occlusion indicator eta; the paper's L_occ-sil is the same sum on an inpainted target),
the sums counted at a ``reference_resolution`` crop (``a`` = the area of a rendered pixel
there; ``recon.losses.silhouette``), the off-screen penalty on the full image
(``recon.losses.offscreen_penalty``). The hypothesis with the lowest loss at its last step
wins. The size stays the category's prior mean (an intrinsic scale the joint stage refines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import roma
import torch
from torch import Tensor

from recon.losses import edge_chamfer, edge_distance_transform, offscreen_penalty, silhouette_l2
from recon.optimize.common import resample_mask, square_crop
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox


@dataclass(frozen=True)
class PoseSearchSettings:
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


@dataclass(frozen=True)
class SearchResult:
    loss: float
    rotation: Tensor  # (3, 3)
    translation: Tensor  # (3,)
    iou: float  # soft IoU of the winner's silhouette with the target on keep's pixels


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


class SearchCrop:
    """The target, keep, edge distances and pixel area at the rendered crop: a square around
    the boxes of the target and of the visible mask, grown by ``crop_expansion``."""

    def __init__(self, target: np.ndarray, keep: np.ndarray | None, visible: np.ndarray,
                 camera: Camera, settings: PoseSearchSettings, device):
        boxes = [b for b in (mask_bbox(target), mask_bbox(visible)) if b is not None]
        self.camera = square_crop(boxes, settings.crop_expansion, camera, settings.resolution)
        m = resample_mask(target, self.camera, camera)
        self.target = torch.as_tensor(m, dtype=torch.float32, device=device)
        self.keep = None if keep is None else torch.as_tensor(
            resample_mask(keep, self.camera, camera) | m, dtype=torch.float32, device=device)
        ratio = settings.reference_resolution / settings.resolution
        self.kernel = max(3, 2 * round((settings.edge_kernel / ratio - 1) / 2) + 1)
        dt = edge_distance_transform(m, kernel=self.kernel, power=1.0, device=device)
        self.dt = (dt * ratio) ** settings.edge_power  # distances in reference pixels
        self.area = ratio ** 2
        self.box = mask_bbox(target)


def search_losses(world: Tensor, faces: Tensor, crop: SearchCrop, full: Camera,
                  settings: PoseSearchSettings) -> Tensor:
    """(B,) the search loss of B placed copies of one mesh, world: (B, V, 3)."""
    out = render_meshes(world, faces, crop.camera, settings=RenderSettings(), with_depth=False)
    b = world.shape[0]
    target = crop.target.expand(b, -1, -1)
    keep = None if crop.keep is None else crop.keep.expand(b, -1, -1)
    loss = silhouette_l2(out.silhouette, target, keep, normalise="sum", pixel_area=crop.area)
    if settings.edge_weight > 0:
        loss = loss + settings.edge_weight * edge_chamfer(
            out.silhouette, crop.dt, keep, crop.kernel, normalise="sum", pixel_area=crop.area)
    K = torch.as_tensor(full.K, dtype=world.dtype, device=world.device)
    off = offscreen_penalty(world, K, full.width, full.height, reduction="none")
    return loss + settings.offscreen_weight * off  # (B,)


def soft_iou(world: Tensor, faces: Tensor, crop: SearchCrop) -> float:
    """Soft IoU of the silhouette of ``world`` (V, 3) with the target on keep's pixels."""
    with torch.no_grad():
        sil = render_meshes([world], faces, crop.camera, settings=RenderSettings(),
                            with_depth=False).silhouette[0]
        keep = torch.ones_like(sil) if crop.keep is None else crop.keep
        inter = (keep * sil * crop.target).sum()
        union = (keep * (sil + crop.target - sil * crop.target)).sum()
        return float(inter / union) if float(union) > 0 else 0.0


def pose_search(vertices: Tensor, faces: Tensor, target: np.ndarray, keep: np.ndarray | None,
                visible: np.ndarray, camera: Camera, settings: PoseSearchSettings
                ) -> SearchResult:
    """The best of ``settings.hypotheses`` refined random rotations of one mesh (vertices
    (V, 3) at the size to fit) for ``target`` (H, W) bool, counting ``keep``'s pixels (None:
    all); ``visible``: the detected mask (the crop covers it too)."""
    device = vertices.device
    crop = SearchCrop(target, keep, visible, camera, settings, device)
    rotations = random_rotations(settings.hypotheses, settings.seed).to(device)
    best = (math.inf, None, None)
    for start in range(0, settings.hypotheses, settings.batch):
        R0 = rotations[start:start + settings.batch]
        with torch.no_grad():
            t0 = box_translation(torch.einsum("bij,vj->bvi", R0, vertices), crop.box, camera)
        r6 = matrix_to_rot6d(R0).clone().requires_grad_(True)
        t = t0.clone().requires_grad_(True)
        opt = torch.optim.Adam([r6, t], lr=settings.lr)
        last = None
        for _ in range(settings.iterations):
            opt.zero_grad(set_to_none=True)
            R = rot6d_to_matrix(r6)
            world = torch.einsum("bij,vj->bvi", R, vertices) + t[:, None]
            loss = search_losses(world, faces, crop, camera, settings)
            last = (loss.detach().clone(), R.detach().clone(), t.detach().clone())
            loss.sum().backward()
            opt.step()
        if last is None:  # no steps: the initial hypotheses as they are
            with torch.no_grad():
                world = torch.einsum("bij,vj->bvi", R0, vertices) + t0[:, None]
                last = (search_losses(world, faces, crop, camera, settings), R0, t0)
        k = int(torch.argmin(last[0]))
        if float(last[0][k]) < best[0]:
            best = (float(last[0][k]), last[1][k], last[2][k])
    loss, R, t = best
    iou = soft_iou(vertices @ R.T + t, faces, crop)
    return SearchResult(loss, R, t, iou)

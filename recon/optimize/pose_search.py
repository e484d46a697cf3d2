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

Several meshes fitted to one target (a category's exemplars) share its crop and its steps:
each step renders every mesh's hypotheses, one render per mesh with its copies as one padded
tensor (``pose_search_meshes``). Each hypothesis is refined on its own loss alone (Adam is
elementwise, each rendered layer independent), so this gives each mesh the result of its own
search, within float rounding; for the same reason the batches of hypotheses run on
``torch.get_num_threads()`` threads (``optim.threads``) with the same results bit for bit.
The box fit uses the mesh's convex-hull vertices only: a projected box's extremes lie on
them (perspective projection maps the hull onto the projections' hull), the same boxes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import roma
import torch
from scipy.spatial import ConvexHull, QhullError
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


def hull_vertices(vertices: Tensor) -> Tensor:
    """(H, 3) the vertices of ``vertices`` (V, 3) on their convex hull (all of them when the
    mesh is flat or too small for a hull): enough for every projected box of the mesh."""
    points = vertices.detach().cpu().double().numpy()
    try:
        index = np.sort(ConvexHull(points).vertices)
    except (QhullError, ValueError):
        return vertices
    return vertices[torch.as_tensor(index, device=vertices.device)]


def search_losses(worlds: Sequence[Tensor], faces: Sequence[Tensor], crop: SearchCrop,
                  full: Camera, settings: PoseSearchSettings) -> Tensor:
    """(sum B_i,) the search loss of the placed copies of several meshes rendered together,
    worlds[i]: (B_i, V_i, 3) copies of the mesh with ``faces[i]``."""
    # One render per mesh, its copies as one padded tensor (the layers are independent).
    silhouette = torch.cat([render_meshes(w, f, crop.camera, settings=RenderSettings(),
                                          with_depth=False).silhouette
                            for w, f in zip(worlds, faces, strict=True)])
    b = len(silhouette)
    target = crop.target.expand(b, -1, -1)
    keep = None if crop.keep is None else crop.keep.expand(b, -1, -1)
    loss = silhouette_l2(silhouette, target, keep, normalise="sum", pixel_area=crop.area)
    if settings.edge_weight > 0:
        loss = loss + settings.edge_weight * edge_chamfer(
            silhouette, crop.dt, keep, crop.kernel, normalise="sum", pixel_area=crop.area)
    K = torch.as_tensor(full.K, dtype=worlds[0].dtype, device=worlds[0].device)
    off = torch.cat([offscreen_penalty(w, K, full.width, full.height, reduction="none")
                     for w in worlds])
    return loss + settings.offscreen_weight * off  # (sum B_i,)


def placed(R: Tensor, vertices: Tensor, t: Tensor) -> Tensor:
    """(B, V, 3) the mesh rotated by each R (B, 3, 3) and moved by each t (B, 3)."""
    return torch.einsum("bij,vj->bvi", R, vertices) + t[:, None]


def initial_translations(R0: Tensor, hull: Tensor, crop: SearchCrop, camera: Camera) -> Tensor:
    """(B, 3) PHOSA's per-rotation box fit of the mesh (its hull vertices) to the target."""
    with torch.no_grad():
        return box_translation(torch.einsum("bij,vj->bvi", R0, hull), crop.box, camera)


def refine_hypotheses(meshes: Sequence[tuple[Tensor, Tensor]], R0: Sequence[Tensor],
                      t0: Sequence[Tensor], crop: SearchCrop, camera: Camera,
                      settings: PoseSearchSettings, iterations: int
                      ) -> list[tuple[Tensor, Tensor, Tensor]]:
    """``iterations`` Adam steps on every mesh's hypotheses (R0[i] (B_i, 3, 3), t0[i]
    (B_i, 3)), all rendered together; per mesh the loss (B_i,), R and t of its hypotheses at
    their last step (before its update, as PHOSA keeps them; no steps: as they are)."""
    sizes = [len(r) for r in R0]
    vertices = [v for v, _ in meshes]
    faces = [f for _, f in meshes]

    def split(x: Tensor) -> list[Tensor]:
        return list(torch.split(x, sizes))

    if iterations == 0:
        with torch.no_grad():
            loss = search_losses([placed(r, v, t) for r, v, t in zip(R0, vertices, t0,
                                                                         strict=True)],
                                 faces, crop, camera, settings)
        return list(zip(split(loss), R0, t0, strict=True))
    r6 = matrix_to_rot6d(torch.cat(list(R0))).clone().requires_grad_(True)
    t = torch.cat(list(t0)).clone().requires_grad_(True)
    opt = torch.optim.Adam([r6, t], lr=settings.lr)
    last = None
    for _ in range(iterations):
        opt.zero_grad(set_to_none=True)
        R = rot6d_to_matrix(r6)
        worlds = [placed(r, v, tt) for r, v, tt in zip(split(R), vertices, split(t),
                                                        strict=True)]
        loss = search_losses(worlds, faces, crop, camera, settings)
        last = (loss.detach().clone(), R.detach().clone(), t.detach().clone())
        loss.sum().backward()
        opt.step()
    return list(zip(*(split(x) for x in last), strict=True))


def in_parallel(work, items, meshes: Sequence[tuple[Tensor, Tensor]]) -> list:
    """``[work(item) for item in items]``, on up to ``torch.get_num_threads()`` threads on CPU
    (``optim.threads``; one thread: in order, here). The search's batches share nothing (each
    hypothesis is refined on its own loss; a batch's renders, losses and Adam steps depend on
    its hypotheses alone), so each batch's result is the one it has alone, bit for bit: the
    order of the threads changes nothing. The warp kernels are loaded first, by one render
    here, so that no two threads load them at once."""
    items = list(items)
    workers = min(torch.get_num_threads(), len(items))
    if workers <= 1 or meshes[0][0].device.type != "cpu":
        return [work(item) for item in items]
    vertices, faces = meshes[0]
    with torch.no_grad():
        render_meshes([vertices + torch.tensor([0.0, 0.0, 10.0], dtype=vertices.dtype)],
                      faces, Camera(f=8.0, cx=3.5, cy=3.5, width=8, height=8),
                      settings=RenderSettings(), with_depth=False)
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(work, items))


def soft_iou(world: Tensor, faces: Tensor, crop: SearchCrop) -> float:
    """Soft IoU of the silhouette of ``world`` (V, 3) with the target on keep's pixels."""
    with torch.no_grad():
        sil = render_meshes([world], faces, crop.camera, settings=RenderSettings(),
                            with_depth=False).silhouette[0]
        keep = torch.ones_like(sil) if crop.keep is None else crop.keep
        inter = (keep * sil * crop.target).sum()
        union = (keep * (sil + crop.target - sil * crop.target)).sum()
        return float(inter / union) if float(union) > 0 else 0.0


def best_hypothesis(found: tuple[Tensor, Tensor, Tensor]) -> tuple[float, Tensor, Tensor]:
    """The lowest-loss hypothesis of (losses (B,), R (B, 3, 3), t (B, 3))."""
    k = int(torch.argmin(found[0]))
    return float(found[0][k]), found[1][k], found[2][k]


def pose_search_meshes(meshes: Sequence[tuple[Tensor, Tensor]], target: np.ndarray,
                       keep: np.ndarray | None, visible: np.ndarray, camera: Camera,
                       settings: PoseSearchSettings) -> list[SearchResult]:
    """Per mesh (vertices (V_i, 3) at the size to fit, faces), the best of
    ``settings.hypotheses`` refined random rotations for ``target`` (H, W) bool, counting
    ``keep``'s pixels (None: all); ``visible``: the detected mask (the crop covers it too).
    The meshes' hypotheses share each render (module docstring)."""
    device = meshes[0][0].device
    crop = SearchCrop(target, keep, visible, camera, settings, device)
    rotations = random_rotations(settings.hypotheses, settings.seed).to(device)
    hulls = [hull_vertices(v) for v, _ in meshes]
    best = [(math.inf, None, None)] * len(meshes)

    def batch(start: int) -> list[tuple[Tensor, Tensor, Tensor]]:
        R0 = rotations[start:start + settings.batch]
        t0 = [initial_translations(R0, h, crop, camera) for h in hulls]
        return refine_hypotheses(meshes, [R0] * len(meshes), t0, crop, camera, settings,
                                 settings.iterations)

    for found in in_parallel(batch, range(0, settings.hypotheses, settings.batch), meshes):
        for i, f in enumerate(found):
            candidate = best_hypothesis(f)
            if candidate[0] < best[i][0]:
                best[i] = candidate
    return [finish(mesh, b, crop) for mesh, b in zip(meshes, best, strict=True)]


def finish(mesh: tuple[Tensor, Tensor], best: tuple[float, Tensor, Tensor],
           crop: SearchCrop) -> SearchResult:
    """The winning hypothesis as a result, with its soft IoU."""
    (vertices, faces), (loss, R, t) = mesh, best
    return SearchResult(loss, R, t, soft_iou(vertices @ R.T + t, faces, crop))


def pose_search(vertices: Tensor, faces: Tensor, target: np.ndarray, keep: np.ndarray | None,
                visible: np.ndarray, camera: Camera, settings: PoseSearchSettings
                ) -> SearchResult:
    """``pose_search_meshes`` for one mesh."""
    return pose_search_meshes([(vertices, faces)], target, keep, visible, camera, settings)[0]

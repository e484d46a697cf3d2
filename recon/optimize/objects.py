"""Stage 2: object 6-DoF fitting to a mask with the occlusion-aware silhouette loss.

For every exemplar of the object's category and every candidate target (the plain occluded
mask and one refined mask per inpainted occluder subset), many rotation hypotheses are fitted
at low resolution in one batched render (upright yaws, the same turned on end, and uniform
random rotations — PHOSA draws 2000 at random; upright objects make a yaw grid the better use
of a CPU), the best few are refined at full crop resolution, and the exemplar / subset / pose
with the lowest L_occ-sil wins:

    L_occ-sil = mean_p (eta * S - M)^2 + w_edge * mean_p E(eta * S) * DT_M      (eq. 12)

The pose is R (axis-angle residual on the hypothesis), translation in projected form
(u, v, log z); the scale stays at the category's prior mean here (silhouettes cannot tell
scale from depth) and is refined in the joint stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import roma
import torch
from torch import Tensor

from recon.errors import ReconError
from recon.losses import edge_distance_transform, occlusion_aware_silhouette
from recon.optimize.common import StageRecord, resample_mask, square_crop
from recon.render import RenderSettings, render_meshes
from recon.scene import Camera, mask_bbox

if TYPE_CHECKING:
    from recon.optimize.state import ObjectFit


@dataclass(frozen=True)
class ObjectStageSettings:
    exemplars: int = 2
    hypotheses: int = 32
    coarse_resolution: int = 64
    coarse_iterations: int = 30
    keep: int = 3
    resolution: int = 128
    iterations: int = 40
    lr_rotation: float = 0.05
    lr_pixels: float = 1.0
    lr_depth: float = 0.03
    edge_weight: float = 0.5
    edge_power: float = 0.5
    use_eta: bool = True
    crop_expansion: float = 0.3
    seed: int = 0
    subset_rule: str = "loss"  # how the occluder subset is chosen (SUBSET_RULES, best_fit)


@dataclass(frozen=True)
class Candidate:
    """One target to fit: an occluder subset's (refined) mask and its eta (full image)."""

    subset: tuple[int, ...]
    target: np.ndarray  # (H, W) bool
    eta: np.ndarray | None  # (H, W) bool, None = 1 everywhere
    index: int = 0  # position among the occluder subsets tried (0: nothing removed)


@dataclass(frozen=True)
class FitResult:
    exemplar: str
    candidate: Candidate
    rotation: Tensor  # (3, 3)
    uvl: Tensor  # (3,)
    log_s: float
    loss: float
    iou: float = 0.0  # soft IoU of the fitted silhouette with the target on eta's pixels


SUBSET_RULES = ("loss", "iou")


def hypothesis_rotations(count: int, seed: int, dtype=torch.float32) -> Tensor:
    """(count, 3, 3): half upright yaws, a quarter on end (long axis vertical), the rest
    uniform random (seeded)."""
    n_yaw = max(1, count // 2)
    n_end = max(0, count // 4)
    n_rand = max(0, count - n_yaw - n_end)
    yaws = torch.arange(n_yaw, dtype=torch.float64) * (2 * math.pi / n_yaw)
    up = torch.zeros(n_yaw, 3, dtype=torch.float64)
    up[:, 1] = yaws
    rots = [roma.rotvec_to_rotmat(up)]
    if n_end:
        end_yaw = torch.zeros(n_end, 3, dtype=torch.float64)
        end_yaw[:, 1] = torch.arange(n_end, dtype=torch.float64) * (2 * math.pi / n_end)
        tilt = torch.tensor([0.0, 0.0, math.pi / 2], dtype=torch.float64)
        rots.append(roma.rotvec_to_rotmat(end_yaw) @ roma.rotvec_to_rotmat(tilt))
    if n_rand:
        gen = torch.Generator().manual_seed(seed)
        q = torch.randn(n_rand, 4, generator=gen, dtype=torch.float64)
        rots.append(roma.unitquat_to_rotmat(q / q.norm(dim=1, keepdim=True)))
    return torch.cat(rots).to(dtype)


def _batched_world(v: Tensor, R0: Tensor, omega: Tensor, uvl: Tensor, log_s: float,
                   intrinsics: tuple[float, float, float]) -> Tensor:
    """(B, V, 3) world vertices of B poses of one mesh v (V, 3)."""
    f, cx, cy = intrinsics
    R = roma.rotvec_to_rotmat(omega) @ R0  # (B, 3, 3)
    z = torch.exp(uvl[:, 2])
    t = torch.stack([(uvl[:, 0] - cx) / f * z, (uvl[:, 1] - cy) / f * z, z], dim=1)  # (B, 3)
    return math.exp(log_s) * torch.einsum("bij,vj->bvi", R, v) + t[:, None]


class _Target:
    """A candidate's target, eta and edge distances at one crop camera."""

    def __init__(self, cand: Candidate, crop: Camera, full: Camera, settings, device):
        tgt = resample_mask(cand.target, crop, full)
        self.target = torch.as_tensor(tgt, dtype=torch.float32, device=device)
        self.eta = None
        if settings.use_eta and cand.eta is not None:
            eta = resample_mask(cand.eta, crop, full)
            self.eta = torch.as_tensor(eta, dtype=torch.float32, device=device)
        self.dt = None
        if settings.edge_weight > 0:
            self.dt = edge_distance_transform(tgt, power=settings.edge_power, device=device)


def _loss(world: Tensor, faces: Tensor, crop: Camera, tgt: _Target, edge_weight: float
          ) -> Tensor:
    out = render_meshes(list(world), faces, crop, settings=RenderSettings(), with_depth=False)
    b = world.shape[0]
    sil = out.silhouette
    terms = occlusion_aware_silhouette(
        sil, tgt.target.expand(b, -1, -1),
        None if tgt.eta is None else tgt.eta.expand(b, -1, -1),
        None if tgt.dt is None else tgt.dt.expand(b, -1, -1), reduction="none")
    return terms.mask + edge_weight * terms.edge  # (B,)


def _soft_iou(world: Tensor, faces: Tensor, crop: Camera, tgt: _Target) -> float:
    """Soft IoU of the rendered silhouette of ``world`` (1, V, 3) with the target, counting
    only the pixels eta keeps."""
    with torch.no_grad():
        sil = render_meshes(list(world), faces, crop, settings=RenderSettings(),
                            with_depth=False).silhouette[0]
        keep = torch.ones_like(sil) if tgt.eta is None else tgt.eta
        inter = (keep * sil * tgt.target).sum()
        union = (keep * (sil + tgt.target - sil * tgt.target)).sum()
        return float(inter / union) if float(union) > 0 else 0.0


def _optimise(v, faces, R0, uvl, log_s, crop, tgt, settings, iterations, intrinsics):
    omega = torch.zeros(len(R0), 3, dtype=v.dtype, device=v.device, requires_grad=True)
    uv = uvl[:, :2].clone().requires_grad_(True)
    depth = uvl[:, 2:].clone().requires_grad_(True)
    opt = torch.optim.Adam([{"params": [omega], "lr": settings.lr_rotation},
                            {"params": [uv], "lr": settings.lr_pixels},
                            {"params": [depth], "lr": settings.lr_depth}])
    best = torch.full((len(R0),), math.inf, dtype=v.dtype, device=v.device)
    best_omega, best_uvl = omega.detach().clone(), uvl.detach().clone()
    history = []
    for _ in range(iterations):
        opt.zero_grad(set_to_none=True)
        current = torch.cat([uv, depth], dim=1)
        loss = _loss(_batched_world(v, R0, omega, current, log_s, intrinsics), faces, crop,
                     tgt, settings.edge_weight)
        with torch.no_grad():
            better = loss < best
            best = torch.where(better, loss.detach(), best)
            best_omega[better] = omega.detach()[better]
            best_uvl[better] = current.detach()[better]
        history.append(float(loss.detach().min()))
        loss.sum().backward()
        opt.step()
    R = roma.rotvec_to_rotmat(best_omega) @ R0
    return R.detach(), best_uvl, best, history


def initial_uvl(target: np.ndarray, extent: float, camera: Camera, count: int,
                dtype=torch.float32, device="cpu") -> Tensor:
    """(count, 3) translation guesses: the mask-box centre, at the depth where an object of
    longest dimension ``extent`` spans the box."""
    x0, y0, x1, y1 = mask_bbox(target)
    size = max(x1 - x0, y1 - y0)
    z = camera.f * extent * 0.8 / size
    uvl = torch.tensor([0.5 * (x0 + x1) - 0.5, 0.5 * (y0 + y1) - 0.5, math.log(z)],
                       dtype=dtype, device=device)
    return uvl.expand(count, 3).clone()


def fit_candidate(v: Tensor, faces: Tensor, exemplar: str, extent: float, log_s: float,
                  cand: Candidate, camera: Camera, visible: np.ndarray,
                  settings: ObjectStageSettings, record: StageRecord) -> FitResult:
    """Coarse-to-fine fit of one exemplar to one candidate target."""
    device, dtype = v.device, v.dtype
    intrinsics = (camera.f, camera.cx, camera.cy)
    boxes = [b for b in (mask_bbox(cand.target), mask_bbox(visible)) if b is not None]
    coarse = square_crop(boxes, settings.crop_expansion, camera, settings.coarse_resolution)
    fine = square_crop(boxes, settings.crop_expansion, camera, settings.resolution)
    R0 = hypothesis_rotations(settings.hypotheses, settings.seed, dtype).to(device)
    uvl = initial_uvl(cand.target, extent * math.exp(log_s), camera, len(R0), dtype, device)
    R, uvl, best, hist = _optimise(v, faces, R0, uvl, log_s, coarse,
                                   _Target(cand, coarse, camera, settings, device), settings,
                                   settings.coarse_iterations, intrinsics)
    keep = torch.argsort(best)[: settings.keep]
    fine_target = _Target(cand, fine, camera, settings, device)
    R, uvl, best, hist2 = _optimise(v, faces, R[keep], uvl[keep], log_s, fine, fine_target,
                                    settings, settings.iterations, intrinsics)
    k = int(torch.argmin(best))
    record.add({"fit_loss": hist2[-1]})
    iou = _soft_iou(_batched_world(v, R[k:k + 1], torch.zeros(1, 3, dtype=dtype, device=device),
                                   uvl[k:k + 1], log_s, intrinsics), faces, fine, fine_target)
    return FitResult(exemplar, cand, R[k], uvl[k].detach(), log_s, float(best[k]), iou)


def fit_candidates(category: str, exemplars, candidates: list[Candidate],
                   visible: np.ndarray, camera: Camera, scale_mean: float,
                   settings: ObjectStageSettings, record: StageRecord, device
                   ) -> list[FitResult]:
    """Every candidate target's best fit over the exemplars (chosen among the exemplars by
    ``settings.subset_rule``, as the candidates are), in the candidates' order; empty targets
    are left out."""
    log_s = math.log(scale_mean)
    meshes = []
    for ex in exemplars:
        v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32, device=device)
        faces = torch.tensor(np.asarray(ex.faces), dtype=torch.int64, device=device)
        meshes.append((ex.name, v, faces, float(np.ptp(np.asarray(ex.vertices), axis=0).max())))
    out = []
    for cand in candidates:
        if cand.target.sum() == 0:
            continue
        fits = [fit_candidate(v, faces, name, extent, log_s, cand, camera, visible, settings,
                              record) for name, v, faces, extent in meshes]
        out.append(choose_fit(fits, settings.subset_rule))
    if not out:
        raise ReconError(f"{category} object: every candidate target mask is empty")
    return out


def choose_fit(fits: list[FitResult], rule: str) -> FitResult:
    """The winning candidate's fit by ``rule`` (see `best_fit`)."""
    if rule not in SUBSET_RULES:
        raise ReconError(f"subset_rule '{rule}': expected one of {', '.join(SUBSET_RULES)}")
    best = fits[0]
    for result in fits[1:]:
        if _better(result, best, rule):
            best = result
    return best


def best_fit(category: str, exemplars, candidates: list[Candidate], visible: np.ndarray,
             camera: Camera, scale_mean: float, settings: ObjectStageSettings,
             record: StageRecord, device) -> FitResult:
    """Fit every exemplar to every candidate target and choose by ``settings.subset_rule``.

    ``"loss"`` is the paper's rule: the lowest L_occ-sil wins. It compares sums over different
    targets: the plain candidate's eta ignores the occluded pixels, so it has fewer pixels to
    explain and usually wins even when an inpainted target recovered the hidden part.
    ``"iou"`` scores each fit by the soft IoU of its silhouette with its own
    target on the pixels eta keeps: a ratio, so a larger recovered target is not penalised
    for its size, and a fit that explains its target well wins whatever the target's area.
    Measured against the paper's rule on synth-v2's occluded kind: ``benchmarks/occlusion.py``.
    """
    return choose_fit(fit_candidates(category, exemplars, candidates, visible, camera,
                                     scale_mean, settings, record, device),
                      settings.subset_rule)


def _better(a: FitResult, b: FitResult, rule: str) -> bool:
    if rule == "iou":
        return a.iou > b.iou or (a.iou == b.iou and a.loss < b.loss)
    return a.loss < b.loss


def object_fit(object_id: str, category: str, exemplar, result: FitResult,
               visible: np.ndarray, camera: Camera, scale_mean: float, scale_std: float,
               device) -> ObjectFit:
    """The fitted object as the joint stage takes it."""
    from recon.optimize.state import ObjectFit, Placed

    v = torch.tensor(np.asarray(exemplar.vertices), dtype=torch.float32, device=device)
    faces = torch.tensor(np.asarray(exemplar.faces), dtype=torch.int64, device=device)
    intrinsics = (camera.f, camera.cx, camera.cy)
    pose = Placed(result.rotation.to(device), torch.zeros(3, dtype=v.dtype, device=device),
                  result.uvl.to(device), torch.tensor(result.log_s, dtype=v.dtype, device=device),
                  intrinsics)
    parts = {k: torch.tensor(np.asarray(ids), dtype=torch.int64, device=device)
             for k, ids in exemplar.parts.items()}
    cand = result.candidate
    eta = cand.eta if cand.eta is not None else np.ones_like(visible)
    return ObjectFit(id=object_id, category=category, exemplar=exemplar.name, vertices=v,
                     faces=faces, part_ids=parts, contacts=dict(exemplar.contacts),
                     scale_mean=scale_mean, scale_std=scale_std, pose=pose,
                     target=cand.target, eta=eta, visible_mask=visible, subset=cand.subset,
                     loss=result.loss)

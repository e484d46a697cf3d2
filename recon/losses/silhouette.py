"""Occlusion-aware silhouette loss (the paper's eq. 12) and PHOSA's off-screen penalty.

With soft silhouettes S (B, H, W), target masks M (B, H, W) and no-occlusion indicators eta
(B, H, W) (1 where the target is observable, 0 where another instance occludes it):

    mask term  L_mask = mean_p (eta * S - M)^2
    edge term  L_edge = mean_p E(eta * S)(p) * DT_M(p),   E(X) = maxpool_k(X) - X

E is a soft band of k // 2 pixels just outside the rendered silhouette (PHOSA: k = 7) and DT_M
the distance, in pixels, from each pixel to the target's own band (``edge_map``): a one-way
chamfer from the rendered edge to the target edge, 0 at a perfect fit, optionally raised to a
power (PHOSA: 0.5); see ``edge_distance_transform``.

Normalisation (``normalise``), one form for each user: "pixels" the mean over the H * W
pixels of each item (a weight keeps its meaning when the crop resolution changes); "keep" a
ratio to the kept pixels (PHOSA's joint stage); "sum" a pixel sum times the area one rendered
pixel stands for at a reference crop (PHOSA's pose search, counted at its 256-px crop).
PHOSA's target convention (1 object, 0 background, -1 other instances) is M = [T > 0] with
keep = [T >= 0]: the no-occlusion indicator eta of the plain detected mask (``phosa_target``).
``occlusion_aware_silhouette`` gives both terms as per-pixel means, summed over the batch
(``reduction="sum"``) or per item ("none"); ``edge_dt=None`` drops the edge term; the plain
masked L2 of the no_occ_sil ablation is ``visible=None`` (eta = 1) with ``edge_dt=None``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape


@dataclass(frozen=True)
class SilhouetteTerms:
    """The named terms: () each for reduction "sum", (B,) for "none"."""

    mask: Tensor
    edge: Tensor

    def total(self, edge_weight: float = 1.0) -> Tensor:
        return self.mask + edge_weight * self.edge


def edge_map(mask: np.ndarray, kernel: int = 7) -> np.ndarray:
    """Edge band of a mask, as the loss sees edges: the pixels outside the mask within the
    ``kernel`` x ``kernel`` window of a mask pixel, i.e. where maxpool_k(M) - M > 0 (PHOSA). A
    perfectly fitting rendered silhouette has exactly this band, so the edge term is 0 there.

    mask: (H, W) bool-like. Returns (H, W) bool.
    """
    m = np.asarray(mask).astype(bool)
    if m.ndim != 2:
        raise input_error(None, "mask", m.shape, "a 2-D (H, W) mask")
    _check_kernel(kernel)
    return ndimage.maximum_filter(m, size=kernel, mode="constant", cval=False) & ~m


def edge_distance_transform(mask: np.ndarray, kernel: int = 7, power: float = 1.0,
                            device: torch.device | str | None = None,
                            dtype: torch.dtype = torch.float32) -> Tensor:
    """DT_M: Euclidean distance in pixels from each pixel to the nearest pixel of
    ``edge_map(mask, kernel)``, raised to ``power`` (PHOSA: 0.5). A mask without an edge band
    (empty, or covering the whole image) gives zeros.

    mask: (H, W) bool-like. Returns (H, W) tensor.
    """
    if not power > 0:
        raise input_error(None, "power", power, "a positive number")
    edges = edge_map(mask, kernel)
    if not edges.any():
        return torch.zeros(edges.shape, dtype=dtype, device=device)
    dt = ndimage.distance_transform_edt(~edges) ** power
    return torch.as_tensor(dt, dtype=dtype, device=device)


Normalise = Literal["pixels", "keep", "sum"]


def silhouette_l2(silhouette: Tensor, target: Tensor, keep: Tensor | None = None,
                  normalise: Normalise = "pixels", pixel_area: float = 1.0) -> Tensor:
    """(B,) the masked L2 sum_p (keep * S - M)^2 of each item, normalised by ``normalise``:
    "pixels" the mean over H * W; "keep" divided by sum_p keep (PHOSA's joint stage);
    "sum" the plain sum times ``pixel_area`` (PHOSA's pose search: the area one rendered
    pixel stands for at its crop size).

    silhouette: (B, H, W) soft silhouettes; target: (B, H, W) M (float or bool); keep:
    (B, H, W) eta, the pixels that count (float or bool; None = all).
    """
    check_shape("silhouette", silhouette, (None, None, None))
    shape = tuple(silhouette.shape)
    m = _as_float("target", target, shape, silhouette)
    k = None if keep is None else _as_float("keep", keep, shape, silhouette)
    s = silhouette if k is None else k * silhouette  # (B, H, W)
    sq = ((s - m) ** 2).sum((1, 2))  # (B,)
    return _normalised(sq, k, silhouette, normalise, pixel_area)


def edge_chamfer(silhouette: Tensor, edge_dt: Tensor, keep: Tensor | None = None,
                 kernel: int = 7, normalise: Normalise = "pixels", pixel_area: float = 1.0
                 ) -> Tensor:
    """(B,) the one-way edge chamfer sum_p E(keep * S)(p) * DT_M(p), E(X) = maxpool_k(X) - X,
    normalised as ``silhouette_l2`` ("pixels" or "sum"). edge_dt: (H, W) or (B, H, W)."""
    check_shape("silhouette", silhouette, (None, None, None))
    _check_kernel(kernel)
    shape = tuple(silhouette.shape)
    k = None if keep is None else _as_float("keep", keep, shape, silhouette)
    dt = edge_dt.to(silhouette.dtype)
    if dt.ndim == 2:
        dt = dt.expand(shape)
    dt = _as_float("edge_dt", dt, shape, silhouette)
    s = silhouette if k is None else k * silhouette
    band = box_max(s, kernel) - s
    return _normalised((band * dt).sum((1, 2)), None, silhouette, normalise, pixel_area)


def box_max(x: Tensor, kernel: int) -> Tensor:
    """(B, H, W) maximum over each pixel's ``kernel`` x ``kernel`` window (the image's
    outside ignored): ``max_pool2d(x, kernel, stride=1, padding=kernel // 2)``, as a row pass
    then a column pass (2k comparisons a pixel, not k^2). The same values, and the gradient
    goes to the same pixel: both take a window's first maximum in row-major order (the
    column pass the topmost row holding it, the row pass that row's leftmost)."""
    pad = kernel // 2
    rows = F.max_pool2d(x[:, None], (1, kernel), stride=1, padding=(0, pad))
    return F.max_pool2d(rows, (kernel, 1), stride=1, padding=(pad, 0))[:, 0]


def _normalised(total: Tensor, keep: Tensor | None, like: Tensor, normalise: str,
                pixel_area: float) -> Tensor:
    if normalise == "pixels":
        return total / max(like.shape[1] * like.shape[2], 1)
    if normalise == "keep":
        kept = (torch.ones_like(like) if keep is None else keep).sum((1, 2))
        return total / kept.clamp(min=1.0)
    if normalise == "sum":
        return total * pixel_area
    raise input_error(None, "normalise", normalise, "'pixels', 'keep' or 'sum'")


def occlusion_aware_silhouette(silhouette: Tensor, target: Tensor, visible: Tensor | None = None,
                               edge_dt: Tensor | None = None, kernel: int = 7,
                               reduction: Literal["sum", "none"] = "sum") -> SilhouetteTerms:
    """The mask and edge terms above, as means over each item's pixels
    (``silhouette_l2`` and ``edge_chamfer`` with normalise="pixels").

    silhouette: (B, H, W) soft silhouettes in [0, 1]; target: (B, H, W) masks (float or bool);
    visible: (B, H, W) eta (float or bool; None = 1); edge_dt: (B, H, W) DT of each target's edge
    (None drops the edge term); kernel: odd max-pool size.
    """
    check_shape("silhouette", silhouette, (None, None, None))
    if reduction not in ("sum", "none"):
        raise input_error(None, "reduction", reduction, "'sum' or 'none'")
    _check_kernel(kernel)
    if edge_dt is not None:
        _as_float("edge_dt", edge_dt, tuple(silhouette.shape), silhouette)
    mask = silhouette_l2(silhouette, target, visible)
    edge = mask * 0.0 if edge_dt is None else edge_chamfer(silhouette, edge_dt, visible, kernel)
    if reduction == "sum":
        return SilhouetteTerms(mask.sum(), edge.sum())
    return SilhouetteTerms(mask, edge)


def offscreen_penalty(points: Tensor, K: Tensor, width: int, height: int, far: float = 100.0,
                      near: float = 1e-3, reduction: Literal["sum", "none"] = "sum") -> Tensor:
    """PHOSA's off-screen penalty for camera-frame vertices (OpenCV: z forward).

    Per vertex: relu(|x_n| - 1) + relu(|y_n| - 1) for the projection in normalised image
    coordinates ([-1, 1] across the image's pixel extent), counted for vertices in front of the
    ``near`` plane only, plus relu(near - z) (behind the camera) + relu(z - far). Summed over the
    vertices of each item. points: (B, V, 3) or (V, 3); K: (3, 3). Returns () or (B,) ("none").
    """
    if points.ndim == 2:
        points = points[None]
    check_shape("points", points, (None, None, 3))
    check_shape("K", K, (3, 3))
    if reduction not in ("sum", "none"):
        raise input_error(None, "reduction", reduction, "'sum' or 'none'")
    z = points[..., 2]  # (B, V)
    front = z > near
    inv = 1.0 / torch.where(front, z, torch.ones_like(z))  # (B, V)
    K = K.to(points.dtype)
    x, y = points[..., 0] * inv, points[..., 1] * inv  # (B, V) normalised camera coordinates
    u = K[0, 0] * x + K[0, 1] * y + K[0, 2]
    v = K[1, 1] * y + K[1, 2]
    # pixel extent [-0.5, W - 0.5] -> [-1, 1]
    side = ((F.relu(((2 * u + 1) / width - 1).abs() - 1)
             + F.relu(((2 * v + 1) / height - 1).abs() - 1)) * front).sum(-1)
    depth = (F.relu(near - z) + F.relu(z - far)).sum(-1)
    out = side + depth  # (B,)
    return out.sum() if reduction == "sum" else out


def phosa_target(target: Tensor) -> tuple[Tensor, Tensor]:
    """PHOSA's target T in {-1, 0, 1} as (M, keep) = ([T > 0], [T >= 0]), floats like T."""
    return (target > 0).to(target.dtype), (target >= 0).to(target.dtype)


def _as_float(name: str, x: Tensor, shape: tuple[int, ...], like: Tensor) -> Tensor:
    check_shape(name, x, shape, floating=False)
    return x.to(like.dtype)


def _check_kernel(kernel: int) -> None:
    if isinstance(kernel, bool) or not isinstance(kernel, int) or kernel < 3 or kernel % 2 == 0:
        raise input_error(None, "kernel", kernel, "an odd int >= 3")

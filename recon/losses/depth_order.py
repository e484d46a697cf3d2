"""Ordinal depth loss over pairs of instances: where an instance's visible mask says it is in
front, and another renders in front of it.

With per-instance rendered depth D (N, H, W), hard coverage S (N, H, W) and the observed
visible masks M (N, H, W), an ordered pair (i, j) costs, on the pixels where M_i and not M_j,
both render and j renders in front of i, softplus(clamp(D_i - D_j, 0, max_gap)) (PHOSA:
max_gap 2). ``pairwise_ordinal_depth`` sums these per pair and reduces them in PHOSA's form
(the sum over pairs, counted at its 640 px image, over the number of overlapping pairs) or
in ours' (each pair over its contested pixels; the image's mean): one function, the
reduction a parameter.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape, empty_zero

PHOSA_IMAGE_SIZE = 640  # PHOSA's image long side: its pixel sums are counted at this size


def _check_inputs(depth: Tensor, coverage: Tensor, masks: Tensor, max_gap: float,
                  reduction: str) -> tuple[int, int, int]:
    """Both forms' argument checks; returns (N, H, W)."""
    if reduction not in ("phosa", "pair", "image"):
        raise input_error(None, "reduction", reduction, "'phosa', 'pair' or 'image'")
    check_shape("depth", depth, (None, None, None))
    n, h, w = depth.shape
    check_shape("coverage", coverage, (n, h, w), floating=False)
    check_shape("masks", masks, (n, h, w), floating=False)
    if coverage.dtype != torch.bool or masks.dtype != torch.bool:
        raise input_error(None, "coverage/masks", (coverage.dtype, masks.dtype), "bool tensors")
    if not max_gap > 0:
        raise input_error(None, "max_gap", max_gap, "a positive number")
    return n, h, w


def pairwise_ordinal_depth(depth: Tensor, coverage: Tensor, masks: Tensor,
                           pair_mask: Tensor | None = None, pair_weight: Tensor | None = None,
                           max_gap: float = 2.0, pixel_area: float = 1.0,
                           reduction: Literal["phosa", "pair", "image"] = "phosa") -> Tensor:
    """PHOSA's ordinal depth loss over every ordered pair of instances; returns ().

    For each ordered pair (i, j), the pixels where i's mask is set and j's is not, both render
    (S_i, S_j) and j renders in front of i (D_j < D_i) cost softplus(clamp(D_i - D_j, 0,
    max_gap)); the loss is the sum over pairs (times ``pair_weight[i, j]``) of these pixel sums
    (times ``pixel_area``: a render smaller than PHOSA's counts (640 / r)^2 per pixel), divided
    by the number of ordered pairs whose silhouettes overlap, self-pairs (i, i) included as the
    release counts them.

    depth: (N, H, W); coverage: (N, H, W) bool (S); masks: (N, H, W) bool (the observed
    visible masks); pair_mask: optional (N, N) bool, the pairs (i, j) that may be penalised —
    self-pairs then count only for instances in an allowed pair; pair_weight: optional (N, N).

    ``reduction``: "phosa" as above; "pair" (ours' pair_depth extra) each ordered pair's pixel
    sum divided by the pair's contested pixels (observed as either, both render: the pixels
    E-depth counts), summed over pairs, so a small overlap pulls as hard as a large one and
    the value does not depend on the resolution; "image" the pixel sum over the image's
    pixel count (the mean over the image). ``pixel_area`` applies to "phosa" only.

    Only pairs whose silhouettes share a pixel can cost anything, and only their wrongly
    ordered pixels carry a gradient: the value is built from those pixels alone (gathered, not
    an (N, N, H, W) tensor), so its cost grows with the overlapping pairs' contested area, not
    with N^2 H W. ``pairwise_ordinal_depth_dense`` is the every-pair form it equals.
    """
    n, h, w = _check_inputs(depth, coverage, masks, max_gap, reduction)
    if pair_weight is not None:
        check_shape("pair_weight", pair_weight, (n, n))
    eye = torch.eye(n, dtype=torch.bool, device=depth.device)
    allowed = ~eye
    if pair_mask is not None:
        check_shape("pair_mask", pair_mask, (n, n), floating=False)
        allowed = pair_mask.to(torch.bool) & ~eye
    if n == 0 or h * w == 0:
        return empty_zero(depth)
    cover = coverage.reshape(n, -1)
    seen = masks.reshape(n, -1)
    flat_depth = depth.reshape(n, -1)
    with torch.no_grad():
        flat = cover.to(depth.dtype)
        overlap = (flat @ flat.T) > 0  # (N, N) silhouettes share a pixel
        involved = allowed.any(0) | allowed.any(1) if pair_mask is not None else \
            torch.ones(n, dtype=torch.bool, device=depth.device)
        counted = overlap & (allowed | torch.diag(involved))
        num_pairs = int(counted.sum())
        live = overlap & allowed  # (i, i) never costs: i cannot be seen and unseen
        if pair_weight is not None:
            live = live & (pair_weight != 0)
        first, second = live.nonzero(as_tuple=True)  # (P,) each
    if num_pairs == 0 or first.numel() == 0:
        return empty_zero(depth)
    with torch.no_grad():
        d = flat_depth.detach()
        both = cover[first] & cover[second]  # (P, HW)
        # pair p, pixel k: first[p] observed, second[p] not, both render, second in front
        wrong = both & seen[first] & ~seen[second] & (d[second] < d[first])
        pair_of, pixel = wrong.nonzero(as_tuple=True)
    if pair_of.numel() == 0:
        return empty_zero(depth)
    gap = (flat_depth[first[pair_of], pixel] - flat_depth[second[pair_of], pixel]
           ).clamp(0.0, max_gap)
    cost = torch.zeros(first.numel(), dtype=depth.dtype, device=depth.device).index_add(
        0, pair_of, F.softplus(gap))  # (P,)
    if pair_weight is not None:
        cost = cost * pair_weight.to(depth.dtype)[first, second]
    if reduction == "image":
        return cost.sum() / (h * w)
    if reduction == "pair":
        with torch.no_grad():
            contested = ((seen[first] | seen[second]) & both).sum(1).clamp(min=1).to(depth.dtype)
        return (cost / contested).sum()
    return cost.sum() * pixel_area / num_pairs


def pairwise_ordinal_depth_dense(depth: Tensor, coverage: Tensor, masks: Tensor,
                           pair_mask: Tensor | None = None, pair_weight: Tensor | None = None,
                           max_gap: float = 2.0, pixel_area: float = 1.0,
                           reduction: Literal["phosa", "pair", "image"] = "phosa") -> Tensor:
    """The (N, N, H, W) form of ``pairwise_ordinal_depth``: every ordered pair at every pixel,
    the reference its tests compare against (same arguments, same value). Returns ().

    For each ordered pair (i, j), the pixels where i's mask is set and j's is not, both render
    (S_i, S_j) and j renders in front of i (D_j < D_i) cost softplus(clamp(D_i - D_j, 0,
    max_gap)); the loss is the sum over pairs (times ``pair_weight[i, j]``) of these pixel sums
    (times ``pixel_area``: a render smaller than PHOSA's counts (640 / r)^2 per pixel), divided
    by the number of ordered pairs whose silhouettes overlap, self-pairs (i, i) included as the
    release counts them.

    depth: (N, H, W); coverage: (N, H, W) bool (S); masks: (N, H, W) bool (the observed
    visible masks); pair_mask: optional (N, N) bool, the pairs (i, j) that may be penalised —
    self-pairs then count only for instances in an allowed pair; pair_weight: optional (N, N).

    ``reduction``: "phosa" as above; "pair" (ours' pair_depth extra) each ordered pair's pixel
    sum divided by the pair's contested pixels (observed as either, both render: the pixels
    E-depth counts), summed over pairs, so a small overlap pulls as hard as a large one and
    the value does not depend on the resolution; "image" the pixel sum over the image's
    pixel count (the mean over the image). ``pixel_area`` applies to "phosa" only.
    """
    n, h, w = _check_inputs(depth, coverage, masks, max_gap, reduction)
    allowed = torch.ones(n, n, dtype=torch.bool, device=depth.device)
    if pair_mask is not None:
        check_shape("pair_mask", pair_mask, (n, n), floating=False)
        allowed = pair_mask.to(torch.bool) & ~torch.eye(n, dtype=torch.bool, device=depth.device)
    if n == 0 or h * w == 0:
        return empty_zero(depth)
    with torch.no_grad():
        flat = coverage.reshape(n, -1).to(depth.dtype)
        overlap = (flat @ flat.T) > 0  # (N, N) silhouettes share a pixel
        involved = allowed.any(0) | allowed.any(1) if pair_mask is not None else \
            torch.ones(n, dtype=torch.bool, device=depth.device)
        counted = overlap & (allowed | torch.diag(involved))
        num_pairs = int(counted.sum())
        # [i, j]: i observed, j not, both render, j in front of i
        wrong = (masks[:, None] & ~masks[None] & coverage[:, None] & coverage[None]
                 & (depth[None] < depth[:, None]) & allowed[:, :, None, None])
    if num_pairs == 0 or not bool(wrong.any()):
        return empty_zero(depth)
    gap = (depth[:, None] - depth[None]).clamp(0.0, max_gap)  # (N, N, H, W)
    cost = torch.where(wrong, F.softplus(gap), torch.zeros_like(gap)).sum((2, 3))  # (N, N)
    if pair_weight is not None:
        check_shape("pair_weight", pair_weight, (n, n))
        cost = cost * pair_weight.to(depth.dtype)
    if reduction == "image":
        return cost.sum() / (h * w)
    if reduction == "pair":
        with torch.no_grad():
            either = (masks[:, None] | masks[None]) & coverage[:, None] & coverage[None]
            contested = either.sum((2, 3)).clamp(min=1).to(depth.dtype)  # (N, N)
        return (cost / contested).sum()
    return cost.sum() * pixel_area / num_pairs

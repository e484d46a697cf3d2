"""Ordinal depth loss: where the observed front instance is not the rendered front instance.

With per-instance rendered depth D (N, H, W), hard coverage C (N, H, W) and the observed instance
map y (H, W) (index of the instance whose visible mask covers the pixel, -1 for none), the
rendered front instance is ybar(p) = argmin_k {D_k(p) : C_k(p)} (-1 where nothing renders). A
pixel is penalised when y(p) and ybar(p) are both set, differ, the observed instance renders
there too (C_y(p)), and (y(p), ybar(p)) is an allowed pair:

    L = sum_p softplus(min(D_y(p)(p) - D_ybar(p)(p), max_gap)) / (H * W)

Every penalised pixel costs at least log 2 (the difference is positive there). ``max_gap``
(PHOSA: 2) saturates the gradient beyond that depth gap; None leaves it unclamped. Dividing by the
image's pixel count makes the loss the mean over the image, so a weight keeps its meaning when
the optimisation runs at another resolution; ``reduction="sum"`` returns the plain sum.

``reduction="pair"`` divides each penalised pixel by the number of *contested* pixels of its
unordered pair {y, ybar} — pixels observed as either of the two where both render, the pixels
E-depth counts for the pair — so the loss is a sum over pairs of (cost of the wrong pixels / the
pair's contested pixels). A pair that overlaps on a few pixels (a racket over a face) then pulls
as hard as one that overlaps on thousands, as it weighs in the image's E-depth, while a few
wrong pixels of a large, mostly right overlap stay a small share; the value no longer depends
on the resolution either.
Pixels where the observed instance does not render are the silhouette loss's business.

``pairwise_ordinal_depth`` is PHOSA's form of the same idea, over every ordered pair rather
than the rendered front instance, summed over pixels and divided by the overlapping pairs.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape, empty_zero


def rendered_front(depth: Tensor, coverage: Tensor) -> Tensor:
    """ybar: (H, W) long index of the nearest covering instance, -1 where none covers.

    depth: (N, H, W); coverage: (N, H, W) bool. No gradient.
    """
    with torch.no_grad():
        d = depth.detach().masked_fill(~coverage, torch.inf)
        front = d.argmin(0)  # (H, W)
        return front.masked_fill(~coverage.any(0), -1)


def depth_order_loss(depth: Tensor, coverage: Tensor, observed: Tensor,
                     pair_mask: Tensor | None = None, max_gap: float | None = None,
                     reduction: Literal["image", "sum", "pair"] = "image") -> Tensor:
    """The ordinal depth loss above; returns ().

    depth: (N, H, W) rendered depth (any value where not covered, e.g. a far value);
    coverage: (N, H, W) bool; observed: (H, W) long in [-1, N); pair_mask: optional (N, N) bool,
    True where observed y in front of rendered ybar may be penalised (default: all pairs).
    """
    _check(depth, coverage, observed, pair_mask, max_gap, reduction)
    n, h, w = depth.shape
    if n == 0 or h * w == 0:
        return empty_zero(depth)
    observed = observed.long()
    front = rendered_front(depth, coverage)  # (H, W)
    seen = observed.clamp(min=0)
    wrong = (observed >= 0) & (front >= 0) & (observed != front)
    wrong &= coverage.gather(0, seen[None])[0]
    if pair_mask is not None:
        wrong &= pair_mask[seen, front.clamp(min=0)]
    if not bool(wrong.any()):
        return empty_zero(depth)
    d_seen = depth.gather(0, seen[None])[0][wrong]  # (P,)
    d_front = depth.gather(0, front.clamp(min=0)[None])[0][wrong]  # (P,)
    gap = d_seen - d_front
    if max_gap is not None:
        gap = gap.clamp(max=max_gap)
    if reduction == "pair":
        count = contested_counts(coverage, observed, pair_mask)  # (N, N)
        count = count + count.T  # unordered pairs
        weight = 1.0 / count[seen[wrong], front[wrong]].to(depth.dtype)
        return (F.softplus(gap) * weight).sum()
    total = F.softplus(gap).sum()
    return total / (h * w) if reduction == "image" else total


def contested_counts(coverage: Tensor, observed: Tensor, pair_mask: Tensor | None = None
                     ) -> Tensor:
    """(N, N) long: [a, b] = pixels observed as a where a and b both render (a != b, and
    pair_mask[a, b] when given). No gradient."""
    with torch.no_grad():
        n = coverage.shape[0]
        seen = observed.long().clamp(min=0)
        base = (observed >= 0) & coverage.gather(0, seen[None])[0]  # observed instance renders
        out = torch.zeros(n, n, dtype=torch.long, device=coverage.device)
        for b in range(n):
            hit = base & coverage[b] & (seen != b)
            out[:, b] = torch.bincount(seen[hit], minlength=n)
        if pair_mask is not None:
            out = out * pair_mask.long()
        return out


def _check(depth: Tensor, coverage: Tensor, observed: Tensor, pair_mask: Tensor | None,
           max_gap: float | None, reduction: str) -> None:
    check_shape("depth", depth, (None, None, None))
    n, h, w = depth.shape
    check_shape("coverage", coverage, (n, h, w), floating=False)
    if coverage.dtype != torch.bool:
        raise input_error(None, "coverage", coverage.dtype, "a bool tensor")
    check_shape("observed", observed, (h, w), floating=False)
    if observed.dtype not in (torch.int64, torch.int32):
        raise input_error(None, "observed", observed.dtype, "an integer tensor (int64)")
    if observed.numel() and (observed.min() < -1 or observed.max() >= n):
        raise input_error(None, "observed", f"values in [{int(observed.min())}, "
                          f"{int(observed.max())}]", f"instance indices in [-1, {n - 1}]")
    if pair_mask is not None:
        check_shape("pair_mask", pair_mask, (n, n), floating=False)
        if pair_mask.dtype != torch.bool:
            raise input_error(None, "pair_mask", pair_mask.dtype, "a bool tensor")
    if max_gap is not None and not max_gap > 0:
        raise input_error(None, "max_gap", max_gap, "a positive number or None")
    if reduction not in ("image", "sum", "pair"):
        raise input_error(None, "reduction", reduction, "'image', 'sum' or 'pair'")


PHOSA_IMAGE_SIZE = 640  # PHOSA's image long side: its pixel sums are counted at this size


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
    """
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

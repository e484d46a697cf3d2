"""The ordinal depth loss's reductions on known layouts, against a naive per-pixel loop, and
its gradient (PHOSA's form: tests/test_losses_phosa.py)."""

import math

import pytest
import torch

from recon.errors import ReconError
from recon.losses import pairwise_ordinal_depth
from recon.losses.depth_order import pairwise_ordinal_depth_dense

D = torch.float64
FAR = 100.0


def _two_strips(front_depth=2.0, back_depth=3.0):
    """Instance 0 covers columns 0-5, instance 1 columns 3-8 of a 4 x 10 image; they overlap on
    columns 3-5 (12 pixels)."""
    depth = torch.full((2, 4, 10), FAR, dtype=D)
    cover = torch.zeros(2, 4, 10, dtype=torch.bool)
    cover[0, :, :6] = cover[1, :, 3:9] = True
    depth[0][cover[0]] = front_depth
    depth[1][cover[1]] = back_depth
    return depth, cover


def _masks(front_in_overlap: int) -> torch.Tensor:
    m = torch.zeros(2, 4, 10, dtype=torch.bool)
    m[0, :, :3], m[1, :, 6:9] = True, True
    m[front_in_overlap, :, 3:6] = True
    return m


@pytest.mark.parametrize("reduction", ["phosa", "pair", "image"])
def test_right_order_costs_nothing(reduction):
    depth, cover = _two_strips()
    depth.requires_grad_(True)
    loss = pairwise_ordinal_depth(depth, cover, _masks(0), reduction=reduction)
    assert loss.item() == 0.0 and loss.grad_fn is not None


def test_swapped_order_costs_the_overlap_in_each_reduction():
    """Instance 1 is seen in front on the 12 overlapping pixels but renders 1 m behind."""
    depth, cover = _two_strips()
    cost = 12 * math.log(1 + math.e)
    masks = _masks(1)
    assert pairwise_ordinal_depth(depth, cover, masks).item() == pytest.approx(cost / 4)
    # the pair's contested pixels: observed as either where both render, the 12 of the overlap
    assert pairwise_ordinal_depth(depth, cover, masks, reduction="pair").item() == \
        pytest.approx(cost / 12)
    assert pairwise_ordinal_depth(depth, cover, masks, reduction="image").item() == \
        pytest.approx(cost / 40)


def _naive(depth, cover, masks, max_gap, reduction):
    n, h, w = depth.shape
    total = 0.0
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            cost, contested = 0.0, 0
            for y in range(h):
                for x in range(w):
                    both = bool(cover[i, y, x] and cover[j, y, x])
                    contested += both and bool(masks[i, y, x] or masks[j, y, x])
                    if both and masks[i, y, x] and not masks[j, y, x] and \
                            depth[j, y, x] < depth[i, y, x]:
                        gap = min(float(depth[i, y, x] - depth[j, y, x]), max_gap)
                        cost += math.log(1 + math.exp(gap))
            total += cost / max(contested, 1) if reduction == "pair" else cost
    return total / (h * w) if reduction == "image" else total


@pytest.mark.parametrize("reduction", ["pair", "image"])
@pytest.mark.parametrize("seed", [0, 1])
def test_reductions_match_a_naive_loop(reduction, seed):
    g = torch.Generator().manual_seed(seed)
    depth = 1 + 4 * torch.rand(3, 5, 6, generator=g, dtype=D)
    cover = torch.rand(3, 5, 6, generator=g) > 0.3
    owner = torch.randint(-1, 3, (5, 6), generator=g)
    masks = owner[None] == torch.arange(3)[:, None, None]
    got = pairwise_ordinal_depth(depth, cover, masks, max_gap=1.5, reduction=reduction)
    assert got.item() == pytest.approx(_naive(depth, cover, masks, 1.5, reduction), rel=1e-9)


@pytest.mark.parametrize("reduction", ["phosa", "pair", "image"])
def test_gradcheck(reduction):
    depth, cover = _two_strips(front_depth=2.2, back_depth=2.9)
    depth = depth + 0.01 * torch.rand(depth.shape, generator=torch.Generator().manual_seed(0),
                                      dtype=D)
    masks = _masks(1)
    assert torch.autograd.gradcheck(
        lambda d: pairwise_ordinal_depth(d, cover, masks, reduction=reduction),
        (depth.clone().requires_grad_(True),))


def test_bad_input_names_the_argument():
    depth, cover = _two_strips()
    with pytest.raises(ReconError, match="reduction"):
        pairwise_ordinal_depth(depth, cover, _masks(0), reduction="mean")
    with pytest.raises(ReconError, match="coverage"):
        pairwise_ordinal_depth(depth, cover[:1], _masks(0))
    with pytest.raises(ReconError, match="max_gap"):
        pairwise_ordinal_depth(depth, cover, _masks(0), max_gap=0.0)


@pytest.mark.parametrize("reduction", ["phosa", "pair", "image"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_form_equals_the_every_pair_form_in_value_and_gradient(reduction, seed):
    """Five instances, random depth / coverage / ownership, a pair mask and weights with zeros:
    the gathered form and the (N, N, H, W) reference give the same loss and depth gradient."""
    g = torch.Generator().manual_seed(seed)
    n = 5
    depth = 1 + 4 * torch.rand(n, 12, 14, generator=g, dtype=D)
    cover = torch.rand(n, 12, 14, generator=g) > 0.4
    cover[4] = False  # an instance that renders nowhere
    owner = torch.randint(-1, n, (12, 14), generator=g)
    masks = owner[None] == torch.arange(n)[:, None, None]
    pair_mask = torch.rand(n, n, generator=g) > 0.3 if seed else None
    weight = torch.rand(n, n, generator=g, dtype=D) * (torch.rand(n, n, generator=g) > 0.2)
    for pw in (None, weight):
        a = depth.clone().requires_grad_(True)
        b = depth.clone().requires_grad_(True)
        fast = pairwise_ordinal_depth(a, cover, masks, pair_mask, pw, 1.5, 2.0, reduction)
        ref = pairwise_ordinal_depth_dense(b, cover, masks, pair_mask, pw, 1.5, 2.0, reduction)
        assert fast.item() > 0
        assert fast.item() == pytest.approx(ref.item(), rel=1e-12)
        fast.backward()
        ref.backward()
        assert torch.allclose(a.grad, b.grad, rtol=1e-12, atol=1e-15)


def test_sparse_form_is_zero_with_a_graph_when_no_silhouettes_overlap():
    depth = torch.rand(3, 6, 6, dtype=D, requires_grad=True)
    cover = torch.zeros(3, 6, 6, dtype=torch.bool)
    cover[0, :2], cover[1, 2:4], cover[2, 4:] = True, True, True
    masks = cover.clone()
    loss = pairwise_ordinal_depth(depth, cover, masks)
    assert loss.item() == 0.0 and loss.grad_fn is not None

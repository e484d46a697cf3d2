"""Ordinal depth loss on known layouts, against a naive per-pixel loop, and its gradient."""

import math

import pytest
import torch

from recon.errors import ReconError
from recon.losses import depth_order_loss, rendered_front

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


def _observed(front_in_overlap: int) -> torch.Tensor:
    y = torch.full((4, 10), -1, dtype=torch.long)
    y[:, :3], y[:, 6:9] = 0, 1
    y[:, 3:6] = front_in_overlap
    return y


def test_right_order_costs_nothing():
    depth, cover = _two_strips()
    depth.requires_grad_(True)
    loss = depth_order_loss(depth, cover, _observed(0))
    assert loss.item() == 0.0 and loss.grad_fn is not None


def test_swapped_order_is_penalised():
    depth, cover = _two_strips()
    loss = depth_order_loss(depth, cover, _observed(1))
    assert loss.item() == pytest.approx(12 * math.log1p(math.exp(1.0)) / 40)
    summed = depth_order_loss(depth, cover, _observed(1), reduction="sum")
    assert summed.item() == pytest.approx(12 * math.log1p(math.exp(1.0)))
    assert summed.item() > 12 * math.log(2)


def test_clamp_and_pair_mask():
    depth, cover = _two_strips(front_depth=2.0, back_depth=7.0)
    clamped = depth_order_loss(depth, cover, _observed(1), max_gap=2.0, reduction="sum")
    assert clamped.item() == pytest.approx(12 * math.log1p(math.exp(2.0)))
    mask = torch.ones(2, 2, dtype=torch.bool)
    mask[1, 0] = False  # do not penalise "1 observed in front of rendered 0"
    assert depth_order_loss(depth, cover, _observed(1), pair_mask=mask).item() == 0.0


def test_observed_instance_must_render():
    depth, cover = _two_strips()
    y = _observed(1)
    y[:, 0] = 1  # instance 1 observed where only instance 0 renders: not this loss's business
    assert depth_order_loss(depth, cover, y, reduction="sum").item() == pytest.approx(
        12 * math.log1p(math.exp(1.0)))


def _naive(depth, cover, observed, max_gap=None):
    n, h, w = depth.shape
    total = 0.0
    for r in range(h):
        for c in range(w):
            ks = [k for k in range(n) if cover[k, r, c]]
            y = int(observed[r, c])
            if not ks or y < 0 or not cover[y, r, c]:
                continue
            front = min(ks, key=lambda k: float(depth[k, r, c]))
            if front != y:
                gap = float(depth[y, r, c] - depth[front, r, c])
                gap = min(gap, max_gap) if max_gap is not None else gap
                total += math.log1p(math.exp(gap))
    return total / (h * w)


def test_matches_naive_loop_on_random_scene():
    g = torch.Generator().manual_seed(0)
    depth = torch.rand(3, 9, 11, generator=g, dtype=D) * 4 + 1
    cover = torch.rand(3, 9, 11, generator=g) > 0.4
    observed = torch.randint(-1, 3, (9, 11), generator=g)
    for max_gap in (None, 1.5):
        got = depth_order_loss(depth, cover, observed, max_gap=max_gap).item()
        assert got == pytest.approx(_naive(depth, cover, observed, max_gap))
        assert got > 0
    front = rendered_front(depth, cover)
    d = depth.masked_fill(~cover, torch.inf)
    assert torch.equal(front[cover.any(0)], d.argmin(0)[cover.any(0)])
    assert (front[~cover.any(0)] == -1).all()


def _naive_pair(depth, cover, observed, max_gap=None):
    """Per unordered pair {a, b}: sum of the costs of its wrong pixels (observed one, the other
    rendered in front) over its pixels observed as a or b where both render."""
    n, h, w = depth.shape
    cost, contested = {}, {}
    for r in range(h):
        for c in range(w):
            y = int(observed[r, c])
            if y < 0 or not cover[y, r, c]:
                continue
            ks = [k for k in range(n) if cover[k, r, c]]
            for b in ks:
                if b != y:
                    key = (min(y, b), max(y, b))
                    contested[key] = contested.get(key, 0) + 1
            front = min(ks, key=lambda k: float(depth[k, r, c]))
            if front != y:
                gap = float(depth[y, r, c] - depth[front, r, c])
                gap = min(gap, max_gap) if max_gap is not None else gap
                key = (min(y, front), max(y, front))
                cost[key] = cost.get(key, 0.0) + math.log1p(math.exp(gap))
    return sum(v / contested[k] for k, v in cost.items())


def test_pair_reduction_is_the_mean_over_each_pairs_contested_pixels():
    depth, cover = _two_strips()
    y = _observed(1)
    y[:2, 3:6] = 0  # 6 of the 12 overlap pixels observed as 0 (right), 6 as 1 (wrong)
    # pair {0, 1}: 12 contested pixels, 6 wrong
    got = depth_order_loss(depth, cover, y, reduction="pair").item()
    assert got == pytest.approx(6 * math.log1p(math.exp(1.0)) / 12)
    # the same share of a pair wrong costs the same however large the overlap
    big_d, big_c, big_y = torch.cat([depth] * 5, 1), torch.cat([cover] * 5, 1), torch.cat([y] * 5)
    assert depth_order_loss(big_d, big_c, big_y, reduction="pair").item() == pytest.approx(got)
    assert depth_order_loss(big_d, big_c, big_y, reduction="sum").item() == pytest.approx(
        5 * depth_order_loss(depth, cover, y, reduction="sum").item())


def test_pair_reduction_matches_naive_loop_and_gradcheck():
    g = torch.Generator().manual_seed(3)
    depth = (torch.rand(4, 8, 9, generator=g, dtype=D) * 4 + 1).requires_grad_(True)
    cover = torch.rand(4, 8, 9, generator=g) > 0.4
    observed = torch.randint(-1, 4, (8, 9), generator=g)
    for max_gap in (None, 1.5):
        got = depth_order_loss(depth, cover, observed, max_gap=max_gap, reduction="pair")
        assert got.item() == pytest.approx(_naive_pair(depth.detach(), cover, observed, max_gap))
        assert got.item() > 0
    assert torch.autograd.gradcheck(
        lambda d: depth_order_loss(d, cover, observed, reduction="pair"), (depth,))


def test_gradcheck_depth():
    g = torch.Generator().manual_seed(1)
    depth = (torch.rand(3, 6, 7, generator=g, dtype=D) * 3 + 1).requires_grad_(True)
    cover = torch.rand(3, 6, 7, generator=g) > 0.3
    observed = torch.randint(-1, 3, (6, 7), generator=g)
    assert depth_order_loss(depth, cover, observed).item() > 0
    assert torch.autograd.gradcheck(lambda d: depth_order_loss(d, cover, observed), (depth,))


def test_empty_and_bad_input():
    depth = torch.full((2, 3, 3), FAR, dtype=D, requires_grad=True)
    cover = torch.zeros(2, 3, 3, dtype=torch.bool)
    loss = depth_order_loss(depth, cover, torch.zeros(3, 3, dtype=torch.long))
    loss.backward()
    assert loss.item() == 0.0 and torch.equal(depth.grad, torch.zeros_like(depth))
    with pytest.raises(ReconError, match="coverage"):
        depth_order_loss(depth, cover[:1], torch.zeros(3, 3, dtype=torch.long))
    with pytest.raises(ReconError, match="observed"):
        depth_order_loss(depth, cover, torch.full((3, 3), 5, dtype=torch.long))
    with pytest.raises(ReconError, match="observed"):
        depth_order_loss(depth, cover, torch.zeros(3, 4, dtype=torch.long))

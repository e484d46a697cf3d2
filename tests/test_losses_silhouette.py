"""Occlusion-aware silhouette loss, edge helpers, off-screen penalty and the scale prior."""

import numpy as np
import pytest
import torch
from scipy import ndimage

from recon.errors import ReconError
from recon.losses import (
    edge_distance_transform,
    edge_map,
    occlusion_aware_silhouette,
    offscreen_penalty,
    scale_prior,
)

D = torch.float64


def _disc(h=40, w=48, cx=20.0, cy=18.0, r=9.0):
    yy, xx = np.mgrid[:h, :w]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r


def test_edge_map_is_outer_band():
    m = np.zeros((20, 20), bool)
    m[5:10, 6:12] = True
    band = edge_map(m, kernel=3)
    expected = ndimage.binary_dilation(m, structure=np.ones((3, 3))) & ~m
    assert np.array_equal(band, expected)
    assert not edge_map(np.ones((5, 5), bool)).any()


def test_edge_distance_transform_values():
    m = np.zeros((9, 9), bool)
    m[4, 4] = True
    dt = edge_distance_transform(m, kernel=3)  # band: the 8 neighbours of (4, 4)
    assert dt[4, 4].item() == pytest.approx(1.0) and dt[3, 3].item() == 0.0
    assert dt[4, 0].item() == pytest.approx(3.0)
    assert edge_distance_transform(m, kernel=3, power=0.5)[4, 0].item() == pytest.approx(3**0.5)
    assert torch.equal(edge_distance_transform(np.zeros((4, 4), bool)), torch.zeros(4, 4))


def test_perfect_fit_is_zero():
    m = _disc()
    target = torch.tensor(m[None], dtype=D)
    dt = edge_distance_transform(m, dtype=D)[None]
    terms = occlusion_aware_silhouette(target.clone(), target, edge_dt=dt)
    assert terms.mask.item() == 0.0 and terms.edge.item() == 0.0


def test_shift_costs_symmetric_difference_and_edge_grows():
    m = _disc()
    target = torch.tensor(m[None], dtype=D)
    dt = edge_distance_transform(m, dtype=D)[None]
    edges = []
    for shift in (1, 3, 6):
        s = torch.tensor(_disc(cx=20.0 + shift)[None], dtype=D)
        terms = occlusion_aware_silhouette(s, target, edge_dt=dt)
        assert terms.mask.item() == pytest.approx((m ^ _disc(cx=20.0 + shift)).sum() / m.size)
        edges.append(terms.edge.item())
    assert 0 < edges[0] < edges[1] < edges[2]


def test_occluded_pixels_are_ignored():
    full = _disc()
    occluder = np.zeros_like(full)
    occluder[:, 22:] = True
    visible_target = full & ~occluder
    s = torch.tensor(full[None], dtype=D)  # the whole object renders, partly behind the occluder
    eta = torch.tensor(~occluder[None])
    target = torch.tensor(visible_target[None])
    assert occlusion_aware_silhouette(s, target, visible=eta).mask.item() == 0.0
    assert occlusion_aware_silhouette(s, target).mask.item() > 0  # plain masked L2


def test_per_item_reduction_and_no_edge():
    m = _disc()
    target = torch.tensor(np.stack([m, m]), dtype=D)
    s = torch.tensor(np.stack([m, _disc(cx=25.0)]), dtype=D)
    per_item = occlusion_aware_silhouette(s, target, reduction="none")
    assert per_item.mask.shape == (2,) and per_item.mask[0].item() == 0.0
    assert torch.equal(per_item.edge, torch.zeros(2, dtype=D))
    summed = occlusion_aware_silhouette(s, target, edge_dt=torch.ones_like(s))
    assert summed.total(0.5).item() == pytest.approx(summed.mask.item() + 0.5 * summed.edge.item())


def test_gradcheck_silhouette():
    g = torch.Generator().manual_seed(0)
    s = torch.rand(2, 6, 7, generator=g, dtype=D).requires_grad_(True)
    target = torch.rand(2, 6, 7, generator=g) > 0.5
    eta = torch.rand(2, 6, 7, generator=g) > 0.2
    dt = torch.rand(2, 6, 7, generator=g, dtype=D)

    def loss(s):
        return occlusion_aware_silhouette(s, target, eta, dt, kernel=3).total(0.7)

    assert torch.autograd.gradcheck(loss, (s,))


def test_silhouette_bad_input():
    s = torch.zeros(1, 4, 4, dtype=D)
    with pytest.raises(ReconError, match="target"):
        occlusion_aware_silhouette(s, torch.zeros(1, 4, 5))
    with pytest.raises(ReconError, match="kernel"):
        occlusion_aware_silhouette(s, s, kernel=4)
    with pytest.raises(ReconError, match="edge_dt"):
        occlusion_aware_silhouette(s, s, edge_dt=torch.zeros(4, 4))


K = torch.tensor([[100.0, 0, 49.5], [0, 100, 39.5], [0, 0, 1]], dtype=D)  # 100 x 80 image


def test_offscreen_penalty_values():
    inside = torch.tensor([[0.0, 0.0, 2.0], [0.4, 0.3, 2.0]], dtype=D)
    assert offscreen_penalty(inside, K, 100, 80).item() == 0.0
    # x = 1.5 at z = 1 projects to u = 199.5, i.e. x_n = (2u + 1) / 100 - 1 = 3: penalty 2
    right = torch.tensor([[1.5, 0.0, 1.0]], dtype=D)
    assert offscreen_penalty(right, K, 100, 80).item() == pytest.approx(2.0)
    behind = torch.tensor([[0.0, 0.0, -0.5]], dtype=D)
    assert offscreen_penalty(behind, K, 100, 80).item() == pytest.approx(0.5 + 1e-3)
    too_far = torch.tensor([[0.0, 0.0, 101.0]], dtype=D)
    assert offscreen_penalty(too_far, K, 100, 80).item() == pytest.approx(1.0)
    batch = torch.stack([inside[:1], right])
    assert offscreen_penalty(batch, K, 100, 80, reduction="none").tolist() == pytest.approx(
        [0.0, 2.0])


def test_offscreen_gradcheck():
    pts = torch.tensor([[1.5, 0.2, 1.0], [-2.0, 1.1, 1.3], [0.1, 0.1, -0.2]], dtype=D,
                       requires_grad=True)
    assert torch.autograd.gradcheck(lambda p: offscreen_penalty(p, K, 100, 80), (pts,))


def test_scale_prior():
    s = torch.tensor([1.2, 0.5], dtype=D, requires_grad=True)
    assert scale_prior(s).item() == pytest.approx(0.04 + 0.25)
    mean = torch.tensor([1.0, 0.4], dtype=D)
    assert scale_prior(s, mean, std=0.1).item() == pytest.approx(4.0 + 1.0)
    assert torch.autograd.gradcheck(lambda s: scale_prior(s, mean, torch.tensor([0.2, 0.3],
                                                                                dtype=D)), (s,))
    empty = scale_prior(torch.zeros(0, dtype=D, requires_grad=True))
    assert empty.item() == 0.0 and empty.grad_fn is not None
    with pytest.raises(ReconError, match="mean"):
        scale_prior(s, torch.ones(3, dtype=D))
    with pytest.raises(ReconError, match="std"):
        scale_prior(s, std=0.0)


@pytest.mark.parametrize("kernel", [3, 7])
def test_box_max_equals_max_pool_with_the_same_gradient(kernel):
    """The separable window maximum against the 2-D pool, on silhouette-like images (hard 0 /
    1 with ramps: windows full of ties) and random ones: the same values, and the gradient on
    the same pixels."""
    from recon.losses.silhouette import box_max

    gen = torch.Generator().manual_seed(0)
    hard = (torch.rand(5, 20, 23, generator=gen, dtype=torch.float64) > 0.5).double()
    hard[:, ::3] = torch.rand(5, 7, 23, generator=gen, dtype=torch.float64).clamp(0.3, 1.0)
    for x in (hard, torch.rand(5, 20, 23, generator=gen, dtype=torch.float64)):
        x = x.clone().requires_grad_(True)
        weight = torch.randn(5, 20, 23, generator=gen, dtype=torch.float64)
        pooled = torch.nn.functional.max_pool2d(x[:, None], kernel, stride=1,
                                                padding=kernel // 2)[:, 0]
        (expected,) = torch.autograd.grad((pooled * weight).sum(), x)
        separable = box_max(x, kernel)
        (got,) = torch.autograd.grad((separable * weight).sum(), x)
        assert torch.equal(separable, pooled)
        assert torch.allclose(got, expected, rtol=0, atol=1e-12)
        assert torch.equal(got != 0, expected != 0)

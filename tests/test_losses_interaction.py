"""Coarse and fine interaction losses and the two interaction tests."""

import pytest
import torch

from recon.errors import ReconError
from recon.losses import (
    BoxOverlap2DZGap,
    BoxOverlap3D,
    PartPair,
    coarse_interaction,
    fine_interaction,
)

D = torch.float64


def _cloud(centre, half=0.5, n=50, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, 3, generator=g, dtype=D) * 2 - 1) * half + torch.tensor(centre, dtype=D)


def test_coarse_is_centroid_distance_and_decreases():
    values = []
    for x in (0.8, 0.6, 0.4, 0.2):
        a, b = _cloud([0, 0, 3]), _cloud([x, 0.1, 3], seed=1)
        got = coarse_interaction([a, b], [(0, 1)])
        assert got.item() == pytest.approx((a.mean(0) - b.mean(0)).norm().item())
        values.append(got.item())
    assert all(p > q for p, q in zip(values, values[1:], strict=False))


def test_coarse_zero_when_boxes_apart():
    a = _cloud([0, 0, 3]).requires_grad_(True)
    b = _cloud([1.2, 0, 3], seed=1)
    got = coarse_interaction([a, b], [(0, 1)])
    assert got.item() == 0.0 and got.grad_fn is not None
    assert coarse_interaction([a, b], [(0, 1)], BoxOverlap3D(expansion=0.5)).item() > 0
    assert coarse_interaction([a, b], []).item() == 0.0


def test_two_d_box_and_z_gap_test():
    K = torch.tensor([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]], dtype=D)
    a = _cloud([0, 0, 3], half=0.2)
    far_behind = _cloud([0, 0, 6], half=0.2, seed=1)  # same image box, 2.6 m z gap
    assert not BoxOverlap3D()(a, far_behind)
    assert BoxOverlap2DZGap(K, z_threshold=3.0)(a, far_behind)
    assert not BoxOverlap2DZGap(K, z_threshold=2.0)(a, far_behind)
    aside = _cloud([2, 0, 3], half=0.2, seed=2)
    assert not BoxOverlap2DZGap(K, z_threshold=10.0)(a, aside)
    got = coarse_interaction([a, far_behind], [(0, 1)], BoxOverlap2DZGap(K, z_threshold=3.0))
    assert got.item() == pytest.approx((a.mean(0) - far_behind.mean(0)).norm().item())


def test_fine_uses_part_vertices():
    body = _cloud([0, 0, 3])
    obj = _cloud([0.7, 0, 3], seed=1)
    hand = torch.nonzero(body[:, 0] > 0.3)[:, 0]
    handle = torch.nonzero(obj[:, 0] < 0.4)[:, 0]
    pair = PartPair(0, hand, 1, handle)
    got = fine_interaction([body, obj], [pair])
    expected = (body[hand].mean(0) - obj[handle].mean(0)).norm().item()
    assert got.item() == pytest.approx(expected)
    far_part = PartPair(0, torch.nonzero(body[:, 0] < -0.3)[:, 0], 1, handle)
    assert fine_interaction([body, obj], [far_part]).item() == 0.0


def test_gradcheck():
    a = _cloud([0, 0, 3], n=12).requires_grad_(True)
    b = _cloud([0.4, 0.1, 3.2], n=10, seed=1).requires_grad_(True)
    ids = torch.tensor([0, 3, 5])
    assert torch.autograd.gradcheck(lambda a, b: coarse_interaction([a, b], [(0, 1)]), (a, b))
    assert torch.autograd.gradcheck(
        lambda a, b: fine_interaction([a, b], [PartPair(0, ids, 1, ids)], BoxOverlap3D(1.0)),
        (a, b))


def test_coincident_centroids_have_finite_gradient():
    a = _cloud([0, 0, 3]).requires_grad_(True)
    got = coarse_interaction([a, a.detach().clone()], [(0, 1)])
    got.backward()
    assert torch.isfinite(a.grad).all()


def test_bad_input():
    a, b = _cloud([0, 0, 3]), _cloud([0.1, 0, 3])
    with pytest.raises(ReconError, match="pairs"):
        coarse_interaction([a, b], [(0, 2)])
    with pytest.raises(ReconError, match="a_ids"):
        fine_interaction([a, b], [PartPair(0, torch.tensor([99]), 1, torch.tensor([0]))])
    with pytest.raises(ReconError, match="vertices"):
        coarse_interaction([a[:, :2], b], [(0, 1)])
    with pytest.raises(ReconError, match="K"):
        BoxOverlap2DZGap(torch.eye(2, dtype=D))

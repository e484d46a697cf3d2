"""PHOSA's interaction tests and loss, the one form every method uses, on known geometry."""

import pytest
import torch

from recon.losses import box_iou, centroid_mse, image_box, person_partners, z_gap

D = torch.float64


def _cloud(centre, half=0.2, n=50, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, 3, generator=g, dtype=D) * 2 - 1) * half + torch.tensor(centre, dtype=D)


def test_image_box_projects_and_grows_about_its_centre():
    K = torch.tensor([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]], dtype=D)
    pts = torch.tensor([[0.0, 0.0, 2.0], [0.2, 0.4, 2.0]], dtype=D)
    assert image_box(pts, K).tolist() == pytest.approx([50, 40, 60, 60])
    assert image_box(pts, K, 1.0).tolist() == pytest.approx([45, 30, 65, 70])
    assert box_iou([0, 0, 2, 2], [1, 1, 3, 3]) == pytest.approx(1 / 7)
    assert box_iou([0, 0, 1, 1], [2, 2, 3, 3]) == 0.0


def test_person_pairs_need_overlapping_boxes_and_a_small_z_gap():
    K = torch.eye(3, dtype=D)
    a, b = _cloud([0.0, 0.0, 4.0]), _cloud([0.1, 0.0, 4.2], seed=1)  # overlap, same depth
    far = _cloud([0.1, 0.0, 6.0], seed=2)  # overlaps in the image, 1.4 m behind
    side = _cloud([3.0, 0.0, 4.0], seed=3)  # beside: no image overlap
    assert person_partners([a, b, far, side], 0.5, K) == [(0, 1)]
    assert person_partners([a, far], 2.0, K) == [(0, 1)]
    assert z_gap(a, far) == pytest.approx(float(far[:, 2].min() - a[:, 2].max()))


def test_centroid_mse_gradient_pulls_centroids_together():
    a = _cloud([0.0, 0.0, 4.0]).requires_grad_(True)
    b = _cloud([0.6, 0.0, 4.0], seed=1)
    loss = centroid_mse(a, b)
    expected = ((a.mean(0) - b.mean(0)) ** 2).mean()
    assert float(loss) == pytest.approx(float(expected))
    loss.backward()
    assert float(a.grad[:, 0].sum()) < 0  # moving a towards +x lowers the loss
    assert torch.autograd.gradcheck(lambda x: centroid_mse(x, b), (a.detach().clone()
                                                                     .requires_grad_(True),))

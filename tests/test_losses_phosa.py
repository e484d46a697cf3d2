"""PHOSA's terms against naive re-implementations written from the released formulas, on
small known scenes (values to 1e-5 relative)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from recon.losses import (
    centroid_mse,
    coarse_partners,
    edge_chamfer_sum,
    keep_ratio_silhouette,
    masked_sum_silhouette,
    pairwise_ordinal_depth,
    part_pair_interacts,
    z_gap,
)


def _scene(seed: int, n: int = 3, h: int = 6, w: int = 7):
    g = torch.Generator().manual_seed(seed)
    depth = 1 + 4 * torch.rand(n, h, w, generator=g, dtype=torch.float64)
    coverage = torch.rand(n, h, w, generator=g) > 0.3
    owner = torch.randint(-1, n, (h, w), generator=g)
    masks = owner[None] == torch.arange(n)[:, None, None]
    return depth, coverage, masks


def _naive_depth(depth, coverage, masks, allowed, weight, max_gap, area):
    n, h, w = depth.shape
    num_pairs = 0
    for i in range(n):
        for j in range(n):
            ok = allowed[i][j] or (i == j and (any(allowed[i]) or any(r[i] for r in allowed)))
            if ok and any(coverage[i, y, x] and coverage[j, y, x]
                          for y in range(h) for x in range(w)):
                num_pairs += 1
    total = 0.0
    for i in range(n):
        for j in range(n):
            if i == j or not allowed[i][j]:
                continue
            for y in range(h):
                for x in range(w):
                    di, dj = float(depth[i, y, x]), float(depth[j, y, x])
                    if (masks[i, y, x] and not masks[j, y, x] and coverage[i, y, x]
                            and coverage[j, y, x] and dj < di):
                        gap = min(max(di - dj, 0.0), max_gap)
                        total += weight[i][j] * math.log(1 + math.exp(gap)) * area
    return total / num_pairs


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pairwise_ordinal_depth_matches_the_released_formula(seed):
    depth, coverage, masks = _scene(seed)
    n = depth.shape[0]
    everyone = [[True] * n for _ in range(n)]
    ones = [[1.0] * n for _ in range(n)]
    got = pairwise_ordinal_depth(depth, coverage, masks, max_gap=2.0)
    assert float(got) == pytest.approx(_naive_depth(depth, coverage, masks, everyone, ones,
                                                    2.0, 1.0), rel=1e-5)
    # a subset of pairs, per-pair weights and a pixel area
    allowed = [[False, True, False], [True, False, False], [False, False, False]]
    weight = [[0.0, 0.5, 1.0], [2.0, 0.0, 3.0], [1.0, 1.0, 0.0]]
    got = pairwise_ordinal_depth(depth, coverage, masks, torch.tensor(allowed),
                                 torch.tensor(weight, dtype=torch.float64), 1.5, 16.0)
    assert float(got) == pytest.approx(_naive_depth(depth, coverage, masks, allowed, weight,
                                                    1.5, 16.0), rel=1e-5)


def test_pairwise_ordinal_depth_counts_people_pairs_and_self_pairs():
    """Two people overlapping on one pixel column, the back one observed there: one wrong
    pixel of gap 1, and 4 overlapping ordered pairs (0,0), (1,1), (0,1), (1,0)."""
    depth = torch.full((2, 1, 3), 100.0)
    coverage = torch.zeros(2, 1, 3, dtype=torch.bool)
    depth[0, 0, :2], coverage[0, 0, :2] = 3.0, True  # person 0, behind
    depth[1, 0, 1:], coverage[1, 0, 1:] = 2.0, True  # person 1, in front
    masks = torch.tensor([[[True, True, False]], [[False, False, True]]])
    got = pairwise_ordinal_depth(depth, coverage, masks)
    assert float(got) == pytest.approx(math.log(1 + math.e) / 4, rel=1e-6)
    d = depth.clone().requires_grad_(True)
    pairwise_ordinal_depth(d, coverage, masks).backward()
    assert d.grad[0, 0, 1] > 0 and d.grad[1, 0, 1] < 0  # push 0 forward, 1 back


def _naive_sil(s, t):
    keep = (t >= 0).astype(float)
    ref = (t > 0).astype(float)
    return ((keep * s - ref) ** 2).sum(), keep.sum()


def _naive_maxpool(x, k):
    h, w = x.shape
    r = k // 2
    out = np.zeros_like(x)
    for y in range(h):
        for x_ in range(w):
            out[y, x_] = x[max(0, y - r):y + r + 1, max(0, x_ - r):x_ + r + 1].max()
    return out


def test_silhouette_and_edge_terms_match_the_released_formulas():
    g = np.random.default_rng(3)
    s = g.random((2, 9, 8))
    t = g.integers(-1, 2, (2, 9, 8)).astype(np.float64)
    dt = g.random((9, 8))
    st, tt = torch.tensor(s), torch.tensor(t)
    ratio = keep_ratio_silhouette(st, tt)
    summed = masked_sum_silhouette(st, tt, pixel_area=4.0)
    edge = edge_chamfer_sum(st, tt, torch.tensor(dt), kernel=3, pixel_area=4.0)
    for b in range(2):
        sq, kept = _naive_sil(s[b], t[b])
        assert float(ratio[b]) == pytest.approx(sq / kept, rel=1e-5)
        assert float(summed[b]) == pytest.approx(4.0 * sq, rel=1e-5)
        x = (t[b] >= 0) * s[b]
        band = _naive_maxpool(x, 3) - x
        assert float(edge[b]) == pytest.approx(4.0 * (band * dt).sum(), rel=1e-5)


def test_centroid_mse_and_z_gap():
    a = torch.tensor([[0.0, 0.0, 1.0], [2.0, 0.0, 3.0]])
    b = torch.tensor([[1.0, 3.0, 5.0]])
    assert float(centroid_mse(a, b)) == pytest.approx((0 + 9 + 9) / 3)
    assert z_gap(a, b) == pytest.approx(2.0)
    assert z_gap(a, a + 0.5) == 0.0


def test_coarse_partners_take_the_best_overlap_within_the_z_gap():
    K = torch.eye(3)
    hand = torch.tensor([[0.0, 0.0, 4.0], [0.1 * 4, 0.1 * 4, 4.0]])
    person = torch.cat([hand, torch.tensor([[-0.5 * 4, -1.0 * 4, 4.2]])])
    near = torch.tensor([[0.05 * 4, 0.05 * 4, 4.1], [0.3 * 4, 0.3 * 4, 4.3]])  # overlaps hand
    far_box = torch.tensor([[0.05 * 20, 0.05 * 20, 20.0], [0.12 * 20, 0.12 * 20, 21.0]])
    parts = [{"left_hand": hand}]
    body = [("left_hand",), ("left_hand",)]
    # the far object overlaps more in 2D, but its z gap (> 15 m) exceeds the threshold
    pairs = coarse_partners([person], parts, [near, far_box], body, [0.0, 0.0], [2.0, 2.0], K)
    assert pairs == []  # PHOSA picks the best 2D overlap first, then tests its z gap
    pairs = coarse_partners([person], parts, [near], body[:1], [0.0], [2.0], K)
    assert pairs == [(0, 0)]
    away = torch.tensor([[0.5 * 4, 0.5 * 4, 4.0], [0.6 * 4, 0.6 * 4, 4.0]])
    assert coarse_partners([person], parts, [away], body[:1], [0.0], [2.0], K) == []
    # grown by PHOSA's expansion, the boxes touch and IoU > 0
    assert coarse_partners([person], parts, [away], body[:1], [4.0], [2.0], K) == [(0, 0)]


def test_part_pairs_need_touching_grown_boxes_and_a_small_z_gap():
    K = torch.eye(3)
    seat = torch.tensor([[0.0, 0.0, 4.0], [0.4, 0.4, 4.0]])  # image box 0..0.1
    butt = torch.tensor([[0.45, 0.45, 5.0], [1.0, 1.0, 5.0]])  # image box 0.09..0.2
    assert part_pair_interacts(seat, butt, 0.0, 2.0, K)
    assert not part_pair_interacts(seat, butt, 0.0, 0.5, K)  # z gap 1 m
    apart = butt * torch.tensor([2.0, 2.0, 1.0])  # image box 0.18..0.4
    assert not part_pair_interacts(seat, apart, 0.0, 2.0, K)
    assert part_pair_interacts(seat, apart, 2.5, 2.0, K)  # grown boxes touch

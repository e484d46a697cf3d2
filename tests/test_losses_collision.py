"""SDF collision between placed meshes on known geometry, pair selection and gradients."""

import numpy as np
import pytest
import torch
import trimesh

from recon.errors import ReconError
from recon.losses import (
    PlacedGrid,
    boxes_overlap,
    kind_pair_mask,
    overlapping_boxes,
    pair_collision,
    penetration,
    scene_collision,
    sdf_grid,
)

D = torch.float64


def _cube(resolution):
    m = trimesh.creation.box((1.0, 1.0, 1.0)).subdivide().subdivide()  # 98 vertices
    v, f = torch.tensor(m.vertices), torch.tensor(m.faces)
    return v, sdf_grid(v, f, resolution=resolution)


V, GRID = _cube(16)
_, ALIGNED = _cube(13)  # nodes every 0.1 over [-0.6, 0.6]: the cube's faces lie on nodes


def _placed(t, s=1.0, rot=None, grad=False, grid=GRID):
    t = torch.as_tensor(t, dtype=D).clone().requires_grad_(grad)
    s = torch.tensor(s, dtype=D, requires_grad=grad)
    rot = torch.eye(3, dtype=D) if rot is None else rot
    return PlacedGrid(grid, rot, t, s), s * V @ rot.T + t


def test_disjoint_boxes_cost_nothing():
    a, va = _placed([0.0, 0, 0], grad=True)
    b, vb = _placed([1.5, 0, 0], grad=True)
    terms = scene_collision([a, b], [va, vb])
    assert terms.total.item() == 0.0 and terms.total.grad_fn is not None
    terms.total.backward()
    assert torch.equal(a.translation.grad, torch.zeros(3, dtype=D))


def test_overlap_positive_and_decreasing_with_separation():
    values = []
    for gap in (0.5, 0.6, 0.7, 0.8, 0.9):
        a, va = _placed([0.0, 0, 0])
        b, vb = _placed([gap, 0.05, 0.0])
        values.append(scene_collision([a, b], [va, vb]).total.item())
    assert all(v > 0 for v in values)
    assert all(x > y for x, y in zip(values, values[1:], strict=False))


def test_penetration_matches_analytic_box_depth():
    """Cube j shifted by 0.8 along x: its vertices inside cube i lie in 0.3 <= x <= 0.5 on the
    faces y, z = +-0.5 (depth 0) or on the face x = 0.3 (depth 0.2), except on its edges; phi is
    linear between the nodes there, so trilinear sampling is exact."""
    a, _ = _placed([0.0, 0, 0], grid=ALIGNED)
    _, vb = _placed([0.8, 0.0, 0.0])
    expected = np.clip((0.5 - np.abs(vb.numpy())).min(-1), 0, None).sum()
    assert expected == pytest.approx(0.2 * 9)  # the 3 x 3 inner vertices of face x = 0.3
    assert penetration(a, vb).item() == pytest.approx(expected, rel=1e-6)
    gap = np.sqrt(0.8 ** 2 + 1e-6)
    assert pair_collision(a, vb, torch.tensor([0.8, 0, 0], dtype=D)).item() == pytest.approx(
        expected / np.exp(gap), rel=1e-6)


def test_robustifier_is_bounded():
    a, va = _placed([0.0, 0, 0])
    b, vb = _placed([0.1, 0, 0])
    plain = scene_collision([a, b], [va, vb]).total
    robust = scene_collision([a, b], [va, vb], rho=0.2).total
    assert 0 < robust.item() < 2 * len(V) and robust.item() != plain.item()


def test_pair_matrix_and_mask():
    placed = [_placed([0.0, 0, 0]), _placed([0.4, 0, 0]), _placed([0.8, 0.0, 0.1])]
    grids, verts = [p for p, _ in placed], [v for _, v in placed]
    terms = scene_collision(grids, verts)
    m = terms.pairs
    assert m.shape == (3, 3) and torch.equal(m.diagonal(), torch.zeros(3, dtype=D))
    assert m[0, 2].item() > 0  # boxes [-.5,.5] and [.3,1.3] overlap
    assert m[0, 1].item() == pytest.approx(
        pair_collision(grids[0], verts[1], grids[1].translation).item())
    assert terms.total.item() == pytest.approx(m.sum().item())
    only = torch.zeros(3, 3, dtype=torch.bool)
    only[1, 2] = True
    masked = scene_collision(grids, verts, pair_mask=only)
    assert masked.total.item() == pytest.approx(m[1, 2].item())
    # the total alone (the loss's form): the same value, no matrix
    alone = scene_collision(grids, verts, with_pairs=False)
    assert alone.pairs is None and alone.total.item() == terms.total.item()
    none = scene_collision(grids, verts, pair_mask=torch.zeros(3, 3, dtype=torch.bool),
                           with_pairs=False)
    assert none.total.item() == 0.0


def test_box_test_needs_all_three_axes():
    """Pairs are skipped per pair: a mesh separated from one neighbour still collides with
    another (the isolated-box filter bug would drop it)."""
    a, va = _placed([0.0, 0, 0])
    b, vb = _placed([0.7, 0, 0])
    c, vc = _placed([1.4, 0, 0])
    assert boxes_overlap(va, vb) and not boxes_overlap(va, vc)
    shifted = va + torch.tensor([0.2, 0.3, 1.1], dtype=D)  # overlaps along x, y, not z
    assert not boxes_overlap(va, shifted)
    terms = scene_collision([a, b, c], [va, vb, vc])
    assert terms.pairs[0, 1].item() > 0 and terms.pairs[1, 2].item() > 0
    assert terms.pairs[0, 2].item() == 0


def test_kind_pair_mask():
    m = kind_pair_mask(["human", "human", "object"], "human", "object")
    assert m.tolist() == [[False, False, True], [False, False, True], [True, True, False]]
    hh = kind_pair_mask(["human", "human", "object"], "human", "human")
    assert hh.tolist() == [[False, True, False], [True, False, False], [False, False, False]]
    with pytest.raises(ReconError, match="kinds"):
        kind_pair_mask(["human", "chair"], "human", "object")


def test_gradcheck_scene_collision():
    rng = np.random.default_rng(0)
    rot = torch.tensor(trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3])
    ta = torch.tensor([0.01, 0.02, -0.03], dtype=D, requires_grad=True)
    tb = torch.tensor([0.53, 0.11, 0.07], dtype=D, requires_grad=True)
    sa = torch.tensor(1.05, dtype=D, requires_grad=True)
    ra = rot.clone().requires_grad_(True)
    vb = (V @ rot.T * 0.9 + tb.detach()).requires_grad_(True)

    def loss(ta, tb, sa, ra, vb):
        a = PlacedGrid(GRID, ra, ta, sa)
        b = PlacedGrid(GRID, torch.eye(3, dtype=D), tb, torch.tensor(0.9, dtype=D))
        va = sa * V @ ra.T + ta
        return scene_collision([a, b], [va, vb], rho=0.2).total

    assert loss(ta, tb, sa, ra, vb).item() > 0
    assert torch.autograd.gradcheck(loss, (ta, tb, sa, ra, vb))


def test_same_translation_is_finite():
    a, va = _placed([0.0, 0, 0], grad=True)
    b, vb = _placed([0.0, 0, 0], grad=True)
    total = scene_collision([a, b], [va, vb]).total
    total.backward()
    assert torch.isfinite(a.translation.grad).all() and total.item() > 0


def test_single_mesh_and_bad_input():
    a, va = _placed([0.0, 0, 0], grad=True)
    one = scene_collision([a], [va])
    assert one.total.item() == 0.0 and one.total.grad_fn is not None
    with pytest.raises(ReconError, match="vertices"):
        scene_collision([a, a], [va])
    with pytest.raises(ReconError, match="pair_mask"):
        scene_collision([a, a], [va, va], pair_mask=torch.ones(3, 3, dtype=torch.bool))
    with pytest.raises(ReconError, match="translation"):
        scene_collision([PlacedGrid(GRID, a.rotation, torch.zeros(2, dtype=D), a.scale)], [va])


def test_overlapping_boxes_matrix_equals_the_pairwise_test():
    """Random point clouds, some touching, some apart, one sharing only a face: the matrix built
    from each set's bounds taken once equals boxes_overlap pair by pair."""
    g = torch.Generator().manual_seed(3)
    clouds = [torch.rand(20, 3, generator=g) + torch.tensor([k * 0.6, 0.0, 0.0])
              for k in range(5)]
    clouds.append(torch.tensor([[1.0, 0.0, 0.0], [1.2, 1.0, 1.0]]) + clouds[1].amax(0)
                  - torch.tensor([1.0, 0.0, 0.0]))
    others = clouds[::2]
    got = overlapping_boxes(clouds, others)
    want = [[boxes_overlap(a, b) for b in others] for a in clouds]
    assert got == want and any(any(r) for r in want) and not all(all(r) for r in want)
    assert overlapping_boxes(clouds, clouds) == [[boxes_overlap(a, b) for b in clouds]
                                                  for a in clouds]
    assert overlapping_boxes([], clouds) == [] and overlapping_boxes(clouds, []) == [[]] * 6


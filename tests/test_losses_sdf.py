"""Penetration grids: fast construction against naive references, sampling axis order,
transforms and gradients."""

import os

import numpy as np
import pytest
import torch
import trimesh

from recon.errors import ReconError
from recon.losses import SDFGrid, grid_box, point_mesh_distance, sample_phi, sdf_grid
from recon.losses.geometry import point_triangle_distance
from recon.losses.sdf import inside_lattice


def _mesh(m: trimesh.Trimesh) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.tensor(m.vertices), torch.tensor(m.faces)


def _nodes(grid: SDFGrid) -> torch.Tensor:
    """(Z, Y, X, 3) node positions."""
    gx, gy, gz = grid.resolution
    axes = [torch.linspace(float(grid.lower[a]), float(grid.upper[a]), n, dtype=torch.float64)
            for a, n in enumerate((gx, gy, gz))]
    z, y, x = torch.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    return torch.stack([x, y, z], dim=-1)


def _naive_phi(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Slow reference: trimesh's exact signed distance (positive inside)."""
    return np.maximum(trimesh.proximity.signed_distance(mesh, points), 0.0)


def test_box_grid_is_exact_at_nodes():
    half = np.array([0.5, 0.3, 0.2])
    v, f = _mesh(trimesh.creation.box(2 * half))
    grid = sdf_grid(v, f, resolution=32)
    lo, hi = grid_box(v)
    assert torch.allclose(grid.lower, lo) and torch.allclose(grid.upper, hi)
    assert torch.allclose(grid.upper - grid.lower, torch.tensor(2 * half * 1.2))  # per-axis pad
    p = _nodes(grid).numpy()
    expected = np.clip((half - np.abs(p)).min(-1), 0, None)  # distance to the nearest face
    np.testing.assert_allclose(grid.phi.numpy(), expected, atol=1e-9)


@pytest.mark.parametrize("shape", ["sphere", "torus"])
def test_grid_matches_naive_reference(shape):
    mesh = (trimesh.creation.icosphere(3, 0.5) if shape == "sphere"
            else trimesh.creation.torus(0.5, 0.2, major_sections=24, minor_sections=12))
    v, f = _mesh(mesh)
    grid = sdf_grid(v, f, resolution=24)
    nodes = _nodes(grid).reshape(-1, 3).numpy()
    # inside test on every node against embree/ray-based containment
    inside = grid.phi.reshape(-1).numpy() > 0
    ref_inside = mesh.contains(nodes)
    differ = nodes[inside != ref_inside]
    if len(differ):  # disagreement only on the surface itself
        assert (np.abs(trimesh.proximity.signed_distance(mesh, differ)) < 1e-6).all()
    # exact values at a random subset of nodes
    rng = np.random.default_rng(0)
    pick = rng.choice(len(nodes), 200, replace=False)
    np.testing.assert_allclose(grid.phi.reshape(-1).numpy()[pick], _naive_phi(mesh, nodes[pick]),
                               atol=1e-7)
    # trilinear samples between nodes: within half a voxel
    pts = rng.uniform(grid.lower.numpy(), grid.upper.numpy(), (150, 3))
    got = sample_phi(grid, torch.tensor(pts)).numpy()
    assert np.abs(got - _naive_phi(mesh, pts)).max() <= 0.5 * float(grid.spacing.max())


def test_cubic_box_and_resolution():
    v, f = _mesh(trimesh.creation.box((1.0, 0.5, 0.25)))
    grid = sdf_grid(v, f, resolution=9, cubic=True, padding=0.0)
    assert grid.phi.shape == (9, 9, 9)
    assert torch.allclose(grid.upper - grid.lower, torch.full((3,), 1.0, dtype=torch.float64))


def test_point_triangle_distance_matches_closest_point():
    rng = np.random.default_rng(1)
    tri = rng.normal(size=(500, 3, 3))
    p = rng.normal(size=(500, 3)) * 2
    ref = np.linalg.norm(trimesh.triangles.closest_point(tri, p) - p, axis=1)
    got = point_triangle_distance(torch.tensor(p), torch.tensor(tri)).numpy()
    np.testing.assert_allclose(got, ref, atol=1e-9)


def test_point_mesh_distance_culling_is_exact():
    mesh = trimesh.creation.icosphere(3, 0.5)
    v, f = _mesh(mesh)
    p = torch.tensor(np.random.default_rng(2).uniform(-0.6, 0.6, (500, 3)))
    ref = np.abs(trimesh.proximity.signed_distance(mesh, p.numpy()))
    for cell in (None, 0.1):
        np.testing.assert_allclose(point_mesh_distance(p, v, f, cell).numpy(), ref, atol=1e-9)


def test_inside_lattice_axes():
    """A box off-centre in x only: the inside nodes must sit where x says, in the [z, y, x]
    layout."""
    m = trimesh.creation.box((0.2, 1.0, 1.0))
    m.apply_translation((0.3, 0, 0))
    v, f = _mesh(m)
    lower = torch.tensor([-0.5, -0.55, -0.55], dtype=torch.float64)
    spacing = torch.full((3,), 0.1, dtype=torch.float64)
    inside = inside_lattice(v, f, lower, spacing, 12)
    xs = lower[0] + spacing[0] * torch.arange(12, dtype=torch.float64)
    expected_x = (xs > 0.2) & (xs < 0.4)
    yz = lower[1] + spacing[1] * torch.arange(12, dtype=torch.float64)
    assert torch.equal(inside.any(0).any(0), expected_x)
    assert torch.equal(inside.any(1).any(1), yz.abs() < 0.5)  # along z
    assert torch.equal(inside.any(0).any(1), yz.abs() < 0.5)  # along y


def test_sample_axis_order():
    """phi[k, j, i] = i + 10 j + 100 k must be read back at node (x_i, y_j, z_k)."""
    gx, gy, gz = 4, 5, 6
    k, j, i = torch.meshgrid(torch.arange(gz), torch.arange(gy), torch.arange(gx), indexing="ij")
    phi = (i + 10 * j + 100 * k).double()
    grid = SDFGrid(phi, torch.tensor([0.0, -1.0, 2.0], dtype=torch.float64),
                   torch.tensor([3.0, 3.0, 7.0], dtype=torch.float64))
    # (i, j, k) = (1, 1, 2) and (2.5, 3, 5)
    node = torch.tensor([[1.0, 0.0, 4.0], [2.5, 2.0, 7.0]], dtype=torch.float64)
    assert torch.allclose(sample_phi(grid, node), torch.tensor([211.0, 532.5],
                                                               dtype=torch.float64))
    outside = torch.tensor([[10.0, 0.0, 4.0]], dtype=torch.float64)
    assert sample_phi(grid, outside).item() == 0.0


def test_sample_with_similarity_transform():
    v, f = _mesh(trimesh.creation.box((1.0, 0.6, 0.4)))
    grid = sdf_grid(v, f, resolution=16)
    rng = np.random.default_rng(3)
    local = torch.tensor(rng.uniform(-0.5, 0.5, (50, 3)))
    rot = torch.tensor(trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3])
    t, s = torch.tensor([0.3, -1.0, 4.0], dtype=torch.float64), torch.tensor(1.7,
                                                                             dtype=torch.float64)
    world = s * local @ rot.T + t
    assert torch.allclose(sample_phi(grid, world, rot, t, s), s * sample_phi(grid, local))


def test_sample_gradcheck():
    v, f = _mesh(trimesh.creation.icosphere(2, 0.5))
    grid = sdf_grid(v, f, resolution=12)
    rng = np.random.default_rng(4)
    pts = torch.tensor(rng.uniform(-0.3, 0.3, (20, 3)), requires_grad=True)
    rot = torch.tensor(trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3],
                       requires_grad=True)
    t = torch.tensor([0.05, -0.02, 0.01], dtype=torch.float64, requires_grad=True)
    s = torch.tensor(1.1, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda *a: sample_phi(grid, *a), (pts, rot, t, s))


def test_bad_meshes_raise():
    m = trimesh.creation.box((1, 1, 1))
    v, f = _mesh(m)
    with pytest.raises(ReconError, match="watertight"):
        sdf_grid(v, f[:-1])
    with pytest.raises(ReconError, match="faces"):
        sdf_grid(v, f.double())
    with pytest.raises(ReconError, match="faces"):
        sdf_grid(v, f + 100)
    with pytest.raises(ReconError, match="vertices"):
        sdf_grid(v[:, :2], f)
    with pytest.raises(ReconError, match="resolution"):
        sdf_grid(v, f, resolution=1)
    grid = sdf_grid(v, f, resolution=4)
    with pytest.raises(ReconError, match="rotation"):
        sample_phi(grid, v, rotation=torch.eye(2, dtype=torch.float64))


@pytest.mark.skipif("ANNY_CACHE_DIR" not in os.environ, reason="needs the prebuilt anny cache")
def test_anny_proxy_grid_matches_naive_reference():
    import anny

    model = anny.Anny(topology="notoes_collapse5pc")
    with torch.no_grad():
        v = model()["vertices"][0]
    f = model.get_triangular_faces()
    grid = sdf_grid(v.float(), f, resolution=32)
    assert grid.phi.dtype == torch.float32 and grid.phi.shape == (32, 32, 32)
    mesh = trimesh.Trimesh(v.numpy(), f.numpy(), process=False)
    nodes = _nodes(grid.to(dtype=torch.float64)).reshape(-1, 3).numpy()
    phi = grid.phi.reshape(-1).double().numpy()
    rng = np.random.default_rng(5)
    pick = np.concatenate([rng.choice(np.flatnonzero(phi > 0), 100, replace=False),
                           rng.choice(np.flatnonzero(phi == 0), 60, replace=False)])
    np.testing.assert_allclose(phi[pick], _naive_phi(mesh, nodes[pick]), atol=1e-5)

"""Ray casting, inside tests, surface distances and pair collisions on known geometry."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from eval.metrics.collision import intersection_volume, pair_collision
from eval.metrics.raycast import (
    RayMesh,
    VoxelGrid,
    depth_map,
    inside_by_parity,
    occupancy,
    projected_box,
)
from recon.scene import Camera


def box(extents, centre) -> RayMesh:
    mesh = trimesh.creation.box(extents=extents)
    return RayMesh.from_arrays(mesh.vertices + centre, mesh.faces)


def sphere(radius, centre, subdivisions=4) -> RayMesh:
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return RayMesh.from_arrays(mesh.vertices + centre, mesh.faces)


def test_depth_map_of_a_box_is_its_front_face_depth():
    camera = Camera.default(64, 48)
    depth = depth_map(box([0.5, 0.5, 0.5], [0.0, 0.0, 3.0]), camera)
    # The front face z = 2.75 spans |x|, |y| <= 0.25: pixels |u - cx| <= f * 0.25 / 2.75.
    half = camera.f * 0.25 / 2.75
    us, vs = np.meshgrid(np.arange(64), np.arange(48))
    front = (np.abs(us - camera.cx) < half - 0.5) & (np.abs(vs - camera.cy) < half - 0.5)
    assert np.allclose(depth[front], 2.75, atol=1e-5)
    far = (np.abs(us - camera.cx) > half + 1) | (np.abs(vs - camera.cy) > half + 1)
    assert np.isinf(depth[far]).all()


def test_projected_box_clips_and_skips_off_image_meshes():
    camera = Camera.default(64, 48)
    assert projected_box(np.array([[10.0, 0.0, 1.0], [11.0, 0.1, 1.0]]), camera) is None
    assert projected_box(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]), camera) == (0, 0, 64, 48)
    x0, y0, x1, y1 = projected_box(np.array([[-0.1, -0.1, 1.0], [0.1, 0.1, 1.0]]), camera)
    assert (x0, x1) == (25, 40) and (y0, y1) == (17, 32)


def test_parity_inside_matches_a_sphere():
    ball = sphere(0.5, [0.0, 0.0, 2.0])
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.7, 0.7, (2000, 3)) + [0.0, 0.0, 2.0]
    r = np.linalg.norm(points - [0.0, 0.0, 2.0], axis=1)
    clear = np.abs(r - 0.5) > 0.01  # the icosphere is within 3 mm of the true sphere
    inside = inside_by_parity(ball, points)
    assert (inside[clear] == (r[clear] < 0.5)).all()


def test_surface_distance_matches_a_naive_loop():
    ball = sphere(0.4, [0.1, -0.2, 2.5], subdivisions=3)
    rng = np.random.default_rng(1)
    points = rng.uniform(-0.6, 0.6, (60, 3)) + [0.1, -0.2, 2.5]
    triangles = ball.mesh.triangles
    naive = np.array([np.linalg.norm(trimesh.triangles.closest_point(
        triangles, np.repeat(p[None], len(triangles), axis=0)) - p, axis=1).min()
        for p in points])
    assert np.allclose(ball.triangle_index.distances(points), naive, atol=1e-9)


def test_occupancy_volume_of_a_sphere():
    ball = sphere(0.3, [0.0, 0.0, 2.0])
    grid = VoxelGrid.over(ball.lower, ball.upper, 0.01)
    volume = occupancy(ball, grid).sum() * grid.cell_volume
    assert volume == pytest.approx(ball.mesh.volume, rel=0.02)


def test_boxes_overlapping_by_5cm_collide():
    small = box([0.4, 0.4, 0.4], [0.0, 0.0, 3.0])
    big = box([0.6, 0.6, 0.6], [0.45, 0.0, 3.0])  # spans x from 0.15: 5 cm into `small`
    col = pair_collision(small, big)
    assert col.collides
    assert col.max_depth_m == pytest.approx(0.05, abs=0.005)
    assert col.mean_depth_m == pytest.approx(0.05, abs=0.005)
    assert col.volume_m3 == pytest.approx(0.05 * 0.4 * 0.4, rel=0.05)
    # Same answer with the roles swapped and with a dense mesh (many inside vertices).
    dense = trimesh.creation.box(extents=[0.4, 0.4, 0.4]).subdivide().subdivide()
    dense = RayMesh.from_arrays(dense.vertices + [0.0, 0.0, 3.0], dense.faces)
    col = pair_collision(big, dense)
    assert col.collides and col.n_inside > 4
    assert col.max_depth_m == pytest.approx(0.05, abs=0.005)


def test_boxes_apart_do_not_collide():
    col = pair_collision(box([0.4] * 3, [0.0, 0.0, 3.0]), box([0.6] * 3, [0.55, 0.0, 3.0]))
    assert not col.collides and col.n_inside == 0 and col.volume_m3 == 0.0


def test_shallow_contact_is_below_the_tolerance():
    small = box([0.4, 0.4, 0.4], [0.0, 0.0, 3.0])
    big = box([0.6, 0.6, 0.6], [0.495, 0.0, 3.0])  # 5 mm deep
    assert not pair_collision(small, big, col_tol=0.01).collides
    col = pair_collision(small, big, col_tol=0.001)
    assert col.collides and col.max_depth_m == pytest.approx(0.005, abs=0.001)


def test_sphere_lens_volume():
    a, b = sphere(0.3, [0.0, 0.0, 3.0]), sphere(0.3, [0.4, 0.0, 3.0])
    r, d = 0.3, 0.4
    lens = np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
    assert intersection_volume(a, b, voxel=0.01) == pytest.approx(lens, rel=0.05)
    col = pair_collision(a, b)
    # The deepest vertex of one sphere inside the other: 2r - d = 0.2 m along the axis.
    assert col.collides and col.max_depth_m == pytest.approx(0.2, abs=0.01)

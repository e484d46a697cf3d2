"""Embree ray casting: per-instance depth maps, inside/outside tests by ray parity and
occupancy grids.

The metrics make their own depth and coverage here rather than through the method's
renderer, so the evaluation is an independent reference. Rays leave the camera centre
through pixel centres at integer pixel coordinates ``(u, v)`` of the scene's camera
(OpenCV convention: x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from eval.metrics.distance import TriangleIndex
from recon.scene import Camera

# Three fixed, non-axis-aligned, pairwise far-apart directions for the parity vote; irrational
# components keep them off the edges and faces of axis-aligned meshes.
_PARITY_DIRECTIONS = np.array([
    [0.5773502691896258, 0.5773502691896258, 0.5773502691896258],
    [-0.7071067811865476, 0.1414213562373095, 0.6928203230275509],
    [0.2672612419124244, -0.8017837257372732, 0.5345224838248488],
])
_PARITY_DIRECTIONS = _PARITY_DIRECTIONS + np.array([1e-3 * math.pi, 1e-3 * math.e, 1e-3 * 0.7])
_PARITY_DIRECTIONS /= np.linalg.norm(_PARITY_DIRECTIONS, axis=1, keepdims=True)
_MAX_HITS = 200

PixelBox = tuple[int, int, int, int]  # x0, y0, x1, y1: integer pixel coordinates, end exclusive


@dataclass(frozen=True)
class RayMesh:
    """A mesh with its ray intersector (BVH built on first use) and its bounds."""

    mesh: trimesh.Trimesh
    intersector: RayMeshIntersector
    lower: np.ndarray  # (3,) axis-aligned bounds, metres
    upper: np.ndarray  # (3,)

    @classmethod
    def from_arrays(cls, vertices: np.ndarray, faces: np.ndarray) -> RayMesh:
        """Wrap (V, 3) vertices and (F, 3) faces without any processing of the topology."""
        mesh = trimesh.Trimesh(np.asarray(vertices, dtype=np.float64),
                               np.asarray(faces, dtype=np.int64), process=False)
        return cls(mesh=mesh, intersector=RayMeshIntersector(mesh),
                   lower=mesh.vertices.min(axis=0), upper=mesh.vertices.max(axis=0))

    @cached_property
    def triangle_index(self) -> TriangleIndex:
        """Index for exact point-to-surface distances, built on first use."""
        return TriangleIndex.of(self.mesh)

    def count_hits(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, ...]:
        """All surface hits along (N, 3) rays: (ray index (M,), hit location (M, 3))."""
        _, index_ray, locations = self.intersector.intersects_id(
            origins, directions, multiple_hits=True, max_hits=_MAX_HITS, return_locations=True)
        return index_ray, locations


def projected_box(vertices: np.ndarray, camera: Camera) -> PixelBox | None:
    """Integer pixel box holding every pixel centre the mesh can cover, clipped to the image;
    the whole image when the mesh reaches the camera plane; None when off-image."""
    if not (vertices[:, 2] > 1e-6).all():
        return 0, 0, camera.width, camera.height
    uv = camera.project(np.asarray(vertices, dtype=np.float64))
    x0, y0 = np.floor(uv.min(axis=0)).astype(int)
    x1, y1 = np.ceil(uv.max(axis=0)).astype(int) + 1
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, camera.width), min(y1, camera.height)
    if x0 >= x1 or y0 >= y1:
        return None
    return int(x0), int(y0), int(x1), int(y1)


def depth_map(ray_mesh: RayMesh, camera: Camera) -> np.ndarray:
    """(H, W) float32 z-buffer of the mesh (camera-frame z of the first hit), +inf where the
    ray through the pixel centre misses; rays are cast only inside the projected box."""
    depth = np.full((camera.height, camera.width), np.inf, dtype=np.float32)
    box = projected_box(ray_mesh.mesh.vertices, camera)
    if box is None:
        return depth
    x0, y0, x1, y1 = box
    us, vs = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))  # (h, w) each
    directions = np.stack([(us.ravel() - camera.cx) / camera.f,
                           (vs.ravel() - camera.cy) / camera.f,
                           np.ones(us.size)], axis=1)  # (h*w, 3)
    origins = np.zeros_like(directions)
    _, index_ray, locations = ray_mesh.intersector.intersects_id(
        origins, directions, multiple_hits=False, return_locations=True)
    crop = np.full(us.size, np.inf, dtype=np.float32)
    crop[index_ray] = locations[:, 2]
    depth[y0:y1, x0:x1] = crop.reshape(us.shape)
    return depth


def inside_by_parity(ray_mesh: RayMesh, points: np.ndarray) -> np.ndarray:
    """(N,) bool: which (N, 3) points lie inside the (watertight) mesh, by the parity of the
    surface crossings along three fixed directions and a majority vote. Points outside the
    mesh's bounds are outside without casting."""
    points = np.asarray(points, dtype=np.float64)
    inside = np.zeros(len(points), dtype=bool)
    candidates = np.flatnonzero(((points >= ray_mesh.lower) & (points <= ray_mesh.upper))
                                .all(axis=1))
    if len(candidates) == 0:
        return inside
    votes = np.zeros(len(candidates), dtype=np.int64)
    for direction in _PARITY_DIRECTIONS:
        directions = np.broadcast_to(direction, (len(candidates), 3))
        index_ray, _ = ray_mesh.count_hits(points[candidates], directions)
        crossings = np.bincount(index_ray, minlength=len(candidates))
        votes += crossings % 2
    inside[candidates] = votes >= 2
    return inside


@dataclass(frozen=True)
class VoxelGrid:
    """A regular grid tiling the box [lower, upper] exactly: ``shape`` cells of size ``step``."""

    lower: np.ndarray  # (3,)
    step: np.ndarray  # (3,)
    shape: tuple[int, int, int]

    @classmethod
    def over(cls, lower: np.ndarray, upper: np.ndarray, voxel: float) -> VoxelGrid:
        extent = np.maximum(np.asarray(upper, float) - lower, 0.0)
        counts = np.maximum(np.ceil(extent / voxel - 1e-9), 1).astype(int)
        return cls(lower=np.asarray(lower, float), step=extent / counts,
                   shape=tuple(int(c) for c in counts))

    def centres(self, axis: int) -> np.ndarray:
        return self.lower[axis] + (np.arange(self.shape[axis]) + 0.5) * self.step[axis]

    @property
    def cell_volume(self) -> float:
        return float(np.prod(self.step))


def occupancy(ray_mesh: RayMesh, grid: VoxelGrid) -> np.ndarray:
    """Bool grid of ``grid.shape``: cell centres inside the mesh. One ray per grid column along
    each axis counts crossings before every centre (scanline parity); the three axes vote."""
    votes = np.zeros(grid.shape, dtype=np.int8)
    for axis in range(3):
        votes += _scanline_parity(ray_mesh, grid, axis)
    return votes >= 2


def _scanline_parity(ray_mesh: RayMesh, grid: VoxelGrid, axis: int) -> np.ndarray:
    """Parity of crossings before each cell centre, for rays along ``axis`` entering the mesh
    bounds from below."""
    others = [k for k in range(3) if k != axis]
    ca, cb = np.meshgrid(grid.centres(others[0]), grid.centres(others[1]), indexing="ij")
    n_rays = ca.size
    origins = np.empty((n_rays, 3))
    origins[:, others[0]] = ca.ravel()
    origins[:, others[1]] = cb.ravel()
    origins[:, axis] = min(ray_mesh.lower[axis], grid.lower[axis]) - 0.01
    directions = np.zeros((n_rays, 3))
    directions[:, axis] = 1.0
    index_ray, locations = ray_mesh.count_hits(origins, directions)
    centres = grid.centres(axis)
    first_cell_after = np.searchsorted(centres, locations[:, axis], side="right")  # (M,)
    flips = np.zeros((n_rays, len(centres) + 1), dtype=np.int32)
    np.add.at(flips, (index_ray, first_cell_after), 1)
    parity = (np.cumsum(flips[:, :-1], axis=1) % 2).astype(np.int8)  # (n_rays, n_axis)
    parity = parity.reshape(ca.shape + (len(centres),))  # (n_o0, n_o1, n_axis)
    # Back to (x, y, z) order: the ray axis is last in `parity`.
    order = [others[0], others[1], axis]
    return np.transpose(parity, np.argsort(order))

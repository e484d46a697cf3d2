"""Interpenetration of a pair of meshes (DESIGN.md §4, E_H-col / E_HO-col).

A pair interpenetrates when either mesh has a vertex inside the other deeper than
``col_tol``. Inside/outside comes from ray parity (meshes are expected to be watertight),
the depth of an inside vertex is its distance to the other mesh's surface, and the
intersection volume is counted on an occupancy grid over the overlap of the two meshes'
axis-aligned boxes (a cell counts when its centre is inside both meshes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eval.metrics.raycast import RayMesh, VoxelGrid, inside_by_parity, occupancy

DEFAULT_COL_TOL_M = 0.01
DEFAULT_VOXEL_M = 0.01


@dataclass(frozen=True)
class Collision:
    """Interpenetration of one pair. Depths in metres, volume in cubic metres."""

    collides: bool  # some vertex is deeper than col_tol inside the other mesh
    n_inside: int  # vertices of either mesh inside the other
    mean_depth_m: float  # mean depth of the inside vertices; 0.0 when none is inside
    max_depth_m: float  # 0.0 when none is inside
    volume_m3: float


def penetration_depths(inner: RayMesh, outer: RayMesh) -> np.ndarray:
    """Depths (m) of the vertices of ``inner`` that lie inside ``outer``: their distance to
    ``outer``'s surface. Returns a (K,) array, K = number of inside vertices."""
    vertices = inner.mesh.vertices  # (V, 3)
    inside = inside_by_parity(outer, vertices)
    if not inside.any():
        return np.zeros(0)
    return outer.triangle_index.distances(vertices[inside])


def intersection_volume(a: RayMesh, b: RayMesh, voxel: float = DEFAULT_VOXEL_M) -> float:
    """Volume (m³) inside both meshes, from an occupancy grid of about ``voxel``-sized cells
    tiling the intersection of their bounding boxes; 0.0 when the boxes are disjoint."""
    lower = np.maximum(a.lower, b.lower)
    upper = np.minimum(a.upper, b.upper)
    if (upper <= lower).any():
        return 0.0
    grid = VoxelGrid.over(lower, upper, voxel)
    inside_a = occupancy(a, grid)
    if not inside_a.any():
        return 0.0
    both = inside_a & occupancy(b, grid)
    return float(both.sum()) * grid.cell_volume


def pair_collision(a: RayMesh, b: RayMesh, col_tol: float = DEFAULT_COL_TOL_M,
                   voxel: float = DEFAULT_VOXEL_M) -> Collision:
    """Interpenetration of meshes ``a`` and ``b`` (both directions)."""
    if (np.minimum(a.upper, b.upper) < np.maximum(a.lower, b.lower)).any():
        return Collision(collides=False, n_inside=0, mean_depth_m=0.0, max_depth_m=0.0,
                         volume_m3=0.0)
    depths = np.concatenate([penetration_depths(a, b), penetration_depths(b, a)])
    deepest = float(depths.max()) if len(depths) else 0.0
    return Collision(collides=deepest > col_tol, n_inside=len(depths),
                     mean_depth_m=float(depths.mean()) if len(depths) else 0.0,
                     max_depth_m=deepest, volume_m3=intersection_volume(a, b, voxel))

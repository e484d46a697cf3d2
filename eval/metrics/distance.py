"""Exact distance from points to a triangle mesh's surface, vectorised.

A k-d tree over triangle centroids gives, for each point, an upper bound (the exact distance
to the triangles with the nearest centroids); every triangle that could be closer has its
centroid within that bound plus the largest centroid-to-corner radius, and only those
candidates are tested exactly (``trimesh.triangles.closest_point``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import trimesh
from scipy.spatial import cKDTree

_NEAREST_CENTROIDS = 8
_MAX_PAIRS_PER_BATCH = 200_000
_POINTS_PER_BATCH = 256


@dataclass(frozen=True)
class TriangleIndex:
    """Triangles of a mesh indexed by centroid for distance queries."""

    triangles: np.ndarray  # (F, 3, 3)

    @classmethod
    def of(cls, mesh: trimesh.Trimesh) -> TriangleIndex:
        return cls(triangles=np.asarray(mesh.vertices, dtype=np.float64)[mesh.faces])

    @cached_property
    def centroids(self) -> np.ndarray:
        return self.triangles.mean(axis=1)  # (F, 3)

    @cached_property
    def radii(self) -> np.ndarray:
        """(F,) distance from each centroid to its farthest corner."""
        return np.linalg.norm(self.triangles - self.centroids[:, None], axis=2).max(axis=1)

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.centroids)

    def distances(self, points: np.ndarray) -> np.ndarray:
        """(N,) exact distances from (N, 3) points to the surface."""
        points = np.asarray(points, dtype=np.float64)
        if len(points) == 0:
            return np.zeros(0)
        k = min(_NEAREST_CENTROIDS, len(self.triangles))
        _, near = self.tree.query(points, k=k)  # (N, k)
        near = near.reshape(len(points), k)
        bound = self._exact(np.repeat(np.arange(len(points)), k), near.ravel(), points)
        bound = bound.reshape(len(points), k).min(axis=1)  # (N,) upper bounds
        result = bound.copy()
        for start in range(0, len(points), _POINTS_PER_BATCH):
            chunk = np.arange(start, min(start + _POINTS_PER_BATCH, len(points)))
            self._refine(points, chunk, bound, result)
        return result

    def _refine(self, points: np.ndarray, chunk: np.ndarray, bound: np.ndarray,
                result: np.ndarray) -> None:
        """Lower ``result[chunk]`` to the exact distance over every candidate triangle."""
        lists = self.tree.query_ball_point(points[chunk], bound[chunk] + self.radii.max()
                                           + 1e-12, return_sorted=False)
        counts = np.fromiter((len(c) for c in lists), dtype=np.int64, count=len(chunk))
        tri = np.concatenate([np.asarray(c, dtype=np.int64) for c in lists])
        pt = np.repeat(chunk, counts)
        gap = np.linalg.norm(points[pt] - self.centroids[tri], axis=1) - self.radii[tri]
        keep = gap <= bound[pt]
        pt, tri = pt[keep], tri[keep]
        for start in range(0, len(pt), _MAX_PAIRS_PER_BATCH):
            sl = slice(start, start + _MAX_PAIRS_PER_BATCH)
            np.minimum.at(result, pt[sl], self._exact(pt[sl], tri[sl], points))

    def _exact(self, pt: np.ndarray, tri: np.ndarray, points: np.ndarray) -> np.ndarray:
        closest = trimesh.triangles.closest_point(self.triangles[tri], points[pt])  # (M, 3)
        return np.linalg.norm(closest - points[pt], axis=1)

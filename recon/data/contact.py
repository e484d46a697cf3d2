"""Interpenetration checks and resolution for composing ground-truth scenes.

A scene generator poses people and objects against each other (sitting on a bench, holding a
bat). Ground truth must not interpenetrate deeper than a tolerance, so each placement is
checked, nudged apart along a chosen direction, and rejected if it cannot be fixed.
"""

from __future__ import annotations

import numpy as np
import trimesh

GT_TOLERANCE = 0.005  # metres: the deepest interpenetration a ground-truth scene may have


def _inside(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    lo, hi = mesh.bounds
    candidate = np.all((points >= lo) & (points <= hi), axis=1)
    inside = np.zeros(len(points), bool)
    if candidate.any():
        inside[candidate] = mesh.contains(points[candidate])
    return inside


def penetration_depth(a: trimesh.Trimesh, b: trimesh.Trimesh) -> float:
    """Deepest vertex of either mesh inside the other, in metres (0 when apart)."""
    if not _boxes_overlap(a.bounds, b.bounds):
        return 0.0
    deepest = 0.0
    for container, points in ((a, b.vertices), (b, a.vertices)):
        inside = _inside(container, np.asarray(points))
        if inside.any():
            _, dist, _ = trimesh.proximity.closest_point(container, np.asarray(points)[inside])
            deepest = max(deepest, float(dist.max()))
    return deepest


def _boxes_overlap(ba: np.ndarray, bb: np.ndarray) -> bool:
    return bool(np.all(ba[0] <= bb[1]) and np.all(bb[0] <= ba[1]))


def separate(moving: trimesh.Trimesh, fixed: list[trimesh.Trimesh], direction: np.ndarray,
             step: float = 0.01, max_distance: float = 0.4,
             tolerance: float = GT_TOLERANCE) -> np.ndarray | None:
    """The smallest offset along ``direction`` (in ``step`` increments) that leaves ``moving``
    penetrating none of ``fixed`` by more than ``tolerance``; None when none up to
    ``max_distance`` does."""
    direction = np.asarray(direction, float)
    direction = direction / np.linalg.norm(direction)
    for k in range(int(round(max_distance / step)) + 1):
        offset = direction * step * k
        moved = moving.copy()
        moved.apply_translation(offset)
        if all(penetration_depth(moved, other) <= tolerance for other in fixed):
            return offset
    return None


def rotation_y(angle: float) -> np.ndarray:
    """Rotation about the vertical (y) axis; positive turns +z towards +x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking direction ``a`` to direction ``b``."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -0.999999:
        axis = np.cross(a, [1.0, 0, 0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)

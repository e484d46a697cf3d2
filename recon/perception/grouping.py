"""Grouping same-colour connected components into instances by proximity: an instance cut
in two by an occluder stays one instance; far-apart look-alikes stay two."""

from __future__ import annotations

import numpy as np
from scipy import ndimage


def _closest_points(a: np.ndarray, b: np.ndarray) -> tuple[float, tuple[int, int],
                                                             tuple[int, int]]:
    """Smallest Euclidean distance between the pixels of bool masks ``a`` and ``b`` (same
    shape, both non-empty) and the two closest pixels (y, x), computed on the union box."""
    ys, xs = np.nonzero(a | b)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    crop_a, crop_b = a[y0:y1, x0:x1], b[y0:y1, x0:x1]
    dist, (iy, ix) = ndimage.distance_transform_edt(~crop_a, return_indices=True)
    by, bx = np.nonzero(crop_b)
    k = int(np.argmin(dist[by, bx]))
    pb = (int(by[k]), int(bx[k]))
    pa = (int(iy[pb]), int(ix[pb]))
    return float(dist[pb]), (pa[0] + y0, pa[1] + x0), (pb[0] + y0, pb[1] + x0)


def _gap_foreground_fraction(p: tuple[int, int], q: tuple[int, int],
                             foreground: np.ndarray) -> float:
    """Fraction of the pixels strictly between p and q on the segment pq that are
    foreground."""
    n = int(np.ceil(np.hypot(q[0] - p[0], q[1] - p[1])))
    if n < 2:
        return 1.0
    t = np.linspace(0.0, 1.0, n + 1)[1:-1]
    ys = np.rint(p[0] + t * (q[0] - p[0])).astype(int)
    xs = np.rint(p[1] + t * (q[1] - p[1])).astype(int)
    return float(foreground[ys, xs].mean())


def _extent(mask: np.ndarray) -> float:
    ys, xs = np.nonzero(mask)
    return float(max(ys.max() - ys.min() + 1, xs.max() - xs.min() + 1))


def group_components(parts: list[np.ndarray], foreground: np.ndarray, touch_px: float,
                     gap_factor: float, min_foreground: float) -> list[np.ndarray]:
    """Merge components (each an (H, W) bool mask of one colour key) into instances.

    Two components merge when their closest pixels are at most ``touch_px`` apart, or when
    that gap is at most ``gap_factor`` times the sum of their extents (longer box sides) and
    at least ``min_foreground`` of the straight segment across it is ``foreground`` (H, W)
    bool, i.e. something else covers the gap. Merging is transitive. Returns one (H, W) bool
    mask per instance, in the order of each group's first component.
    """
    n = len(parts)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    extents = [_extent(m) for m in parts]
    boxes = [ndimage.find_objects(m.astype(np.uint8))[0] for m in parts]
    for i in range(n):
        for j in range(i + 1, n):
            if find(i) == find(j):
                continue
            limit = max(touch_px, gap_factor * (extents[i] + extents[j]))
            if _box_gap(boxes[i], boxes[j]) > limit:
                continue
            dist, p, q = _closest_points(parts[i], parts[j])
            if dist <= touch_px or (dist <= limit and
                                    _gap_foreground_fraction(p, q, foreground) >= min_foreground):
                parent[find(j)] = find(i)
    groups: dict[int, np.ndarray] = {}
    for i in range(n):
        root = find(i)
        groups[root] = groups[root] | parts[i] if root in groups else parts[i].copy()
    return list(groups.values())


def _box_gap(a: tuple[slice, slice], b: tuple[slice, slice]) -> float:
    """Lower bound on the pixel distance between two masks from their bounding slices."""
    dy = max(a[0].start - b[0].stop + 1, b[0].start - a[0].stop + 1, 0)
    dx = max(a[1].start - b[1].stop + 1, b[1].start - a[1].stop + 1, 0)
    return float(np.hypot(dy, dx))

"""Interaction losses: pull interacting instances (coarse) and parts (fine) together.

    L = sum over candidate pairs (a, b) of mu(a, b) * ||C(a) - C(b)||_2

with C the centroid of a vertex set (a whole mesh for the coarse term, a body part or an object
part for the fine term) and mu in {0, 1} decided on every call without gradient by an
interaction test: ``BoxOverlap3D`` (the default: the two sets' axis-aligned 3D boxes, each grown
about its centre by ``1 + expansion``, intersect) or ``BoxOverlap2DZGap`` (PHOSA: the projected
2D boxes, grown alike, intersect and the gap between the sets' z ranges is below a threshold).
The sum is not divided by the number of pairs, so that a pair that stops interacting does not
raise the others' weight. ``eps`` inside the square root keeps the norm differentiable when the
centroids coincide.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape, empty_zero


@dataclass(frozen=True)
class BoxOverlap3D:
    """mu = 1 when the 3D boxes of the two vertex sets, grown by ``1 + expansion``, intersect."""

    expansion: float = 0.0

    def __call__(self, a: Tensor, b: Tensor) -> bool:
        with torch.no_grad():
            (lo_a, hi_a), (lo_b, hi_b) = _grown(a, self.expansion), _grown(b, self.expansion)
            return bool(((lo_a <= hi_b) & (lo_b <= hi_a)).all())


@dataclass(frozen=True)
class BoxOverlap2DZGap:
    """PHOSA's test: the image boxes of the projected sets (pinhole ``K`` (3, 3), camera frame,
    z forward), grown by ``1 + expansion``, intersect, and the gap between the z ranges
    [min z, max z] of the sets (0 when they overlap) is below ``z_threshold``."""

    K: Tensor  # (3, 3)
    expansion: float = 0.0
    z_threshold: float = float("inf")

    def __post_init__(self) -> None:
        check_shape("K", self.K, (3, 3))

    def __call__(self, a: Tensor, b: Tensor) -> bool:
        with torch.no_grad():
            ua, ub = _project(a, self.K), _project(b, self.K)
            (lo_a, hi_a), (lo_b, hi_b) = _grown(ua, self.expansion), _grown(ub, self.expansion)
            if not bool(((lo_a <= hi_b) & (lo_b <= hi_a)).all()):
                return False
            za, zb = a[:, 2], b[:, 2]
            gap = torch.clamp(torch.maximum(za.min() - zb.max(), zb.min() - za.max()), min=0)
            return bool(gap < self.z_threshold)


@dataclass(frozen=True)
class PartPair:
    """A body part <-> object part pair for the fine term: vertex ids into instance a's and
    instance b's vertex tensors."""

    a: int
    a_ids: Tensor  # (Ka,) long
    b: int
    b_ids: Tensor  # (Kb,) long


def centroid_distance(a: Tensor, b: Tensor, eps: float = 1e-12) -> Tensor:
    """||mean(a) - mean(b)||_2 of vertex sets (Va, 3), (Vb, 3); ()."""
    d = a.mean(0) - b.mean(0)
    return torch.sqrt((d * d).sum() + eps)


def coarse_interaction(vertices: Sequence[Tensor], pairs: Sequence[tuple[int, int]],
                       test: BoxOverlap3D | BoxOverlap2DZGap = BoxOverlap3D(),
                       eps: float = 1e-12) -> Tensor:
    """Sum of mu(a, b) * ||C(a) - C(b)|| over the candidate pairs; ().

    vertices: instance vertex tensors (V_k, 3), world (camera) frame; pairs: (a, b) indices.
    """
    _check_vertices(vertices)
    sets = []
    for k, (a, b) in enumerate(pairs):
        _check_index(f"pairs[{k}]", (a, b), len(vertices))
        sets.append((vertices[a], vertices[b]))
    return _sum(sets, test, eps, vertices)


def fine_interaction(vertices: Sequence[Tensor], part_pairs: Sequence[PartPair],
                     test: BoxOverlap3D | BoxOverlap2DZGap = BoxOverlap3D(),
                     eps: float = 1e-12) -> Tensor:
    """Sum of mu * ||C(part a) - C(part b)|| over body-part <-> object-part pairs, mu decided on
    the parts' own vertices; ()."""
    _check_vertices(vertices)
    sets = []
    for k, pp in enumerate(part_pairs):
        _check_index(f"part_pairs[{k}]", (pp.a, pp.b), len(vertices))
        for side, inst, ids in (("a_ids", pp.a, pp.a_ids), ("b_ids", pp.b, pp.b_ids)):
            n = len(vertices[inst])
            if (not isinstance(ids, Tensor) or ids.ndim != 1 or ids.numel() == 0
                    or ids.is_floating_point() or ids.min() < 0 or ids.max() >= n):
                raise input_error(None, f"part_pairs[{k}].{side}", ids,
                                  f"a non-empty 1-D integer tensor of vertex ids in [0, {n})")
        sets.append((vertices[pp.a][pp.a_ids], vertices[pp.b][pp.b_ids]))
    return _sum(sets, test, eps, vertices)


def _sum(sets: list[tuple[Tensor, Tensor]], test, eps: float,
         vertices: Sequence[Tensor]) -> Tensor:
    terms = [centroid_distance(a, b, eps) for a, b in sets if test(a, b)]
    return torch.stack(terms).sum() if terms else empty_zero(*vertices)


def _grown(x: Tensor, expansion: float) -> tuple[Tensor, Tensor]:
    lo, hi = x.amin(0), x.amax(0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * (1 + expansion)
    return centre - half, centre + half


def _project(x: Tensor, K: Tensor) -> Tensor:
    uvw = x @ K.to(x.dtype).T  # (V, 3)
    return uvw[:, :2] / uvw[:, 2:].clamp(min=1e-9)


def _check_vertices(vertices: Sequence[Tensor]) -> None:
    if len(vertices) == 0:
        raise input_error(None, "vertices", "an empty list", "at least one vertex tensor")
    for k, v in enumerate(vertices):
        check_shape(f"vertices[{k}]", v, (None, 3))
        if len(v) == 0:
            raise input_error(None, f"vertices[{k}]", "0 vertices", "at least one vertex")


def _check_index(name: str, pair: tuple[int, int], n: int) -> None:
    try:
        a, b = (operator.index(i) for i in pair)
    except (TypeError, ValueError):
        a = b = -1
    if not (0 <= a < n and 0 <= b < n and a != b):
        raise input_error(None, name, pair, f"two different instance indices in [0, {n})")

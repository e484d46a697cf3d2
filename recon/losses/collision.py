"""SDF collision loss between placed meshes (the paper's eq. 4-6, after Jiang et al.).

For meshes i, j with penetration grids phi_i (see ``recon.losses.sdf``):

    P_ij = sum_{v in V_j} rho(phi_i(v))              phi_i in world units (metres), i's frame
    L_ij = P_ij / exp(sqrt(||T_i - T_j||^2 + delta))  T = the meshes' translations
    L    = sum over the allowed ordered pairs (i, j), i != j, of L_ij

with rho the identity or the Geman-McClure robustifier rho(x) = (x/r)^2 / ((x/r)^2 + 1), r in
metres. L_H-collision allows all human pairs; L_HO-collision the human-object pairs in both
directions (``recon.losses.pairs.kind_pair_mask``). A pair whose world vertex boxes are disjoint
(separated along at least one axis) cannot collide and is skipped without sampling. Sums are not
normalised by vertex counts: use the same proxy resolution for every run whose losses are compared.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_points, check_scalar, check_shape, empty_zero
from recon.losses.sdf import SDFGrid, sample_phi


@dataclass(frozen=True)
class PlacedGrid:
    """A mesh's penetration grid and the similarity placing it in the world:
    world = scale * rotation @ local + translation."""

    grid: SDFGrid
    rotation: Tensor  # (3, 3)
    translation: Tensor  # (3,)
    scale: Tensor  # ()


@dataclass(frozen=True)
class CollisionTerms:
    """The scene sum and, for logging, the per-pair matrix: ``pairs[i, j] = L_ij`` (mesh j's
    vertices in mesh i's grid); skipped and disallowed pairs and the diagonal hold 0."""

    total: Tensor  # ()
    pairs: Tensor | None  # (N, N); None when asked without it


def geman_mcclure(x: Tensor, rho: float) -> Tensor:
    """rho(x) = (x/r)^2 / ((x/r)^2 + 1): ~ (x/r)^2 near 0, saturating at 1."""
    q = (x / rho) ** 2
    return q / (q + 1)


def penetration(placed: PlacedGrid, vertices: Tensor, rho: float | None = None) -> Tensor:
    """P_ij: sum over world vertices (V, 3) of (robustified) phi of the placed mesh; ()."""
    phi = sample_phi(placed.grid, vertices, placed.rotation, placed.translation, placed.scale)
    return (geman_mcclure(phi, rho) if rho is not None else phi).sum()


def boxes_overlap(a: Tensor, b: Tensor) -> bool:
    """Whether the axis-aligned boxes of two point sets (Va, 3), (Vb, 3) intersect (closed boxes,
    overlapping along x AND y AND z). No gradient."""
    with torch.no_grad():
        return bool(((a.amin(0) <= b.amax(0)) & (b.amin(0) <= a.amax(0))).all())


def overlapping_boxes(a: Sequence[Tensor], b: Sequence[Tensor]) -> list[list[bool]]:
    """``boxes_overlap(a[i], b[j])`` for every i, j, from each set's bounds taken once. No
    gradient."""
    if not a or not b:
        return [[] for _ in a]
    with torch.no_grad():
        lo_a, hi_a = _bounds(a)
        lo_b, hi_b = _bounds(b) if b is not a else (lo_a, hi_a)
        hit = ((lo_a[:, None] <= hi_b[None]) & (lo_b[None] <= hi_a[:, None])).all(-1)
        return hit.tolist()


def _bounds(points: Sequence[Tensor]) -> tuple[Tensor, Tensor]:
    """(N, 3) lower and upper corners of N point sets' boxes (one reduction when the sets
    are of one size, as people's proxies are)."""
    if len({len(v) for v in points}) == 1:
        return torch.stack(list(points)).aminmax(dim=1)
    lo, hi = zip(*(v.aminmax(dim=0) for v in points), strict=True)
    return torch.stack(lo), torch.stack(hi)


def pair_collision(placed_i: PlacedGrid, vertices_j: Tensor, translation_j: Tensor,
                   rho: float | None = None, delta: float = 1e-6) -> Tensor:
    """L_ij = P_ij / exp(sqrt(||T_i - T_j||^2 + delta)); vertices_j: (V, 3) world; ()."""
    gap = torch.sqrt(((placed_i.translation - translation_j) ** 2).sum() + delta)
    return penetration(placed_i, vertices_j, rho) / torch.exp(gap)


def scene_collision(placed: Sequence[PlacedGrid], vertices: Sequence[Tensor],
                    pair_mask: Tensor | None = None, rho: float | None = None,
                    delta: float = 1e-6, with_pairs: bool = True) -> CollisionTerms:
    """Sum of L_ij over ordered pairs i != j whose vertex boxes overlap.

    placed: N placed grids; vertices: N world vertex tensors (V_k, 3) of the same meshes (proxy
    resolution), each placed by its grid's similarity; pair_mask: optional (N, N) bool, True
    where (i, j) may be penalised (default: all i != j); ``with_pairs=False`` leaves the
    per-pair matrix out (``pairs`` None: a loss that needs only the total).
    """
    n = _check(placed, vertices, pair_mask)
    pairs = [[None] * n for _ in range(n)]
    touching = overlapping_boxes(vertices, vertices)
    allowed = pair_mask.tolist() if pair_mask is not None else None
    for i in range(n):
        for j in range(n):
            if i == j or (allowed is not None and not allowed[i][j]):
                continue
            if touching[i][j]:
                pairs[i][j] = pair_collision(placed[i], vertices[j], placed[j].translation,
                                             rho, delta)
    found = [x for row in pairs for x in row if x is not None]
    if found and not with_pairs:
        return CollisionTerms(total=torch.stack(found).sum(), pairs=None)
    zero = empty_zero(*vertices, *(p.translation for p in placed), *(p.scale for p in placed))
    total = torch.stack(found).sum() if found else zero
    if not with_pairs:
        return CollisionTerms(total=total, pairs=None)
    rows = [torch.stack([zero if x is None else x for x in row]) for row in pairs]
    matrix = torch.stack(rows) if rows else zero.reshape(0, 0)
    return CollisionTerms(total=total, pairs=matrix)


def _check(placed: Sequence[PlacedGrid], vertices: Sequence[Tensor],
           pair_mask: Tensor | None) -> int:
    n = len(placed)
    if len(vertices) != n:
        raise input_error(None, "vertices", f"{len(vertices)} tensors",
                          f"one vertex tensor per placed grid ({n})")
    if n == 0:
        raise input_error(None, "placed", "an empty list", "at least one placed grid")
    for k, (p, v) in enumerate(zip(placed, vertices, strict=True)):
        check_points(f"vertices[{k}]", v)
        check_shape(f"vertices[{k}]", v, (None, 3))
        if len(v) == 0:
            raise input_error(None, f"vertices[{k}]", "0 vertices", "at least one vertex")
        check_shape(f"placed[{k}].rotation", p.rotation, (3, 3))
        check_shape(f"placed[{k}].translation", p.translation, (3,))
        check_scalar(f"placed[{k}].scale", p.scale, like=v)
    if pair_mask is not None:
        check_shape("pair_mask", pair_mask, (n, n), floating=False)
        if pair_mask.dtype != torch.bool:
            raise input_error(None, "pair_mask", pair_mask.dtype, "a bool tensor")
    return n

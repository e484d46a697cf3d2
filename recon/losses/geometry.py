"""Point-triangle distance, the kernel of the penetration grids.

Both forms find the closest point's Voronoi region (Ericson, Real-Time Collision Detection,
5.1.5) branch-free. The closest point is written a + s (b - a) + t (c - a); only the two dot
products d1 = ab.ap and d2 = ac.ap depend on the point, so the all-pairs form gets them from
two matrix products.
"""

from __future__ import annotations

import torch
from torch import Tensor


def point_triangle_distance(p: Tensor, tri: Tensor) -> Tensor:
    """Distance from points to triangles, elementwise.

    p: (..., 3); tri: (..., 3, 3) corners a, b, c. Returns (...).
    """
    a = tri[..., 0, :]
    ab, ac, ap = tri[..., 1, :] - a, tri[..., 2, :] - a, p - a
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    s, t = _closest(d1, d2, (ab * ab).sum(-1), (ab * ac).sum(-1), (ac * ac).sum(-1))
    return (ap - s[..., None] * ab - t[..., None] * ac).norm(dim=-1)


def point_triangle_distance_matrix(p: Tensor, tri: Tensor) -> Tensor:
    """Distance from every point to every triangle.

    p: (M, 3); tri: (K, 3, 3). Returns (M, K). Uses the expanded quadratic form
    |ap - s ab - t ac|^2, so run it in float64 when distances are small against coordinates.
    """
    a = tri[:, 0]  # (K, 3)
    ab, ac = tri[:, 1] - a, tri[:, 2] - a
    abab, abac, acac = (ab * ab).sum(-1), (ab * ac).sum(-1), (ac * ac).sum(-1)  # (K,)
    d1 = p @ ab.T - (a * ab).sum(-1)  # (M, K)
    d2 = p @ ac.T - (a * ac).sum(-1)
    apap = (p * p).sum(-1)[:, None] - 2 * p @ a.T + (a * a).sum(-1)  # (M, K) |p - a|^2
    s, t = _closest(d1, d2, abab, abac, acac)
    sq = apap - 2 * (s * d1 + t * d2) + s * s * abab + 2 * s * t * abac + t * t * acac
    return sq.clamp(min=0).sqrt()


def _closest(d1: Tensor, d2: Tensor, abab: Tensor, abac: Tensor, acac: Tensor
             ) -> tuple[Tensor, Tensor]:
    """(s, t) of the closest point from the point's products d1, d2 and the triangle's."""
    d3, d4 = d1 - abab, d2 - abac  # the same products from b
    d5, d6 = d1 - abac, d2 - acac  # and from c
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    tiny = torch.finfo(d1.dtype).tiny

    def ratio(num: Tensor, den: Tensor) -> Tensor:
        return num / den.clamp(min=tiny)

    total = va + vb + vc
    s, t = ratio(vb, total), ratio(vc, total)  # interior
    zero, one = torch.zeros_like(s), torch.ones_like(s)
    bc_w = ratio(d4 - d3, (d4 - d3) + (d5 - d6))
    regions = [  # lowest precedence first; later entries override
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), 1 - bc_w, bc_w),  # edge bc
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), zero, ratio(d2, d2 - d6)),  # edge ac
        ((d6 >= 0) & (d5 <= d6), zero, one),  # vertex c
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), ratio(d1, d1 - d3), zero),  # edge ab
        ((d3 >= 0) & (d4 <= d3), one, zero),  # vertex b
        ((d1 <= 0) & (d2 <= 0), zero, zero),  # vertex a
    ]
    for cond, rs, rt in regions:
        s, t = torch.where(cond, rs, s), torch.where(cond, rt, t)
    return s, t

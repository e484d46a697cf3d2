"""Penetration grids of watertight meshes and their sampling at world points.

A grid stores phi = -min(SDF, 0): the distance to the surface at points inside the mesh and 0
outside, at the nodes of a regular lattice over the mesh's bounding box in the mesh's own frame.
It is built once per mesh (the mesh then only moves rigidly and scales) and is constant: gradients
flow through the sample positions only.

Construction, in plain torch on the mesh's device:

- inside/outside by ray parity along +z, one ray per (x, y) lattice column: each triangle is
  intersected only with the columns inside its projected bounding box, and a cumulative sum of
  the crossings along the column gives the parity at every node (O(G^2 F_hit + G^3));
- distance by exact point-triangle distance, at inside nodes only; nodes are grouped in cells of
  4^3 and each cell is compared only with the triangles that can be nearer than its nearest
  vertex bound (all (node, triangle) pairs of a cell at once, from two matrix products).

The lattice columns are shifted by a millionth of a voxel so that no ray meets an edge or a vertex
of a mesh whose vertices sit on lattice values (a box); this moves the inside test by that much.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_points, check_scalar, check_shape
from recon.losses.geometry import point_triangle_distance, point_triangle_distance_matrix

_JITTER = (0.7548776662e-6, 0.5698402910e-6)  # column shift in voxels (x, y), incommensurate
_CHUNK = 1 << 20  # (point, triangle) pairs per batched step
_CELL_FACES = 64  # above this many faces, distances are culled per cell of 4^3 nodes
_DENSE_FACES = 256  # up to this many candidates, a cell takes all (node, triangle) pairs


@dataclass(frozen=True)
class SDFGrid:
    """phi = -min(SDF, 0) of a mesh on a lattice in the mesh's frame, in the mesh's units.

    ``phi[k, j, i]`` is the value at node ``lower + (i, j, k) * (upper - lower) / (G - 1)``, i.e.
    the layout (D, H, W) = (z, y, x) that ``grid_sample`` expects with points given as (x, y, z).
    ``lower`` and ``upper`` are the first and last nodes (the ``align_corners=True`` lattice).
    """

    phi: Tensor  # (D, H, W)
    lower: Tensor  # (3,)
    upper: Tensor  # (3,)

    @property
    def resolution(self) -> tuple[int, int, int]:
        """Nodes along (x, y, z)."""
        d, h, w = self.phi.shape
        return w, h, d

    @property
    def spacing(self) -> Tensor:
        """(3,) node spacing along x, y, z."""
        n = torch.tensor(self.resolution, dtype=self.lower.dtype, device=self.lower.device)
        return (self.upper - self.lower) / (n - 1)

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None
           ) -> SDFGrid:
        return SDFGrid(*(x.to(device=device, dtype=dtype) for x in (self.phi, self.lower,
                                                                     self.upper)))


def grid_box(vertices: Tensor, padding: float = 0.2, cubic: bool = False) -> tuple[Tensor, Tensor]:
    """The lattice box of a mesh: its bounding box grown about its centre by ``1 + padding``
    along every axis (per-axis, the default, keeps thin objects resolved), or the cube whose side
    is ``1 + padding`` times the longest extent (``cubic``, as Jiang et al.).

    vertices: (V, 3). Returns lower, upper: (3,) each.
    """
    lo, hi = vertices.amin(0), vertices.amax(0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    if cubic:
        half = half.amax().expand(3)
    half = half * (1.0 + padding)
    return centre - half, centre + half


@torch.no_grad()
def sdf_grid(vertices: Tensor, faces: Tensor, resolution: int = 32, padding: float = 0.2,
             cubic: bool = False) -> SDFGrid:
    """Build the penetration grid of a closed mesh, once, in the mesh's own frame.

    vertices: (V, 3) float; faces: (F, 3) integer indices into vertices. The mesh must be closed
    (every undirected edge shared by an even number of faces), since the inside test is ray
    parity. ``resolution`` nodes per axis over the box of ``grid_box(vertices, padding, cubic)``.
    Computed in float64 on the vertices' device; ``phi`` is returned in the vertices' dtype.
    """
    _check_mesh(vertices, faces)
    if isinstance(resolution, bool) or not isinstance(resolution, int) or resolution < 2:
        raise input_error(None, "resolution", resolution, "an int >= 2")
    if not 0.0 <= padding:
        raise input_error(None, "padding", padding, "a float >= 0")
    v = vertices.detach().to(torch.float64)
    faces = faces.to(device=v.device, dtype=torch.long)
    lower, upper = grid_box(v, padding, cubic)
    spacing = (upper - lower) / (resolution - 1)
    axes = [lower[a] + spacing[a] * torch.arange(resolution, dtype=v.dtype, device=v.device)
            for a in range(3)]
    inside = inside_lattice(v, faces, lower, spacing, resolution)  # (Z, Y, X)
    phi = torch.zeros(inside.shape, dtype=v.dtype, device=v.device)
    k, j, i = inside.nonzero(as_tuple=True)
    if k.numel():
        points = torch.stack([axes[0][i], axes[1][j], axes[2][k]], dim=-1)  # (M, 3)
        cell = 4 * spacing if len(faces) > _CELL_FACES else None
        phi[k, j, i] = point_mesh_distance(points, v, faces, cell)
    return SDFGrid(phi.to(vertices.dtype), lower.to(vertices.dtype), upper.to(vertices.dtype))


def inside_lattice(vertices: Tensor, faces: Tensor, lower: Tensor, spacing: Tensor,
                   resolution: int) -> Tensor:
    """Inside test at the lattice nodes by ray parity along +z.

    vertices: (V, 3) float64; faces: (F, 3) long; lower, spacing: (3,). Returns (G, G, G) bool
    indexed [z, y, x].
    """
    g = resolution
    tri = vertices[faces]  # (F, 3, 3)
    # Triangle corners in column units, so that column (i, j) sits at (i, j) + jitter.
    xy = (tri[..., :2] - lower[:2]) / spacing[:2] - tri.new_tensor(_JITTER)  # (F, 3, 2)
    i0 = xy[..., 0].amin(1).ceil().clamp(min=0).long()
    i1 = xy[..., 0].amax(1).floor().clamp(max=g - 1).long()
    j0 = xy[..., 1].amin(1).ceil().clamp(min=0).long()
    j1 = xy[..., 1].amax(1).floor().clamp(max=g - 1).long()
    ni, nj = (i1 - i0 + 1).clamp(min=0), (j1 - j0 + 1).clamp(min=0)
    count = ni * nj  # (F,) columns under each triangle's box
    face = torch.repeat_interleave(torch.arange(len(faces), device=faces.device), count)  # (P,)
    start = torch.cumsum(count, 0) - count
    local = torch.arange(face.numel(), device=faces.device) - start[face]
    ci = i0[face] + local // nj[face]
    cj = j0[face] + local % nj[face]

    a, b, c = xy[face, 0], xy[face, 1], xy[face, 2]  # (P, 2) each
    p = torch.stack([ci, cj], dim=-1).to(xy.dtype)
    wa, wb, wc = _cross2(b - p, c - p), _cross2(c - p, a - p), _cross2(a - p, b - p)
    area = wa + wb + wc
    hit = ((wa > 0) & (wb > 0) & (wc > 0)) | ((wa < 0) & (wb < 0) & (wc < 0))
    hit &= area != 0
    wa, wb, wc, area, face = wa[hit], wb[hit], wc[hit], area[hit], face[hit]
    z = (wa * tri[face, 0, 2] + wb * tri[face, 1, 2] + wc * tri[face, 2, 2]) / area
    # Nodes k with lower_z + k * dz > z are above the crossing.
    first_above = ((z - lower[2]) / spacing[2]).floor().long().add(1).clamp(0, g)
    crossings = torch.zeros((g * g, g + 1), dtype=torch.int32, device=faces.device)
    column = cj[hit] * g + ci[hit]
    crossings.index_put_((column, first_above), torch.ones_like(column, dtype=torch.int32),
                         accumulate=True)
    below = crossings.cumsum(1)[:, :g]  # (Y*X, Z) crossings under each node
    return (below % 2 == 1).reshape(g, g, g).permute(2, 0, 1)


def _cross2(u: Tensor, v: Tensor) -> Tensor:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def point_mesh_distance(points: Tensor, vertices: Tensor, faces: Tensor,
                        cell: Tensor | float | None = None) -> Tensor:
    """Unsigned distance from each point to the nearest triangle of a mesh (exact).

    points: (M, 3); vertices: (V, 3); faces: (F, 3). Returns (M,). Points are grouped into cells
    of side ``cell`` (a number or (3,) per axis; default: one cell); per cell, only triangles that
    can be nearer than the nearest vertex bound are kept; the exact distances to those are then
    taken for all (point, triangle) pairs of the cell.
    """
    tri = vertices[faces]  # (F, 3, 3)
    centre = tri.mean(1)  # (F, 3)
    radius = (tri - centre[:, None]).norm(dim=-1).amax(1)  # (F,)
    out = torch.empty(len(points), dtype=points.dtype, device=points.device)
    if cell is None:
        groups = [torch.arange(len(points), device=points.device)]
    else:
        key = ((points - points.amin(0)) / cell).floor().long()  # (M, 3)
        span = key.amax(0) + 1
        _, group = torch.unique((key[:, 0] * span[1] + key[:, 1]) * span[2] + key[:, 2],
                                return_inverse=True)
        order = torch.argsort(group)
        groups = torch.split(order, torch.bincount(group).tolist())
    for idx in groups:
        p = points[idx]  # (m, 3)
        c = p.mean(0)
        r = (p - c).norm(dim=-1).amax()
        bound = (vertices - c).norm(dim=-1).amin() + r  # no point of the cell is farther
        cand = ((centre - c).norm(dim=-1) - radius - r <= bound + 1e-9).nonzero()[:, 0]  # (K,)
        out[idx] = _nearest(p - c, tri[cand] - c)  # centred: small coordinates
    return out


def _nearest(p: Tensor, tri: Tensor) -> Tensor:
    """Distance from points (m, 3) to the nearest of triangles (K, 3, 3), in row chunks. With
    many triangles, each point first drops those that cannot beat its nearest corner; where that
    leaves most pairs (round shapes seen from inside), all pairs are taken at once instead."""
    rows = max(1, _CHUNK // max(1, len(tri)))
    out = []
    for s in range(0, len(p), rows):
        q = p[s:s + rows]  # (m, 3)
        if len(tri) <= _DENSE_FACES:
            out.append(point_triangle_distance_matrix(q, tri).amin(1))
            continue
        centre = tri.mean(1)  # (K, 3)
        radius = (tri - centre[:, None]).norm(dim=-1).amax(1)  # (K,)
        bound = _sq_dist(q, tri.reshape(-1, 3)).amin(1).clamp(min=0).sqrt()  # (m,) nearest corner
        near = _sq_dist(q, centre) <= (bound[:, None] + radius + 1e-9) ** 2  # (m, K)
        qi, ti = near.nonzero(as_tuple=True)
        if len(qi) > near.numel() // 4:
            out.append(point_triangle_distance_matrix(q, tri).amin(1))
            continue
        d = point_triangle_distance(q[qi], tri[ti])
        out.append(torch.full_like(bound, torch.inf).scatter_reduce(0, qi, d, "amin"))
    return torch.cat(out)


def _sq_dist(a: Tensor, b: Tensor) -> Tensor:
    """(m, n) squared distances between rows of a (m, 3) and b (n, 3), by a matrix product."""
    return (a * a).sum(-1)[:, None] - 2 * a @ b.T + (b * b).sum(-1)


def sample_phi(grid: SDFGrid, points: Tensor, rotation: Tensor | None = None,
               translation: Tensor | None = None, scale: Tensor | float | None = None) -> Tensor:
    """phi of a placed mesh at world points, in world units, by trilinear interpolation.

    The mesh's world vertices are ``s * R x + t``; a world point maps to the grid frame by
    ``x_local = R^T (x - t) / s`` and phi scales by ``s``. points: (..., 3); rotation: (3, 3);
    translation: (3,); scale: () positive. Points outside the lattice box get 0. Differentiable
    w.r.t. points, rotation, translation and scale (not w.r.t. the grid, which is moved to the
    points' device and dtype; keep it there with ``SDFGrid.to`` to avoid a copy per call).
    """
    check_points("points", points)
    local = points
    if translation is not None:
        check_shape("translation", translation, (3,))
        local = local - translation
    if rotation is not None:
        check_shape("rotation", rotation, (3, 3))
        local = local @ rotation  # row form of R^T (x - t)
    if scale is not None:
        scale = check_scalar("scale", scale, like=points)
        local = local / scale
    grid = grid.to(device=points.device, dtype=points.dtype)  # no-op when already there
    phi, lower, upper = grid.phi.detach(), grid.lower, grid.upper
    u = 2 * (local - lower) / (upper - lower) - 1  # (..., 3) in [-1, 1] over the lattice
    value = F.grid_sample(phi[None, None], u.reshape(1, -1, 1, 1, 3), mode="bilinear",
                          padding_mode="zeros", align_corners=True)
    value = value.reshape(points.shape[:-1])
    return value * scale if scale is not None else value


def _check_mesh(vertices: Tensor, faces: Tensor) -> None:
    check_points("vertices", vertices)
    if vertices.ndim != 2 or len(vertices) < 4:
        raise input_error(None, "vertices", tuple(vertices.shape), "shape (V, 3) with V >= 4")
    if not torch.isfinite(vertices).all():
        raise input_error(None, "vertices", "non-finite values", "finite coordinates")
    if (not isinstance(faces, Tensor) or faces.ndim != 2 or faces.shape[1] != 3
            or len(faces) < 4 or faces.is_floating_point()):
        shown = tuple(faces.shape) if isinstance(faces, Tensor) else type(faces).__name__
        raise input_error(None, "faces", shown, "an integer tensor of shape (F, 3), F >= 4")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise input_error(None, "faces", f"indices in [{int(faces.min())}, {int(faces.max())}]",
                          f"indices in [0, {len(vertices) - 1}]")
    extent = vertices.amax(0) - vertices.amin(0)
    if not (extent > 0).all():
        raise input_error(None, "vertices", f"extent {extent.tolist()}",
                          "a mesh with positive extent along x, y and z")
    edges = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).sort(dim=1).values
    _, uses = torch.unique(edges[:, 0] * len(vertices) + edges[:, 1], return_counts=True)
    if (uses % 2).any():
        raise input_error(None, "faces", f"{int((uses % 2).sum())} edges used an odd number "
                          "of times", "a closed (watertight) mesh")

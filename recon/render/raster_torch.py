"""Hard passes in plain torch (any device): the reference for the compiled kernels.

Both passes enumerate, for every face (or edge), the pixel centres inside its clipped
bounding box as one flat batch of candidate (primitive, pixel) pairs, test them, and reduce
with ``scatter_reduce(amin)`` on packed int64 keys ``(quantised distance << 27) | index``,
so that one minimum gives both the nearest distance and which primitive it belongs to.
Pixel centres sit at integer coordinates.
"""

from __future__ import annotations

import torch

EMPTY = torch.iinfo(torch.int64).max
INDEX_BITS = 27  # up to 2**27 faces / edges per render
INDEX_MASK = (1 << INDEX_BITS) - 1
DEPTH_SCALE = float(1 << 20)  # z-buffer depth quantum: 2**-20 m (~1 micron)
DISTANCE_SCALE = float(1 << 20)  # edge-distance quantum in pixels


def pixel_boxes(lo_x: torch.Tensor, hi_x: torch.Tensor, lo_y: torch.Tensor, hi_y: torch.Tensor,
                width: int, height: int) -> tuple[torch.Tensor, ...]:
    """Float extents (K,) -> integer pixel boxes x0, y0 (K,) and sizes nx, ny (K,) (0 if
    empty) of the pixel centres inside [lo, hi], clipped to the image."""
    x0 = torch.ceil(lo_x.clamp(-1.0, float(width))).clamp(min=0.0)
    x1 = torch.floor(hi_x.clamp(-1.0, float(width))).clamp(max=float(width - 1))
    y0 = torch.ceil(lo_y.clamp(-1.0, float(height))).clamp(min=0.0)
    y1 = torch.floor(hi_y.clamp(-1.0, float(height))).clamp(max=float(height - 1))
    nx = (x1 - x0 + 1.0).clamp(min=0.0).to(torch.int64)
    ny = (y1 - y0 + 1.0).clamp(min=0.0).to(torch.int64)
    return x0.to(torch.int64), y0.to(torch.int64), nx, ny


def _expand(x0, y0, nx, ny, max_pixels: int):
    """Yield (primitive index (P,), px (P,), py (P,)) chunks of candidate pixel centres."""
    counts = nx * ny
    nonempty = torch.nonzero(counts > 0).squeeze(1)
    if len(nonempty) == 0:
        return
    counts = counts[nonempty]
    cumulative = torch.cumsum(counts, 0)
    total = int(cumulative[-1])
    start = 0
    done = 0
    while done < total:
        # Primitives whose candidates end within the chunk (at least one primitive).
        end = int(torch.searchsorted(cumulative, done + max_pixels, right=True))
        end = max(end, start + 1)
        ids = nonempty[start:end]
        c = counts[start:end]
        prim = torch.repeat_interleave(ids, c)
        first = torch.repeat_interleave(torch.cumsum(c, 0) - c, c)
        local = torch.arange(len(prim), device=prim.device) - first
        w = nx[prim]
        yield prim, x0[prim] + local % w, y0[prim] + local // w
        done = int(cumulative[end - 1])
        start = end


def rasterize_faces(proj: torch.Tensor, faces: torch.Tensor, face_layer: torch.Tensor,
                    num_layers: int, height: int, width: int, near: float,
                    max_pixels: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Z-buffer of every face into its own layer.

    proj: (N, 3) float32 pixel x, pixel y and camera z of every vertex; faces: (M, 3) int64;
    face_layer: (M,) int32 layer of each face. Returns keys (L*H*W,) int64 (EMPTY where
    nothing covers; else quantised depth << 27 | face) and facing (M,) int32: +1 / -1 by the
    sign of the projected area, 0 for dropped (a vertex at z <= near) or degenerate faces.
    """
    tri = proj[faces]  # (M, 3, 3)
    ax, ay, az = tri[:, 0, 0], tri[:, 0, 1], tri[:, 0, 2]
    bx, by, bz = tri[:, 1, 0], tri[:, 1, 1], tri[:, 1, 2]
    cx, cy, cz = tri[:, 2, 0], tri[:, 2, 1], tri[:, 2, 2]
    area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    valid = (az > near) & (bz > near) & (cz > near) & (area != 0)
    facing = torch.where(valid, torch.sign(area), torch.zeros_like(area)).to(torch.int32)
    keys = torch.full((num_layers * height * width,), EMPTY, dtype=torch.int64,
                      device=proj.device)
    x0, y0, nx, ny = pixel_boxes(torch.minimum(torch.minimum(ax, bx), cx),
                                 torch.maximum(torch.maximum(ax, bx), cx),
                                 torch.minimum(torch.minimum(ay, by), cy),
                                 torch.maximum(torch.maximum(ay, by), cy), width, height)
    nx = torch.where(valid, nx, 0)
    inv_area = 1.0 / torch.where(valid, area, torch.ones_like(area))
    for f, px, py in _expand(x0, y0, nx, ny, max_pixels):
        fx, fy = px.to(proj.dtype), py.to(proj.dtype)
        w0 = ((cx[f] - bx[f]) * (fy - by[f]) - (cy[f] - by[f]) * (fx - bx[f])) * inv_area[f]
        w1 = ((ax[f] - cx[f]) * (fy - cy[f]) - (ay[f] - cy[f]) * (fx - cx[f])) * inv_area[f]
        w2 = ((bx[f] - ax[f]) * (fy - ay[f]) - (by[f] - ay[f]) * (fx - ax[f])) * inv_area[f]
        inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        f, px, py = f[inside], px[inside], py[inside]
        w0, w1, w2 = w0[inside], w1[inside], w2[inside]
        z = 1.0 / (w0 / az[f] + w1 / bz[f] + w2 / cz[f])
        q = (z * DEPTH_SCALE).clamp(max=float(1 << 36) - 1.0).to(torch.int64)
        pixel = (face_layer[f].to(torch.int64) * height + py) * width + px
        keys.scatter_reduce_(0, pixel, (q << INDEX_BITS) | f, reduce="amin")
    return keys, facing


def candidate_edges(edge_faces: torch.Tensor, facing: torch.Tensor) -> torch.Tensor:
    """(E,) bool: edges on the contour (the faces on either side face opposite ways, or one
    side is missing, dropped or degenerate) - where a mesh's silhouette can run."""
    first = facing[edge_faces[:, 0]]
    second = torch.where(edge_faces[:, 1] >= 0, facing[edge_faces[:, 1].clamp(min=0)], 0)
    return first != second


def splat_edges(proj: torch.Tensor, edge_vertices: torch.Tensor, edge_faces: torch.Tensor,
                facing: torch.Tensor, face_layer: torch.Tensor, num_layers: int, height: int,
                width: int, half_width: float, max_pixels: int) -> torch.Tensor:
    """Nearest contour edge of each pixel centre within ``half_width`` pixels, per layer.

    Returns keys (L*H*W,) int64: EMPTY, or quantised distance << 27 | edge index.
    """
    keys = torch.full((num_layers * height * width,), EMPTY, dtype=torch.int64,
                      device=proj.device)
    chosen = torch.nonzero(candidate_edges(edge_faces, facing)).squeeze(1)
    if len(chosen) == 0:
        return keys
    a = proj[edge_vertices[chosen, 0], :2]  # (C, 2)
    b = proj[edge_vertices[chosen, 1], :2]
    layer = face_layer[edge_faces[chosen, 0]].to(torch.int64)
    x0, y0, nx, ny = pixel_boxes(torch.minimum(a[:, 0], b[:, 0]) - half_width,
                                 torch.maximum(a[:, 0], b[:, 0]) + half_width,
                                 torch.minimum(a[:, 1], b[:, 1]) - half_width,
                                 torch.maximum(a[:, 1], b[:, 1]) + half_width, width, height)
    for e, px, py in _expand(x0, y0, nx, ny, max_pixels):
        distance = segment_distance(torch.stack([px, py], 1).to(proj.dtype), a[e], b[e])
        near_edge = distance < half_width
        e, px, py, distance = e[near_edge], px[near_edge], py[near_edge], distance[near_edge]
        q = (distance * DISTANCE_SCALE).to(torch.int64)
        pixel = (layer[e] * height + py) * width + px
        keys.scatter_reduce_(0, pixel, (q << INDEX_BITS) | chosen[e], reduce="amin")
    return keys


def segment_distance(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor,
                     eps: float = 1e-12) -> torch.Tensor:
    """Distance (K,) from points p (K, 2) to segments [a, b] (K, 2); smooth where positive
    (``eps`` keeps the gradient finite at zero distance and for zero-length segments)."""
    ab = b - a
    t = (((p - a) * ab).sum(1) / (ab * ab).sum(1).clamp(min=eps)).clamp(0.0, 1.0)
    offset = p - (a + t[:, None] * ab)
    return torch.sqrt((offset * offset).sum(1) + eps)


def resolve_faces(keys: torch.Tensor, face_offsets: torch.Tensor, num_layers: int
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Decode z-buffer keys (L*H*W,): face_id (L*H*W,) int64 within each layer's mesh
    (-1 = none), coverage (L*H*W,) bool, covered pixels (K,) int64 and their global faces
    (K,) int64."""
    coverage = keys != EMPTY
    global_face = keys & INDEX_MASK
    face_id = global_face.view(num_layers, -1) - face_offsets[:, None]
    face_id = face_id.masked_fill_(~coverage.view(num_layers, -1), -1).view(-1)
    covered = torch.nonzero(coverage).squeeze(1)
    return face_id, coverage, covered, global_face.index_select(0, covered)


def border_edges(edge_keys: torch.Tensor, coverage: torch.Tensor, height: int, width: int,
                 radius: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Pixels (S,) int64 with a contour edge within reach whose (2r+1)^2 neighbourhood holds
    both covered and uncovered pixels of their layer (outside the image counts as
    uncovered), and those edges (S,) int64. Contour edges inside a silhouette (an arm over
    the torso) are thereby left out."""
    pixels = torch.nonzero(edge_keys != EMPTY).squeeze(1)  # (C,)
    offsets = torch.arange(-radius, radius + 1, device=pixels.device)
    x = pixels % width
    y = (pixels // width) % height
    nx = x[:, None, None] + offsets[None, None, :]  # (C, 1, S)
    ny = y[:, None, None] + offsets[None, :, None]  # (C, S, 1)
    inside_image = (nx >= 0) & (nx < width) & (ny >= 0) & (ny < height)  # (C, S, S)
    neighbour = pixels[:, None, None] + (ny - y[:, None, None]) * width + (nx - x[:, None, None])
    covered = coverage[neighbour.clamp(0, len(coverage) - 1)] & inside_image
    centre = coverage[pixels][:, None, None]
    pixels = pixels[(covered != centre).flatten(1).any(1)]
    return pixels, edge_keys.index_select(0, pixels) & INDEX_MASK

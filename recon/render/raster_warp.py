"""Hard passes as warp kernels (compiled on CPU and CUDA), one thread per face or edge.

Same arithmetic and the same packed int64 keys as :mod:`recon.render.raster_torch`; the
reduction is an ``atomic_min`` per pixel. This module imports warp, so it is only imported
when the warp backend is first used (importing :mod:`recon.render` starts nothing).
"""

from __future__ import annotations

import torch
import warp as wp

from recon.render.raster_torch import (
    DEPTH_SCALE,
    DISTANCE_SCALE,
    EMPTY,
    INDEX_BITS,
    INDEX_MASK,
)

_INDEX_BITS = wp.constant(wp.int64(INDEX_BITS))
_DEPTH_SCALE = wp.constant(DEPTH_SCALE)
_DISTANCE_SCALE = wp.constant(DISTANCE_SCALE)
_MAX_Q = wp.constant(float(1 << 36) - 1.0)
_EMPTY = wp.constant(wp.int64(EMPTY))
_INDEX_MASK = wp.constant(wp.int64(INDEX_MASK))


@wp.func
def _box(lo: float, hi: float, size: int):
    x0 = wp.max(wp.ceil(wp.clamp(lo, -1.0, float(size))), 0.0)
    x1 = wp.min(wp.floor(wp.clamp(hi, -1.0, float(size))), float(size - 1))
    return wp.vec2i(int(x0), int(x1))


@wp.kernel
def _project(points: wp.array(dtype=wp.vec3), f: float, cx: float, cy: float, near: float,
             out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    p = points[i]
    scale = f / wp.max(p[2], near)
    out[i] = wp.vec3(p[0] * scale + cx, p[1] * scale + cy, p[2])


@wp.kernel
def _raster_faces(proj: wp.array(dtype=wp.vec3), faces: wp.array(dtype=wp.vec3l),
                  face_layer: wp.array(dtype=wp.int32), width: int, height: int, near: float,
                  keys: wp.array(dtype=wp.int64), facing: wp.array(dtype=wp.int32)):
    f = wp.tid()
    ia = faces[f][0]
    ib = faces[f][1]
    ic = faces[f][2]
    a = proj[ia]
    b = proj[ib]
    c = proj[ic]
    area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    if a[2] <= near or b[2] <= near or c[2] <= near or area == 0.0:
        facing[f] = 0
        return
    if area > 0.0:
        facing[f] = 1
    else:
        facing[f] = -1
    inv_area = 1.0 / area
    bx = _box(wp.min(wp.min(a[0], b[0]), c[0]), wp.max(wp.max(a[0], b[0]), c[0]), width)
    by = _box(wp.min(wp.min(a[1], b[1]), c[1]), wp.max(wp.max(a[1], b[1]), c[1]), height)
    base = int(face_layer[f]) * height * width
    fid = wp.int64(f)
    for y in range(by[0], by[1] + 1):
        fy = float(y)
        for x in range(bx[0], bx[1] + 1):
            fx = float(x)
            w0 = ((c[0] - b[0]) * (fy - b[1]) - (c[1] - b[1]) * (fx - b[0])) * inv_area
            w1 = ((a[0] - c[0]) * (fy - c[1]) - (a[1] - c[1]) * (fx - c[0])) * inv_area
            w2 = ((b[0] - a[0]) * (fy - a[1]) - (b[1] - a[1]) * (fx - a[0])) * inv_area
            if w0 >= 0.0 and w1 >= 0.0 and w2 >= 0.0:
                z = 1.0 / (w0 / a[2] + w1 / b[2] + w2 / c[2])
                q = wp.int64(wp.min(z * _DEPTH_SCALE, _MAX_Q))
                wp.atomic_min(keys, base + y * width + x, (q << _INDEX_BITS) | fid)


@wp.kernel
def _splat_edges(proj: wp.array(dtype=wp.vec3), edge_vertices: wp.array(dtype=wp.vec2l),
                 edge_faces: wp.array(dtype=wp.vec2l), facing: wp.array(dtype=wp.int32),
                 face_layer: wp.array(dtype=wp.int32), width: int, height: int,
                 half_width: float, keys: wp.array(dtype=wp.int64)):
    e = wp.tid()
    f0 = edge_faces[e][0]
    f1 = edge_faces[e][1]
    s1 = 0
    if f1 >= wp.int64(0):
        s1 = facing[f1]
    if facing[f0] == s1:
        return
    p = proj[edge_vertices[e][0]]
    q = proj[edge_vertices[e][1]]
    abx = q[0] - p[0]
    aby = q[1] - p[1]
    length2 = wp.max(abx * abx + aby * aby, 1e-12)
    bx = _box(wp.min(p[0], q[0]) - half_width, wp.max(p[0], q[0]) + half_width, width)
    by = _box(wp.min(p[1], q[1]) - half_width, wp.max(p[1], q[1]) + half_width, height)
    base = int(face_layer[f0]) * height * width
    eid = wp.int64(e)
    for y in range(by[0], by[1] + 1):
        fy = float(y)
        for x in range(bx[0], bx[1] + 1):
            fx = float(x)
            t = wp.clamp(((fx - p[0]) * abx + (fy - p[1]) * aby) / length2, 0.0, 1.0)
            ox = fx - (p[0] + t * abx)
            oy = fy - (p[1] + t * aby)
            d = wp.sqrt(ox * ox + oy * oy + 1e-12)
            if d < half_width:
                key = (wp.int64(d * _DISTANCE_SCALE) << _INDEX_BITS) | eid
                wp.atomic_min(keys, base + y * width + x, key)


@wp.kernel
def _resolve_faces(keys: wp.array(dtype=wp.int64), face_offsets: wp.array(dtype=wp.int64),
                   layer_size: int, face_id: wp.array(dtype=wp.int64),
                   coverage: wp.array(dtype=wp.bool), count: wp.array(dtype=wp.int32),
                   covered: wp.array(dtype=wp.int64), covered_face: wp.array(dtype=wp.int64)):
    i = wp.tid()
    key = keys[i]
    if key == _EMPTY:
        face_id[i] = wp.int64(-1)
        coverage[i] = False
        return
    face = key & _INDEX_MASK
    face_id[i] = face - face_offsets[i // layer_size]
    coverage[i] = True
    slot = wp.atomic_add(count, 0, 1)
    covered[slot] = wp.int64(i)
    covered_face[slot] = face


@wp.kernel
def _border_edges(edge_keys: wp.array(dtype=wp.int64), coverage: wp.array(dtype=wp.bool),
                  height: int, width: int, radius: int, count: wp.array(dtype=wp.int32),
                  pixels: wp.array(dtype=wp.int64), edges: wp.array(dtype=wp.int64)):
    i = wp.tid()
    key = edge_keys[i]
    if key == _EMPTY:
        return
    x = i % width
    y = (i // width) % height
    centre = int(0)  # noqa: UP018 - warp needs a typed (dynamic) variable here
    if coverage[i]:
        centre = 1
    mixed = int(0)  # noqa: UP018
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            nx = x + dx
            ny = y + dy
            neighbour = int(0)  # noqa: UP018
            if nx >= 0 and nx < width and ny >= 0 and ny < height:
                if coverage[i + dy * width + dx]:
                    neighbour = 1
            if neighbour != centre:
                mixed = 1
    if mixed == 1:
        slot = wp.atomic_add(count, 0, 1)
        pixels[slot] = wp.int64(i)
        edges[slot] = key & _INDEX_MASK


def _wrap(tensor: torch.Tensor, dtype=None):
    """A torch tensor as a warp array descriptor (no copy; the descriptor form skips the
    ``wp.array`` object, whose construction costs more than a small kernel's run)."""
    return wp.from_torch(tensor, dtype=dtype, requires_grad=False, return_ctype=True)


def _device(tensor: torch.Tensor) -> str:
    return "cpu" if tensor.device.type == "cpu" else f"cuda:{tensor.device.index or 0}"


def project_points(points: torch.Tensor, f: float, cx: float, cy: float, near: float
                   ) -> torch.Tensor:
    """As :func:`recon.render.differentiable.hard_projection` (float32 (N, 3) in, same out)."""
    out = torch.empty_like(points)
    if len(points):
        wp.launch(_project, dim=len(points), device=_device(points), inputs=[
            _wrap(points.contiguous(), dtype=wp.vec3), float(f), float(cx), float(cy),
            float(near), _wrap(out, dtype=wp.vec3)])
    return out


def rasterize_faces(proj: torch.Tensor, faces: torch.Tensor, face_layer: torch.Tensor,
                    num_layers: int, height: int, width: int, near: float,
                    ) -> tuple[torch.Tensor, torch.Tensor]:
    """As :func:`recon.render.raster_torch.rasterize_faces` (same outputs)."""
    device = _device(proj)
    keys = torch.full((num_layers * height * width,), EMPTY, dtype=torch.int64,
                      device=proj.device)
    facing = torch.empty(len(faces), dtype=torch.int32, device=proj.device)
    if len(faces):
        wp.launch(_raster_faces, dim=len(faces), device=device, inputs=[
            _wrap(proj.contiguous(), dtype=wp.vec3),
            _wrap(faces.contiguous(), dtype=wp.vec3l),
            _wrap(face_layer.contiguous()), width, height, float(near),
            _wrap(keys), _wrap(facing)])
    return keys, facing


def splat_edges(proj: torch.Tensor, edge_vertices: torch.Tensor, edge_faces: torch.Tensor,
                facing: torch.Tensor, face_layer: torch.Tensor, num_layers: int, height: int,
                width: int, half_width: float) -> torch.Tensor:
    """As :func:`recon.render.raster_torch.splat_edges` (same outputs)."""
    keys = torch.full((num_layers * height * width,), EMPTY, dtype=torch.int64,
                      device=proj.device)
    if len(edge_vertices):
        wp.launch(_splat_edges, dim=len(edge_vertices), device=_device(proj), inputs=[
            _wrap(proj.contiguous(), dtype=wp.vec3),
            _wrap(edge_vertices.contiguous(), dtype=wp.vec2l),
            _wrap(edge_faces.contiguous(), dtype=wp.vec2l),
            _wrap(facing), _wrap(face_layer.contiguous()), width, height,
            float(half_width), _wrap(keys)])
    return keys


def resolve_faces(keys: torch.Tensor, face_offsets: torch.Tensor, num_layers: int
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """As :func:`recon.render.raster_torch.resolve_faces` (covered pixels in any order)."""
    size = len(keys)
    device = keys.device
    face_id = torch.empty(size, dtype=torch.int64, device=device)
    coverage = torch.empty(size, dtype=torch.bool, device=device)
    count = torch.zeros(1, dtype=torch.int32, device=device)
    covered = torch.empty(size, dtype=torch.int64, device=device)
    covered_face = torch.empty(size, dtype=torch.int64, device=device)
    wp.launch(_resolve_faces, dim=size, device=_device(keys), inputs=[
        _wrap(keys), _wrap(face_offsets.contiguous()), size // num_layers,
        _wrap(face_id), _wrap(coverage), _wrap(count),
        _wrap(covered), _wrap(covered_face)])
    found = int(count[0])
    return face_id, coverage, covered[:found], covered_face[:found]


def border_edges(edge_keys: torch.Tensor, coverage: torch.Tensor, height: int, width: int,
                 radius: int) -> tuple[torch.Tensor, torch.Tensor]:
    """As :func:`recon.render.raster_torch.border_edges` (pixels in any order)."""
    size = len(edge_keys)
    device = edge_keys.device
    count = torch.zeros(1, dtype=torch.int32, device=device)
    pixels = torch.empty(size, dtype=torch.int64, device=device)
    edges = torch.empty(size, dtype=torch.int64, device=device)
    wp.launch(_border_edges, dim=size, device=_device(edge_keys), inputs=[
        _wrap(edge_keys), _wrap(coverage), height, width, radius,
        _wrap(count), _wrap(pixels), _wrap(edges)])
    found = int(count[0])
    return pixels[:found], edges[:found]

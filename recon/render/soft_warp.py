"""The differentiable stage of :mod:`recon.render.differentiable` as fused warp kernels.

Two autograd functions, each one kernel forward and one backward instead of some forty torch
operators and their autograd nodes:

- :class:`EdgeRamp`: the silhouette, hard coverage with the edge ramp written at the
  border pixels, ``clamp(0.5 + sign * d / (2 * edge_width), 0, 1)``, d the pixel centre's
  distance to its contour edge projected from the two end vertices;
- :class:`RayPlaneDepth`: the depth, ``far`` with the ray-plane depth of each covered
  pixel's face written in.

Same arithmetic as the torch form (:func:`recon.render.differentiable._soft_silhouette`,
``_depth``), which stays the reference (and the float64 path for gradient checks). Backward
is written out, not traced. For the ramp, the distance to a segment's nearest point moves
with the end points at weights (1 - t, t), plus the chain through t where t is inside
[0, 1]: zero in exact arithmetic, in float it keeps the gradient's direction right at pixels
within a fraction of a pixel of the edge, as autograd does. For the depth,
z = (n . v0) / (n . r) with n = (v1 - v0) x (v2 - v0). Gradients are scattered to the
vertices with atomic adds, so they run on CPU and CUDA alike. float32 only.
"""

from __future__ import annotations

import contextlib

import torch
import warp as wp

from recon.scene import Camera


@wp.func
def _projected(v: wp.vec3, f: float, cx: float, cy: float, near: float):
    z = wp.max(v[2], near)
    return wp.vec2(f * v[0] / z + cx, f * v[1] / z + cy)


@wp.func
def _projection_grad(v: wp.vec3, g: wp.vec2, f: float, near: float):
    """d(projected)/d(v)^T g; no gradient to z where it is clamped to ``near``."""
    if v[2] < near:
        return wp.vec3(f * g[0] / near, f * g[1] / near, 0.0)
    inv = 1.0 / v[2]
    return wp.vec3(f * g[0] * inv, f * g[1] * inv,
                   -f * (g[0] * v[0] + g[1] * v[1]) * inv * inv)


@wp.func
def _pixel_centre(i: wp.int64, width: int, height: int):
    row = i // wp.int64(width)
    return wp.vec2(float(i - row * wp.int64(width)), float(row % wp.int64(height)))


@wp.kernel
def _ramp_forward(verts: wp.array(dtype=wp.vec3), soft: wp.array(dtype=wp.int64),
                  ends: wp.array(dtype=wp.vec2l), coverage: wp.array(dtype=wp.bool),
                  f: float, cx: float, cy: float, near: float, inv_span: float, width: int,
                  height: int, out: wp.array(dtype=float)):
    k = wp.tid()
    i = soft[k]
    p = _pixel_centre(i, width, height)
    a = _projected(verts[ends[k][0]], f, cx, cy, near)
    b = _projected(verts[ends[k][1]], f, cx, cy, near)
    ab = b - a
    t = wp.clamp(wp.dot(p - a, ab) / wp.max(wp.dot(ab, ab), 1e-12), 0.0, 1.0)
    o = p - (a + t * ab)
    d = wp.sqrt(wp.dot(o, o) + 1e-12)
    if not coverage[i]:
        d = -d
    out[i] = wp.clamp(0.5 + d * inv_span, 0.0, 1.0)


@wp.kernel
def _ramp_backward(verts: wp.array(dtype=wp.vec3), soft: wp.array(dtype=wp.int64),
                   ends: wp.array(dtype=wp.vec2l), coverage: wp.array(dtype=wp.bool),
                   f: float, cx: float, cy: float, near: float, inv_span: float, width: int,
                   height: int, grad_out: wp.array(dtype=float),
                   grad_verts: wp.array(dtype=wp.vec3)):
    k = wp.tid()
    i = soft[k]
    p = _pixel_centre(i, width, height)
    va = verts[ends[k][0]]
    vb = verts[ends[k][1]]
    a = _projected(va, f, cx, cy, near)
    b = _projected(vb, f, cx, cy, near)
    ab = b - a
    pa = p - a
    u = wp.dot(pa, ab)
    length2 = wp.dot(ab, ab)
    span = wp.max(length2, 1e-12)
    t_free = u / span
    t = wp.clamp(t_free, 0.0, 1.0)
    o = p - (a + t * ab)
    d = wp.sqrt(wp.dot(o, o) + 1e-12)
    sign = float(1.0)  # noqa: UP018 - a dynamic variable (warp)
    if not coverage[i]:
        sign = -1.0
    value = 0.5 + sign * d * inv_span
    if value < 0.0 or value > 1.0:
        return
    g_d = grad_out[i] * sign * inv_span  # dL/dd
    g_o = (g_d / d) * o  # dL/do at fixed t
    g_a = -(1.0 - t) * g_o
    g_b = -t * g_o
    if t_free >= 0.0 and t_free <= 1.0:
        # through t as well: zero in exact arithmetic (o is orthogonal to ab), but in float
        # it removes the rounding's component of o along the edge, which near the edge
        # (d << 1 px) would otherwise turn the gradient
        g_t = -g_d * wp.dot(o, ab) / d
        dt_da = -(ab + pa) / span
        dt_db = pa / span
        if length2 > 1e-12:
            dt_da = dt_da + (2.0 * u / (span * span)) * ab
            dt_db = dt_db - (2.0 * u / (span * span)) * ab
        g_a = g_a + g_t * dt_da
        g_b = g_b + g_t * dt_db
    wp.atomic_add(grad_verts, ends[k][0], _projection_grad(va, g_a, f, near))
    wp.atomic_add(grad_verts, ends[k][1], _projection_grad(vb, g_b, f, near))


@wp.func
def _plane_depth(v0: wp.vec3, v1: wp.vec3, v2: wp.vec3, r: wp.vec3):
    """(z before the clamp, the floored denominator, its sign branch: 1 above the floor,
    2 / -2 at +floor / -floor)."""
    n = wp.cross(v1 - v0, v2 - v0)
    along = wp.dot(n, r)
    floor = 1e-6 * (wp.abs(n[0]) + wp.abs(n[1]) + wp.abs(n[2]))
    branch = int(1)  # noqa: UP018 - a dynamic variable (warp)
    if along >= 0.0:
        if along < floor:
            along = floor
            branch = 2
    else:
        if along > -floor:
            along = -floor
            branch = -2
    return wp.vec3(wp.dot(n, v0) / along, along, float(branch))


@wp.func
def _sign(x: float):
    """-1, 0 or 1 (torch's sign: the gradient of |x|)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@wp.func
def _ray(i: wp.int64, width: int, height: int, f: float, cx: float, cy: float):
    c = _pixel_centre(i, width, height)
    return wp.vec3((c[0] - cx) / f, (c[1] - cy) / f, 1.0)


@wp.func
def _z_range(v0: wp.vec3, v1: wp.vec3, v2: wp.vec3):
    """(lowest, highest) z of a face's corners: the bounds its ray-plane depth is kept in."""
    return wp.vec2(wp.min(wp.min(v0[2], v1[2]), v2[2]), wp.max(wp.max(v0[2], v1[2]), v2[2]))


@wp.kernel
def _depth_forward(verts: wp.array(dtype=wp.vec3), faces: wp.array(dtype=wp.vec3l),
                   covered: wp.array(dtype=wp.int64), covered_face: wp.array(dtype=wp.int64),
                   f: float, cx: float, cy: float, width: int, height: int,
                   out: wp.array(dtype=float)):
    k = wp.tid()
    i = covered[k]
    face = faces[covered_face[k]]
    v0 = verts[face[0]]
    v1 = verts[face[1]]
    v2 = verts[face[2]]
    zd = _plane_depth(v0, v1, v2, _ray(i, width, height, f, cx, cy))
    zr = _z_range(v0, v1, v2)
    out[i] = wp.clamp(zd[0], zr[0], zr[1])


@wp.kernel
def _depth_backward(verts: wp.array(dtype=wp.vec3), faces: wp.array(dtype=wp.vec3l),
                    covered: wp.array(dtype=wp.int64), covered_face: wp.array(dtype=wp.int64),
                    f: float, cx: float, cy: float, width: int, height: int,
                    grad_out: wp.array(dtype=float), grad_verts: wp.array(dtype=wp.vec3)):
    k = wp.tid()
    i = covered[k]
    face = faces[covered_face[k]]
    v0 = verts[face[0]]
    v1 = verts[face[1]]
    v2 = verts[face[2]]
    r = _ray(i, width, height, f, cx, cy)
    zd = _plane_depth(v0, v1, v2, r)
    z = zd[0]
    zr = _z_range(v0, v1, v2)
    if z < zr[0] or z > zr[1]:  # clamped to the face's own z range (bounds without gradient)
        return
    g = grad_out[i]
    along = zd[1]
    e1 = v1 - v0
    e2 = v2 - v0
    n = wp.cross(e1, e2)
    g_num = g / along  # dL/d(n . v0)
    g_den = -g * z / along  # dL/d(along)
    g_n = g_num * v0
    if zd[2] == 1.0:
        g_n = g_n + g_den * r
    else:  # along = +-1e-6 |n|_1
        s = float(1.0)  # noqa: UP018
        if zd[2] < 0.0:
            s = -1.0
        g_n = g_n + (g_den * s * 1e-6) * wp.vec3(_sign(n[0]), _sign(n[1]), _sign(n[2]))
    g_e1 = wp.cross(e2, g_n)
    g_e2 = wp.cross(g_n, e1)
    wp.atomic_add(grad_verts, face[0], g_num * n - g_e1 - g_e2)
    wp.atomic_add(grad_verts, face[1], g_e1)
    wp.atomic_add(grad_verts, face[2], g_e2)


def _arr(tensor: torch.Tensor, dtype=None):
    return wp.from_torch(tensor.contiguous(), dtype=dtype, requires_grad=False,
                         return_ctype=True)


def _device(tensor: torch.Tensor) -> str:
    return "cpu" if tensor.device.type == "cpu" else f"cuda:{tensor.device.index or 0}"


def _stream(tensor: torch.Tensor):
    """Run on torch's current stream (CUDA) so that ordering is kept."""
    if tensor.device.type != "cuda":
        return contextlib.nullcontext()
    return wp.ScopedStream(wp.stream_from_torch(tensor.device))


class EdgeRamp(torch.autograd.Function):
    """verts (N, 3) float32 -> silhouette (L*H*W,): ``coverage`` as 0/1, the ramp written
    at the border pixels ``soft`` (S,) whose contour edges are ``ends`` (S, 2)."""

    @staticmethod
    def forward(ctx, verts, soft, ends, coverage, camera: Camera, near: float,
                edge_width: float):
        out = coverage.to(torch.float32)
        if len(soft):
            inv_span = 1.0 / (2.0 * edge_width)
            with _stream(verts):
                wp.launch(_ramp_forward, dim=len(soft), device=_device(verts), inputs=[
                    _arr(verts, wp.vec3), _arr(soft), _arr(ends, wp.vec2l), _arr(coverage),
                    float(camera.f), float(camera.cx), float(camera.cy), float(near), inv_span,
                    camera.width, camera.height, _arr(out)])
        ctx.save_for_backward(verts, soft, ends, coverage)
        ctx.settings = (camera, float(near), float(edge_width))
        return out

    @staticmethod
    def backward(ctx, grad_out):
        verts, soft, ends, coverage = ctx.saved_tensors
        camera, near, edge_width = ctx.settings
        grad = torch.zeros_like(verts)
        if len(soft):
            with _stream(verts):
                wp.launch(_ramp_backward, dim=len(soft), device=_device(verts), inputs=[
                    _arr(verts, wp.vec3), _arr(soft), _arr(ends, wp.vec2l), _arr(coverage),
                    float(camera.f), float(camera.cx), float(camera.cy), near,
                    1.0 / (2.0 * edge_width), camera.width, camera.height,
                    _arr(grad_out.to(torch.float32)), _arr(grad, wp.vec3)])
        return grad, None, None, None, None, None, None


class RayPlaneDepth(torch.autograd.Function):
    """verts (N, 3) float32 -> depth (size,): ``far``, with the ray-plane depth of face
    ``faces[covered_face[k]]`` at pixel ``covered[k]``."""

    @staticmethod
    def forward(ctx, verts, faces, covered, covered_face, camera: Camera, far: float,
                size: int):
        out = torch.full((size,), far, dtype=torch.float32, device=verts.device)
        if len(covered):
            with _stream(verts):
                wp.launch(_depth_forward, dim=len(covered), device=_device(verts), inputs=[
                    _arr(verts, wp.vec3), _arr(faces, wp.vec3l), _arr(covered),
                    _arr(covered_face), float(camera.f), float(camera.cx), float(camera.cy),
                    camera.width, camera.height, _arr(out)])
        ctx.save_for_backward(verts, faces, covered, covered_face)
        ctx.camera = camera
        return out

    @staticmethod
    def backward(ctx, grad_out):
        verts, faces, covered, covered_face = ctx.saved_tensors
        camera = ctx.camera
        grad = torch.zeros_like(verts)
        if len(covered):
            with _stream(verts):
                wp.launch(_depth_backward, dim=len(covered), device=_device(verts), inputs=[
                    _arr(verts, wp.vec3), _arr(faces, wp.vec3l), _arr(covered),
                    _arr(covered_face), float(camera.f), float(camera.cx), float(camera.cy),
                    camera.width, camera.height, _arr(grad_out.to(torch.float32)),
                    _arr(grad, wp.vec3)])
        return grad, None, None, None, None, None, None

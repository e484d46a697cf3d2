"""The collision term's penetration sum as one warp kernel with a written-out backward.

``penetration(placed, vertices)`` without a robustifier is P = sum_v s phi(R^T (v - t) / s):
the points mapped into the grid's frame, phi sampled trilinearly on the ``align_corners``
lattice with zeros outside (exactly ``torch.nn.functional.grid_sample``'s bilinear mode with
zero padding), scaled back to world units. The torch form (``recon.losses.sdf.sample_phi``)
stays the reference and the float64 path; this one replaces its fifteen operators and their
autograd nodes per call by one launch each way. With g the lattice gradient of phi at the
point's local coordinates l and y = v - t:

    dP/dv = R g,   dP/dt = -sum R g,   dP/dR = sum y g^T,   dP/ds = sum (phi - g . l)

Gradients to the points are written per point; those to R, t and s are summed with atomic
adds, so the kernel runs on CPU and CUDA alike. float32 only.
"""

from __future__ import annotations

import contextlib
import functools

import torch
import warp as wp


@wp.func
def _node(phi: wp.array3d(dtype=float), k: int, j: int, i: int):
    """phi at node (k, j, i), zero outside the lattice (grid_sample's zero padding)."""
    if (k < 0 or j < 0 or i < 0 or k >= phi.shape[0] or j >= phi.shape[1]
            or i >= phi.shape[2]):
        return 0.0
    return phi[k, j, i]


@wp.func
def _sample(phi: wp.array3d(dtype=float), p: wp.vec3):
    """(phi, dphi/dp) at lattice coordinates p = (x, y, z) in node units; trilinear."""
    x0 = wp.floor(p[0])
    y0 = wp.floor(p[1])
    z0 = wp.floor(p[2])
    fx = p[0] - x0
    fy = p[1] - y0
    fz = p[2] - z0
    i = int(x0)
    j = int(y0)
    k = int(z0)
    c000 = _node(phi, k, j, i)
    c001 = _node(phi, k, j, i + 1)
    c010 = _node(phi, k, j + 1, i)
    c011 = _node(phi, k, j + 1, i + 1)
    c100 = _node(phi, k + 1, j, i)
    c101 = _node(phi, k + 1, j, i + 1)
    c110 = _node(phi, k + 1, j + 1, i)
    c111 = _node(phi, k + 1, j + 1, i + 1)
    # along x first, then y, then z
    c00 = c000 + fx * (c001 - c000)
    c01 = c010 + fx * (c011 - c010)
    c10 = c100 + fx * (c101 - c100)
    c11 = c110 + fx * (c111 - c110)
    c0 = c00 + fy * (c01 - c00)
    c1 = c10 + fy * (c11 - c10)
    value = c0 + fz * (c1 - c0)
    dz = c1 - c0
    dy = (1.0 - fz) * (c01 - c00) + fz * (c11 - c10)
    dx = ((1.0 - fz) * ((1.0 - fy) * (c001 - c000) + fy * (c011 - c010))
          + fz * ((1.0 - fy) * (c101 - c100) + fy * (c111 - c110)))
    return value, wp.vec3(dx, dy, dz)


@wp.func
def _local(v: wp.vec3, R: wp.mat33, t: wp.vec3, s: float):
    """R^T (v - t) / s (the point in the grid's frame)."""
    return wp.transpose(R) * (v - t) / s


@wp.func
def _to_nodes(q: wp.vec3, lower: wp.vec3, per_unit: wp.vec3):
    return wp.cw_mul(q - lower, per_unit)


@wp.kernel
def _penetration_forward(points: wp.array(dtype=wp.vec3), phi: wp.array3d(dtype=float),
                         lattice: wp.array(dtype=wp.vec3), rotation: wp.array(dtype=wp.mat33),
                         translation: wp.array(dtype=wp.vec3), scale: wp.array(dtype=float),
                         total: wp.array(dtype=float)):
    n = wp.tid()
    s = scale[0]
    q = _local(points[n], rotation[0], translation[0], s)
    value, grad = _sample(phi, _to_nodes(q, lattice[0], lattice[1]))
    wp.atomic_add(total, 0, s * value)


@wp.kernel
def _penetration_backward(points: wp.array(dtype=wp.vec3), phi: wp.array3d(dtype=float),
                          lattice: wp.array(dtype=wp.vec3), rotation: wp.array(dtype=wp.mat33),
                          translation: wp.array(dtype=wp.vec3), scale: wp.array(dtype=float),
                          grad_total: wp.array(dtype=float),
                          grad_points: wp.array(dtype=wp.vec3),
                          grad_R: wp.array(dtype=wp.mat33), grad_t: wp.array(dtype=wp.vec3),
                          grad_s: wp.array(dtype=float)):
    n = wp.tid()
    R = rotation[0]
    upstream = grad_total[0]
    y = points[n] - translation[0]
    q = wp.transpose(R) * y / scale[0]
    value, node_grad = _sample(phi, _to_nodes(q, lattice[0], lattice[1]))
    g = upstream * wp.cw_mul(node_grad, lattice[1])  # upstream x the gradient of phi in q
    world = R * g
    grad_points[n] = world
    wp.atomic_add(grad_t, 0, -world)
    wp.atomic_add(grad_R, 0, wp.outer(y, g))
    wp.atomic_add(grad_s, 0, upstream * value - wp.dot(g, q))


def _arr(tensor: torch.Tensor, dtype=None):
    return wp.from_torch(tensor.contiguous(), dtype=dtype, requires_grad=False,
                         return_ctype=True)


def _device(tensor: torch.Tensor) -> str:
    return "cpu" if tensor.device.type == "cpu" else f"cuda:{tensor.device.index or 0}"


def _stream(tensor: torch.Tensor):
    if tensor.device.type != "cuda":
        return contextlib.nullcontext()
    return wp.ScopedStream(wp.stream_from_torch(tensor.device))


@functools.lru_cache(maxsize=256)
def _lattice(phi: torch.Tensor, lower: torch.Tensor, upper: torch.Tensor) -> torch.Tensor:
    """(2, 3): the lattice's first node, and nodes per unit length along x, y, z (taken once
    per grid: tensors hash by identity, and grids are not changed in place)."""
    d, h, w = phi.shape
    nodes = torch.tensor([w - 1, h - 1, d - 1], dtype=torch.float32, device=phi.device)
    lower = lower.detach().to(torch.float32)
    return torch.stack([lower, nodes / (upper.detach().to(torch.float32) - lower)])


def penetration_sum(points: torch.Tensor, rotation: torch.Tensor, translation: torch.Tensor,
                    scale: torch.Tensor, phi: torch.Tensor, lower: torch.Tensor,
                    upper: torch.Tensor) -> torch.Tensor:
    """P () for points (V, 3) and the similarity (R (3, 3), t (3,), s ()) placing the grid
    (phi (D, H, W), lower and upper (3,)); float32, differentiable in the points, R, t, s."""
    return Penetration.apply(points, rotation, translation, scale, phi.detach(),
                             _lattice(phi, lower, upper))


class Penetration(torch.autograd.Function):
    """points (V, 3), R (3, 3), t (3,), s () float32, the grid's phi (D, H, W) and its
    lattice (``_lattice``) -> P ()."""

    @staticmethod
    def forward(ctx, points, rotation, translation, scale, phi, lattice):
        frame = (rotation.detach().reshape(1, 3, 3), translation.detach().reshape(1, 3),
                 scale.detach().reshape(1))
        total = torch.zeros(1, dtype=torch.float32, device=points.device)
        if len(points):
            with _stream(points):
                wp.launch(_penetration_forward, dim=len(points), device=_device(points),
                          inputs=[_arr(points, wp.vec3), _arr(phi), _arr(lattice, wp.vec3),
                                  _arr(frame[0], wp.mat33), _arr(frame[1], wp.vec3),
                                  _arr(frame[2]), _arr(total)])
        ctx.save_for_backward(points, phi, lattice, *frame)
        return total[0]

    @staticmethod
    def backward(ctx, upstream):
        points, phi, lattice, rotation, translation, scale = ctx.saved_tensors
        device = points.device
        grad_points = torch.zeros_like(points)
        grad_R = torch.zeros(1, 3, 3, dtype=torch.float32, device=device)
        grad_t = torch.zeros(1, 3, dtype=torch.float32, device=device)
        grad_s = torch.zeros(1, dtype=torch.float32, device=device)
        if len(points):
            with _stream(points):
                wp.launch(_penetration_backward, dim=len(points), device=_device(points),
                          inputs=[_arr(points, wp.vec3), _arr(phi), _arr(lattice, wp.vec3),
                                  _arr(rotation, wp.mat33), _arr(translation, wp.vec3),
                                  _arr(scale), _arr(upstream.reshape(1).to(torch.float32)),
                                  _arr(grad_points, wp.vec3), _arr(grad_R, wp.mat33),
                                  _arr(grad_t, wp.vec3), _arr(grad_s)])
        return grad_points, grad_R[0], grad_t[0], grad_s[0], None, None

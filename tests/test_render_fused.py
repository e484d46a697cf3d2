"""The fused warp kernels of the renderer's differentiable stage (recon.render.soft_warp)
against the torch form they replace (the reference), on the same hard pass: values and
gradients, plus a finite-difference check of the fused path itself."""

import pytest
import roma
import torch
import trimesh

import recon.render.differentiable as differentiable
from recon.render import render_meshes
from recon.scene import Camera

CAMERA = Camera(f=70.0, cx=31.5, cy=27.0, width=64, height=56)


def _mesh(mesh: trimesh.Trimesh, offset) -> tuple[torch.Tensor, torch.Tensor]:
    return (torch.tensor(mesh.vertices, dtype=torch.float32) + torch.tensor(offset),
            torch.tensor(mesh.faces, dtype=torch.int64))


def _scene():
    """A tilted torus (inner contours, grazing faces), a sphere cut by the image border and
    a turned box."""
    torus = trimesh.creation.torus(0.5, 0.17, major_sections=32, minor_sections=12)
    torus.apply_transform(trimesh.transformations.rotation_matrix(1.1, [1.0, 0.3, 0.0]))
    box = trimesh.creation.box((0.5, 0.3, 0.4))
    box.apply_transform(trimesh.transformations.rotation_matrix(0.6, [0.5, 1.0, 0.2]))
    meshes = [_mesh(torus, (0.1, -0.05, 3.0)),
              _mesh(trimesh.creation.icosphere(subdivisions=2, radius=0.5), (0.95, 0.55, 2.2)),
              _mesh(box, (-0.5, 0.3, 2.0))]
    return [v for v, _ in meshes], [f for _, f in meshes]


def _render_and_grads(vertices, faces, fused: bool, monkeypatch):
    if not fused:
        monkeypatch.setattr(differentiable, "_fused_kernels", lambda hard, verts: None)
    leaves = [v.clone().requires_grad_(True) for v in vertices]
    out = render_meshes(leaves, faces, CAMERA)
    weights = torch.linspace(0.0, 1.0, out.silhouette.numel()).view_as(out.silhouette)
    loss = (out.silhouette * weights).sum() + (out.depth * out.coverage * weights).sum()
    loss.backward()
    monkeypatch.undo()
    return out, [v.grad for v in leaves]


def test_the_fused_kernels_apply_to_float32_on_warp_only():
    from recon.render.hard import HardPass
    from recon.render.settings import RenderSettings

    warp = HardPass(RenderSettings(backend="warp"), torch.device("cpu"))
    torch_pass = HardPass(RenderSettings(backend="torch"), torch.device("cpu"))
    assert differentiable._fused_kernels(warp, torch.zeros(3, 3)) is not None
    assert differentiable._fused_kernels(warp, torch.zeros(3, 3, dtype=torch.float64)) is None
    assert differentiable._fused_kernels(torch_pass, torch.zeros(3, 3)) is None


def test_fused_silhouette_and_depth_match_the_torch_form(monkeypatch):
    vertices, faces = _scene()
    fused, fused_grads = _render_and_grads(vertices, faces, True, monkeypatch)
    ref, ref_grads = _render_and_grads(vertices, faces, False, monkeypatch)
    assert torch.equal(fused.coverage, ref.coverage)
    soft = (ref.silhouette > 0) & (ref.silhouette < 1)
    assert int(soft.sum()) > 100  # the ramp is exercised
    assert torch.allclose(fused.silhouette, ref.silhouette, atol=1e-6)
    assert torch.allclose(fused.depth, ref.depth, atol=1e-5)
    for a, b in zip(fused_grads, ref_grads, strict=True):
        assert float(b.abs().max()) > 0
        assert torch.allclose(a, b, atol=1e-4 * float(b.abs().max()), rtol=0)


def test_fused_gradients_match_finite_differences():
    """float32 throughout (the fused path): steps of 1e-3 in pose parameters."""
    base = torch.tensor(trimesh.creation.icosphere(subdivisions=2, radius=0.45).vertices,
                        dtype=torch.float32) + torch.tensor([0.0, 0.0, 2.5])
    faces = torch.tensor(trimesh.creation.icosphere(subdivisions=2).faces, dtype=torch.int64)
    centre = base.mean(0)

    def pose(params):
        rotation = roma.rotvec_to_rotmat(params[3:6])
        return params[6] * (base - centre) @ rotation.T + centre + params[:3]

    target_params = torch.tensor([0.04, -0.03, 0.1, 0.0, 0.1, 0.0, 0.93])
    target = render_meshes([pose(target_params)], [faces], CAMERA).coverage[0].float()
    weights = torch.rand(target.shape, generator=torch.Generator().manual_seed(3))

    def loss_of(params):
        out = render_meshes([pose(params)], [faces], CAMERA)
        depth = torch.where(out.coverage[0], out.depth[0], torch.zeros(()))
        return (out.silhouette[0] - target).square().sum() + 0.1 * (depth * weights).sum()

    start = torch.tensor([0.0, 0.0, 0.0, 0.05, -0.1, 0.08, 1.0])
    params = start.clone().requires_grad_(True)
    (analytic,) = torch.autograd.grad(loss_of(params), params)
    numeric = torch.zeros_like(start)
    eps = 1e-3
    with torch.no_grad():
        for i in range(len(start)):
            step = torch.zeros_like(start)
            step[i] = eps
            numeric[i] = (loss_of(start + step) - loss_of(start - step)) / (2 * eps)
    cosine = float((analytic * numeric).sum() / (analytic.norm() * numeric.norm()))
    assert cosine >= 0.98
    for group in (slice(0, 3), slice(3, 6)):
        a, n = analytic[group], numeric[group]
        assert float((a * n).sum() / (a.norm() * n.norm())) >= 0.95


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_fused_kernels_on_cuda_match_cpu():
    vertices, faces = _scene()
    outs, grads = [], []
    for device in ("cpu", "cuda"):
        leaves = [v.to(device).requires_grad_(True) for v in vertices]
        out = render_meshes(leaves, [f.to(device) for f in faces], CAMERA)
        (out.silhouette.sum() + (out.depth * out.coverage).sum()).backward()
        outs.append(out)
        grads.append([v.grad.cpu() for v in leaves])
    assert torch.allclose(outs[0].silhouette, outs[1].silhouette.cpu(), atol=1e-5)
    for a, b in zip(*grads, strict=True):
        assert torch.allclose(a, b, atol=1e-3 * float(a.abs().max()), rtol=0)


def test_fused_ramp_gradient_keeps_float64_accuracy_near_edges():
    """Pixels within a small fraction of a pixel of a contour edge: the gradient's direction
    there rests on the chain through the segment parameter (zero in exact arithmetic), so
    the fused float32 gradient must stay as close to the float64 reference as torch's."""
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.6)
    base = torch.tensor(sphere.vertices, dtype=torch.float64) + torch.tensor([0.05, 0.02, 2.0])
    faces = torch.tensor(sphere.faces, dtype=torch.int64)
    camera = Camera.default(256, 256)

    def grad(vertices):
        leaf = vertices.clone().requires_grad_(True)
        render_meshes([leaf], [faces], camera, with_depth=False).silhouette.sum().backward()
        return leaf.grad.double()

    reference = grad(base)
    error = float((grad(base.float()) - reference).norm() / reference.norm())
    assert error < 2e-5  # 2e-6 measured; 1.4e-4 with the chain through t left out


def test_warp_projection_equals_the_torch_projection():
    from recon.render.hard import HardPass
    from recon.render.settings import RenderSettings

    vertices, _ = _scene()
    points = torch.cat(vertices)
    points[0, 2] = 0.001  # behind the near plane: z clamped in the division only
    hard = HardPass(RenderSettings(backend="warp"), torch.device("cpu"))
    warp = hard.project(points, CAMERA, 0.01)
    reference = differentiable.hard_projection(points, CAMERA, 0.01)
    assert torch.allclose(warp, reference, rtol=1e-6, atol=0)  # to float rounding (FMA)
    assert HardPass(RenderSettings(backend="torch"), torch.device("cpu")).project(
        points, CAMERA, 0.01) is None

"""Differentiable renderer: gradients against finite differences, hard pass against embree
ray casting, known geometry, borders, the near plane, and the two backends against each
other."""

import numpy as np
import pytest
import roma
import torch
import trimesh

from recon.errors import ReconError
from recon.render import RenderSettings, render_meshes, scene_visibility
from recon.render.packing import mesh_topology
from recon.scene import Camera

CAMERA = Camera(f=70.0, cx=31.5, cy=27.0, width=64, height=56)


def _tensors(mesh: trimesh.Trimesh, offset, dtype=torch.float64):
    vertices = torch.tensor(mesh.vertices + np.asarray(offset), dtype=dtype)
    return vertices, torch.tensor(mesh.faces, dtype=torch.int64)


def _sphere(offset=(0.0, 0.0, 2.5), radius=0.45):
    return _tensors(trimesh.creation.icosphere(subdivisions=2, radius=radius), offset)


def _torus(offset=(0.1, -0.05, 3.0)):
    torus = trimesh.creation.torus(0.5, 0.17, major_sections=32, minor_sections=12)
    torus.apply_transform(trimesh.transformations.rotation_matrix(1.1, [1.0, 0.3, 0.0]))
    return _tensors(torus, offset)


def _box(extents, offset, dtype=torch.float64):
    return _tensors(trimesh.creation.box(extents), offset, dtype)


def _pose(params: torch.Tensor, base: torch.Tensor) -> torch.Tensor:
    """params (7,): translation (3), axis-angle (3), scale (1) about the centroid."""
    centre = base.mean(0)
    rotation = roma.rotvec_to_rotmat(params[3:6])
    return params[6] * (base - centre) @ rotation.T + centre + params[:3]


def _gradients(loss_of, params: torch.Tensor, eps: float = 1e-5):
    params = params.clone().requires_grad_(True)
    loss = loss_of(params)
    (analytic,) = torch.autograd.grad(loss, params)
    numeric = torch.zeros_like(params)
    with torch.no_grad():
        for i in range(len(params)):
            step = torch.zeros_like(params)
            step[i] = eps
            numeric[i] = (loss_of(params + step) - loss_of(params - step)) / (2 * eps)
    return analytic, numeric


def _cosine(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a * b).sum() / (a.norm() * b.norm()))


START = torch.tensor([0.0, 0.0, 0.0, 0.05, -0.1, 0.08, 1.0], dtype=torch.float64)


@pytest.mark.parametrize("make", [_sphere, _torus], ids=["sphere", "torus"])
def test_silhouette_gradient_matches_finite_differences(make):
    base, faces = make()
    target_vertices = _pose(torch.tensor([0.04, -0.03, 0.1, 0.0, 0.1, 0.0, 0.93],
                                         dtype=torch.float64), base)
    target = render_meshes([target_vertices], [faces], CAMERA).coverage[0].to(torch.float64)

    def loss_of(params):
        out = render_meshes([_pose(params, base)], [faces], CAMERA, with_depth=False)
        return (out.silhouette[0] - target).square().sum()

    analytic, numeric = _gradients(loss_of, START)
    assert torch.isfinite(analytic).all()
    assert _cosine(analytic, numeric) >= 0.98
    # Each group (translation, rotation, scale) on its own, too.
    for group in (slice(0, 3), slice(3, 6), slice(6, 7)):
        assert _cosine(analytic[group], numeric[group]) >= 0.98


@pytest.mark.parametrize("make", [_sphere, _torus], ids=["sphere", "torus"])
def test_depth_gradient_matches_finite_differences(make):
    base, faces = make()
    reference = render_meshes([_pose(START, base)], [faces], CAMERA)
    # Pixels well inside the silhouette, so that small steps keep them covered.
    inside = -torch.nn.functional.max_pool2d(-reference.silhouette[0][None].float(), 5, 1, 2)[0]
    weights = torch.rand(inside.shape, generator=torch.Generator().manual_seed(1),
                         dtype=torch.float64) * (inside > 0.999)

    def loss_of(params):
        out = render_meshes([_pose(params, base)], [faces], CAMERA, with_silhouette=False)
        return (out.depth[0] * weights).sum()

    analytic, numeric = _gradients(loss_of, START)
    assert _cosine(analytic, numeric) >= 0.98
    for group in (slice(0, 3), slice(3, 6), slice(6, 7)):
        assert _cosine(analytic[group], numeric[group]) >= 0.98


def _ray_cast(vertices: torch.Tensor, faces: torch.Tensor, camera: Camera):
    """Independent reference: embree rays through every pixel centre -> (H, W) hit, depth."""
    mesh = trimesh.Trimesh(vertices.detach().numpy(), faces.numpy(), process=False)
    ys, xs = np.mgrid[0:camera.height, 0:camera.width]
    directions = np.stack([(xs - camera.cx) / camera.f, (ys - camera.cy) / camera.f,
                           np.ones_like(xs, dtype=float)], -1).reshape(-1, 3)
    origins = np.zeros_like(directions)
    intersector = trimesh.ray.ray_pyembree.RayMeshIntersector(mesh)
    locations, ray_index, _ = intersector.intersects_location(origins, directions,
                                                              multiple_hits=False)
    hit = np.zeros(len(directions), bool)
    depth = np.full(len(directions), np.inf)
    hit[ray_index] = True
    depth[ray_index] = locations[:, 2]
    shape = (camera.height, camera.width)
    return hit.reshape(shape), depth.reshape(shape)


def _scene_meshes():
    """A torus, a sphere cut by the image border and a box, float32."""
    meshes = [_torus(), _sphere((0.95, 0.55, 2.2), 0.5), _box((0.5, 0.3, 0.4), (-0.5, 0.3, 2.0))]
    rotation = roma.rotvec_to_rotmat(torch.tensor([0.3, 0.5, 0.1], dtype=torch.float64))
    box_v, box_f = meshes[2]
    meshes[2] = ((box_v - box_v.mean(0)) @ rotation.T + box_v.mean(0), box_f)
    return [v.float() for v, _ in meshes], [f for _, f in meshes]


@pytest.mark.parametrize("backend", ["warp", "torch"])
def test_coverage_and_depth_match_ray_casting(backend):
    vertices, faces = _scene_meshes()
    camera = Camera(f=90.0, cx=40.0, cy=35.5, width=80, height=72)
    out = render_meshes(vertices, faces, camera, RenderSettings(backend=backend))
    for i, (v, f) in enumerate(zip(vertices, faces, strict=True)):
        hit, depth = _ray_cast(v, f, camera)
        assert hit.sum() > 100
        coverage = out.coverage[i].numpy()
        assert (coverage == hit).mean() >= 0.995
        both = coverage & hit
        assert np.abs(out.depth[i].numpy()[both] - depth[both]).max() <= 1e-4
        assert (out.depth[i][~out.coverage[i]] == out.far).all()
        assert ((out.face_id[i] >= 0) == out.coverage[i]).all()
        assert int(out.face_id[i].max()) < len(f)


def test_two_boxes_front_instance_everywhere():
    near_box = _box((0.4, 0.4, 0.4), (0.0, 0.0, 2.0))
    far_box = _box((0.4, 0.4, 0.4), (0.3, 0.1, 3.0))
    out = render_meshes([near_box[0], far_box[0]], [near_box[1], far_box[1]], CAMERA)
    vis = scene_visibility(out)
    near_cov, far_cov = out.coverage[0], out.coverage[1]
    overlap = near_cov & far_cov
    assert overlap.sum() > 50 and (far_cov & ~near_cov).sum() > 20
    assert (vis.instance[near_cov] == 0).all()
    assert (vis.instance[far_cov & ~near_cov] == 1).all()
    assert (vis.instance[~near_cov & ~far_cov] == -1).all()
    # Only the boxes' front faces face the camera: planes z = 1.8 and z = 2.8.
    assert torch.allclose(vis.depth[near_cov], torch.tensor(1.8, dtype=torch.float64))
    assert torch.allclose(vis.depth[far_cov & ~near_cov], torch.tensor(2.8, dtype=torch.float64))
    assert (vis.depth[~near_cov & ~far_cov] == out.far).all()


def test_soft_silhouette_area_matches_projected_area():
    vertices, faces = _box((0.4, 0.4, 0.4), (-0.07, 0.03, 2.0))
    camera = Camera(f=64.0, cx=31.6, cy=27.3, width=64, height=56)
    out = render_meshes([vertices], [faces], camera, with_depth=False)
    # Only the front face (z = 1.8) is seen: a square of side 0.4 f / 1.8 pixels.
    area = (0.4 * camera.f / 1.8) ** 2
    assert abs(float(out.silhouette.sum()) - area) < 0.01 * area
    assert abs(int(out.coverage.sum()) - area) < 0.1 * area
    assert float(out.silhouette.min()) >= 0.0 and float(out.silhouette.max()) <= 1.0


def test_silhouette_area_gradient_matches_the_projected_area_derivative():
    # Front face at depth z: area = (0.4 f / z)^2, so d area / d z = -2 area / z. Moving
    # sideways leaves the area unchanged; the ramp is exact along edges but not at the
    # square's corners, so sideways the two edges' terms (each L f / z) cancel only mostly.
    vertices, faces = _box((0.4, 0.4, 0.4), (0.05, -0.02, 2.0))
    shift = torch.zeros(3, dtype=torch.float64, requires_grad=True)
    camera = Camera(f=64.0, cx=31.6, cy=27.3, width=64, height=56)
    out = render_meshes([vertices + shift], [faces], camera, with_depth=False)
    out.silhouette.sum().backward()
    area = (0.4 * camera.f / 1.8) ** 2
    assert abs(float(shift.grad[2]) - (-2.0 * area / 1.8)) < 0.03 * (2.0 * area / 1.8)
    one_edge = area ** 0.5 * camera.f / 1.8
    assert abs(float(shift.grad[0])) < 0.1 * one_edge
    assert abs(float(shift.grad[1])) < 0.1 * one_edge


def test_mesh_partly_outside_the_image():
    vertices, faces = _sphere((0.55, -0.4, 1.8), 0.5)  # crosses two image borders
    hit, depth = _ray_cast(vertices.float(), faces, CAMERA)
    out = render_meshes([vertices], [faces], CAMERA)
    assert (out.coverage[0].numpy() == hit).mean() >= 0.995
    assert out.coverage[0, 0, -1] and not out.coverage[0, -1, 0]
    target = torch.zeros(CAMERA.height, CAMERA.width, dtype=torch.float64)

    def loss_of(params):
        out = render_meshes([_pose(params, vertices)], [faces], CAMERA)
        return (out.silhouette[0] - target).square().sum()

    analytic, numeric = _gradients(loss_of, START)
    assert torch.isfinite(analytic).all()
    assert _cosine(analytic[:3], numeric[:3]) >= 0.98


def test_faces_crossing_the_near_plane_are_dropped():
    # A long box from z = -1 (behind the camera) to z = 3, off to one side.
    vertices, faces = _box((0.6, 0.6, 4.0), (0.5, 0.1, 1.0))
    settings = RenderSettings(near=0.01)
    kept = faces[(vertices[faces][..., 2] > settings.near).all(1)]
    assert 0 < len(kept) < len(faces)
    params = torch.tensor([0.0] * 6 + [1.0], dtype=torch.float64, requires_grad=True)
    out = render_meshes([_pose(params, vertices)], [faces], CAMERA, settings)
    reference = render_meshes([vertices], [kept], CAMERA, settings)
    assert int(out.coverage.sum()) > 0
    assert torch.equal(out.coverage, reference.coverage)
    assert torch.allclose(out.depth, reference.depth)
    assert torch.isfinite(out.silhouette).all() and torch.isfinite(out.depth).all()
    (out.silhouette.sum() + (out.depth * out.coverage).sum()).backward()
    assert torch.isfinite(params.grad).all() and params.grad.abs().sum() > 0


def test_mesh_behind_the_camera_renders_nothing():
    vertices, faces = _sphere((0.0, 0.0, -2.0))
    vertices.requires_grad_(True)
    out = render_meshes([vertices], [faces], CAMERA)
    assert not out.coverage.any() and (out.face_id == -1).all()
    assert (out.silhouette == 0).all() and (out.depth == out.far).all()
    (out.silhouette.sum() + out.depth.sum()).backward()
    assert torch.isfinite(vertices.grad).all() and (vertices.grad == 0).all()


def test_warp_and_torch_backends_agree():
    vertices, faces = _scene_meshes()
    grads = {}
    outs = {}
    for backend in ("warp", "torch"):
        leaves = [v.clone().double().requires_grad_(True) for v in vertices]
        out = render_meshes(leaves, faces, CAMERA, RenderSettings(backend=backend))
        weights = torch.linspace(0, 1, out.silhouette.numel(), dtype=torch.float64)
        loss = (out.silhouette.reshape(-1) * weights).sum()
        loss = loss + (out.depth * out.coverage).sum()
        loss.backward()
        grads[backend] = [v.grad for v in leaves]
        outs[backend] = out
    warp, ref = outs["warp"], outs["torch"]
    assert (warp.face_id == ref.face_id).float().mean() >= 0.999
    assert torch.equal(warp.coverage, ref.coverage)
    assert torch.allclose(warp.silhouette, ref.silhouette, atol=1e-5)
    assert torch.allclose(warp.depth, ref.depth, atol=1e-5)
    for a, b in zip(grads["warp"], grads["torch"], strict=True):
        assert torch.allclose(a, b, atol=1e-4 * float(b.abs().max()) + 1e-9)


def test_padded_batch_equals_list_and_small_chunks_equal_large():
    (v0, f0), (v1, f1) = _sphere(), _box((0.3, 0.3, 0.3), (0.3, 0.2, 2.0))
    padded_v = torch.zeros(2, max(len(v0), len(v1)), 3, dtype=torch.float64)
    padded_v[0, :len(v0)], padded_v[1, :len(v1)] = v0, v1
    padded_f = torch.full((2, max(len(f0), len(f1)), 3), -1, dtype=torch.int64)
    padded_f[0, :len(f0)], padded_f[1, :len(f1)] = f0, f1
    listed = render_meshes([v0, v1], [f0, f1], CAMERA)
    padded = render_meshes(padded_v, padded_f, CAMERA)
    chunked = render_meshes([v0, v1], [f0, f1], CAMERA,
                            RenderSettings(backend="torch", max_chunk_pixels=1024))
    for other in (padded, chunked):
        assert torch.equal(listed.face_id, other.face_id)
        assert torch.allclose(listed.silhouette, other.silhouette)
        assert torch.allclose(listed.depth, other.depth)


def test_inward_winding_renders_the_same():
    vertices, faces = _torus()
    outward = render_meshes([vertices], [faces], CAMERA)
    inward = render_meshes([vertices], [faces[:, [0, 2, 1]]], CAMERA)
    assert torch.equal(outward.coverage, inward.coverage)
    assert torch.allclose(outward.silhouette, inward.silhouette)
    assert torch.allclose(outward.depth, inward.depth)


def test_importing_starts_no_warp():
    import subprocess
    import sys

    code = "import sys, recon.render; print('warp' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "False"


def test_edge_topology_of_closed_and_open_meshes():
    box = trimesh.creation.box((1, 1, 1))
    topology = mesh_topology(torch.tensor(box.faces), len(box.vertices))
    assert topology.edge_vertices.shape == (18, 2) and (topology.edge_faces >= 0).all()
    plate = torch.tensor([[0, 1, 2], [0, 2, 3]])
    topology = mesh_topology(plate, 4)
    assert len(topology.edge_vertices) == 5
    assert int((topology.edge_faces[:, 1] < 0).sum()) == 4


def test_topology_cache_sees_in_place_changes():
    faces = torch.tensor(trimesh.creation.box((1, 1, 1)).faces)
    assert len(mesh_topology(faces, 8).edge_vertices) == 18
    faces[0] = torch.tensor([0, 1, 7])  # a different (no longer closed) mesh, same tensor
    edges = mesh_topology(faces, 8)
    assert len(edges.edge_vertices) != 18 or (edges.edge_faces < 0).any()


def test_open_plate_silhouette_has_soft_boundary():
    corners = torch.tensor([[-0.3, -0.3, 2.0], [0.3, -0.3, 2.0], [0.3, 0.3, 2.0],
                            [-0.3, 0.3, 2.0]], dtype=torch.float64, requires_grad=True)
    out = render_meshes([corners], [torch.tensor([[0, 1, 2], [0, 2, 3]])], CAMERA)
    side = 0.6 * CAMERA.f / 2.0
    assert abs(float(out.silhouette.detach().sum()) - side * side) < 0.01 * side * side
    out.silhouette.sum().backward()  # growing the plate grows the silhouette
    outward = (corners.grad[:, :2] * corners.detach()[:, :2]).sum()
    assert outward > 0


def test_bad_input_raises_recon_error():
    vertices, faces = _sphere()
    with pytest.raises(ReconError, match="vertices"):
        render_meshes([vertices[:, :2]], [faces], CAMERA)
    with pytest.raises(ReconError, match=r"faces\[0\] values"):
        render_meshes([vertices[:10]], [faces], CAMERA)
    bad = vertices.clone()
    bad[3, 1] = float("nan")
    with pytest.raises(ReconError, match="finite"):
        render_meshes([bad], [faces], CAMERA)
    with pytest.raises(ReconError, match="one face tensor per mesh"):
        render_meshes([vertices, vertices], [faces], CAMERA)
    with pytest.raises(ReconError, match="camera"):
        render_meshes([vertices], [faces], Camera(0.0, 1.0, 1.0, 4, 4))
    with pytest.raises(ReconError, match="edge_width"):
        RenderSettings(edge_width=0.0)
    with pytest.raises(ReconError, match="backend"):
        RenderSettings(backend="opengl")
    out = render_meshes([vertices], [faces], CAMERA, with_depth=False)
    with pytest.raises(ReconError, match="with_depth"):
        scene_visibility(out)


def test_settings_are_frozen_and_hashable():
    settings = RenderSettings(edge_width=1.5)
    assert hash(settings) == hash(RenderSettings(edge_width=1.5))
    with pytest.raises(AttributeError):
        settings.far = 3.0  # type: ignore[misc]


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_matches_cpu():
    vertices, faces = _scene_meshes()
    cpu = render_meshes(vertices, faces, CAMERA)
    cuda = render_meshes([v.cuda() for v in vertices], [f.cuda() for f in faces], CAMERA)
    assert torch.equal(cpu.coverage, cuda.coverage.cpu())
    assert torch.allclose(cpu.silhouette, cuda.silhouette.cpu(), atol=1e-5)
    assert torch.allclose(cpu.depth, cuda.depth.cpu(), atol=1e-5)


@pytest.mark.slow
def test_posed_body_silhouette_gradient_matches_finite_differences():
    """A real body (anny, 27k faces, internal contours at folds and limbs). Steps of
    ~0.05 px: with much smaller steps the differences pick up rare one-pixel jumps where an
    internal contour meets the outline."""
    import os

    os.environ.setdefault("ANNY_CACHE_DIR", os.path.expanduser("~/.cache/anny"))
    anny = pytest.importorskip("anny")
    model = anny.Anny().to(torch.float32)
    pose = torch.eye(4).repeat(1, model.bone_count, 1, 1)
    pose[0, model.bone_labels.index("upperarm01.L"), :3, :3] = roma.rotvec_to_rotmat(
        torch.tensor([0.0, 0.4, 0.3]))
    with torch.no_grad():
        native = model(pose_parameters=pose)["vertices"][0].double()
    base = torch.stack([native[:, 0], -native[:, 2], native[:, 1]], 1) + torch.tensor(
        [0.1, 0.1, 3.5], dtype=torch.float64)
    faces = model.faces
    camera = Camera.default(96, 96)
    target_vertices = _pose(torch.tensor([0.04, -0.03, 0.1, 0.0, 0.1, 0.0, 0.97],
                                         dtype=torch.float64), base)
    target = render_meshes([target_vertices], [faces], camera).coverage[0].to(torch.float64)

    def loss_of(params):
        out = render_meshes([_pose(params, base)], [faces], camera, with_depth=False)
        return (out.silhouette[0] - target).square().sum()

    analytic, numeric = _gradients(loss_of, START, eps=1e-3)
    assert _cosine(analytic, numeric) >= 0.98
    for group in (slice(0, 3), slice(3, 6), slice(6, 7)):
        assert _cosine(analytic[group], numeric[group]) >= 0.98


def test_one_camera_per_mesh_renders_each_as_its_own_camera_does():
    """Each object's crop in one call (the joint stage's sil term): layer k equals mesh k
    rendered alone by camera k, values and gradients, up to float rounding."""
    vertices, faces = _scene_meshes()
    image = Camera(f=300.0, cx=160.0, cy=120.0, width=320, height=240)
    crops = [image.crop(40.0, 10.0, 150.0, 48), image.crop(170.0, 90.0, 120.0, 48),
             image.crop(20.0, 100.0, 100.0, 48)]
    weights = torch.rand(48, 48, generator=torch.Generator().manual_seed(2))
    alone, alone_grads = [], []
    for v, f, camera in zip(vertices, faces, crops, strict=True):
        leaf = v.clone().requires_grad_(True)
        out = render_meshes([leaf], [f], camera)
        ((out.silhouette[0] + out.depth[0] * out.coverage[0]) * weights).sum().backward()
        alone.append(out)
        alone_grads.append(leaf.grad)
    leaves = [v.clone().requires_grad_(True) for v in vertices]
    together = render_meshes(leaves, faces, crops)
    ((together.silhouette + together.depth * together.coverage) * weights).sum().backward()
    for k, out in enumerate(alone):
        assert out.coverage[0].any()
        assert torch.equal(together.coverage[k], out.coverage[0])
        assert torch.allclose(together.silhouette[k], out.silhouette[0], atol=1e-4)
        assert torch.allclose(together.depth[k], out.depth[0], atol=1e-5)
        scale = float(alone_grads[k].abs().max())
        assert torch.allclose(leaves[k].grad, alone_grads[k], atol=1e-3 * scale, rtol=0)


def test_one_camera_per_mesh_needs_one_size_and_one_camera_each():
    vertices, faces = _scene_meshes()
    with pytest.raises(ReconError, match="one per mesh"):
        render_meshes(vertices, faces, [CAMERA, CAMERA])
    other = Camera(f=70.0, cx=31.5, cy=27.0, width=64, height=64)
    with pytest.raises(ReconError, match="one image size"):
        render_meshes(vertices, faces, [CAMERA, CAMERA, other])

"""Differentiable silhouettes and depth maps of a batch of meshes.

Per call, for B meshes rendered each into its own layer:

1. hard pass (no gradient): a z-buffer per mesh gives the nearest face at every pixel
   centre; faces with a vertex at ``z <= near`` are dropped;
2. contour pass (no gradient): the mesh's contour edges (between faces facing opposite ways
   in the image, or at a boundary) are splatted, giving the nearest one within
   ``edge_width`` pixels of each pixel centre;
3. with gradient, gathered only where needed: at pixels on the hard silhouette's border
   (their (2r+1)^2 neighbourhood, r = ceil(edge_width), holds both covered and uncovered
   pixels, outside the image counting as uncovered; contour edges inside the silhouette,
   such as an arm's over the torso, thereby stay hard),
   ``silhouette = clamp(0.5 + sign * distance_to_edge / (2 * edge_width), 0, 1)`` with the
   sign from the hard coverage, so moving the contour changes the silhouette; at covered
   pixels, ``depth`` = where the pixel's ray meets the plane of its face (exact ray-cast
   depth, differentiable in the face's three vertices).

Face winding need only be consistent (contours are where facing flips), not outward.

On the warp backend, float32 vertices take step 3 as fused kernels with a written-out
backward (:mod:`recon.render.soft_warp`) and the projection for the hard passes as one
kernel; the torch form in this module is their reference and the float64 path (gradient
checks). One call can also give each mesh its own camera of one image size
(:func:`_one_camera`: every object's silhouette crop in one render).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from recon.errors import input_error
from recon.render.hard import HardPass
from recon.render.packing import PackedTopology, as_mesh_lists, check_camera, pack_topology
from recon.render.raster_torch import INDEX_MASK, segment_distance
from recon.render.settings import RenderOutput, RenderSettings, Visibility
from recon.scene import Camera

_DEFAULT = RenderSettings()


def project(vertices: torch.Tensor, camera: Camera, near: float) -> torch.Tensor:
    """(N, 3) camera-frame points -> (N, 2) pixel coordinates; z is clamped to ``near`` so
    that points behind the camera (whose faces are dropped) give finite values and grads."""
    z = vertices[:, 2].clamp(min=near)
    return torch.stack([camera.f * vertices[:, 0] / z + camera.cx,
                        camera.f * vertices[:, 1] / z + camera.cy], dim=1)


def hard_projection(vertices: torch.Tensor, camera: Camera, near: float) -> torch.Tensor:
    """(N, 3) points -> (N, 3) float32 pixel x, pixel y and camera z for the hard passes."""
    points = vertices.to(torch.float32)
    z = points[:, 2:]
    scale = camera.f / z.clamp(min=near)
    centre = torch.tensor([camera.cx, camera.cy], dtype=torch.float32, device=points.device)
    return torch.cat([points[:, :2] * scale + centre, z], dim=1)


def render_meshes(vertices: torch.Tensor | Sequence[torch.Tensor],
                  faces: torch.Tensor | Sequence[torch.Tensor],
                  camera: Camera | Sequence[Camera], settings: RenderSettings = _DEFAULT,
                  with_depth: bool = True, with_silhouette: bool = True) -> RenderOutput:
    """Render each of B meshes into its own (camera.height, camera.width) layer.

    vertices: list of B (V_i, 3) float tensors in the camera frame (metres), or a padded
        (B, V, 3) tensor; all on one device and of one dtype (float32, or float64 for
        gradient checks).
    faces: list of B (F_i, 3) integer tensors, one (F, 3) tensor shared by all, or a padded
        (B, F, 3) tensor with -1 rows; consistently wound (outward as usual).
    camera: output size is (camera.height, camera.width); render smaller with
        ``camera.scaled_to(256)`` or a crop camera ``camera.crop(...)``. Or one camera per
        mesh, all of one size (each object's crop in one call): each layer is what its own
        camera sees (see :func:`_one_camera`).
    Returns a :class:`RenderOutput` (silhouette and depth None when not requested).
    """
    vertex_list, face_list = as_mesh_lists(vertices, faces)
    padded = isinstance(vertices, torch.Tensor)
    if not isinstance(camera, Camera):
        vertex_list, camera = _one_camera(vertex_list, camera)
        padded = False
    check_camera(camera)
    topology = pack_topology(face_list, [len(v) for v in vertex_list])
    if padded:  # (B, V, 3): one view, not B pieces concatenated (nor B autograd nodes)
        verts = vertices.reshape(-1, 3)
    else:
        verts = torch.cat(vertex_list) if len(vertex_list) > 1 else vertex_list[0]  # (N, 3)
    num_faces, num_edges = len(topology.faces), len(topology.edge_vertices)
    if max(num_faces, num_edges) > INDEX_MASK:
        raise input_error("render", "faces", num_faces, f"at most {INDEX_MASK} faces in all")
    # One reduction: a NaN or infinite coordinate makes the sum non-finite.
    if not math.isfinite(float(verts.detach().sum())):
        raise input_error("render", "vertices", "non-finite values", "finite coordinates")
    num_meshes, height, width = len(vertex_list), camera.height, camera.width
    hard = HardPass(settings, verts.device)

    with torch.no_grad():
        proj = hard.project(verts.detach().to(torch.float32), camera, settings.near)
        if proj is None:
            proj = hard_projection(verts.detach(), camera, settings.near)  # (N, 3) float32
        face_keys, facing = hard.rasterize(proj, topology.faces, topology.face_mesh,
                                           num_meshes, height, width)
        face_id, coverage, covered, covered_face = hard.resolve_faces(
            face_keys, topology.face_offsets, num_meshes)  # (B*H*W,) x 2, (K,) x 2

    silhouette = depth = None
    fused = _fused_kernels(hard, verts)
    if with_silhouette:
        silhouette = _soft_silhouette(verts, proj, topology, facing, coverage, hard, camera,
                                      num_meshes, settings.edge_width, fused)
    if with_depth:
        if fused is not None:
            depth = fused.RayPlaneDepth.apply(verts, topology.faces, covered, covered_face,
                                              camera, settings.far, len(coverage))
        else:
            depth = _depth(verts, topology, covered, covered_face, camera, settings.far,
                           len(coverage))
    shape = (num_meshes, height, width)
    return RenderOutput(
        silhouette=None if silhouette is None else silhouette.view(shape),
        depth=None if depth is None else depth.view(shape),
        face_id=face_id.view(shape), coverage=coverage.view(shape), far=settings.far)


def _one_camera(vertex_list: list[torch.Tensor], cameras: Sequence[Camera]
                ) -> tuple[list[torch.Tensor], Camera]:
    """Meshes seen each by its own camera (one image size) -> the same meshes seen by one
    camera: (X, Y, Z) -> (f X + (cx - c) Z, f Y + (cy - c) Z, Z) with the shared camera's
    focal 1 and principal point c = (cx0, cy0), the first camera's. Each mesh lands on the same
    pixels at the same depth as under its own camera (the map is linear, so it keeps planes,
    rays through the camera centre and z); exact up to float rounding."""
    cameras = list(cameras)
    if len(cameras) != len(vertex_list) or not all(isinstance(c, Camera) for c in cameras):
        raise input_error("render", "camera", f"{len(cameras)} cameras",
                          f"a Camera, or one per mesh ({len(vertex_list)})")
    for c in cameras:
        check_camera(c)
    size = (cameras[0].width, cameras[0].height)
    if any((c.width, c.height) != size for c in cameras):
        raise input_error("render", "camera sizes", sorted({(c.width, c.height) for c in cameras}),
                          "one image size for every mesh's camera")
    shared = Camera(f=1.0, cx=cameras[0].cx, cy=cameras[0].cy, width=size[0], height=size[1])
    out = []
    for v, c in zip(vertex_list, cameras, strict=True):
        z = v[:, 2:]
        out.append(torch.cat([c.f * v[:, :2] + z * torch.tensor(
            [c.cx - shared.cx, c.cy - shared.cy], dtype=v.dtype, device=v.device), z], 1))
    return out, shared


def _fused_kernels(hard: HardPass, verts: torch.Tensor):
    """The fused warp kernels of the differentiable stage (:mod:`recon.render.soft_warp`)
    where they apply: the warp backend and float32 vertices; else None (the torch form,
    which is the reference and the float64 path)."""
    if hard.name != "warp" or verts.dtype != torch.float32:
        return None
    from recon.render import soft_warp

    return soft_warp


def _soft_silhouette(verts: torch.Tensor, proj: torch.Tensor, topology: PackedTopology,
                     facing: torch.Tensor, coverage: torch.Tensor, hard: HardPass,
                     camera: Camera, num_meshes: int, edge_width: float,
                     fused=None) -> torch.Tensor:
    """(B*H*W,) silhouette: hard coverage, replaced near the border by the edge ramp."""
    height, width = camera.height, camera.width
    with torch.no_grad():
        edge_keys = hard.splat_edges(proj, topology.edge_vertices, topology.edge_faces, facing,
                                     topology.face_mesh, num_meshes, height, width)
        soft, edge = hard.border_edges(edge_keys, coverage, height, width,
                                       math.ceil(edge_width))  # (K,), (K,)
        ends = topology.edge_vertices.index_select(0, edge)  # (K, 2)
    if fused is not None:
        return fused.EdgeRamp.apply(verts, soft, ends, coverage, camera, hard.settings.near,
                                    edge_width)
    with torch.no_grad():
        inside = coverage.index_select(0, soft)
        row = soft // width
        centre = torch.stack([soft - row * width, row % height], 1).to(verts.dtype)  # (K, 2)
    # Project only the vertices used, so that gradients stay sparse until the gather.
    ends_xy = project(verts.index_select(0, ends.view(-1)), camera, hard.settings.near)
    ends_xy = ends_xy.view(-1, 2, 2)  # (K, 2 ends, xy)
    distance = segment_distance(centre, ends_xy[:, 0], ends_xy[:, 1])
    signed = torch.where(inside, distance, -distance)
    ramp = (0.5 + signed / (2.0 * edge_width)).clamp(0.0, 1.0)  # (K,)
    return coverage.to(verts.dtype).index_put((soft,), ramp)


def _depth(verts: torch.Tensor, topology: PackedTopology, covered: torch.Tensor,
           covered_face: torch.Tensor, camera: Camera, far: float, size: int) -> torch.Tensor:
    """(size,) depth: ray-plane intersection at the covered pixels (K,) (whose global faces
    are covered_face (K,)), ``far`` elsewhere."""
    height, width = camera.height, camera.width
    with torch.no_grad():
        corners = topology.faces.index_select(0, covered_face)  # (K, 3)
        row = covered // width
        ray = torch.stack([((covered - row * width).to(verts.dtype) - camera.cx) / camera.f,
                           ((row % height).to(verts.dtype) - camera.cy) / camera.f,
                           torch.ones(len(covered), dtype=verts.dtype, device=verts.device)],
                          1)  # (K, 3)
    tri = verts.index_select(0, corners.view(-1)).view(-1, 3, 3)  # (K, 3 corners, xyz)
    v0 = tri[:, 0]
    normal = torch.linalg.cross(tri[:, 1] - v0, tri[:, 2] - v0)  # (K, 3)
    along = (normal * ray).sum(1)
    # Grazing faces: bound the ray-plane denominator, then keep z within the face's z range.
    floor = 1e-6 * normal.abs().sum(1)
    along = torch.where(along >= 0, torch.maximum(along, floor), torch.minimum(along, -floor))
    z_low, z_high = torch.aminmax(tri.detach()[:, :, 2], dim=1)
    z = torch.clamp((normal * v0).sum(1) / along, z_low, z_high)
    background = torch.full((size,), far, dtype=verts.dtype, device=verts.device)
    return background.index_put((covered,), z)


def scene_visibility(out: RenderOutput) -> Visibility:
    """Front-most mesh per pixel of a render made with ``with_depth=True``."""
    if out.depth is None:
        raise input_error("scene_visibility", "out.depth", None,
                          "a RenderOutput rendered with with_depth=True")
    masked = torch.where(out.coverage, out.depth, torch.full_like(out.depth, math.inf))
    front = masked.detach().argmin(dim=0)  # (H, W)
    any_cover = out.coverage.any(dim=0)
    depth = out.depth.gather(0, front[None])[0]
    return Visibility(instance=torch.where(any_cover, front, -1),
                      depth=torch.where(any_cover, depth, torch.full_like(depth, out.far)))


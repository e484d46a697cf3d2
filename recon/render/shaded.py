"""Shaded pictures (not differentiable): Lambert + ambient under a white directional light,
smooth normals, per-instance or per-face colours, over a background image.

The same rasterisation gives the picture and its buffers (front instance, face and depth per
pixel), so masks taken from :class:`ShadedOutput` match the image pixel for pixel.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from recon.errors import input_error
from recon.render.differentiable import hard_projection
from recon.render.hard import HardPass
from recon.render.packing import PackedTopology, check_camera, pack_topology
from recon.render.raster_torch import EMPTY, INDEX_MASK
from recon.render.settings import RenderSettings
from recon.scene import Camera

Colour = tuple[int, int, int] | Sequence[int] | np.ndarray
DEFAULT_LIGHT = (-0.4, -0.7, -0.6)  # towards the light: upper left, in front (camera frame)
DEFAULT_COLOUR = (190, 190, 190)


@dataclass(frozen=True)
class ShadedOutput:
    """A shaded picture and its buffers, all (H, W) at the output resolution.

    image: (H, W, 3) uint8 RGB. instance: (H, W) int64 index (into the input lists) of the
    front mesh at each pixel centre, -1 = background. face_id: (H, W) int64 face within that
    mesh, -1 = background. depth: (H, W) float32 camera z of the front surface, inf on the
    background.
    """

    image: np.ndarray
    instance: np.ndarray
    face_id: np.ndarray
    depth: np.ndarray

    def visible_masks(self, count: int) -> np.ndarray:
        """(count, H, W) bool: where each of the ``count`` meshes is in front."""
        return self.instance[None] == np.arange(count)[:, None, None]


def shade(vertices: Sequence[np.ndarray | torch.Tensor], faces: Sequence[np.ndarray | torch.Tensor],
          camera: Camera, colours: Sequence[Colour] | None = None,
          background: np.ndarray | None = None, light_dir: Sequence[float] = DEFAULT_LIGHT,
          ambient: float = 0.35, alpha: float = 1.0, supersample: int = 1,
          background_colour: Sequence[int] = (255, 255, 255), return_ids: bool = False,
          ) -> np.ndarray | ShadedOutput:
    """Shade B meshes (camera frame) as seen by ``camera``.

    vertices / faces: B (V_i, 3) float and (F_i, 3) int arrays or tensors (tensors may sit
        on any device; the picture is made there).
    colours: per mesh an RGB triple (0-255) or an (F_i, 3) uint8 per-face array; default grey.
    background: (H, W, 3) uint8 image of the camera's size, or None for background_colour.
    light_dir: direction towards the light in the camera frame (white light).
    alpha: opacity of the meshes over the background. supersample: anti-aliasing factor
        (s x s samples per pixel; buffers stay at the pixel centres).
    Returns the (H, W, 3) uint8 image, or a :class:`ShadedOutput` when ``return_ids``.
    """
    check_camera(camera)
    if len(vertices) != len(faces):
        raise input_error("shade", "faces", f"{len(faces)} meshes",
                          f"one per vertices array ({len(vertices)})")
    if supersample < 1 or int(supersample) != supersample:
        raise input_error("shade", "supersample", supersample, "an integer >= 1")
    if not 0.0 <= alpha <= 1.0:
        raise input_error("shade", "alpha", alpha, "an opacity in [0, 1]")
    device = next((v.device for v in vertices if isinstance(v, torch.Tensor)),
                  torch.device("cpu"))
    verts = [torch.as_tensor(np.asarray(v) if not isinstance(v, torch.Tensor) else v,
                             dtype=torch.float32, device=device) for v in vertices]
    face_list = [torch.as_tensor(np.asarray(f) if not isinstance(f, torch.Tensor) else f,
                                 dtype=torch.int64, device=device) for f in faces]
    if not verts:
        return _empty_output(camera, background, background_colour, return_ids)
    topology = pack_topology(face_list, [len(v) for v in verts])
    packed = torch.cat(verts)  # (N, 3)
    if not bool(torch.isfinite(packed).all()):
        raise input_error("shade", "vertices", "non-finite values", "finite coordinates")
    face_colour = _face_colours(colours, face_list, device)  # (M, 3) in [0, 1]
    settings = RenderSettings(backend="auto")
    hard = HardPass(settings, device)
    with torch.no_grad():
        light = torch.tensor(light_dir, dtype=torch.float32, device=device)
        light = light / light.norm().clamp(min=1e-12)
        normals = _vertex_normals(packed, topology.faces)
        fine = camera.scaled(supersample) if supersample > 1 else camera
        face, covered, hit = _front_faces(packed, topology, fine, hard)
        rgb = _background(background, background_colour, camera, device)  # (H, W, 3)
        if supersample > 1:
            rgb = rgb.repeat_interleave(supersample, 0).repeat_interleave(supersample, 1)
        if len(covered):
            lit = _lambert(packed, normals, topology.faces, face[covered], hit, light,
                           ambient)  # (K,)
            colour = face_colour[face[covered]] * lit[:, None]
            flat = rgb.view(-1, 3)
            flat[covered] = alpha * colour + (1.0 - alpha) * flat[covered]
        if supersample > 1:
            rgb = F.avg_pool2d(rgb.permute(2, 0, 1)[None], supersample)[0].permute(1, 2, 0)
        image = (rgb * 255.0 + 0.5).clamp(0, 255).to(torch.uint8).cpu().numpy()
        if not return_ids:
            return image
        if supersample > 1:
            face, covered, hit = _front_faces(packed, topology, camera, hard)
        mesh = torch.where(face >= 0, topology.face_mesh[face.clamp(min=0)].to(torch.int64), -1)
        local = torch.where(face >= 0, face - topology.face_offsets[mesh.clamp(min=0)], -1)
        depth = torch.full(face.shape, float("inf"), device=device)
        depth[covered] = hit[:, 2]
    shape = (camera.height, camera.width)
    return ShadedOutput(image=image, instance=mesh.view(shape).cpu().numpy(),
                        face_id=local.view(shape).cpu().numpy(),
                        depth=depth.view(shape).cpu().numpy())


def _front_faces(packed: torch.Tensor, topology: PackedTopology, camera: Camera,
                 hard: HardPass) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One z-buffer of all meshes: global face per pixel (H*W,) (-1 = none), the covered
    pixels (K,) and the points (K, 3) where their rays meet their faces' planes."""
    proj = hard_projection(packed, camera, hard.settings.near)  # (N, 3)
    layer = torch.zeros_like(topology.face_mesh)
    keys, _ = hard.rasterize(proj, topology.faces, layer, 1, camera.height, camera.width)
    face = torch.where(keys != EMPTY, keys & INDEX_MASK, -1)
    covered = torch.nonzero(face >= 0).squeeze(1)  # (K,)
    ray = torch.stack([((covered % camera.width).to(torch.float32) - camera.cx) / camera.f,
                       ((covered // camera.width).to(torch.float32) - camera.cy) / camera.f,
                       torch.ones(len(covered), device=packed.device)], 1)  # (K, 3)
    corners = topology.faces[face[covered]]
    v0, v1, v2 = packed[corners[:, 0]], packed[corners[:, 1]], packed[corners[:, 2]]
    normal = torch.linalg.cross(v1 - v0, v2 - v0)
    along = (normal * ray).sum(1)
    along = torch.where(along.abs() < 1e-12, torch.full_like(along, 1e-12), along)
    t = ((normal * v0).sum(1) / along).clamp(min=0.0)
    return face, covered, ray * t[:, None]


def _lambert(packed: torch.Tensor, normals: torch.Tensor, faces: torch.Tensor,
             face: torch.Tensor, hit: torch.Tensor, light: torch.Tensor,
             ambient: float) -> torch.Tensor:
    """Intensity (K,) at hit points (K, 3) on faces (K,): smooth normals, two-sided."""
    corners = faces[face]  # (K, 3)
    v0, v1, v2 = packed[corners[:, 0]], packed[corners[:, 1]], packed[corners[:, 2]]
    n = torch.linalg.cross(v1 - v0, v2 - v0)
    n2 = (n * n).sum(1).clamp(min=1e-30)
    b0 = (torch.linalg.cross(v1 - hit, v2 - hit) * n).sum(1) / n2
    b1 = (torch.linalg.cross(v2 - hit, v0 - hit) * n).sum(1) / n2
    b0, b1 = b0.clamp(0, 1), b1.clamp(0, 1)
    b2 = (1.0 - b0 - b1).clamp(0, 1)
    normal = (b0[:, None] * normals[corners[:, 0]] + b1[:, None] * normals[corners[:, 1]]
              + b2[:, None] * normals[corners[:, 2]])
    normal = normal / normal.norm(dim=1, keepdim=True).clamp(min=1e-12)
    facing_away = (normal * hit).sum(1) > 0  # the camera sits at the origin
    normal = torch.where(facing_away[:, None], -normal, normal)
    return ambient + (1.0 - ambient) * (normal @ light).clamp(min=0.0)


def _vertex_normals(packed: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """(N, 3) area-weighted unit vertex normals."""
    v0, v1, v2 = packed[faces[:, 0]], packed[faces[:, 1]], packed[faces[:, 2]]
    face_normal = torch.linalg.cross(v1 - v0, v2 - v0)  # (M, 3), length = 2 * area
    normals = torch.zeros_like(packed)
    for k in range(3):
        normals.index_add_(0, faces[:, k], face_normal)
    return normals / normals.norm(dim=1, keepdim=True).clamp(min=1e-20)


def _face_colours(colours: Sequence[Colour] | None, face_list: list[torch.Tensor],
                  device: torch.device) -> torch.Tensor:
    """(M, 3) float colour in [0, 1] of every packed face."""
    if colours is not None and len(colours) != len(face_list):
        raise input_error("shade", "colours", f"{len(colours)} entries",
                          f"one per mesh ({len(face_list)})")
    tables = []
    for i, faces in enumerate(face_list):
        colour = np.asarray(DEFAULT_COLOUR if colours is None else colours[i])
        if colour.shape == (3,):
            table = np.broadcast_to(colour, (len(faces), 3))
        elif colour.shape == (len(faces), 3):
            table = colour
        else:
            raise input_error("shade", f"colours[{i}] shape", colour.shape,
                              f"(3,) RGB or ({len(faces)}, 3) per-face RGB")
        tables.append(torch.as_tensor(np.ascontiguousarray(table), dtype=torch.float32))
    return (torch.cat(tables) / 255.0).to(device)


def _background(background: np.ndarray | None, background_colour: Sequence[int],
                camera: Camera, device: torch.device) -> torch.Tensor:
    """(H, W, 3) float image in [0, 1]."""
    shape = (camera.height, camera.width, 3)
    if background is None:
        colour = torch.tensor(list(background_colour), dtype=torch.float32, device=device)
        return (colour / 255.0).expand(shape).clone()
    background = np.asarray(background)
    if background.shape != shape or background.dtype != np.uint8:
        raise input_error("shade", "background", f"{background.dtype} {background.shape}",
                          f"a uint8 image of shape {shape}")
    return torch.from_numpy(background).to(device, torch.float32) / 255.0


def _empty_output(camera: Camera, background: np.ndarray | None,
                  background_colour: Sequence[int], return_ids: bool) -> np.ndarray | ShadedOutput:
    rgb = _background(background, background_colour, camera, torch.device("cpu"))
    image = (rgb * 255.0 + 0.5).to(torch.uint8).numpy()
    if not return_ids:
        return image
    shape = (camera.height, camera.width)
    return ShadedOutput(image=image, instance=np.full(shape, -1, np.int64),
                        face_id=np.full(shape, -1, np.int64),
                        depth=np.full(shape, np.inf, np.float32))

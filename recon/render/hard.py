"""Choice of the hard-pass backend (warp kernels or the torch reference) per device."""

from __future__ import annotations

from functools import cache
from types import ModuleType

import torch

from recon.errors import ReconError
from recon.render import raster_torch
from recon.render.settings import RenderSettings


@cache
def _warp_backend() -> ModuleType | None:
    """The warp kernels module, or None where warp cannot be imported or started."""
    try:
        import warp as wp

        wp.config.quiet = True  # no start-up banner on stdout
        wp.config.log_level = wp.LOG_WARNING  # nor a line per kernel module loaded
        wp.init()
        from recon.render import raster_warp
    except Exception:  # noqa: BLE001 - any failure to start warp means: use torch
        return None
    return raster_warp


@cache
def _warp_runs_on(device_type: str, index: int | None) -> bool:
    backend = _warp_backend()
    if backend is None or device_type not in ("cpu", "cuda"):
        return False
    if device_type == "cpu":
        return True
    import warp as wp

    return wp.is_cuda_available() and (index or 0) < wp.get_cuda_device_count()


def backend_name(settings: RenderSettings, device: torch.device) -> str:
    """'warp' or 'torch': the backend that renders on ``device`` under ``settings``."""
    if settings.backend == "torch":
        return "torch"
    if _warp_runs_on(device.type, device.index):
        return "warp"
    if settings.backend == "warp":
        raise ReconError(f"render: backend 'warp' cannot run on device {device}; "
                         "expected warp-lang with a CPU or CUDA device, or backend 'torch'")
    return "torch"


class HardPass:
    """The two no-gradient passes, on the backend chosen for the device."""

    def __init__(self, settings: RenderSettings, device: torch.device):
        self.settings = settings
        self.name = backend_name(settings, device)
        self.device = device

    def project(self, points: torch.Tensor, camera, near: float) -> torch.Tensor | None:
        """(N, 3) float32 camera-frame points -> pixel x, y and z (one warp kernel); None on
        the torch backend (the caller projects with torch)."""
        if self.name != "warp":
            return None
        return _launch(self.device, _warp_backend().project_points, points, camera.f,
                       camera.cx, camera.cy, near)

    def rasterize(self, proj: torch.Tensor, faces: torch.Tensor, face_layer: torch.Tensor,
                  num_layers: int, height: int, width: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, 3) float32 pixel x, y and z; (M, 3) faces; (M,) int32 layers ->
        keys (L*H*W,) int64 and facing (M,) int32 (see raster_torch.rasterize_faces)."""
        if self.name == "warp":
            return _launch(self.device, _warp_backend().rasterize_faces, proj, faces, face_layer,
                           num_layers, height, width, self.settings.near)
        return raster_torch.rasterize_faces(proj, faces, face_layer, num_layers, height, width,
                                            self.settings.near, self.settings.max_chunk_pixels)

    def splat_edges(self, proj: torch.Tensor, edge_vertices: torch.Tensor,
                    edge_faces: torch.Tensor, facing: torch.Tensor, face_layer: torch.Tensor,
                    num_layers: int, height: int, width: int) -> torch.Tensor:
        """Nearest contour edge per pixel within edge_width: keys (L*H*W,) int64."""
        half_width = self.settings.edge_width
        if self.name == "warp":
            return _launch(self.device, _warp_backend().splat_edges, proj, edge_vertices,
                           edge_faces, facing, face_layer, num_layers, height, width, half_width)
        return raster_torch.splat_edges(proj, edge_vertices, edge_faces, facing, face_layer,
                                        num_layers, height, width, half_width,
                                        self.settings.max_chunk_pixels)


    def resolve_faces(self, keys: torch.Tensor, face_offsets: torch.Tensor, num_layers: int,
                      ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """keys -> face_id, coverage, covered pixels, their global faces (see raster_torch)."""
        if self.name == "warp":
            return _launch(self.device, _warp_backend().resolve_faces, keys, face_offsets,
                           num_layers)
        return raster_torch.resolve_faces(keys, face_offsets, num_layers)

    def border_edges(self, edge_keys: torch.Tensor, coverage: torch.Tensor, height: int,
                     width: int, radius: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Silhouette-border pixels with a contour edge in reach, and those edges."""
        if self.name == "warp":
            return _launch(self.device, _warp_backend().border_edges, edge_keys, coverage,
                           height, width, radius)
        return raster_torch.border_edges(edge_keys, coverage, height, width, radius)


def _launch(device: torch.device, function, *args):
    """Run a warp pass on torch's current stream (CUDA) so that ordering is kept."""
    if device.type != "cuda":
        return function(*args)
    import warp as wp

    with wp.ScopedStream(wp.stream_from_torch(device)):
        return function(*args)

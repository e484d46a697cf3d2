"""Settings and outputs of the differentiable renderer (frozen, as pytorch3d's
``RasterizationSettings`` and ``Fragments``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from recon.errors import input_error

Backend = Literal["auto", "warp", "torch"]
BACKENDS = ("auto", "warp", "torch")

# Depths are quantised to 2**-20 m in the z-buffer keys, which leaves 36 bits of depth.
MAX_DEPTH = 65536.0


@dataclass(frozen=True)
class RenderSettings:
    """How :func:`recon.render.render_meshes` rasterises.

    edge_width: half-width, in pixels, of the linear ramp that makes the silhouette soft at
        its contour: a pixel whose centre lies at signed distance ``d`` (positive inside) from
        the nearest silhouette edge gets ``clamp(0.5 + d / (2 * edge_width), 0, 1)``; pixels
        farther than ``edge_width`` from every silhouette edge keep the hard value. Gradients
        reach vertices only through this ramp.
    far: depth written where a mesh does not cover a pixel (metres).
    near: faces with any vertex at ``z <= near`` (behind or too close to the camera) are
        dropped; the edges they share with kept faces become silhouette edges.
    backend: ``"warp"`` (compiled kernels on CPU and CUDA), ``"torch"`` (vectorised
        reference, any device) or ``"auto"`` (warp where it runs, else torch).
    max_chunk_pixels: candidate (face, pixel) pairs per chunk of the torch backend.
    """

    edge_width: float = 1.0
    far: float = 100.0
    near: float = 0.01
    backend: Backend = "auto"
    max_chunk_pixels: int = 1 << 22

    def __post_init__(self) -> None:
        if not 0.0 < self.edge_width <= 16.0:
            raise input_error("RenderSettings", "edge_width", self.edge_width,
                              "a half-width in pixels in (0, 16]")
        if not 0.0 < self.near < self.far <= MAX_DEPTH:
            raise input_error("RenderSettings", "near/far", (self.near, self.far),
                              f"0 < near < far <= {MAX_DEPTH:g} metres")
        if self.backend not in BACKENDS:
            raise input_error("RenderSettings", "backend", self.backend, f"one of {BACKENDS}")
        if self.max_chunk_pixels < 1024:
            raise input_error("RenderSettings", "max_chunk_pixels", self.max_chunk_pixels,
                              "at least 1024")


@dataclass(frozen=True)
class RenderOutput:
    """Per-mesh buffers of one render; B meshes, an H x W image.

    silhouette: (B, H, W) float in [0, 1]; hard inside/outside, soft within ``edge_width``
        pixels of the silhouette contour, where it carries gradients to the vertices.
        None when not requested.
    depth: (B, H, W) float camera z of the mesh's nearest surface at each pixel centre, with
        gradients to the vertices; ``far`` where the mesh does not cover the pixel. None when
        not requested.
    face_id: (B, H, W) int64 index of the nearest face within its own mesh, -1 = background.
    coverage: (B, H, W) bool, ``face_id >= 0``.
    far: the background depth value.
    """

    silhouette: torch.Tensor | None
    depth: torch.Tensor | None
    face_id: torch.Tensor
    coverage: torch.Tensor
    far: float


@dataclass(frozen=True)
class Visibility:
    """The front-most mesh at each pixel of a render.

    instance: (H, W) int64 index of the front mesh, -1 where no mesh covers the pixel.
    depth: (H, W) float its depth (differentiable where the render's depth is), ``far`` on
        the background.
    """

    instance: torch.Tensor
    depth: torch.Tensor

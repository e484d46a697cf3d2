"""The global transform body frame -> camera frame, and fixed frame changes between native
model frames and the body frame (camera axis convention: x right, y down, z forward)."""

from __future__ import annotations

import roma
import torch

from recon.errors import input_error

# Native frame -> body frame, as rotation matrices acting on column vectors.
# anny: Z up, faces -Y, left +X  ->  y down, faces -z, left +x: a +90 degree turn about x.
ANNY_TO_BODY = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))
# SMPL / SMPL-X: Y up, faces +Z, left +X  ->  a 180 degree turn about x.
SMPL_TO_BODY = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))


def rotation_matrix(rotation: torch.Tensor, source: str = "rotation",
                    batch_dims: int | None = None) -> torch.Tensor:
    """(..., 3) axis-angle or (..., 3, 3) matrix -> (..., 3, 3) matrix. Without
    ``batch_dims`` the trailing shape decides, so a (3, 3) tensor is one matrix; with it (the
    number of leading batch dimensions) the shape is read after them: ``batch_dims=1`` reads
    (3, 3) as three axis-angles."""
    shape = tuple(rotation.shape)
    if batch_dims is None:
        item = shape[-2:] if shape[-2:] == (3, 3) else shape[-1:]
        expected = "(..., 3) axis-angle or (..., 3, 3)"
    else:
        item, lead = shape[batch_dims:], "B, " * batch_dims
        expected = f"({lead}3) axis-angle or ({lead}3, 3)"
    if item == (3, 3):
        return rotation
    if item == (3,):
        return roma.rotvec_to_rotmat(rotation)
    raise input_error(source, "shape", shape, expected)


def global_transform(
    points: torch.Tensor,
    rotation: torch.Tensor | None = None,
    translation: torch.Tensor | None = None,
    scale: torch.Tensor | None = None,
) -> torch.Tensor:
    """``scale * (R(rotation) @ p) + translation`` for a batch of point sets.

    points: (B, N, 3); rotation: (B, 3) axis-angle or (B, 3, 3); translation: (B, 3);
    scale: (B,). Any of the three may be None (identity). Returns (B, N, 3).
    """
    out = points
    if rotation is not None:
        matrix = rotation_matrix(rotation, "global rotation", batch_dims=1)  # (B, 3, 3)
        out = torch.einsum("bij,bnj->bni", matrix.to(points.dtype), out)
    if scale is not None:
        if scale.dim() != 1:
            raise input_error("global transform", "scale shape", tuple(scale.shape), "(B,)")
        out = out * scale.to(points.dtype)[:, None, None]
    if translation is not None:
        out = out + translation.to(points.dtype)[:, None, :]
    return out


def change_rotvec_frame(rotvec: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """Axis-angle (..., 3) expressed in frame-A axes -> the same rotation in frame-B axes,
    where ``frame`` (3, 3) maps A coordinates to B coordinates (a rotation)."""
    return rotvec @ frame.T.to(rotvec.dtype)


def change_rotmat_frame(matrix: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) in frame-A coordinates -> frame-B coordinates,
    ``frame @ M @ frame^T``."""
    frame = frame.to(matrix.dtype)
    return frame @ matrix @ frame.T

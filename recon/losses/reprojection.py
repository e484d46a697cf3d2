"""Ours' reprojection anchor (extra ``reprojection``): people keep their image position.

    L = mean_i || (pi(c_i) - pi(c_i0)) / L_img ||^2

with c_i a person's centroid now, c_i0 where the regressor put it, pi the pinhole projection
and L_img the image's long side: a person may slide along its viewing ray freely.
"""

from __future__ import annotations

from torch import Tensor

from recon.losses._checks import check_shape


def reprojection(centroids: Tensor, reference: Tensor, f: float, long_side: float) -> Tensor:
    """(); centroids, reference: (N, 3) camera frame, z forward; f: focal length (px)."""
    check_shape("centroids", centroids, (None, 3))
    check_shape("reference", reference, tuple(centroids.shape))

    def project(p: Tensor) -> Tensor:
        return f * p[:, :2] / p[:, 2:3]  # (N, 2)

    return (((project(centroids) - project(reference)) / long_side) ** 2).sum(-1).mean()

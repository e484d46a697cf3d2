"""Ours' depth prior (extra ``depth_prior``): each instance may move in depth as far as its
depth is uncertain,

    L = sum_i ((log z_i - log z_i0) / sigma_i)^2

with z_i the instance's depth now, z_i0 where the stage started and sigma_i its relative
depth uncertainty (people: a weak-perspective regressor's; objects: their category's
relative size spread, since a silhouette fixes size / depth, not either).
"""

from __future__ import annotations

from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape


def depth_prior(log_z: Tensor, log_z0: Tensor, sigma: Tensor) -> Tensor:
    """(); log_z, log_z0, sigma: (N,)."""
    check_shape("log_z", log_z, (None,))
    n = log_z.shape[0]
    check_shape("log_z0", log_z0, (n,))
    check_shape("sigma", sigma, (n,))
    if not bool((sigma > 0).all()):
        raise input_error(None, "sigma", sigma.tolist(), "positive values")
    return (((log_z - log_z0) / sigma) ** 2).sum()

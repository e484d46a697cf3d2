"""Intrinsic scale prior: keep per-instance scales near their category mean."""

from __future__ import annotations

import torch
from torch import Tensor

from recon.errors import input_error
from recon.losses._checks import check_shape, empty_zero


def scale_prior(scale: Tensor, mean: Tensor | float = 1.0,
                std: Tensor | float | None = None, weight: Tensor | float | None = None
                ) -> Tensor:
    """sum_k w_k ((s_k - mean_k) / std_k)^2; ().

    scale: (N,) per-instance scales; mean: (N,) or a number (objects: the category's mean
    intrinsic scale; people: 1); std: (N,), a number, or None (no normalisation); weight:
    (N,), a number or None (1). PHOSA's form is std None with its class weights, s in its
    units (half the object's size in metres, ``recon.optimize.joint``).
    """
    check_shape("scale", scale, (None,))
    mean = _broadcast("mean", mean, scale)
    d = scale - mean
    if std is not None:
        std = _broadcast("std", std, scale)
        if not bool((std > 0).all()):
            raise input_error(None, "std", std.tolist(), "positive values")
        d = d / std
    if scale.numel() == 0:
        return empty_zero(scale)
    if weight is not None:
        return (_broadcast("weight", weight, scale) * d * d).sum()
    return (d * d).sum()


def _broadcast(name: str, x: Tensor | float, like: Tensor) -> Tensor:
    if isinstance(x, Tensor):
        if x.ndim == 0:
            return x.to(like.dtype).expand_as(like)
        check_shape(name, x, tuple(like.shape), floating=False)
        return x.to(like.dtype)
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return torch.full_like(like, float(x))
    raise input_error(None, name, x, f"a number or a tensor of shape {tuple(like.shape)}")

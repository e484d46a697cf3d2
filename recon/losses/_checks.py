"""Argument checks shared by the losses; each raises ReconError naming the argument."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from recon.errors import input_error


def _shape(x: object) -> object:
    return tuple(x.shape) if isinstance(x, Tensor) else type(x).__name__


def check_points(name: str, x: object) -> None:
    """A floating tensor of shape (..., 3)."""
    if not isinstance(x, Tensor) or not x.is_floating_point() or x.ndim < 1 or x.shape[-1] != 3:
        raise input_error(None, name, _shape(x), "a float tensor of shape (..., 3)")


def check_shape(name: str, x: object, shape: Sequence[int | None], floating: bool = True) -> None:
    """A tensor of the given shape (None matches any size)."""
    ok = (isinstance(x, Tensor) and x.ndim == len(shape)
          and all(s is None or s == d for s, d in zip(shape, x.shape, strict=True)))
    if ok and floating and not x.is_floating_point():
        ok = False
    if not ok:
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        kind = "a float tensor" if floating else "a tensor"
        raise input_error(None, name, _shape(x), f"{kind} of shape {want}")


def check_scalar(name: str, x: object, like: Tensor) -> Tensor:
    """A number or a 0-dim (or 1-element) float tensor; returned as a 0-dim tensor."""
    if isinstance(x, Tensor):
        if x.numel() != 1 or not x.is_floating_point():
            raise input_error(None, name, _shape(x), "a float scalar tensor")
        return x.reshape(())
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return torch.tensor(float(x), dtype=like.dtype, device=like.device)
    raise input_error(None, name, x, "a number or a float scalar tensor")


def empty_zero(*tensors: Tensor) -> Tensor:
    """An exact zero that keeps the graph of the given tensors (a sum over no elements), so that
    a loss with nothing to sum still has a grad_fn and never produces NaN."""
    out = None
    for t in tensors:
        if isinstance(t, Tensor) and t.is_floating_point():
            z = t.reshape(-1)[:0].sum()
            out = z if out is None else out + z
    if out is None:
        raise ValueError("empty_zero needs at least one float tensor")
    return out

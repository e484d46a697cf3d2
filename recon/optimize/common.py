"""Pieces the three stages share: image-space targets at the loss resolution, crops, the
weighted sum of named terms, the non-finite guard, and the per-iteration record."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
import torch
from torch import Tensor

from recon.errors import ReconError
from recon.scene import Camera

# Called as callback(stage, iteration, terms, meshes) — meshes: {instance id: (V, 3) array},
# given only on iterations where meshes should be logged (else None).
IterationCallback = Callable[[str, int, dict[str, float], dict[str, np.ndarray] | None], None]


@dataclass
class StageRecord:
    """What a stage did: its name, wall time and the history of every named term."""

    name: str
    seconds: float = 0.0
    history: dict[str, list[float]] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)  # e.g. {"cached": True} when reused from the cache
    # peak memory while the stage ran, MiB (``recon.optimize.peak_memory``); not cached
    peak_mb: float | None = None

    def add(self, terms: dict[str, float]) -> None:
        for key, value in terms.items():
            self.history.setdefault(key, []).append(value)


def weighted_total(terms: dict[str, Tensor], weights: dict[str, float], stage: str) -> Tensor:
    """sum_k w_k * term_k over terms with a non-zero weight; raises when one is not finite."""
    total = None
    for name, value in terms.items():
        if not bool(torch.isfinite(value).all()):
            raise ReconError(f"stage '{stage}': loss term '{name}' is not finite ({value.item()})")
        w = weights.get(name, 0.0)
        if w:
            total = w * value if total is None else total + w * value
    if total is None:
        raise ReconError(f"stage '{stage}': every loss term has weight 0; nothing to optimise")
    return total


def check_parameters(params: list[Tensor], stage: str) -> None:
    for p in params:
        if not bool(torch.isfinite(p).all()):
            raise ReconError(f"stage '{stage}': a parameter became non-finite; lower the "
                             "learning rate or check the inputs")


def observed_map(masks: list[np.ndarray | None], camera: Camera, device) -> Tensor:
    """(H, W) long map at ``camera``'s resolution: index of the instance whose visible mask
    covers each pixel (nearest-neighbour resampling), -1 where none does."""
    full = None
    for k, mask in enumerate(masks):
        if mask is None:
            continue
        if full is None:
            full = np.full(mask.shape, -1, np.int32)
        full[mask] = k
    if full is None:
        return torch.full((camera.height, camera.width), -1, dtype=torch.long, device=device)
    small = cv2.resize(full, (camera.width, camera.height), interpolation=cv2.INTER_NEAREST)
    return torch.as_tensor(small, dtype=torch.long, device=device)


def resample_mask(mask: np.ndarray, camera: Camera, full: Camera) -> np.ndarray:
    """A full-image mask seen by ``camera`` (a scaled or cropped version of ``full``):
    area-averaged, thresholded at 0.5."""
    sx = camera.f / full.f
    x0 = (full.cx + 0.5) - (camera.cx + 0.5) / sx
    y0 = (full.cy + 0.5) - (camera.cy + 0.5) / sx
    m = np.float32([[sx, 0, sx * (0.5 - x0) - 0.5], [0, sx, sx * (0.5 - y0) - 0.5]])
    src = mask.astype(np.float32)
    if sx < 0.7:
        src = cv2.GaussianBlur(src, (0, 0), 0.45 / sx)
    out = cv2.warpAffine(src, m, (camera.width, camera.height), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out > 0.5


def square_crop(boxes: list[tuple[float, float, float, float]], expansion: float,
                camera: Camera, out_size: int) -> Camera:
    """The crop camera of the square around the union of ``boxes``, grown by ``expansion``."""
    x0 = min(b[0] for b in boxes)
    y0 = min(b[1] for b in boxes)
    x1 = max(b[2] for b in boxes)
    y1 = max(b[3] for b in boxes)
    side = max(x1 - x0, y1 - y0) * (1 + expansion)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    return camera.crop(cx - side / 2, cy - side / 2, side, out_size)


def loss_camera(camera: Camera, long_side: int) -> Camera:
    return camera.scaled_to(long_side) if max(camera.width, camera.height) > long_side else camera


def should_log(iteration: int, iterations: int, every: int) -> bool:
    return every > 0 and (iteration % every == 0 or iteration == iterations - 1)


def record_iteration(stage: str, iteration: int, iterations: int, log_every: int,
                     terms: dict[str, Tensor], total: Tensor, params: list[Tensor],
                     record: StageRecord, callback: IterationCallback | None,
                     meshes: Callable[[], dict[str, np.ndarray]]) -> None:
    """After an optimiser step: guard the parameters, keep the terms' values, and hand them
    (with the meshes every ``log_every`` iterations) to the callback."""
    check_parameters(params, stage)
    values = {k: float(v.detach()) for k, v in terms.items()}
    values["total"] = float(total.detach())
    record.add(values)
    if callback is not None:
        logged = meshes() if should_log(iteration, iterations, log_every) else None
        callback(stage, iteration, values, logged)


def at_rest(params: list[Tensor], optimiser: torch.optim.Optimizer) -> bool:
    """After an Adam step: whether every parameter's gradient is exactly zero and Adam holds no
    momentum. The step then moved nothing, so every later step sees the same parameters, the
    same loss and the same zero gradient: the stage's result is final (an exact stop, not a
    tolerance). A loss whose weights change with the iteration must check its own terms too."""
    for p in params:
        if p.grad is not None and bool(p.grad.any()):
            return False
        state = optimiser.state.get(p, {})
        if "exp_avg" in state and bool(state["exp_avg"].any()):
            return False
    return True


class Timer:
    def __enter__(self) -> Timer:
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.seconds = time.perf_counter() - self.start


def finite_or_raise(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise ReconError(f"{what} is not finite ({value})")
    return value

"""``load_body_model``: one loaded model per process and configuration."""

from __future__ import annotations

import threading
from pathlib import Path

import torch

from recon.bodies.types import BodyModel
from recon.errors import input_error

BACKENDS = ("anny", "smplx")
_LOADED: dict[tuple, BodyModel] = {}
_LOCK = threading.Lock()


def load_body_model(
    name: str = "anny",
    device: torch.device | str = "cpu",
    cache_dir: str | Path | None = None,
    dtype: torch.dtype = torch.float32,
    model_path: str | Path | None = None,
    num_betas: int = 10,
) -> BodyModel:
    """The body model ``name`` ("anny" or "smplx") on ``device``, loaded once per process for
    each (name, device, dtype, cache_dir, model_path, num_betas) and shared afterwards.

    anny: ``cache_dir`` is anny's data cache (default: env ANNY_CACHE_DIR).
    smplx: ``model_path`` is an SMPL/SMPL-X file (``SMPL_NEUTRAL.pkl``, ``SMPLX_NEUTRAL.npz``);
    needs the optional ``smplx`` package.
    """
    if name not in BACKENDS:
        raise input_error("load_body_model", "name", name, f"one of {BACKENDS}")
    device = torch.device(device)
    key = (name, str(device), dtype, str(cache_dir), str(model_path), num_betas)
    with _LOCK:
        if key not in _LOADED:
            if name == "anny":
                from recon.bodies.anny_backend import AnnyBody

                _LOADED[key] = AnnyBody(device=device, dtype=dtype, cache_dir=cache_dir)
            else:
                from recon.bodies.smplx_backend import SmplxBody

                if model_path is None:
                    raise input_error(
                        "load_body_model",
                        "model_path",
                        None,
                        "the path of an SMPL/SMPL-X model file for 'smplx'",
                    )
                _LOADED[key] = SmplxBody(
                    model_path, device=device, dtype=dtype, num_betas=num_betas
                )
        return _LOADED[key]

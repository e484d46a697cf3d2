"""What a generated benchmark scene says, for the reproducibility checks of synth-v1 and
synth-v2 (tests/test_synth.py, tests/test_synth_v2.py).

Bytes are identical run to run on one machine, not across CPUs (a float rounding in posing or
rasterising flips a pixel or the last digit of a vertex), so a reference holds what the scenes
say — camera, every instance's mesh size and bounds, mask areas, the image's mean colour, the
regressor file — and the comparison allows float noise only.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from recon.scene_io import read_scene


def scene_summary(folder: Path) -> dict:
    from PIL import Image

    gt = read_scene(folder / "gt")
    image = np.asarray(Image.open(folder / "image.png"), dtype=float).reshape(-1, 3)
    out = {"camera": np.asarray(gt.camera.K, float).ravel().tolist(),
           "image_mean": image.mean(0).tolist(), "instances": {},
           "humans_json": json.loads((folder / "init" / "humans.json").read_text())}
    for inst in gt.instances:
        v = np.asarray(inst.vertices, float)
        out["instances"][inst.id] = {
            "category": inst.category, "n_vertices": len(v), "n_faces": len(inst.faces),
            "vertex_stats": [*v.mean(0), *v.min(0), *v.max(0)],
            "mask_pixels": int(np.asarray(inst.mask).sum())}
    return out


def assert_close(got, want, path: str = "") -> None:
    """Equal structure and strings; numbers within 1e-4 (metres, radians, pixels), mask
    areas within 0.2 %, the image's mean colour within 0.05 levels."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), path
        for key in want:
            assert_close(got[key], want[key], f"{path}/{key}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        for k, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_close(g, w, f"{path}[{k}]")
    elif isinstance(want, bool) or isinstance(want, str) or want is None:
        assert got == want, (path, got, want)
    elif path.endswith("mask_pixels"):
        assert abs(got - want) <= max(3, 0.002 * want), (path, got, want)
    elif "image_mean" in path:
        assert abs(got - want) <= 0.05, (path, got, want)
    else:
        assert got == pytest.approx(want, abs=1e-4), (path, got, want)

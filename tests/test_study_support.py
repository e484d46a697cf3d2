"""Tiny run and study folders for the study tests (no tests of its own)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from recon.scene import Camera, Instance, Scene
from recon.scene_io import write_scene


def tiny_scene(shift: float, seed: int) -> Scene:
    """Two boxes (a person-sized one and a bench-sized one) over a 64 x 48 image."""
    cam = Camera.default(64, 48)
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    person = trimesh.creation.box((0.5, 1.2, 0.4))
    bench = trimesh.creation.box((0.8, 0.4, 0.4))
    return Scene(cam, [
        Instance("h0", "human", "person",
                 (person.vertices + [-0.3, 0.0, 4.0]).astype(np.float32), np.asarray(person.faces)),
        Instance("o0", "object", "bench",
                 (bench.vertices + [0.4 + shift, 0.3, 4.2]).astype(np.float32),
                 np.asarray(bench.faces)),
    ], image=image)


def make_run(folder: Path, scenes: list[str], shift: float, status: dict | None) -> Path:
    """A run folder holding ``scenes`` (same images for every run, boxes moved by shift)."""
    for k, name in enumerate(scenes):
        write_scene(tiny_scene(shift, seed=k), folder / "scenes" / name / "result")
    if status is not None:
        (folder / "status.json").write_text(json.dumps(status))
    return folder


def make_two_runs(root: Path, scenes: list[str]) -> tuple[Path, Path]:
    ours = make_run(root / "ours", scenes, 0.0,
                    {"status": "ok", "method": "coherent", "ablation": "full"})
    base = make_run(root / "base", scenes, 0.3, {"status": "ok", "method": "independent"})
    return ours, base

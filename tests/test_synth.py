"""The synthetic benchmark synth-v1: determinism, format, masks, clean ground truth, the error
model, and its reproducibility by name (synth-v2's own checks: tests/test_synth_v2.py)."""

from __future__ import annotations

import filecmp
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from synth_support import assert_close, scene_summary

from recon.data.generate import generate_suite
from recon.data.regressor import simulate_regressor
from recon.data.synth import KINDS
from recon.inputs.humans_json import read_humans
from recon.objects import load_library
from recon.render import render_meshes, scene_visibility
from recon.scene_io import read_scene


@pytest.fixture(scope="module")
def model(body_model):
    return body_model


@pytest.fixture(scope="module")
def suite(tmp_path_factory, model):
    out = tmp_path_factory.mktemp("suite")
    return generate_suite(out, seed=5, count=len(KINDS), kind=None, model=model,
                          library=load_library(), version="v1")


def _files(folder: Path) -> list[Path]:
    return sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())


def test_same_seed_gives_identical_bytes(tmp_path, model, suite):
    again = generate_suite(tmp_path, seed=5, count=1, kind=None, model=model,
                           library=load_library(), version="v1")[0]
    first = suite[0]
    assert _files(first) == _files(again)
    for rel in _files(first):
        assert filecmp.cmp(first / rel, again / rel, shallow=False), rel


def test_every_scene_validates_and_covers_its_kind(suite):
    kinds = set()
    for folder in suite:
        gt = read_scene(folder / "gt")
        kinds.add(gt.meta["kind"])
        assert (folder / "image.png").is_file()
        humans, header = read_humans(folder / "init" / "humans.json")
        assert {h.id for h in humans} == {i.id for i in gt.humans()}
        assert header["image"] == {"width": gt.camera.width, "height": gt.camera.height}
        assert 1 <= len(gt.humans()) <= 4 and len(gt.objects()) <= 3
        if gt.meta["kind"] != "hh":
            assert gt.objects(), folder
    assert kinds == set(KINDS)


# synth-v1's first two scenes (seed 1), summarised when its generator was last changed:
# synth-v1 stays reproducible by name (what a summary holds and the tolerances:
# tests/synth_support.py).
V1_REFERENCE = Path(__file__).parent / "data" / "synth_v1_reference.json"


def test_synth_v1_is_unchanged(tmp_path, model):
    folders = generate_suite(tmp_path, seed=1, count=2, kind=None, model=model,
                             library=load_library(), version="v1")
    reference = json.loads(V1_REFERENCE.read_text())
    assert [f.name for f in folders] == sorted(reference)
    for folder in folders:
        assert_close(scene_summary(folder), reference[folder.name], folder.name)


def test_visible_masks_equal_the_renderers_visibility(suite):
    for folder in suite:
        gt = read_scene(folder / "gt")
        verts = [torch.as_tensor(i.vertices) for i in gt.instances]
        faces = [torch.as_tensor(i.faces) for i in gt.instances]
        with torch.no_grad():
            vis = scene_visibility(render_meshes(verts, faces, gt.camera, with_depth=True))
        front = vis.instance.numpy()
        for k, inst in enumerate(gt.instances):
            assert np.array_equal(inst.mask, front == k), (folder.name, inst.id)


def test_ground_truth_has_no_interpenetration(suite):
    from eval import metrics

    for folder in suite:
        gt = read_scene(folder / "gt")
        scores = metrics.score_scene(gt, col_tol=0.005)
        for key in ("n_colliding_H", "n_colliding_HO"):
            assert not scores[key], (folder.name, key, scores[key])


def test_occluded_scene_hides_an_object(suite):
    folder = next(f for f in suite if f.name.endswith("occluded"))
    gt = read_scene(folder / "gt")
    verts = [torch.as_tensor(i.vertices) for i in gt.instances]
    faces = [torch.as_tensor(i.faces) for i in gt.instances]
    with torch.no_grad():
        full = render_meshes(verts, faces, gt.camera, with_depth=False).coverage.numpy()
    hidden = [1 - inst.mask.sum() / full[k].sum()
              for k, inst in enumerate(gt.instances) if inst.kind == "object"]
    assert max(hidden) > 0.4


def test_depth_error_grows_with_height_difference(model):
    """Two people at the same depth: the taller one is placed closer, the shorter farther,
    by about the ratio of the regressor's (average-ish) height to the true height."""
    from recon.data.regressor import RegressorNoise
    from recon.scene import Camera

    cam = Camera.default(640, 480)
    noise = RegressorNoise(pose_noise=0.0, shape_noise=0.0, rotation_noise=0.0)
    z = 5.0
    depths = {}
    for height in (0.1, 0.5, 0.9):
        phen = {n: 0.5 for n in model.phenotype_names} | {"height": height}
        with torch.no_grad():
            body = model(model.rest_params(1).__class__(
                phenotype=torch.tensor([[phen[n] for n in model.phenotype_names]]),
                translation=torch.tensor([[0.0, 0.0, z]])), proxy=False)
        uv = cam.project(body.vertices[0].numpy().astype(np.float64))
        box = (uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max())
        init = simulate_regressor(model, np.random.default_rng(0), "h", {}, phen, np.eye(3),
                                  box, box, cam, noise)
        depths[height] = init.camera.translation(cam.f)[2]
    assert depths[0.9] < z < depths[0.1]
    assert abs(depths[0.5] - z) < 0.15
    assert abs(depths[0.9] - z) > 2 * abs(depths[0.5] - z)
    assert depths[0.1] - depths[0.9] > 0.3


def test_cli_reports_an_unwritable_folder_without_a_traceback(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    done = subprocess.run([str(Path(sys.executable).parent / "recon-synth"), "--out",
                           str(blocker / "suite"), "--count", "1"], capture_output=True, text=True)
    assert done.returncode == 2
    assert "cannot write to" in done.stderr and "Traceback" not in done.stderr

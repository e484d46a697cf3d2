"""recon-import: a ROMP file of two overlapping benchmark people -> a recon-scene/1 folder
that recon-eval scores against the people it came from; bad input leaves nothing behind."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from regressor_support import benchmark_people, write_romp

from recon.inputs.regressors.romp import romp_camera
from recon.render import render_meshes, scene_visibility
from recon.scene import Instance, Scene
from recon.scene_io import read_scene, write_scene

BIN = Path(sys.executable).parent
W, H = 640, 480


def run(name, *args):
    return subprocess.run([str(BIN / name), *map(str, args)], capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def photo(tmp_path_factory, body_model):
    """A ROMP file of two people, one partly behind the other, their image and ground truth."""
    root = tmp_path_factory.mktemp("import")
    source = benchmark_people(body_model, ["standing", "walking"], [4.0, 5.0], seed=7,
                              xs=[-0.15, 0.35])
    write_romp(root / "photo.npz", body_model, source, W, H)
    image = np.full((H, W, 3), 90, np.uint8)
    cv2.imwrite(str(root / "photo.png"), image)
    camera = romp_camera(W, H)
    faces = body_model.faces
    out = render_meshes(list(source.vertices), faces, camera, with_silhouette=False)
    front = scene_visibility(out).instance.numpy()
    gt = Scene(camera, [Instance(f"h{k}", "human", "person", source.vertices[k].numpy(),
                                 faces.numpy(), mask=front == k) for k in range(2)])
    write_scene(gt, root / "gt")
    return root


def test_import_then_eval_scores_the_imported_people(photo):
    out, job = photo / "romp_scene", photo / "sweep" / "romp"
    result = run("recon-import", photo / "photo.npz", "--format", "romp", "--image",
                 photo / "photo.png", "--out", out, "--job", job, "--gt", photo / "gt")
    assert result.returncode == 0, result.stderr
    scene = read_scene(out)
    assert [i.id for i in scene.humans()] == ["h0", "h1"]
    assert scene.camera.f == pytest.approx(443.4 / 512 * 640)
    assert scene.meta["method"] == "romp" and scene.meta["body_model"] == "anny"
    gt = read_scene(photo / "gt")
    for mine, truth in zip(scene.humans(), gt.humans(), strict=True):
        union = (mine.mask | truth.mask).sum()
        assert (mine.mask & truth.mask).sum() / union > 0.85  # the visible masks agree
    result = run("recon-eval", out, "--gt", photo / "gt", "--json")
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout)
    assert metrics["n_pairs_H"] == 1 and metrics["n_matched"] == 2
    for key in ("E_H-col", "E_H-depth", "PCDR", "trans_err_H_m"):
        assert metrics[key] is not None and np.isfinite(metrics[key]), key
    assert metrics["PCDR"] == 100.0 and metrics["trans_err_H_m"] < 0.03
    assert metrics["E_H-depth"] < 5.0
    in_job = json.loads((job / "scenes" / "romp_scene" / "metrics.json").read_text())
    assert in_job["PCDR"] == metrics["PCDR"] and in_job["E_H-col"] == metrics["E_H-col"]
    result = run("recon-report", photo / "sweep", "--pictures", "0")
    assert result.returncode == 0, result.stderr
    table = (photo / "sweep" / "report.md").read_text().split("## Table 1")[1]
    row = next(line for line in table.splitlines() if line.startswith("| romp / none"))
    assert "| 100 |" in row  # PCDR, as a row beside the other jobs


def test_bad_input_is_one_line_and_leaves_nothing(photo, tmp_path):
    out = tmp_path / "scene"
    cases = [
        ("--format", "openpose"),  # unknown format
        ("--format", "bev", "--image", tmp_path / "missing.png"),
    ]
    for extra in cases:
        args = [photo / "photo.npz", "--image", photo / "photo.png", "--out", out, *extra]
        result = run("recon-import", *args)
        assert result.returncode != 0
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("recon-import: "), result.stderr
        assert "Traceback" not in result.stderr and not out.exists()
    assert "openpose" in run("recon-import", photo / "photo.npz", "--format", "openpose",
                             "--image", photo / "photo.png", "--out", out).stderr
    nan = tmp_path / "nan.npz"
    np.savez(nan, results={"smpl_thetas": np.zeros((1, 72)), "smpl_betas": np.zeros((1, 10)),
                           "cam_trans": np.array([[0.0, np.nan, 5.0]])})
    result = run("recon-import", nan, "--format", "romp", "--image", photo / "photo.png",
                 "--out", out)
    assert result.returncode != 0 and "cam_trans[0, 1]" in result.stderr
    assert not out.exists() and not list(tmp_path.glob(".scene.*"))
    result = run("recon-import", photo / "photo.npz", "--format", "romp", "--image",
                 photo / "photo.png", "--out", out, "--gt", photo / "gt")
    assert result.returncode != 0 and "--gt" in result.stderr and not out.exists()
    out.mkdir()
    result = run("recon-import", photo / "photo.npz", "--format", "romp", "--image",
                 photo / "photo.png", "--out", out)
    assert result.returncode != 0 and "already exists" in result.stderr


def test_staging_folder_is_removed_when_writing_fails(photo, tmp_path, monkeypatch):
    from recon.errors import ReconError
    from recon.inputs import import_cli
    from recon.inputs.humans_json import HumanInit, WeakPerspective

    person = HumanInit("h0", (0, 0, 10, 10), {}, {}, (0, 0, 0), WeakPerspective(100, 0, 0))
    monkeypatch.setattr("recon.inputs.regressors.read_people", lambda *a, **k: ([person],
                                                                                "anny"))

    def fail(scene, folder):
        (Path(folder) / "scene.json").write_text("{")
        raise ReconError("disk full")

    monkeypatch.setattr("recon.scene_io.write_scene", fail)
    monkeypatch.setattr(import_cli, "people_meshes", lambda *a: [
        (torch.zeros(3, 3).numpy() + [0, 0, 5], np.array([[0, 1, 2]]), {})])
    monkeypatch.setattr(import_cli, "visible_masks", lambda *a: [np.zeros((H, W), bool)])
    with pytest.raises(ReconError, match="disk full"):
        import_cli.import_scene(photo / "photo.npz", "romp", photo / "photo.png",
                                tmp_path / "scene")
    assert list(tmp_path.iterdir()) == []

"""`recon-eval` run as the installed console script on scenes written to disk."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import trimesh

from eval.cli import EXIT_BAD_INPUT
from eval.cli import main as eval_main
from eval.metrics import E_METRICS, METRIC_NAMES
from eval.metrics.raycast import RayMesh, depth_map
from recon.scene import Camera, Instance, Scene
from recon.scene_io import write_scene

RECON_EVAL = Path(sys.executable).with_name("recon-eval")
CAMERA = Camera.default(160, 120)


def colliding_scene() -> Scene:
    """Two humans: boxes overlapping by 5 cm, with their true visible masks."""
    instances = []
    for iid, extents, centre in [("a", [0.4] * 3, [0.0, 0.0, 3.0]),
                                 ("b", [0.6] * 3, [0.45, 0.0, 3.0])]:
        mesh = trimesh.creation.box(extents=extents)
        instances.append(Instance(iid, "human", "person", (mesh.vertices + centre)
                                  .astype(np.float32), mesh.faces.astype(np.int64)))
    depths = np.stack([depth_map(RayMesh.from_arrays(i.vertices, i.faces), CAMERA)
                       for i in instances])
    for k, inst in enumerate(instances):
        inst.mask = np.isfinite(depths[k]) & (np.argmin(depths, axis=0) == k)
    return Scene(CAMERA, instances)


def recon_eval(*args) -> subprocess.CompletedProcess:
    assert RECON_EVAL.is_file(), f"{RECON_EVAL} missing: pip install -e . --no-deps"
    return subprocess.run([str(RECON_EVAL), *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def test_json_has_every_metric_with_null_where_not_available(tmp_path):
    write_scene(colliding_scene(), tmp_path / "scene")
    done = recon_eval(tmp_path / "scene", "--json", "--gt", tmp_path / "scene", "--pairs")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert set(METRIC_NAMES) <= set(doc) and set(E_METRICS) <= set(doc)
    assert doc["E_H-col"] == 100.0 and doc["n_pairs_H"] == 1
    assert abs(doc["H-pen_cm"] - 5.0) < 0.5
    assert doc["E_HO-col"] is None and doc["E_HO-depth"] is None  # no objects
    assert doc["PCDR"] == 100.0 and doc["trans_err_m"] == 0.0
    assert doc["E_H-col_rel"] is None  # no --init
    assert [(p["a"], p["b"], p["collides"]) for p in doc["pairs"]] == [("a", "b", True)]


def test_table_and_tolerance_option(tmp_path):
    write_scene(colliding_scene(), tmp_path / "scene")
    done = recon_eval(tmp_path / "scene", "--col-tol", "0.2")
    assert done.returncode == 0, done.stderr
    rows = dict(line.split() for line in done.stdout.splitlines() if line.strip())
    assert rows["E_H-col"] == "0.000"  # 5 cm deep is below a 20 cm tolerance
    assert rows["E_HO-col"] == "n/a" and rows["n_pairs_H"] == "1"
    assert "PCDR" not in rows  # ground-truth rows only with --gt


def test_malformed_scene_exits_2_with_the_message_and_no_traceback(tmp_path):
    folder = tmp_path / "scene"
    write_scene(colliding_scene(), folder)
    doc = json.loads((folder / "scene.json").read_text())
    doc["instances"][1]["kind"] = "animal"
    (folder / "scene.json").write_text(json.dumps(doc))
    done = recon_eval(folder, "--json")
    assert done.returncode == 2
    assert "instances[1].kind" in done.stderr and "'animal'" in done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    done = recon_eval(tmp_path / "missing")
    assert done.returncode == 2 and "not found" in done.stderr
    assert "Traceback" not in done.stderr


def boxes_scene(centres, camera=CAMERA, image=False) -> Scene:
    """Humans as boxes of 0.4 m at ``centres``, their visible masks, and (``image``) a
    picture of them: one colour each on a grey ground."""
    instances = []
    for k, centre in enumerate(centres):
        mesh = trimesh.creation.box(extents=[0.4] * 3)
        instances.append(Instance(f"h{k}", "human", "person", (mesh.vertices + centre)
                                  .astype(np.float32), mesh.faces.astype(np.int64)))
    depths = np.stack([depth_map(RayMesh.from_arrays(i.vertices, i.faces), camera)
                       for i in instances])
    picture = np.full((camera.height, camera.width, 3), 110, np.uint8)
    for k, inst in enumerate(instances):
        inst.mask = np.isfinite(depths[k]) & (np.argmin(depths, axis=0) == k)
        picture[inst.mask] = ((60 + 90 * k) % 256, 200 - 70 * k, 40 + 50 * k)
    return Scene(camera, instances, image=picture if image else None)


HERE, THERE = [[0.0, 0.0, 3.0], [0.45, 0.0, 3.5]], [[-0.6, 0.3, 3.0], [0.2, -0.3, 4.0]]


def _eval_fails(capsys, scene_dir, gt_dir, pattern: str) -> None:
    assert eval_main([str(scene_dir), "--gt", str(gt_dir), "--json"]) == EXIT_BAD_INPUT
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and lines[0].startswith("recon-eval: "), err
    assert pattern in lines[0], lines[0]


def test_a_ground_truth_of_another_scene_is_refused(tmp_path, capsys):
    write_scene(boxes_scene(HERE, image=True), tmp_path / "scene")
    write_scene(boxes_scene(THERE, image=True), tmp_path / "other")
    _eval_fails(capsys, tmp_path / "scene", tmp_path / "other",
                "its image is not the image of")
    write_scene(boxes_scene(HERE, Camera.default(200, 120)), tmp_path / "wide")
    _eval_fails(capsys, tmp_path / "scene", tmp_path / "wide", "image size 200x120; expected "
                "160x120")
    # without images the instance counts tell: three people are not these two
    write_scene(boxes_scene(HERE), tmp_path / "bare")
    write_scene(boxes_scene([*THERE, [0.0, 0.0, 5.0]]), tmp_path / "three")
    _eval_fails(capsys, tmp_path / "bare", tmp_path / "three",
                "3 human instances; expected 2")


def test_the_ground_truth_of_the_same_photo_is_scored(tmp_path, capsys):
    truth = boxes_scene(HERE, image=True)
    write_scene(truth, tmp_path / "gt")
    ok, jpeg = cv2.imencode(".jpg", truth.image[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, 85])
    reencoded = cv2.imdecode(jpeg, cv2.IMREAD_COLOR)[..., ::-1]
    missed = boxes_scene(HERE[:1], image=True)  # a method that found one of the two people
    missed.image = reencoded
    write_scene(missed, tmp_path / "scene")
    assert eval_main([str(tmp_path / "scene"), "--gt", str(tmp_path / "gt"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_matched"] == 1 and doc["trans_err_m"] == 0.0

"""`recon-eval` run as the installed console script on scenes written to disk."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import trimesh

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

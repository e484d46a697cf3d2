"""`data=photos`: the config, the scene folders it finds, the errors that point at
recon-prepare, and the detections' score threshold (data.min_score or the scene's own)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from recon.config import DEFAULT_MIN_SCORE, compose_config, validate
from recon.errors import ReconError
from recon.harness.scenes import find_scenes
from recon.inputs.camera_json import write_camera
from recon.inputs.humans_json import write_humans
from recon.inputs.prepare_record import scene_min_score
from recon.perception.coco import save_coco_detections
from recon.perception.detection import Detection
from recon.pipeline import load_scene_input
from recon.pipeline_parts import detect
from recon.scene import Camera

H, W = 48, 64


def _cfg(*overrides: str):
    cfg = compose_config(["data=photos", *overrides])
    validate(cfg)
    return cfg


def _scene(folder, *, humans=True, record=None):
    folder.mkdir(parents=True)
    Image.fromarray(np.zeros((H, W, 3), np.uint8)).save(folder / "image.png")
    write_camera(folder / "camera.json", Camera(300.0, 32.0, 24.0, W, H), "exif")
    mask = np.zeros((H, W), bool)
    mask[5:40, 10:30] = True
    dets = [Detection("person", 0.9, (10, 5, 30, 40), mask),
            Detection("bench", 0.4, (10, 5, 30, 40), mask),
            Detection("laptop", 0.6, (10, 5, 30, 40), mask)]
    save_coco_detections(folder / "detections.json", dets, image_id="x")
    entries = json.loads((folder / "detections.json").read_text())
    entries.append({**entries[0], "category_id": 62, "category_name": "chair"})
    (folder / "detections.json").write_text(json.dumps(entries))
    if humans:
        write_humans(folder / "init" / "humans.json", [], W, H)
    if record is not None:
        (folder / "prepare.json").write_text(json.dumps(record))
    return folder


def test_photos_config_reads_coco_detections_with_the_scenes_own_threshold(tmp_path):
    cfg = _cfg(f"data.root={tmp_path}")
    assert cfg.data.detector == "coco" and cfg.data.min_score is None
    with pytest.raises(ReconError, match="data.min_score"):
        _cfg("data.min_score=1.5")


def test_without_a_root_the_error_names_recon_prepare():
    cfg = _cfg()
    with pytest.raises(ReconError, match="data.root.*recon-prepare"):
        find_scenes(cfg)


def test_a_folder_of_raw_photos_is_told_to_run_recon_prepare(tmp_path):
    Image.fromarray(np.zeros((H, W, 3), np.uint8)).save(tmp_path / "holiday.jpg")
    with pytest.raises(ReconError, match=r"recon-prepare IMAGE --out .*data=photos"):
        find_scenes(_cfg(f"data.root={tmp_path}"))


def test_a_scene_without_humans_json_is_found_and_its_error_names_recon_prepare(tmp_path):
    folder = _scene(tmp_path / "a", humans=False)
    assert find_scenes(_cfg(f"data.root={tmp_path}")) == [folder]
    with pytest.raises(ReconError, match=r"init/humans\.json: file not found.*recon-prepare"):
        load_scene_input(folder)


def test_threshold_from_the_config_else_prepare_json_else_the_default(tmp_path):
    own = _scene(tmp_path / "own", record={"format": "recon-prepare/1", "min_score": 0.3})
    plain = _scene(tmp_path / "plain")
    assert scene_min_score(own, _cfg().data.min_score) == 0.3
    assert scene_min_score(plain, _cfg().data.min_score) == DEFAULT_MIN_SCORE
    assert scene_min_score(own, _cfg("data.min_score=0.7").data.min_score) == 0.7


def test_detect_skips_and_counts_low_scores_and_other_classes(tmp_path, caplog):
    own = _scene(tmp_path / "own", record={"format": "recon-prepare/1", "min_score": 0.3})
    inp = load_scene_input(own)
    assert inp.camera.f == 300.0
    with caplog.at_level("WARNING", logger="recon.perception.coco"):
        found = detect(inp, _cfg())
    assert [d.category for d in found] == ["person", "bench", "laptop"]
    assert "skipped 0 scoring below 0.30 and 1 of classes" in caplog.text
    assert "chair x1" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="recon.perception.coco"):
        found = detect(inp, _cfg("data.min_score=0.5"))
    assert [d.category for d in found] == ["person", "laptop"]
    assert "skipped 1 scoring below 0.50" in caplog.text

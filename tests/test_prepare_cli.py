"""`recon-prepare`: a scene folder from a photo and a boxes file, a detector's file or a
regressor's; every bad input one line, a non-zero exit and nothing written."""

from __future__ import annotations

import json
import logging
import math
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from pycocotools import mask as coco_mask

from recon.inputs.camera_json import read_camera
from recon.inputs.humans_json import HumanInit, WeakPerspective, read_humans, write_humans
from recon.inputs.prepare import main
from recon.perception import load_coco_detections
from recon.scene import decode_mask

BIN = Path(sys.executable).parent
H, W = 240, 320
PERSON_BOX, BENCH_BOX, CHAIR_BOX = [70, 60, 171, 201], [148, 48, 272, 202], [280, 10, 318, 60]


def _photo(path: Path, exif: dict | None = None) -> Path:
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[:H, :W]
    image = rng.normal(128, 18, (H, W, 3)) + 20 * np.sin(xx / 9.0)[..., None]
    image[(xx >= 150) & (xx < 270) & (yy >= 50) & (yy < 200)] = (40, 60, 200)
    image[((xx - 120) / 45) ** 2 + ((yy - 130) / 65) ** 2 < 1] = (210, 50, 30)
    image = np.clip(image + rng.normal(0, 10, image.shape), 0, 255).astype(np.uint8)
    tags = Image.Exif()
    for tag, value in (exif or {}).items():
        tags.get_ifd(0x8769)[tag] = value
    Image.fromarray(image).save(path, exif=tags, quality=95)
    return path


def _json(path: Path, data) -> Path:
    path.write_text(json.dumps(data))
    return path


def _boxes(tmp_path: Path) -> Path:
    return _json(tmp_path / "boxes.json", [{"category": "person", "bbox": PERSON_BOX},
                                           {"category": "bench", "bbox": BENCH_BOX},
                                           {"category": "chair", "bbox": CHAIR_BOX}])


def _humans(tmp_path: Path, width=W, height=H, people=1) -> Path:
    h = HumanInit("h0", tuple(map(float, PERSON_BOX)), {}, {"height": 0.5}, (0.0, 0.0, 0.0),
                  WeakPerspective(120.0, 0.1, 0.0), 0.9)
    path = tmp_path / "humans.json"
    write_humans(path, [h] * people, width, height)
    return path


def _coco(tmp_path: Path) -> Path:
    m = np.zeros((H, W), bool)
    m[60:200, 75:165] = True
    rle = coco_mask.encode(np.asfortranarray(m.astype(np.uint8)))
    seg = {"size": [H, W], "counts": rle["counts"].decode()}
    return _json(tmp_path / "det.json", [
        {"image_id": 1, "category_id": 1, "bbox": [75, 60, 90, 140], "score": 0.95,
         "segmentation": seg},
        {"image_id": 1, "category_id": 15, "bbox": [148, 48, 124, 154], "score": 0.8},
        {"image_id": 1, "category_id": 15, "bbox": [0, 0, 20, 20], "score": 0.3},
        {"image_id": 1, "category_id": 62, "bbox": [280, 10, 38, 50], "score": 0.9}])


def test_boxes_only_photo_gives_a_complete_scene_folder(tmp_path):
    photo = _photo(tmp_path / "photo.jpg", {0xA405: 28})
    out = tmp_path / "scenes" / "mine"
    done = subprocess.run([str(BIN / "recon-prepare"), str(photo), "--out", str(out),
                           "--boxes", str(_boxes(tmp_path))], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["camera.json", "detections.json",
                                                     "image.png", "init", "prepare.json"]
    assert sorted(p.name for p in out.parent.iterdir()) == ["mine"]  # no temporary left
    camera, source = read_camera(out / "camera.json")
    assert source == "exif"
    assert camera.f == pytest.approx(28 * math.hypot(W, H) / math.hypot(36, 24))
    entries = json.loads((out / "detections.json").read_text())
    assert [(e["category_id"], e["category_name"]) for e in entries] == \
        [(1, "person"), (15, "bench"), (62, "chair")]
    assert "segmentation" not in entries[2]  # the method ignores chairs: no mask made
    person = decode_mask(entries[0]["segmentation"])
    ellipse = np.zeros((H, W), bool)
    yy, xx = np.mgrid[:H, :W]
    ellipse[((xx - 120) / 45) ** 2 + ((yy - 130) / 65) ** 2 < 1] = True
    assert (person & ellipse).sum() / (person | ellipse).sum() > 0.85
    dets = load_coco_detections(out / "detections.json", (H, W))  # what recon-run reads
    assert [d.category for d in dets] == ["person", "bench"]
    humans, header = read_humans(out / "init" / "humans.json")
    assert header["image"] == {"width": W, "height": H} and len(humans) == 1
    assert humans[0].bbox == tuple(map(float, PERSON_BOX))
    record = json.loads((out / "prepare.json").read_text())
    assert record["humans"]["source"] == "silhouette" and record["humans"]["quality"] == \
        "weakest"
    assert record["detections"]["ignored_outside_categories"] == {"chair": 1}
    assert record["detections"]["masks_from_grabcut"] == 2
    assert "weakest" in done.stderr and "1 of other classes" in done.stderr


def test_detector_file_keeps_every_entry_and_counts_the_ignored(tmp_path, capsys):
    photo, out = _photo(tmp_path / "photo.png"), tmp_path / "s" / "one"
    rc = main([str(photo), "--out", str(out), "--detections", str(_coco(tmp_path)),
               "--coco-ids", "90", "--humans", str(_humans(tmp_path)), "--focal", "400",
               "--min-score", "0.5"])
    assert rc == 0, capsys.readouterr().err
    entries = json.loads((out / "detections.json").read_text())
    assert [e["category_name"] for e in entries] == ["person", "bench", "bench", "chair"]
    assert "segmentation" in entries[1] and "grabcut" in entries[1]["source"]
    assert "segmentation" not in entries[2] and "segmentation" not in entries[3]
    summary = json.loads((out / "prepare.json").read_text())["detections"]
    assert (summary["used"], summary["ignored_below_min_score"]) == (2, 1)
    assert summary["ignored_outside_categories"] == {"chair": 1}
    assert read_camera(out / "camera.json") [1] == "option"
    assert read_humans(out / "init" / "humans.json")[0][0].camera.sigma == 120.0
    rc = main([str(photo), "--out", str(out), "--boxes", str(_boxes(tmp_path)), "--humans",
               str(_humans(tmp_path))])  # preparing again replaces the folder
    assert rc == 0 and len(json.loads((out / "detections.json").read_text())) == 3


# COCO's own polygons of COCO-2017 image 000000000531 as YOLO-seg text with COCO's 1-90
# category ids (tests/data/README.md): 8 people, 3 bicycles, 3 tennis rackets, a ball.
COCO_531 = Path(__file__).parent / "data" / "coco_000000000531.txt"


def _prepare_531(tmp_path, capsys, *extra: str) -> dict:
    out = tmp_path / "s" / "531"
    rc = main([str(_photo(tmp_path / "photo.png")), "--out", str(out), "--detections",
               str(COCO_531), "--detections-format", "yolo-txt", "--humans",
               str(_humans(tmp_path)), *extra])
    assert rc == 0, capsys.readouterr().err
    entries = json.loads((out / "detections.json").read_text())
    summary = json.loads((out / "prepare.json").read_text())["detections"]
    return {"names": Counter(e["category_name"] for e in entries), **summary}


def test_coco_ids_in_yolo_text_read_by_labels_or_coco_ids_90(tmp_path, capsys, caplog):
    labels = _json(tmp_path / "L.json", {"1": "person", "2": "bicycle", "3": "car",
                                         "37": "sports ball", "43": "tennis racket",
                                         "44": "bottle", "90": "toothbrush"})
    for extra in (["--labels", str(labels)], ["--coco-ids", "90"]):
        caplog.clear()
        got = _prepare_531(tmp_path, capsys, *extra)
        assert got["names"] == {"person": 8, "bicycle": 3, "tennis racket": 3,
                                "sports ball": 1}, extra
        assert got["used"] == 14 and got["ignored_outside_categories"] == {"sports ball": 1}
        assert not [r for r in caplog.records if "people and" in r.getMessage()]


def test_coco_ids_read_as_the_default_0_79_warn(tmp_path, capsys, caplog):
    with caplog.at_level(logging.WARNING):
        got = _prepare_531(tmp_path, capsys)
    assert got["names"] == {"bicycle": 8, "car": 3, "knife": 3, "surfboard": 1}
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert any("0 people" in m and "bicycle x8" in m and "--coco-ids 90" in m
               for m in warned), warned


def _fails(tmp_path, capsys, args: list[str], pattern: str) -> None:
    out = tmp_path / "scenes" / "bad"
    rc = main([str(_photo(tmp_path / "photo.jpg")), "--out", str(out), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and err[0].startswith("recon-prepare: error: "), err
    assert pattern in err[0], err[0]
    assert not out.exists() and not [p for p in out.parent.glob(".*")]


def test_unknown_format_names(tmp_path, capsys):
    det = _coco(tmp_path)
    _fails(tmp_path, capsys, ["--detections", str(det), "--detections-format", "detectron"],
           "'detectron'; expected one of coco, yolo-txt")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--humans", str(det),
                              "--humans-format", "smplify"], "'smplify'; expected one of romp")


def test_image_size_mismatches(tmp_path, capsys):
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--humans",
                              str(_humans(tmp_path, W // 2, H // 2))], "width 320 and height 240")
    m = np.zeros((W, H), np.uint8)  # transposed: a mask of the photo before an EXIF turn
    rle = coco_mask.encode(np.asfortranarray(m))
    _fails(tmp_path, capsys, ["--detections", str(_json(tmp_path / "d.json", [
        {"image_id": 1, "category_id": 1, "bbox": [0, 0, 5, 5], "score": 0.9,
         "segmentation": {"size": [W, H], "counts": rle["counts"].decode()}}])),
        "--coco-ids", "90"], "before its EXIF rotation")


def test_empty_nan_and_unusable_inputs(tmp_path, capsys):
    _fails(tmp_path, capsys, ["--detections", str(_json(tmp_path / "e.json", [])),
                              "--detections-format", "coco"], "no detections")
    _fails(tmp_path, capsys, ["--boxes", str(_json(tmp_path / "n.json", [
        {"category": "person", "bbox": [1, 2, float("nan"), 9]}]))], "finite")
    _fails(tmp_path, capsys, ["--detections", str(_coco(tmp_path)), "--coco-ids", "90",
                              "--min-score", "0.99"], "nothing to reconstruct")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--humans",
                              str(_humans(tmp_path, people=0))], "no people")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--min-score", "2"],
           "min-score")
    _fails(tmp_path, capsys, [], "give --detections FILE")
    _fails(tmp_path, capsys, ["--detections", str(_coco(tmp_path))], "--coco-ids 90")
    _fails(tmp_path, capsys, ["--detections", str(COCO_531), "--coco-ids", "90", "--labels",
                              str(_json(tmp_path / "L.json", ["person"]))],
           "--coco-ids 90 and --labels")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--focal", "nan"], "focal")
    outside = [{"name": "person", "class": 0, "confidence": 0.9,
                "box": {"x1": 400, "y1": 10, "x2": 450, "y2": 90}}]  # right of the photo
    _fails(tmp_path, capsys, ["--detections", str(_json(tmp_path / "y.json", outside))],
           "a box overlapping the 320x240 photo")


def test_regressor_formats_fail_cleanly_on_a_file_that_is_not_theirs(tmp_path, capsys):
    bogus = tmp_path / "romp.npz"
    bogus.write_bytes(b"not an npz")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--humans", str(bogus),
                              "--humans-format", "romp"], "romp")
    _fails(tmp_path, capsys, ["--boxes", str(_boxes(tmp_path)), "--humans", str(bogus)],
           "--humans-format")


def test_an_existing_folder_of_something_else_is_left_alone(tmp_path, capsys):
    out = tmp_path / "scenes" / "bad"
    out.mkdir(parents=True)
    (out / "mine.txt").write_text("keep me")
    rc = main([str(_photo(tmp_path / "photo.jpg")), "--out", str(out), "--boxes",
               str(_boxes(tmp_path))])
    assert rc == 1 and "not written by recon-prepare" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["mine.txt"]


def test_the_console_script_exits_non_zero_with_one_line(tmp_path):
    out = tmp_path / "scene"
    done = subprocess.run([str(BIN / "recon-prepare"), str(tmp_path / "missing.jpg"), "--out",
                           str(out), "--boxes", str(_boxes(tmp_path))], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("recon-prepare: error: ")
    assert "missing.jpg: file not found" in done.stderr and not out.exists()

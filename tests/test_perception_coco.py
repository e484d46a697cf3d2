"""COCO results ingest: masks round-trip; bad files give clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pycocotools import mask as coco_mask

from recon.errors import ReconError
from recon.perception import (
    CocoResultsDetector,
    Detection,
    Detector,
    load_coco_detections,
    save_coco_detections,
)

H, W = 48, 64


def _masks():
    rng = np.random.default_rng(1)
    a = np.zeros((H, W), bool)
    a[5:30, 10:40] = True
    b = rng.random((H, W)) > 0.7  # an irregular mask
    c = np.zeros((H, W), bool)
    c[40:, 50:] = True
    return a, b, c


def _entry(mask, category_id, score, image_id=7, compressed=True):
    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    if compressed:
        seg = {"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode()}
    else:  # uncompressed RLE, as some exporters write
        flat = mask.T.ravel()
        runs, value, count = [], False, 0
        for px in flat:
            if px == value:
                count += 1
            else:
                runs.append(count)
                value, count = px, 1
        runs.append(count)
        seg = {"size": [H, W], "counts": runs}
    x, y, w, h = coco_mask.toBbox(rle).tolist()
    return {"image_id": image_id, "category_id": category_id, "bbox": [x, y, w, h],
            "score": score, "segmentation": seg}


def _write(tmp_path, entries, name="dets.json"):
    path = tmp_path / name
    path.write_text(json.dumps(entries))
    return path


def test_round_trip_of_masks_categories_and_boxes(tmp_path):
    a, b, c = _masks()
    path = _write(tmp_path, [_entry(a, 1, 0.99), _entry(b, 42, 0.95, compressed=False),
                             _entry(c, 2, 0.30)])
    dets = load_coco_detections(path, (H, W), score_threshold=0.5)
    assert [d.category for d in dets] == ["person", "surfboard"]  # 0.30 is under the threshold
    np.testing.assert_array_equal(dets[0].mask, a)
    np.testing.assert_array_equal(dets[1].mask, b)
    assert dets[0].bbox == (10.0, 5.0, 40.0, 30.0) and dets[0].score == 0.99
    assert len(load_coco_detections(path, (H, W), score_threshold=0.1)) == 3
    assert len(load_coco_detections(path, (H, W), score_threshold=0.99)) == 1  # score >= it
    assert load_coco_detections(path, (H, W), score_threshold=0.995) == []


def test_save_then_load_is_identical(tmp_path):
    a, b, _ = _masks()
    dets = [Detection("bicycle", 0.9, (10.0, 5.0, 40.0, 30.0), a),
            Detection("person", 0.8, (0.0, 0.0, 64.0, 48.0), b)]
    path = tmp_path / "out.json"
    save_coco_detections(path, dets, image_id="img-1")
    back = load_coco_detections(path, (H, W), image_id="img-1", score_threshold=0.0)
    assert [(d.category, d.score, d.bbox) for d in back] == \
        [(d.category, d.score, d.bbox) for d in dets]
    for x, y in zip(back, dets, strict=True):
        np.testing.assert_array_equal(x.mask, y.mask)
    assert json.loads(path.read_text())[0]["category_id"] == 2  # COCO id of bicycle


def test_selects_the_image_when_the_file_holds_several(tmp_path):
    a, b, _ = _masks()
    path = _write(tmp_path, [_entry(a, 1, 0.9, image_id=1), _entry(b, 1, 0.9, image_id=2)])
    dets = load_coco_detections(path, (H, W), image_id=2)
    assert len(dets) == 1 and np.array_equal(dets[0].mask, b)
    with pytest.raises(ReconError, match="image_id"):
        load_coco_detections(path, (H, W))
    assert load_coco_detections(path, (H, W), image_id=3) == []


def test_unknown_category_is_skipped_with_a_warning(tmp_path, caplog):
    a, b, _ = _masks()
    path = _write(tmp_path, [_entry(a, 62, 0.99), _entry(b, 73, 0.99)])  # chair, laptop
    with caplog.at_level("WARNING", logger="recon.perception.coco"):
        dets = load_coco_detections(path, (H, W))
    assert [d.category for d in dets] == ["laptop"]
    assert "category_id 62" in caplog.text and "skipped" in caplog.text


def test_empty_file_gives_an_empty_list(tmp_path):
    assert load_coco_detections(_write(tmp_path, []), (H, W)) == []


def test_errors_name_the_file_and_field(tmp_path):
    a, _, _ = _masks()
    with pytest.raises(ReconError, match="cannot read"):
        load_coco_detections(tmp_path / "missing.json", (H, W))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ReconError, match=r"bad\.json: not valid JSON"):
        load_coco_detections(bad, (H, W))
    with pytest.raises(ReconError, match="top level"):
        load_coco_detections(_write(tmp_path, {"a": 1}), (H, W))
    path = _write(tmp_path, [_entry(a, 1, 0.9)], "other_size.json")
    expected = r"other_size\.json.*\[0\]\.segmentation\.size.*\[96, 64\]"
    with pytest.raises(ReconError, match=expected):
        load_coco_detections(path, (96, 64))
    entry = _entry(a, 1, 0.9)
    del entry["segmentation"]
    with pytest.raises(ReconError, match=r"\[0\]\.segmentation"):
        load_coco_detections(_write(tmp_path, [entry]), (H, W))
    entry = _entry(a, 1, 0.9)
    entry["bbox"] = [1, 2, -3, 4]
    with pytest.raises(ReconError, match=r"\[0\]\.bbox"):
        load_coco_detections(_write(tmp_path, [entry]), (H, W))


def test_results_detector_checks_the_image(tmp_path):
    a, _, _ = _masks()
    detector = CocoResultsDetector(_write(tmp_path, [_entry(a, 1, 0.9)]))
    assert isinstance(detector, Detector)
    found = detector.detect(np.zeros((H, W, 3), np.uint8))
    assert len(found) == 1 and np.array_equal(found[0].mask, a)
    with pytest.raises(ReconError, match="segmentation.size"):
        detector.detect(np.zeros((H + 1, W, 3), np.uint8))

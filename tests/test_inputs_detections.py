"""Every detection format of the ingest, written here from the formats' documented facts
(Detectron2 / YOLO-val COCO results, Ultralytics save_txt and summary(), SAM's generator
records and amg.py folder, mask folders): classes, boxes, masks and the errors."""

from __future__ import annotations

import csv
import json
import logging
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from pycocotools import mask as coco_mask

from recon.errors import ReconError
from recon.inputs.boxes import BoxEntry, read_boxes
from recon.inputs.detections import infer_format, read_detections
from recon.inputs.detections_sam import label_masks

H, W = 60, 80
SHAPE = (H, W)


def _rect(x0, y0, x1, y1) -> np.ndarray:
    m = np.zeros(SHAPE, bool)
    m[y0:y1, x0:x1] = True
    return m


PERSON, BENCH, CHAIR = _rect(10, 5, 30, 55), _rect(35, 30, 75, 50), _rect(50, 2, 70, 20)


def _rle(mask, compressed=True):
    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    if compressed:
        return {"size": [H, W], "counts": rle["counts"].decode()}
    flat, runs, value, count = mask.T.ravel(), [], False, 0  # column-major, zeros first
    for px in flat:
        if px == value:
            count += 1
        else:
            runs.append(count)
            value, count = px, 1
    runs.append(count)
    return {"size": [H, W], "counts": runs}


def _xywh(mask):
    ys, xs = np.nonzero(mask)
    return [float(xs.min()), float(ys.min()), float(xs.max() + 1 - xs.min()),
            float(ys.max() + 1 - ys.min())]


def _coco(ids, scores=(0.9, 0.8, 0.7), image_id=7):
    return [{"image_id": image_id, "category_id": i, "bbox": _xywh(m), "score": s,
             "segmentation": _rle(m)} for i, m, s in zip(ids, (PERSON, BENCH, CHAIR), scores,
                                                          strict=True)]


def _write(path, data):
    path.write_text(json.dumps(data))
    return path


def test_coco_91_ids(tmp_path):
    path = _write(tmp_path / "d.json", _coco([1, 15, 62]))  # person, bench, chair
    found, info = read_detections(path, "coco", SHAPE, coco_ids="90")
    assert [d.name for d in found] == ["person", "bench", "chair"]
    assert [d.category for d in found] == ["person", "bench", None]
    assert [d.coco_id for d in found] == [1, 15, 62] and info["coco_ids"] == "90"
    np.testing.assert_array_equal(found[1].mask, BENCH)
    assert found[1].bbox == (35.0, 30.0, 75.0, 50.0)


def test_coco_contiguous_ids_mean_other_classes(tmp_path):
    path = _write(tmp_path / "d.json", _coco([0, 13, 56]))  # person, bench, chair (0-79)
    found, _ = read_detections(path, "coco", SHAPE, coco_ids="80")
    assert [d.name for d in found] == ["person", "bench", "chair"]
    assert [d.coco_id for d in found] == [1, 15, 62]
    # the same ids read as 91-ids are other classes (13 is a stop sign) or refused (0)
    with pytest.raises(ReconError, match=r"category_id.*0.*1-90"):
        read_detections(path, "coco", SHAPE, coco_ids="90")


def test_coco_ids_are_never_guessed(tmp_path):
    path = _write(tmp_path / "d.json", _coco([1, 15, 62]))
    with pytest.raises(ReconError, match=r"d\.json: category ids \[1, 15, 62\].*--coco-ids"):
        read_detections(path, "coco", SHAPE)
    zero = _write(tmp_path / "z.json", _coco([0, 13, 56]))
    with pytest.raises(ReconError, match="id 0 exists only in the 80 scheme"):
        read_detections(zero, "coco", SHAPE)
    high = _write(tmp_path / "h.json", _coco([1, 85, 12]))
    with pytest.raises(ReconError, match="only in the 90 scheme"):
        read_detections(high, "coco", SHAPE)
    with pytest.raises(ReconError, match="--coco-ids"):
        read_detections(path, "coco", SHAPE, coco_ids="91")


def test_coco_names_in_the_file_decide(tmp_path):
    entries = _coco([0, 13, 56])
    for e, name in zip(entries, ("person", "bench", "chair"), strict=True):
        e["category_name"] = name
    found, info = read_detections(_write(tmp_path / "d.json", entries), "coco", SHAPE)
    assert [d.name for d in found] == ["person", "bench", "chair"]
    assert info["coco_ids"].startswith("names")
    table = {"annotations": _coco([3, 5, 9]),
             "categories": [{"id": 3, "name": "person"}, {"id": 5, "name": "Tennis_Racket"},
                            {"id": 9, "name": "cup"}]}
    found, _ = read_detections(_write(tmp_path / "t.json", table), None, SHAPE)
    assert [d.category for d in found] == ["person", "tennis_racket", None]


def test_coco_uncompressed_rle_polygons_and_box_only(tmp_path):
    entries = _coco([1, 15, 62])
    entries[0]["segmentation"] = _rle(PERSON, compressed=False)
    entries[1]["segmentation"] = [[35, 30, 75, 30, 75, 50, 35, 50]]  # a polygon
    del entries[2]["segmentation"]
    found, _ = read_detections(_write(tmp_path / "d.json", entries), "coco", SHAPE,
                               coco_ids="90")
    np.testing.assert_array_equal(found[0].mask, PERSON)
    iou = (found[1].mask & BENCH).sum() / (found[1].mask | BENCH).sum()
    assert iou > 0.9 and found[2].mask is None


def test_coco_selects_the_photo_of_a_many_image_file(tmp_path):
    entries = _coco([1, 15, 62], image_id=38829) + _coco([1, 1, 1], image_id=5)
    path = _write(tmp_path / "d.json", entries)
    found, info = read_detections(path, "coco", SHAPE, coco_ids="90",
                                  image_name="000000038829.jpg")
    assert len(found) == 3 and info["image_id"] == "38829"
    with pytest.raises(ReconError, match="image_id.*file stem"):
        read_detections(path, "coco", SHAPE, coco_ids="90", image_name="other.jpg")


def test_coco_bad_entries_are_named(tmp_path):
    def fails(entries, pattern, shape=SHAPE):
        with pytest.raises(ReconError, match=pattern):
            read_detections(_write(tmp_path / "bad.json", entries), "coco", shape,
                            coco_ids="90")

    fails(_coco([1, 15, 62]), r"\[0\]\.segmentation\.size.*\[80, 60\].*EXIF", (W, H))
    fails(_coco([1, 15, 62]), r"segmentation\.size.*resized", (2 * H, 2 * W))
    e = _coco([1, 15, 62])
    e[1]["score"] = float("nan")
    fails(e, r"\[1\]\.score")
    e = _coco([1, 15, 62])
    e[0]["bbox"] = [1, 2, float("nan"), 4]
    fails(e, r"\[0\]\.bbox")
    e = _coco([1, 15, 62])
    e[2]["segmentation"]["counts"] = 12
    fails(e, r"\[2\]\.segmentation\.counts")
    with pytest.raises(ReconError, match="no detections"):
        read_detections(_write(tmp_path / "empty.json", []), "coco", SHAPE, coco_ids="90")
    with pytest.raises(ReconError, match="detections-format.*yolo-txt"):
        read_detections(_write(tmp_path / "d.json", []), "detectron", SHAPE)


def _polygon_line(mask, cls, conf=None):
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    pts = contours[0][:, 0].astype(float)
    coords = " ".join(f"{x / W:.5f} {y / H:.5f}" for x, y in pts)
    return f"{cls} {coords}" + (f" {conf}" if conf is not None else "")


def test_yolo_txt_boxes_and_polygons(tmp_path):
    lines = ["0 0.25 0.5 0.25 0.8333 0.91",  # detect with conf: person box
             "13 0.6875 0.6667 0.5 0.3333",  # detect without conf: bench box
             _polygon_line(CHAIR, 56, 0.4),  # segment with conf
             _polygon_line(BENCH, 13)]       # segment without conf
    path = tmp_path / "p.txt"
    path.write_text("\n".join(lines) + "\n")
    assert infer_format(path) == "yolo-txt"
    found, _ = read_detections(path, None, SHAPE)
    assert [(d.name, d.score) for d in found] == [("person", 0.91), ("bench", 1.0),
                                                   ("chair", 0.4), ("bench", 1.0)]
    assert found[0].bbox == pytest.approx((10.0, 5.0, 30.0, 55.0), abs=0.05)
    assert found[0].mask is None and found[1].mask is None
    for det, truth in ((found[2], CHAIR), (found[3], BENCH)):
        assert (det.mask & truth).sum() / (det.mask | truth).sum() > 0.85


def test_yolo_txt_custom_class_names_and_errors(tmp_path):
    path = tmp_path / "p.txt"
    path.write_text("1 0.25 0.5 0.25 0.8333 0.9\n")
    names = tmp_path / "names.txt"
    names.write_text("bench\nperson\n")
    found, _ = read_detections(path, "yolo-txt", SHAPE, labels=names)
    assert found[0].name == "person"
    path.write_text("0 0.25 nan 0.25 0.8333\n")
    with pytest.raises(ReconError, match=r"p\.txt: field 'line 1'.*finite"):
        read_detections(path, "yolo-txt", SHAPE)
    path.write_text("0 25 30 20 50\n")
    with pytest.raises(ReconError, match="normalised"):
        read_detections(path, "yolo-txt", SHAPE)
    path.write_text("99 0.2 0.2 0.1 0.1\n")
    with pytest.raises(ReconError, match="cls"):
        read_detections(path, "yolo-txt", SHAPE)


# COCO's own polygons of COCO-2017 image 000000000531 (640x480) as YOLO-seg text, class ids
# COCO's 1-90 category ids (tests/data/README.md): 8 person (1), 3 bicycle (2), 1 sports ball
# (37) on line 12, 3 tennis racket (43).
COCO_531 = Path(__file__).parent / "data" / "coco_000000000531.txt"
SHAPE_531 = (480, 640)
TRUTH_531 = {"person": 8, "bicycle": 3, "sports ball": 1, "tennis racket": 3}


def _counts(found) -> dict[str, int]:
    return dict(Counter(d.name for d in found))


def test_yolo_txt_of_coco_ids_read_by_a_labels_object_with_gaps(tmp_path):
    """{"1": "person", "2": "bicycle", ...}: the keys are the indices, not an order."""
    labels = _write(tmp_path / "L.json", {"1": "person", "2": "bicycle", "3": "car",
                                          "4": "motorcycle", "37": "sports ball",
                                          "43": "tennis racket", "90": "toothbrush"})
    found, info = read_detections(COCO_531, "yolo-txt", SHAPE_531, labels=labels)
    assert _counts(found) == TRUTH_531 and info["class_names"] == "labels file"
    assert Counter(d.category for d in found) == {"person": 8, "bicycle": 3,
                                                  "tennis_racket": 3, None: 1}
    assert found[11].name == "sports ball" and found[11].source == "yolo-txt line 12"


def test_yolo_txt_coco_ids_90_reads_coco_category_ids(tmp_path):
    found, info = read_detections(COCO_531, "yolo-txt", SHAPE_531, coco_ids="90")
    assert _counts(found) == TRUTH_531 and info["class_names"].startswith("COCO 1-90")
    assert [d.coco_id for d in found] == [1] * 8 + [2] * 3 + [37] + [43] * 3
    path = tmp_path / "gap.txt"
    path.write_text("12 0.2 0.2 0.1 0.1\n")  # 12 is one of COCO's gaps
    with pytest.raises(ReconError, match=r"gap\.txt: field 'line 1\.cls' is 12.*gaps"):
        read_detections(path, "yolo-txt", SHAPE, coco_ids="90")
    labels = _write(tmp_path / "L.json", ["person"])
    with pytest.raises(ReconError, match="--coco-ids 90 and --labels.*give one"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, coco_ids="90", labels=labels)
    with pytest.raises(ReconError, match="--coco-ids.*'91'; expected 90 or 80"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, coco_ids="91")


def test_yolo_txt_coco_ids_read_as_0_79_warn_with_the_counts(caplog):
    with caplog.at_level(logging.WARNING, logger="recon.inputs.detections"):
        found, _ = read_detections(COCO_531, "yolo-txt", SHAPE_531)  # default: 80
    assert _counts(found) == {"bicycle": 8, "car": 3, "surfboard": 1, "knife": 3}
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1, warnings
    assert "0 people and 9 detections of the person + 8 object classes among 15" in warnings[0]
    assert "bicycle x8, car x3, knife x3, surfboard x1" in warnings[0]
    assert "--coco-ids 90" in warnings[0] and "coco_000000000531.txt" in warnings[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="recon.inputs.detections"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, coco_ids="90")
    assert not caplog.records  # people found: no warning


def test_yolo_txt_labels_list_with_nulls_drops_and_counts(tmp_path):
    names = [None] * 44
    names[1], names[2], names[43] = "person", "bicycle", "tennis_racket"
    found, info = read_detections(COCO_531, "yolo-txt", SHAPE_531,
                                  labels=_write(tmp_path / "L.json", names))
    assert _counts(found) == {"person": 8, "bicycle": 3, "tennis racket": 3}
    assert info["dropped_unlabelled"] == 1  # the ball, class 37: null


def test_yolo_txt_index_the_labels_file_does_not_name_is_an_error(tmp_path):
    labels = _write(tmp_path / "L.json", {"1": "person", "2": "bicycle", "43": "racket"})
    with pytest.raises(ReconError, match=r"coco_000000000531\.txt: field 'line 12\.cls' is "
                       r"37; expected a class index that .*L\.json names \(1-2, 43\)"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, labels=labels)
    names = tmp_path / "names.txt"
    names.write_text("person\n\nbicycle\n")
    with pytest.raises(ReconError, match=r"names\.txt: field 'line 2'.*blank line"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, labels=names)
    bad = _write(tmp_path / "B.json", {"one": "person"})
    with pytest.raises(ReconError, match=r"B\.json: field '\(keys\)' is 'one'; expected cl"):
        read_detections(COCO_531, "yolo-txt", SHAPE_531, labels=bad)
    path = tmp_path / "p.txt"
    path.write_text("85 0.2 0.2 0.1 0.1\n")
    with pytest.raises(ReconError, match=r"line 1\.cls' is 85.*0-79.*--coco-ids 90"):
        read_detections(path, "yolo-txt", SHAPE)


def _summary(normalise: bool):
    sx, sy = (1 / W, 1 / H) if normalise else (1.0, 1.0)
    contours, _ = cv2.findContours(BENCH.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    pts = contours[0][:, 0].astype(float)
    return [{"name": "person", "class": 0, "confidence": 0.93,
             "box": {"x1": 10 * sx, "y1": 5 * sy, "x2": 30 * sx, "y2": 55 * sy}},
            {"name": "bench", "class": 13, "confidence": 0.6,
             "box": {"x1": 35 * sx, "y1": 30 * sy, "x2": 75 * sx, "y2": 50 * sy},
             "segments": {"x": list(pts[:, 0] * sx), "y": list(pts[:, 1] * sy)}}]


@pytest.mark.parametrize("normalise", [False, True])
def test_yolo_json_summary_rows(tmp_path, normalise):
    path = _write(tmp_path / "r.json", _summary(normalise))
    assert infer_format(path) == "yolo-json"
    found, info = read_detections(path, None, SHAPE)
    assert info["normalised"] is normalise
    assert [(d.name, d.score) for d in found] == [("person", 0.93), ("bench", 0.6)]
    assert found[0].bbox == pytest.approx((10, 5, 30, 55)) and found[0].mask is None
    assert (found[1].mask & BENCH).sum() / (found[1].mask | BENCH).sum() > 0.9


def test_coco_ids_are_refused_where_a_file_has_no_class_numbers(tmp_path):
    """yolo-json names its classes and SAM's masks have none: --coco-ids would be ignored."""
    summary = _write(tmp_path / "r.json", _summary(False))
    with pytest.raises(ReconError, match="yolo-json, which names its classes.*drop --coco-ids"):
        read_detections(summary, None, SHAPE, coco_ids="90")
    sam = _write(tmp_path / "sam.json", _sam_records())
    with pytest.raises(ReconError, match="sam-json, which has no classes"):
        read_detections(sam, None, SHAPE, coco_ids="80")


def _sam_records(uncompressed=False):
    return [{"segmentation": _rle(m, compressed=not uncompressed), "area": int(m.sum()),
             "bbox": _xywh(m), "predicted_iou": s, "point_coords": [[20.0, 30.0]],
             "stability_score": 0.95, "crop_box": [0, 0, W, H]}
            for m, s in ((PERSON, 0.99), (BENCH, 0.97), (CHAIR, 0.96))]


@pytest.mark.parametrize("uncompressed", [False, True])
def test_sam_json_labelled_by_a_labels_file(tmp_path, uncompressed):
    path = _write(tmp_path / "sam.json", _sam_records(uncompressed))
    assert infer_format(path) == "sam-json"
    found, _ = read_detections(path, None, SHAPE)
    assert all(d.name == "" for d in found)
    np.testing.assert_array_equal(found[2].mask, CHAIR)
    labels = _write(tmp_path / "labels.json", ["person", None, "tennis_racket"])
    kept, rest, info = label_masks(found, labels, None)
    assert [d.category for d in kept] == ["person", "tennis_racket"] and rest == []
    assert info["dropped_unlabelled"] == 1 and kept[0].score == 0.99
    by_id = _write(tmp_path / "by_id.json", {"1": "bench"})
    kept, _, _ = label_masks(found, by_id, None)
    assert [d.name for d in kept] == ["bench"] and np.array_equal(kept[0].mask, BENCH)
    with pytest.raises(ReconError, match="one label per mask: 3"):
        label_masks(found, _write(tmp_path / "short.json", ["person"]), None)
    with pytest.raises(ReconError, match="carry no class.*--labels"):
        label_masks(found, None, None)


def test_sam_masks_labelled_by_box_iou(tmp_path):
    found, _ = read_detections(_write(tmp_path / "sam.json", _sam_records()), None, SHAPE)
    boxes = [BoxEntry("bench", (34.0, 29.0, 76.0, 51.0), 0.8),  # the bench, slightly loose
             BoxEntry("person", (9.0, 4.0, 31.0, 56.0)),
             BoxEntry("bicycle", (0.0, 0.0, 8.0, 8.0))]  # no mask there
    kept, rest, info = label_masks(found, None, boxes)
    assert [(d.name, d.score) for d in kept] == [("bench", 0.8), ("person", 1.0)]
    assert np.array_equal(kept[0].mask, BENCH) and np.array_equal(kept[1].mask, PERSON)
    assert [b.name for b in rest] == ["bicycle"] and info["dropped_unlabelled"] == 1


def test_sam_dir_from_amg_script(tmp_path):
    folder = tmp_path / "amg"
    folder.mkdir()
    header = ["id", "area", "bbox_x0", "bbox_y0", "bbox_w", "bbox_h", "point_input_x",
              "point_input_y", "predicted_iou", "stability_score", "crop_box_x0",
              "crop_box_y0", "crop_box_w", "crop_box_h"]
    with (folder / "metadata.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for k, (m, s) in enumerate(((PERSON, 0.98), (BENCH, 0.91))):
            cv2.imwrite(str(folder / f"{k}.png"), m.astype(np.uint8) * 255)
            writer.writerow([k, int(m.sum()), *_xywh(m), 1, 1, s, 0.9, 0, 0, W, H])
    assert infer_format(folder) == "sam-dir"
    found, _ = read_detections(folder, None, SHAPE)
    assert [d.score for d in found] == [0.98, 0.91]
    np.testing.assert_array_equal(found[1].mask, BENCH)
    cv2.imwrite(str(folder / "1.png"), np.zeros((H, W + 1), np.uint8))
    with pytest.raises(ReconError, match=r"1\.png: field 'size'"):
        read_detections(folder, None, SHAPE)


def test_mask_folder_with_class_names_in_file_names(tmp_path):
    folder = tmp_path / "masks"
    folder.mkdir()
    cv2.imwrite(str(folder / "person_2.png"), PERSON.astype(np.uint8))  # 0/1 values
    cv2.imwrite(str(folder / "tennis_racket.png"), CHAIR.astype(np.uint8) * 255)
    cv2.imwrite(str(folder / "10.png"), BENCH.astype(np.uint8) * 255)
    assert infer_format(folder) == "masks"
    found, _ = read_detections(folder, None, SHAPE)
    assert [d.name for d in found] == ["", "person", "tennis racket"]  # natural name order
    np.testing.assert_array_equal(found[1].mask, PERSON)
    with pytest.raises(ReconError, match=r"\['10'\] carry no class"):
        label_masks(found, None, None)
    kept, _, _ = label_masks(found, _write(tmp_path / "l.json", {"10": "bench"}), None)
    assert [d.name for d in kept] == ["bench"]


def test_boxes_file(tmp_path):
    path = _write(tmp_path / "b.json", [{"category": "person", "bbox": [-5, 2, 30, 70]},
                                        {"category": "Tennis Racket", "bbox": [1, 1, 9, 9],
                                         "score": 0.7}])
    boxes = read_boxes(path, SHAPE)
    assert boxes[0].bbox == (0.0, 2.0, 30.0, 60.0)  # clipped to the photo
    assert (boxes[1].name, boxes[1].score) == ("tennis racket", 0.7)
    for bad, pattern in (([], "non-empty"), ([{"bbox": [0, 0, 5, 5]}], r"\[0\]\.category"),
                         ([{"category": "person", "bbox": [5, 5, 2, 9]}], "x0 < x1"),
                         ([{"category": "person", "bbox": [0, 0, float("nan"), 9]}], "finite"),
                         ([{"category": "person", "bbox": [90, 0, 95, 9]}], "inside")):
        with pytest.raises(ReconError, match=pattern):
            read_boxes(_write(tmp_path / "bad.json", bad), SHAPE)


def test_uncompressed_rle_must_cover_the_image(tmp_path):
    records = _sam_records(uncompressed=True)
    records[1]["segmentation"]["counts"][-1] += 5
    with pytest.raises(ReconError, match=r"\[1\]\.segmentation\.counts.*4800"):
        read_detections(_write(tmp_path / "sam.json", records), "sam-json", SHAPE)

"""The built-in photo suite coco-persons: every shipped photo has its polygons, a photo is
prepared through recon-prepare into a scene folder with COCO's classes read right, once, and
again when the marker says other sources made it; data=coco composes to it."""

from __future__ import annotations

import json
import shutil

import pytest

from recon.config import compose_config, validate
from recon.inputs import photo_suite
from recon.inputs.photo_suite import ensure_photo_suite, photo_ids

ONE = "000000000086"  # one person on a motorcycle (COCO's README row)


def test_the_24_photos_are_shipped_with_their_polygons():
    ids = photo_ids()
    assert len(ids) == 24 and "000000000531" in ids and "000000009400" in ids


@pytest.fixture(scope="module")
def one_photo(tmp_path_factory):
    photos = tmp_path_factory.mktemp("photos")
    for ext in ("jpg", "txt"):
        shutil.copy(photo_suite.PHOTOS / f"{ONE}.{ext}", photos / f"{ONE}.{ext}")
    cache = tmp_path_factory.mktemp("cache")
    return photos, cache, ensure_photo_suite(cache, photos)


def test_a_photo_becomes_a_scene_with_cocos_classes(one_photo):
    _, cache, root = one_photo
    assert root == cache / "suites" / "coco-persons"
    scene = root / ONE
    names = sorted(d["category_name"] for d in json.loads((scene / "detections.json")
                                                           .read_text()))
    assert names == ["handbag", "motorcycle", "person"]
    assert (scene / "image.png").is_file() and (scene / "init" / "humans.json").is_file()
    humans = json.loads((scene / "init" / "humans.json").read_text())
    assert len(humans["humans"]) == 1


def test_prepared_once_and_again_when_the_marker_differs(one_photo):
    photos, cache, root = one_photo
    stamp = (root / ONE / "prepare.json").stat().st_mtime_ns
    assert ensure_photo_suite(cache, photos) == root
    assert (root / ONE / "prepare.json").stat().st_mtime_ns == stamp
    (root / ".complete").write_text("other sources\n")
    ensure_photo_suite(cache, photos)
    assert (root / ".complete").read_text().strip() == photo_suite.preparer_version(photos)


def test_data_coco_is_the_photo_suite():
    cfg = compose_config(["data=coco"])
    validate(cfg)
    assert cfg.data.root is None and cfg.data.suite == "coco-persons"
    assert cfg.data.suite_scenes is None and cfg.data.detector == "coco"

"""benchmarks/scaling.py's sub-scenes of a prepared photo, and the stages' peak memory."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from recon.optimize.peak_memory import PeakMemory

SCALING = Path(__file__).resolve().parents[1] / "benchmarks" / "scaling.py"


@pytest.fixture(scope="module")
def scaling():
    spec = importlib.util.spec_from_file_location("scaling", SCALING)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _photo(folder: Path) -> None:
    """A prepared photo: people at x = 0, 100, 200 (file order), a bench and a cup; the
    regressor outputs in another order (200, 0, 100)."""
    (folder / "init").mkdir(parents=True)
    (folder / "image.png").write_bytes(b"png")
    (folder / "camera.json").write_text("{}")
    people = [{"category_id": 1, "bbox": [x, 10, 40, 90], "score": 0.9} for x in (0, 100, 200)]
    objects = [{"category_id": 15, "bbox": [20, 60, 90, 30], "score": 0.8},
               {"category_id": 47, "bbox": [150, 40, 10, 10], "score": 0.7}]
    (folder / "detections.json").write_text(json.dumps([people[0], objects[0], people[1],
                                                        objects[1], people[2]]))
    humans = [{"id": f"h{x}", "bbox": [x + 2, 12, x + 38, 98]} for x in (200, 0, 100)]
    (folder / "init" / "humans.json").write_text(json.dumps({"format": "recon-humans/1",
                                                             "humans": humans}))


def test_sub_scene_keeps_the_first_people_and_objects_and_their_regressor_outputs(
        scaling, tmp_path):
    _photo(tmp_path / "base")
    have = scaling.write_sub_scene(tmp_path / "base", tmp_path / "sub", 2, 1)
    assert have == (2, 1)
    kept = json.loads((tmp_path / "sub" / "detections.json").read_text())
    assert [(d["category_id"], d["bbox"][0]) for d in kept] == [(1, 0), (1, 100), (15, 20)]
    humans = json.loads((tmp_path / "sub" / "init" / "humans.json").read_text())["humans"]
    assert sorted(h["id"] for h in humans) == ["h0", "h100"]
    assert (tmp_path / "sub" / "image.png").read_bytes() == b"png"
    # more than the photo has: all of them
    assert scaling.write_sub_scene(tmp_path / "base", tmp_path / "sub", 14, 6) == (3, 2)


def test_peak_memory_is_the_stages_own():
    with PeakMemory("cpu") as big:
        block = np.ones(300 * 1024 * 1024 // 8)  # 300 MiB, touched
        del block
    if big.kind == "rss_lifetime":
        pytest.skip("the resident-set peak cannot be reset here")
    with PeakMemory("cpu") as small:
        np.ones(1024)
    assert big.peak_mb > small.peak_mb + 250


def test_close_pairs_count_the_overlapping_boxes_once(scaling):
    # a overlaps b and c; b and c are apart; d is alone; None is left out
    boxes = [(0, 0, 10, 10), (5, 5, 15, 15), (8, -5, 12, 2), (100, 100, 110, 110), None]
    assert scaling.close_pairs(boxes) == 2
    assert scaling.close_pairs([(0, 0, 10, 10), (10, 0, 20, 10)]) == 0  # touching edges only
    assert scaling.close_pairs([]) == 0


def test_growth_is_per_person_and_per_close_pair(scaling, capsys):
    rows = [{"source": "sub-scene", "objects": 1, "people": n, "pairs": pairs, "total_s": t}
            for n, pairs, t in ((1, 0, 2.0), (4, 0, 5.0), (8, 4, 13.0))]
    scaling.print_growth(rows + [{"source": "synth", "objects": 1, "people": 9, "pairs": 0,
                                  "total_s": 99.0}])
    out = capsys.readouterr().out.strip()
    assert out == ("objects=1: 1->4: +1.00 s/person (+0 close pairs); "
                   "4->8: +2.00 s/person (+4 close pairs, +2.00 s per added close pair)")

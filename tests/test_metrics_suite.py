"""benchmarks/method_suite.py's tables beyond the means, on rows with known values: medians,
pooled catastrophe rates, the per-category block and rows measured on different scenes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SUITE = Path(__file__).resolve().parents[1] / "benchmarks" / "method_suite.py"


@pytest.fixture(scope="module")
def suite():
    spec = importlib.util.spec_from_file_location("method_suite", SUITE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def scene(obj: float, person: float) -> dict:
    return {"trans_err_O_m": obj, "n_matched_O": 1, "n_catastrophes_O": int(obj > 1.0),
            "trans_err_H_m": person, "n_matched_H": 1, "n_catastrophes_H": int(person > 0.5),
            "depth_rel_err_O": 10.0 * obj, "depth_rel_err_H": None,
            "trans_err_O_m[surfboard]": obj, "n_matched_O[surfboard]": 1,
            "n_catastrophes_O[surfboard]": int(obj > 1.0)}


ROWS = {"paper": {"s0": scene(0.1, 0.2), "s1": scene(0.2, 0.3), "s2": scene(9.5, 0.6)},
        "phosa": {"s0": scene(0.5, 0.3), "s1": scene(0.6, 0.3), "s2": scene(0.7, 0.3)}}


def test_mean_3_27_median_0_2_and_one_catastrophe_in_three(suite):
    values, counts = suite.robust_values(ROWS)
    paper = values["paper"]
    assert round(paper["objects m"], 2) == 3.27 and paper["objects med m"] == pytest.approx(0.2)
    assert paper["objects cat. %"] == pytest.approx(100 / 3)
    assert paper["people cat. %"] == pytest.approx(100 / 3)  # 0.6 m > 0.5 m
    assert values["phosa"]["objects med m"] == pytest.approx(0.6)
    assert values["phosa"]["objects cat. %"] == 0.0
    assert counts["objects m"] == 3 and counts["people depth %"] == 0
    assert paper["people depth %"] is None  # never 0
    columns = suite.category_columns(ROWS)
    cat_values, _ = suite.robust_values(ROWS, columns)
    assert cat_values["paper"]["surfboard med m"] == pytest.approx(0.2)
    assert cat_values["paper"]["surfboard cat. %"] == pytest.approx(100 / 3)


def test_rows_on_different_scenes_are_said_to_be(suite):
    assert suite.scene_set_note(ROWS) is None
    rows = {**ROWS, "ours": {"s0": scene(0.1, 0.1), "s1": scene(0.1, 0.1),
                             "s3": scene(0.1, 0.1)}}
    note = suite.scene_set_note(rows)
    assert "paper 3, phosa 3, ours 3 scenes" in note
    assert "paired over the 2 scenes all rows ran; left out: s2, s3" in note

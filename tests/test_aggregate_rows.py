"""Rows of a sweep: duplicate jobs (same resolved method, data and code, other scenes) merge
into one row; ``recon-aggregate --summary`` gives each row's mean and median per metric."""

from __future__ import annotations

import math

import pandas as pd
import pytest
import yaml
from test_report_robust import write_job

from eval.aggregate import load_sweep, main
from eval.identity import job_identity


def test_identity_ignores_runtime_keys_and_the_scene_selection_but_not_the_method():
    base = {"data": {"root": "/d", "suite_scenes": 8, "limit": None}, "method": {"name": "ours"},
            "name": "a", "cache": {"dir": "/c"}, "optim": {"threads": 1, "seed": 0}}
    other = yaml.safe_load(yaml.safe_dump(base))
    other["data"]["suite_scenes"], other["name"], other["optim"]["threads"] = None, "b", 2
    assert job_identity(base, "v1") == job_identity(other, "v1")
    assert job_identity(base, "v1") != job_identity(base, "v2")  # other code
    other["method"]["name"] = "paper"
    assert job_identity(base, "v1") != job_identity(other, "v1")
    other = yaml.safe_load(yaml.safe_dump(base))
    other["optim"]["seed"] = 1
    assert job_identity(base, "v1") != job_identity(other, "v1")


def test_summary_merges_duplicates_and_gives_mean_and_median(tmp_path, capsys):
    root = tmp_path / "sweep"
    write_job(root, "method=paper", "paper", 3, 3)
    write_job(root, "method=ours", "ours", 3, 3)
    write_job(root, "data.suite_scenes=null", "ours", 5, None)
    sweep = load_sweep(root)
    assert len({j.identity for j in sweep.jobs}) == 2
    assert main([str(root), "--summary", str(tmp_path / "summary.csv")]) == 0
    summary = pd.read_csv(tmp_path / "summary.csv")
    objects = summary[summary["metric"] == "trans_err_O_m"].set_index("row")
    assert list(objects.index) == ["data.suite_scenes=null", "method=paper"]
    paper = objects.loc["method=paper"]
    assert paper["n"] == 3 and paper["scenes"] == 3
    assert round(paper["mean"], 2) == 3.27 and paper["median"] == pytest.approx(0.2)
    ours = objects.loc["data.suite_scenes=null"]
    assert ours["jobs"] == "data.suite_scenes=null;method=ours" and ours["n"] == 5
    assert ours["median"] == pytest.approx(0.35)
    depth = summary[(summary["metric"] == "depth_rel_err_H")]
    assert depth.empty or all(math.isnan(v) for v in depth["mean"])

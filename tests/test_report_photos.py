"""Report parts for photo sweeps: Table 1 per object category over the photos holding one,
the ROMP / BEV rows named as not run here, and the benchmark's sweeps unchanged."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from test_aggregate_support import make_sweep

from eval.aggregate import load_sweep
from eval.report import photos
from eval.report.document import write_report


def _as_photo_sweep(root: Path) -> Path:
    """The toy sweep with its data root holding prepared photos, one of them with a racket."""
    sweep = make_sweep(root)
    data = root / "photos"
    for name in ("s0", "s1", "s2"):
        (data / name).mkdir(parents=True)
        (data / name / "prepare.json").write_text(json.dumps({"format": "recon-prepare/1"}))
    for job in sweep.iterdir():
        config = job / ".hydra" / "config.yaml"
        if config.is_file():
            doc = yaml.safe_load(config.read_text())
            doc["data"]["root"] = str(data)
            config.write_text(yaml.safe_dump(doc))
        result = job / "scenes" / "s1" / "result" / "scene.json"
        if result.is_file():
            doc = json.loads(result.read_text())
            doc["instances"][1]["category"] = "tennis_racket"
            result.write_text(json.dumps(doc))
    return sweep


def test_photo_sweep_gets_category_blocks_and_the_missing_rows(tmp_path):
    sweep = load_sweep(_as_photo_sweep(tmp_path))
    assert photos.is_photo_sweep(sweep)
    held = photos.photo_categories(sweep)
    assert held["s0"] == {"bench"} and held["s1"] == {"tennis_racket"}
    text = photos.category_blocks(sweep)
    assert "Photos with a bench (2)" in text and "Photos with a tennis racket (1)" in text
    note = photos.missing_rows(sweep)
    assert "ROMP" in note and "BEV" in note and "recon-import" in note
    report = write_report(sweep.root, tmp_path / "r.md").path.read_text()
    assert "## Table 1 by object category" in report and "not run here" in report
    assert "## Table 1 by scene kind" not in report


def test_benchmark_sweep_keeps_its_kind_blocks(tmp_path):
    sweep = load_sweep(make_sweep(tmp_path))
    assert not photos.is_photo_sweep(sweep)
    report = write_report(sweep.root, tmp_path / "r.md").path.read_text()
    assert "## Table 1 by scene kind" in report and "not run here" not in report

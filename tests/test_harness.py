"""Run keys, status.json, resume decisions, scene discovery and metrics.csv."""

from __future__ import annotations

import csv
import functools
import json
from pathlib import Path

import pytest

from recon.config import compose_config as compose_fresh
from recon.errors import ReconError
from recon.harness import (
    JobLayout,
    JobStatus,
    SceneStatus,
    find_scenes,
    job_is_done,
    keyed_config,
    read_status,
    reusable_scenes,
    run_job,
    run_key,
    write_status,
)
from recon.harness.outputs import write_metrics_csv, write_scene_metrics
from recon.harness.run_key import code_version, source_hash
from recon.harness.status import final_state

CODE = "0.1.0+test"


@functools.cache
def _composed(overrides: tuple[str, ...], hydra: bool):
    return compose_fresh(overrides, return_hydra_config=hydra)


def compose_config(overrides=(), return_hydra_config=False):
    """Compose once per distinct override list (composition is slow); hand out copies."""
    return _composed(tuple(overrides), return_hydra_config).copy()


def test_run_key_is_stable_and_ignores_runtime_keys():
    base = run_key(compose_config(), CODE)
    assert base == run_key(compose_config(), CODE)
    same = ["optim.threads=2", "name=other", "cache.dir=/elsewhere", "cache.enabled=false"]
    for override in same:
        assert run_key(compose_config([override]), CODE) == base, override
    assert run_key(compose_config(return_hydra_config=True), CODE) == base


@pytest.mark.parametrize("override", [
    "method.joint.weights.default.collision=3.0", "ablation=no_depth",
    "occlusion.iou_threshold=0.5",
    "method=phosa", "optim.seed=1", "data.limit=3", "tracker=none",
])
def test_run_key_changes_with_anything_that_changes_the_result(override):
    assert run_key(compose_config([override]), CODE) != run_key(compose_config(), CODE)


def test_run_key_changes_with_the_code_version(monkeypatch):
    cfg = compose_config()
    assert run_key(cfg, "0.1.0+aaaa") != run_key(cfg, "0.1.0+bbbb")
    monkeypatch.delenv("RECON_CODE_VERSION", raising=False)
    hashed = code_version()
    assert hashed.startswith("0.1.0+") and len(hashed) == len("0.1.0+") + 12
    assert run_key(cfg) == run_key(cfg, hashed)
    monkeypatch.setenv("RECON_CODE_VERSION", "v1-cluster")
    assert code_version() == "v1-cluster"
    assert run_key(cfg) == run_key(cfg, "v1-cluster") != run_key(cfg, hashed)


def test_keyed_config_drops_hydra_and_runtime_keys():
    keyed = keyed_config(compose_config(return_hydra_config=True))
    assert "hydra" not in keyed and "name" not in keyed and "cache" not in keyed
    assert "threads" not in keyed["optim"] and keyed["optim"]["seed"] == 0


def test_source_hash_follows_file_contents(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    first = source_hash([pkg])
    assert source_hash([pkg]) == first
    (pkg / "a.py").write_text("x = 2\n")
    assert source_hash([pkg]) != first


def job_status(state="ok", key="k1", scenes=("s0", "s1"), failed=()) -> JobStatus:
    entries = tuple(SceneStatus(s, "failed" if s in failed else "ok", 1.5,
                                {} if s in failed else {"humans": 1.0},
                                "boom" if s in failed else None) for s in scenes)
    return JobStatus(status=state, run_key=key, code_version=CODE, method="ours",
                     ablation="full", iou_threshold=0.3, scenes=entries,
                     versions={"torch": "2.13.0"}, overrides=("ablation=full",))


def test_status_round_trips_through_json(tmp_path):
    status = job_status(state="partial", failed=("s1",))
    write_status(tmp_path / "status.json", status)
    assert read_status(tmp_path / "status.json") == status
    doc = json.loads((tmp_path / "status.json").read_text())
    assert doc["scenes"]["s1"] == {"status": "failed", "seconds": 1.5, "stages": {},
                                   "error": "boom"}
    assert doc["iou_threshold"] == 0.3 and doc["run_key"] == "k1"


def test_missing_or_damaged_status_reads_as_none(tmp_path):
    assert read_status(tmp_path / "status.json") is None
    (tmp_path / "status.json").write_text('{"status": "ok"')
    assert read_status(tmp_path / "status.json") is None


def test_final_state():
    ok, bad = SceneStatus("a", "ok"), SceneStatus("b", "failed", error="x")
    assert final_state((ok, ok)) == "ok"
    assert final_state((ok, bad)) == "partial"
    assert final_state((bad,)) == "failed"
    assert final_state(()) == "failed"


def test_only_an_ok_job_with_the_same_key_is_done():
    assert job_is_done(job_status("ok", "k1"), "k1")
    assert not job_is_done(job_status("ok", "k1"), "k2")
    assert not job_is_done(job_status("failed", "k1"), "k1")
    assert not job_is_done(job_status("running", "k1"), "k1")
    assert not job_is_done(None, "k1")


def test_resume_reuses_ok_scenes_whose_outputs_exist(tmp_path):
    layout = JobLayout(tmp_path)
    for name in ("s0", "s1"):
        write_scene_metrics(layout, name, {"E_H-col": 0.0})
        (layout.result(name)).mkdir(parents=True)
        (layout.result(name) / "scene.json").write_text("{}")
    previous = job_status("partial", "k1", scenes=("s0", "s1", "s2"), failed=("s2",))
    assert reusable_scenes(previous, "k1", layout) == {"s0", "s1"}
    assert reusable_scenes(previous, "k2", layout) == set()
    layout.scene_metrics("s1").unlink()
    assert reusable_scenes(previous, "k1", layout) == {"s0"}


def make_suite(root: Path, names: list[str]) -> Path:
    for name in names:
        (root / name / "gt").mkdir(parents=True)
        (root / name / "gt" / "scene.json").write_text("{}")
    (root / "notes").mkdir()
    return root


def test_find_scenes_sorts_filters_and_limits(tmp_path):
    root = make_suite(tmp_path, ["002_ho", "000_hh", "001_mixed"])
    base = ["data.root=" + str(root)]
    names = [p.name for p in find_scenes(compose_config(base))]
    assert names == ["000_hh", "001_mixed", "002_ho"]
    limited = find_scenes(compose_config(base + ["data.limit=2"]))
    assert [p.name for p in limited] == ["000_hh", "001_mixed"]
    picked = find_scenes(compose_config(base + ["data.scenes=[002_ho,000_hh]"]))
    assert [p.name for p in picked] == ["000_hh", "002_ho"]
    single = find_scenes(compose_config(["data.root=" + str(root / "001_mixed")]))
    assert [p.name for p in single] == ["001_mixed"]


def test_find_scenes_names_what_is_wrong(tmp_path):
    root = make_suite(tmp_path / "suite", ["000_hh"])
    with pytest.raises(ReconError, match="'data.scenes'.*999_none"):
        find_scenes(compose_config([f"data.root={root}", "data.scenes=[999_none]"]))
    with pytest.raises(ReconError, match="'data.root'"):
        find_scenes(compose_config([f"data.root={tmp_path / 'missing'}"]))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReconError, match="no scene folders"):
        find_scenes(compose_config([f"data.root={tmp_path / 'empty'}"]))


def test_metrics_csv_has_a_row_per_scene_and_metric(tmp_path):
    layout = JobLayout(tmp_path)
    write_scene_metrics(layout, "s0", {"E_H-col": 25.0, "E_HO-depth": None})
    write_scene_metrics(layout, "s1", {"E_H-col": float("nan"), "E_HO-depth": 3.5})
    assert write_metrics_csv(layout, ["s0", "s1", "s_failed"]) == 4
    with layout.metrics_csv.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["scene", "metric", "value"]
    assert rows[1:] == [["s0", "E_H-col", "25.0"], ["s0", "E_HO-depth", ""],
                        ["s1", "E_H-col", ""], ["s1", "E_HO-depth", "3.5"]]


def test_a_failing_job_records_why_and_does_not_raise(tmp_path):
    cfg = compose_config([f"data.root={tmp_path / 'missing'}", "tracker=none"])
    status = run_job(cfg, tmp_path / "job")
    assert status.status == "failed" and "'data.root'" in status.error
    saved = read_status(tmp_path / "job" / "status.json")
    assert saved.status == "failed" and saved.error == status.error
    assert saved.run_key == run_key(cfg) and saved.method == "ours"
    assert saved.versions["torch"] and saved.finished


def test_a_failed_job_is_redone_not_skipped(tmp_path):
    cfg = compose_config(["occlusion.iou_threshold=2", "tracker=none"])
    first = run_job(cfg, tmp_path)
    second = run_job(cfg, tmp_path)
    assert first.status == second.status == "failed"
    assert second.started >= first.started and second.finished is not None


def test_a_config_that_does_not_resolve_fails_the_job_with_a_message(tmp_path, monkeypatch):
    cfg = compose_config(["tracker=none", "data.suite=${oc.env:RECON_TEST_UNSET_VARIABLE}"])
    monkeypatch.delenv("RECON_TEST_UNSET_VARIABLE", raising=False)
    status = run_job(cfg, tmp_path)
    assert status.status == "failed" and "RECON_TEST_UNSET_VARIABLE" in status.error
    assert read_status(tmp_path / "status.json").error == status.error

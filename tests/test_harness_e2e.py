"""`recon-run` end to end on a 2-scene suite from `recon-synth`: sweeps, resume, failure
isolation and the launchers. The method runs for real with tiny iteration counts
(``+experiment=smoke``)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
SCENES = ["000_hh", "001_ho"]
GRID = ["ablation=full,no_depth", "occlusion.iou_threshold=0.1,0.5"]


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    # Pinned: the sources may be edited while these tests run, which would (rightly) make a
    # re-run redo its jobs. test_harness.py checks the hashed code version itself.
    return {**os.environ, "RECON_CACHE_DIR": str(cache), "RECON_CODE_VERSION": "0.1.0+e2e"}


@pytest.fixture(scope="module")
def suite(tmp_path_factory, env):
    out = tmp_path_factory.mktemp("suite")
    done = subprocess.run([str(BIN / "recon-synth"), "--out", str(out), "--seed", "0",
                           "--count", "2"], capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == SCENES
    return out


def recon_run(args: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    flags = [a for a in args if a.startswith("-")]
    overrides = [a for a in args if not a.startswith("-")]
    return subprocess.run([str(BIN / "recon-run"), *flags, "+experiment=smoke", *overrides],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def jobs_of(sweep_dir: Path) -> dict[str, dict]:
    return {p.parent.name: json.loads(p.read_text()) for p in sweep_dir.glob("*/status.json")}


def metric_rows(job: Path) -> list[dict]:
    with (job / "metrics.csv").open() as fh:
        return list(csv.DictReader(fh))


def verify(paths: list[Path]) -> None:
    done = subprocess.run([str(BIN / "rerun"), "rrd", "verify", *map(str, paths)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def corrupt(folder: Path, scene: str) -> None:
    (folder / scene / "image.png").write_bytes(b"this is not a png")


@pytest.fixture(scope="module")
def grid(tmp_path_factory, suite, env):
    work = tmp_path_factory.mktemp("grid")
    first = recon_run(["-m", f"data.root={suite}", *GRID], work, env)
    assert first.returncode == 0, first.stdout + first.stderr
    sweep = work / "multirun" / "smoke"
    return work, sweep, jobs_of(sweep)


def test_a_2x2_sweep_gives_4_ok_jobs_with_results_metrics_and_recordings(grid):
    _, sweep, jobs = grid
    assert sorted(jobs) == [f"ablation={a},occlusion.iou_threshold={t}"
                            for a in ("full", "no_depth") for t in ("0.1", "0.5")]
    for name, status in jobs.items():
        job = sweep / name
        assert status["status"] == "ok", status
        assert sorted(status["scenes"]) == SCENES
        assert status["ablation"] in name and str(status["iou_threshold"]) in name
        assert all(s["stages"] for s in status["scenes"].values())
        for scene in SCENES:
            for part in ("init", "result"):
                assert (job / "scenes" / scene / part / "scene.json").is_file()
                assert (job / "scenes" / scene / part / "image.png").is_file()
            stages = json.loads((job / "scenes" / scene / "stages.json").read_text())
            assert any(s["history"] for s in stages)
        rows = metric_rows(job)
        assert {r["scene"] for r in rows} == set(SCENES)
        assert {"E_H-col", "E_HO-col", "E_H-depth", "E_HO-depth"} <= {r["metric"] for r in rows}
        assert (job / ".hydra" / "config.yaml").is_file()
    verify(sorted(sweep.glob("*/recordings/*.rrd")))
    assert len(list(sweep.glob("*/recordings/*.rrd"))) == 4 * len(SCENES)


def test_running_the_same_sweep_again_skips_every_job(grid, suite, env):
    work, sweep, jobs = grid
    again = recon_run(["-m", f"data.root={suite}", *GRID], work, env)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("skipped") == 4
    assert jobs_of(sweep) == jobs  # untouched: same start times, same everything


def test_a_corrupt_image_fails_its_scene_only_and_a_fixed_rerun_redoes_just_that_scene(
        tmp_path, suite, env):
    data = tmp_path / "data"
    shutil.copytree(suite, data)
    corrupt(data, "001_ho")
    first = recon_run(["-m", f"data.root={data}", "ablation=full"], tmp_path, env)
    assert first.returncode == 0, first.stderr
    job = tmp_path / "multirun" / "smoke" / "ablation=full"
    status = json.loads((job / "status.json").read_text())
    assert status["status"] == "partial"
    failed, ok = status["scenes"]["001_ho"], status["scenes"]["000_hh"]
    assert failed["status"] == "failed" and "image.png" in failed["error"]
    assert ok["status"] == "ok"
    assert (job / "scenes" / "000_hh" / "result" / "scene.json").is_file()
    assert {r["scene"] for r in metric_rows(job)} == {"000_hh"}
    verify([job / "recordings" / "000_hh.rrd"])

    shutil.copyfile(suite / "001_ho" / "image.png", data / "001_ho" / "image.png")
    second = recon_run(["-m", f"data.root={data}", "ablation=full"], tmp_path, env)
    assert second.returncode == 0, second.stderr
    status = json.loads((job / "status.json").read_text())
    assert status["status"] == "ok" and status["skipped_scenes"] == ["000_hh"]
    assert {r["scene"] for r in metric_rows(job)} == set(SCENES)


def test_a_single_run_whose_every_scene_fails_exits_non_zero(tmp_path, suite, env):
    data = tmp_path / "data"
    shutil.copytree(suite, data)
    for scene in SCENES:
        corrupt(data, scene)
    done = recon_run([f"data.root={data}", "tracker=none"], tmp_path, env)
    assert done.returncode == 1
    assert "Traceback" not in done.stdout + done.stderr
    (status_file,) = tmp_path.glob("outputs/*/*/status.json")
    assert json.loads(status_file.read_text())["status"] == "failed"


def test_the_joblib_launcher_runs_jobs_in_parallel_processes(tmp_path, suite, env):
    done = recon_run(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                      f"data.root={suite}", "data.limit=1", "method=ours,independent"],
                     tmp_path, env)
    assert done.returncode == 0, done.stdout + done.stderr
    jobs = jobs_of(tmp_path / "multirun" / "smoke")
    assert sorted(jobs) == ["data.limit=1,method=independent", "data.limit=1,method=ours"]
    assert all(s["status"] == "ok" for s in jobs.values())
    assert jobs["data.limit=1,method=ours"]["run_key"] != \
        jobs["data.limit=1,method=independent"]["run_key"]


def test_the_submitit_local_launcher_isolates_failing_jobs(tmp_path, env):
    empty = tmp_path / "empty"
    empty.mkdir()
    done = recon_run(["-m", "hydra/launcher=submitit_local", f"data.root={empty}",
                      "tracker=none", "method=ours,phosa"], tmp_path, env)
    assert done.returncode == 0, done.stdout + done.stderr
    jobs = jobs_of(tmp_path / "multirun" / "smoke")
    assert sorted(jobs) == ["method=ours,tracker=none", "method=phosa,tracker=none"]
    assert all(s["status"] == "failed" and "no scene folders" in s["error"]
               for s in jobs.values())

"""`recon-run` as a user runs it: exit codes, messages, sweep folders, failure isolation.

These runs need no pipeline: every job fails fast on its input, which is what they check.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

RECON_RUN = Path(sys.executable).parent / "recon-run"


def recon_run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(RECON_RUN), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=900)


def test_single_run_with_a_bad_config_exits_non_zero_without_a_traceback(tmp_path):
    done = recon_run(["occlusion.iou_threshold=1.5", "tracker=none"], tmp_path)
    assert done.returncode == 1
    output = done.stdout + done.stderr
    assert "occlusion.iou_threshold" in output and "[0.0, 1.0]" in output
    assert "Traceback" not in output
    (status_file,) = tmp_path.glob("outputs/*/*/status.json")
    status = json.loads(status_file.read_text())
    assert status["status"] == "failed" and "occlusion.iou_threshold" in status["error"]
    assert (status_file.parent / ".hydra" / "config.yaml").is_file()


def test_unknown_option_exits_non_zero_listing_the_options(tmp_path):
    done = recon_run(["ablation=no_everything"], tmp_path)
    assert done.returncode == 1
    assert "no_collision" in done.stderr and "Traceback" not in done.stderr


def test_ablation_grid_gives_isolated_jobs_that_each_record_their_failure(tmp_path):
    from recon.config import ABLATIONS

    empty = tmp_path / "no_scenes"
    empty.mkdir()
    done = recon_run(["-m", "+experiment=ablation_grid", f"data.root={empty}", "tracker=none"],
                     tmp_path)
    assert done.returncode == 0, done.stderr  # a failed job never stops the sweep
    jobs = sorted(p.parent for p in (tmp_path / "multirun" / "ablation_grid").glob(
        "*/status.json"))
    names = {p.name for p in jobs}
    assert len(names) == 3 * len(ABLATIONS)  # every ablation (paper's and extras') x 3 thresholds
    assert "ablation=no_occ_sil,occlusion.iou_threshold=0.3,tracker=none" in names
    assert "ablation=no_depth_search,occlusion.iou_threshold=0.1,tracker=none" in names
    assert "ablation=no_occluder_order,occlusion.iou_threshold=0.0,tracker=none" in names
    for job in jobs:
        status = json.loads((job / "status.json").read_text())
        assert status["status"] == "failed" and "no scene folders" in status["error"]
        assert status["ablation"] in job.name
        assert (job / ".hydra" / "overrides.yaml").is_file()

"""`recon-aggregate` and `recon-report` on a real sweep: `recon-synth` makes a one-scene
suite, `recon-run -m` (+experiment=smoke) runs two ablations on it, and the reports are read
back against the jobs' own metrics.csv."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from eval.report.stats import number

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent


def run(args: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    done = subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    work = tmp_path_factory.mktemp("e2e")
    env = {**os.environ, "RECON_CACHE_DIR": str(work / "cache"),
           "RECON_CODE_VERSION": "0.1.0+report-e2e"}
    run(["recon-synth", "--out", str(work / "suite"), "--seed", "0", "--count", "1"], work, env)
    run(["recon-run", "-m", "+experiment=smoke", f"data.root={work / 'suite'}", "data.limit=1",
         "tracker=none", "ablation=full,no_depth"], work, env)
    return work, work / "multirun" / "smoke", env


def metrics_of(job: Path) -> dict[tuple[str, str], str]:
    with (job / "metrics.csv").open() as fh:
        return {(r["scene"], r["metric"]): r["value"] for r in csv.DictReader(fh)}


def test_aggregate_holds_every_row_of_every_job(sweep, tmp_path):
    work, folder, env = sweep
    run(["recon-aggregate", str(folder), "-o", str(tmp_path / "all.csv")], work, env)
    with (tmp_path / "all.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    jobs = sorted(p for p in folder.iterdir() if (p / "status.json").is_file())
    assert [p.name for p in jobs] == ["ablation=full,data.limit=1,tracker=none",
                                      "ablation=no_depth,data.limit=1,tracker=none"]
    for job in jobs:
        mine = {(r["scene"], r["metric"]): r["value"] for r in rows if r["job"] == job.name}
        theirs = metrics_of(job)
        assert mine.keys() == theirs.keys()
        for key, value in theirs.items():
            assert (mine[key] == "") == (value == "")
            if value:
                assert float(mine[key]) == pytest.approx(float(value))
        assert {r["tau"] for r in rows if r["job"] == job.name} == {"0.0"}


def test_report_of_a_real_sweep(sweep):
    work, folder, env = sweep
    run(["recon-report", str(folder), "-o", "reports/example/report.md", "--pictures", "1",
         "--picture-size", "128"], work, env)
    report = work / "reports" / "example" / "report.md"
    text = report.read_text()
    assert "recon-run -m +experiment=smoke" in text and "ablation=full,no_depth" in text
    full = folder / "ablation=full,data.limit=1,tracker=none"
    (scene,) = {s for s, _ in metrics_of(full)}
    table1 = text.split("## Table 1")[1].split("\n## ")[0]
    (line,) = [ln for ln in table1.splitlines() if ln.startswith("| ours / full / τ=0 |")]
    cells = [c.strip().strip("*") for c in line.strip().strip("|").split("|")]
    for column, metric in ((5, "PCDR"), (6, "trans_err_m"), (9, "v2v_err_m")):
        value = metrics_of(full)[(scene, metric)]
        want = "n/a" if value == "" else f"{number(float(value))}"
        assert cells[column].split("**")[0].split(" ")[0] == want, metric
    assert "| ours | 0 | no_depth |" in text and "AUTOMATIC" in text
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert f"report_files/scene_{scene}.png" in links
    for link in links:
        assert (report.parent / link).is_file(), link

"""`load_sweep` / `recon-aggregate`: the tidy table, failed jobs, bad files, CSV/Parquet."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from test_aggregate_support import (
    FAILED_ERROR,
    METRICS,
    SCENES,
    job_name,
    make_sweep,
    write_ok_job,
)

from eval.aggregate import COLUMNS, load_sweep, main, read_table, save_table
from recon.errors import ReconError

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory) -> Path:
    return make_sweep(tmp_path_factory.mktemp("agg"))


def test_the_table_has_one_row_per_job_scene_metric_with_the_written_values(sweep_dir):
    sweep = load_sweep(sweep_dir)
    table = sweep.table
    assert tuple(table.columns) == COLUMNS
    assert len(sweep.jobs) == 5 and sweep.problems == ()
    for (ablation, tau), metrics in METRICS.items():
        rows = table[table["job"] == job_name(ablation, tau)]
        assert set(rows["method"]) == {"ours"} and set(rows["ablation"]) == {ablation}
        assert set(rows["tau"]) == {tau} and set(rows["seed"]) == {0}
        for metric, values in metrics.items():
            got = rows[rows["metric"] == metric].set_index("scene")["value"]
            assert list(got.index) == list(SCENES[:len(values)])
            for scene, want in zip(got.index, values, strict=True):
                if want is None:
                    assert math.isnan(got[scene]), (ablation, tau, metric, scene)
                else:
                    assert got[scene] == pytest.approx(want)
    n_rows = sum(len(m) * len(next(iter(m.values()))) for m in METRICS.values())
    assert len(table) == n_rows
    partial = table[table["job"] == job_name("no_depth", 0.1)]
    assert set(partial["status"]) == {"partial"} and "s2" not in set(partial["scene"])


def test_a_failed_job_is_listed_with_its_error_and_has_no_rows(sweep_dir):
    sweep = load_sweep(sweep_dir)
    failed = job_name("no_collision", 0.3)
    assert [(f.job, f.error) for f in sweep.failed] == [(failed, FAILED_ERROR)]
    assert failed not in set(sweep.table["job"])
    assert sweep.job(failed).status == "failed"


def test_the_sweep_command_comes_from_multirun_yaml(sweep_dir):
    (command,) = load_sweep(sweep_dir).commands
    assert command == ("recon-run -m data.root=/data/toy ablation=full,no_depth,no_collision "
                       "occlusion.iou_threshold=0.1,0.3")


def test_a_single_job_folder_is_a_sweep_of_one_with_its_own_overrides(sweep_dir):
    sweep = load_sweep(sweep_dir / job_name("full", 0.3))
    assert [j.name for j in sweep.jobs] == [job_name("full", 0.3)]
    assert len(sweep.table) == 3 * len(METRICS[("full", 0.3)])
    assert sweep.commands == ("recon-run data.root=/data/toy ablation=full "
                              "occlusion.iou_threshold=0.3",)


def test_corrupt_and_missing_files_are_reported_with_their_path_and_others_still_load(
        tmp_path):
    sweep = tmp_path / "sweep"
    good = write_ok_job(sweep, "full", 0.3)
    broken = write_ok_job(sweep, "no_depth", 0.3)
    (broken / "status.json").write_text("{not json")
    lines = (broken / "metrics.csv").read_text().splitlines()
    lines[2] = lines[2].rsplit(",", 1)[0] + ",lots"
    (broken / "metrics.csv").write_text("\n".join(lines) + "\n")
    third = write_ok_job(sweep, "full", 0.1)
    (third / "metrics.csv").unlink()
    loaded = load_sweep(sweep)
    text = "\n".join(loaded.problems)
    assert f"{broken / 'status.json'}: cannot be read as a job status" in text
    assert f"{broken / 'metrics.csv'}: line 3, field 'value' is 'lots'" in text
    assert f"{third / 'metrics.csv'}: missing" in text
    assert len(loaded.problems) == 3
    # the broken job keeps its identity from .hydra/config.yaml and its other rows
    rows = loaded.table[loaded.table["job"] == broken.name]
    assert set(rows["ablation"]) == {"no_depth"} and set(rows["status"]) == {"unknown"}
    assert len(rows) == 3 * len(METRICS[("no_depth", 0.3)]) - 1
    assert len(loaded.table[loaded.table["job"] == good.name]) == 3 * 8


def test_a_metrics_csv_without_the_columns_is_reported(tmp_path):
    job = write_ok_job(tmp_path / "sweep", "full", 0.3)
    (job / "metrics.csv").write_text("name,score\ns0,1\n")
    (problem,) = load_sweep(tmp_path / "sweep").problems
    assert str(job / "metrics.csv") in problem and "lacks columns ['scene', 'metric', 'value']" \
        in problem


def test_missing_or_empty_folders_raise_a_clear_error(tmp_path):
    with pytest.raises(ReconError, match="sweep folder not found"):
        load_sweep(tmp_path / "nope")
    (tmp_path / "empty" / "junk").mkdir(parents=True)
    with pytest.raises(ReconError, match="no job folders"):
        load_sweep(tmp_path / "empty")


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_save_and_read_round_trip(sweep_dir, tmp_path, suffix):
    table = load_sweep(sweep_dir).table
    back = read_table(save_table(table, tmp_path / f"t{suffix}"))
    assert list(back.columns) == list(COLUMNS) and len(back) == len(table)
    pd.testing.assert_series_equal(back["value"], table["value"].reset_index(drop=True),
                                   check_names=False)
    assert back["value"].isna().sum() == table["value"].isna().sum() > 0


def test_an_unknown_extension_is_refused(sweep_dir, tmp_path):
    with pytest.raises(ReconError, match=r"extension '\.xlsx'.*\.csv, \.parquet"):
        save_table(load_sweep(sweep_dir).table, tmp_path / "t.xlsx")


def test_the_cli_writes_the_default_file_and_names_the_failed_job(sweep_dir, capsys):
    assert main([str(sweep_dir)]) == 0
    out = capsys.readouterr()
    assert "from 4 of 5 jobs (1 failed)" in out.out
    assert FAILED_ERROR in out.err
    assert len(read_table(sweep_dir / "sweep.csv")) == len(load_sweep(sweep_dir).table)


def test_the_cli_exits_non_zero_without_traceback(tmp_path):
    for args in ([str(tmp_path / "nope")], [str(tmp_path), "-o", str(tmp_path / "x.json")]):
        if len(args) > 1:
            write_ok_job(tmp_path, "full", 0.3)
        done = subprocess.run([str(BIN / "recon-aggregate"), *args], capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 2, done.stderr
        assert "Traceback" not in done.stderr and "recon-aggregate: error:" in done.stderr


def test_status_json_of_a_job_that_is_still_running_counts_as_not_finished(tmp_path):
    job = write_ok_job(tmp_path / "sweep", "full", 0.3)
    doc = json.loads((job / "status.json").read_text())
    doc["status"] = "running"
    (job / "status.json").write_text(json.dumps(doc))
    (failed,) = load_sweep(tmp_path / "sweep").failed
    assert failed.error == "did not finish (status.json says 'running')"

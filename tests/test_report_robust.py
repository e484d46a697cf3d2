"""Verdicts robust to catastrophes, known answers: per-scene medians beside means, pooled
catastrophe rates, median differences; duplicate jobs merged into one row; rows on
different scene sets grouped, never cut to their intersection."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from eval.aggregate import load_sweep
from eval.report import ReportOptions, write_report
from eval.report import main as report_main
from eval.report.robust import ROBUST_COLUMNS, column_summaries
from eval.report.scene_sets import scene_groups
from eval.report.stats import paired_rate_difference, pooled_rate, summarise_median
from eval.rows import merge_duplicates
from recon.harness.layout import JobLayout
from recon.harness.outputs import write_metrics_csv, write_scene_metrics
from recon.harness.status import JobStatus, SceneStatus, write_status

CODE = "0.1.0+toy"
# Per method: objects' centroid error per scene (one object a scene); 9.5 m is a catastrophe.
OBJECTS = {"paper": [0.1, 0.2, 9.5], "phosa": [0.5, 0.6, 0.7],
           "ours": [0.15, 0.25, 0.35, 0.4, 0.5]}
PEOPLE = {"paper": [0.2, 0.6, 0.3], "phosa": [0.3, 0.3, 0.3],
          "ours": [0.2, 0.2, 0.2, 0.2, 0.2]}


def scene_metrics(method: str, k: int) -> dict[str, float]:
    obj, person = OBJECTS[method][k], PEOPLE[method][k]
    return {"trans_err_O_m": obj, "trans_err_H_m": person, "n_matched_O": 1,
            "n_catastrophes_O": int(obj > 1.0), "n_matched_H": 2,
            "n_catastrophes_H": int(person > 0.5), "depth_rel_err_O": 10.0 * obj,
            "trans_err_O_m[bench]": obj, "n_matched_O[bench]": 1,
            "n_catastrophes_O[bench]": int(obj > 1.0)}


def write_job(root: Path, folder: str, method: str, n_scenes: int,
              suite_scenes: int | None) -> Path:
    path = root / folder
    layout = JobLayout(path)
    (path / ".hydra").mkdir(parents=True)
    config = {"data": {"root": "/data/toy", "suite_scenes": suite_scenes},
              "method": {"name": method}, "ablation": {"name": "full"},
              "occlusion": {"iou_threshold": 0.0}, "optim": {"seed": 0, "threads": 1},
              "name": folder}
    (path / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    scenes = [f"s{k}" for k in range(n_scenes)]
    for k, name in enumerate(scenes):
        write_scene_metrics(layout, name, scene_metrics(method, k))
    write_metrics_csv(layout, scenes)
    write_status(layout.status, JobStatus(
        "ok", f"key-{method}-{suite_scenes}", CODE, method, "full", 0.0,
        scenes=tuple(SceneStatus(s, "ok", 1.0) for s in scenes)))
    return path


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("robust") / "multirun" / "toy"
    write_job(root, "method=paper", "paper", 3, 3)
    write_job(root, "method=phosa", "phosa", 3, 3)
    # ours three times: twice on the first 3 scenes, once on all 5 (same method, data, code)
    write_job(root, "method=ours", "ours", 3, 3)
    write_job(root, "ablation=full,method=ours", "ours", 3, 3)
    write_job(root, "data.suite_scenes=null", "ours", 5, None)
    return root


@pytest.fixture(scope="module")
def report(sweep_dir, tmp_path_factory) -> str:
    out = tmp_path_factory.mktemp("out") / "report.md"
    return write_report(sweep_dir, out, ReportOptions(pictures=0)).path.read_text()


def section(text: str, title: str) -> str:
    return text.split(title, 1)[1].split("\n## ", 1)[0]


def cells(part: str, label: str) -> list[str]:
    (line,) = [ln for ln in part.splitlines() if ln.startswith(f"| {label} |")]
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_three_scenes_0_1_0_2_9_5_give_mean_3_27_median_0_2_and_one_catastrophe_in_three():
    assert summarise_median([0.1, 0.2, 9.5]).value == pytest.approx(0.2)
    rate = pooled_rate([0, 0, 1], [1, 1, 1])
    assert rate.value == pytest.approx(100 / 3) and rate.n == 3
    assert 0.0 <= rate.low <= rate.value <= rate.high <= 100.0
    # pooled, not a mean of per-scene shares: 1 of 4 objects, not (0 + 1/3) / 2
    assert pooled_rate([0, 1], [1, 3]).value == pytest.approx(25.0)
    diff = paired_rate_difference([0, 0, 1], [1, 1, 1], [0, 0, 0], [1, 1, 1])
    assert diff.value == pytest.approx(-100 / 3)


def test_duplicate_jobs_merge_into_one_row_naming_the_merged_jobs(sweep_dir):
    sweep = load_sweep(sweep_dir)
    rows = merge_duplicates(sweep)
    assert len(sweep.jobs) == 5 and len(rows.jobs) == 3
    (ours,) = [j for j in rows.jobs if j.method == "ours"]
    assert ours.name == "data.suite_scenes=null"  # the one with the most scenes stands
    assert rows.merged[ours.name] == ("data.suite_scenes=null", "ablation=full,method=ours",
                                      "method=ours")
    assert ours.scene_names == {"s0", "s1", "s2", "s3", "s4"}
    table = rows.table[(rows.table["job"] == ours.name)
                       & (rows.table["metric"] == "trans_err_O_m")]
    assert sorted(table["scene"]) == ["s0", "s1", "s2", "s3", "s4"]  # each scene once
    assert rows.merge_notes == ()  # the merged jobs agree on their shared scenes


def test_merged_jobs_that_disagree_are_noted(tmp_path):
    root = tmp_path / "sweep"
    write_job(root, "a", "ours", 3, 3)
    b = write_job(root, "b", "ours", 3, 3)
    csv = (b / "metrics.csv").read_text().replace("0.15", "0.16", 1)
    (b / "metrics.csv").write_text(csv)
    rows = merge_duplicates(load_sweep(root))
    assert len(rows.jobs) == 1
    (note,) = rows.merge_notes
    assert "job `b` differs" in note and "1 scene x metric value" in note


def test_two_scene_sets_are_two_groups(sweep_dir):
    rows = merge_duplicates(load_sweep(sweep_dir))
    groups = scene_groups(rows, rows.jobs)
    assert [len(g.scenes) for g in groups] == [5, 3]
    assert [j.method for j in groups[0].jobs] == ["ours"]
    assert sorted(j.method for j in groups[1].jobs) == ["ours", "paper", "phosa"]
    assert groups[1].wider == {"data.suite_scenes=null": 5}


def test_table1b_has_medians_beside_means_and_pooled_catastrophes(sweep_dir, report):
    rows = merge_duplicates(load_sweep(sweep_dir))
    paper = next(j for j in rows.jobs if j.method == "paper")
    phosa = next(j for j in rows.jobs if j.method == "phosa")
    mean, median, rate = ROBUST_COLUMNS[5], ROBUST_COLUMNS[6], ROBUST_COLUMNS[7]
    n, s, _ = column_summaries(rows, [paper, phosa], mean, None)
    assert n == 3 and s[paper.name].value == pytest.approx(np.mean([0.1, 0.2, 9.5]))
    assert round(s[paper.name].value, 2) == 3.27
    _, s, _ = column_summaries(rows, [paper, phosa], median, None)
    assert s[paper.name].value == pytest.approx(0.2) and s[phosa.name].value == pytest.approx(0.6)
    _, s, tallies = column_summaries(rows, [paper, phosa], rate, None)
    assert s[paper.name].value == pytest.approx(100 / 3) and tallies[paper.name] == (1, 3)
    part = section(report, "## Table 1b")
    assert "**Scene set A: 5 scene(s) (s0, s1, s2, s3, s4)**" in part
    assert "**Scene set B: 3 scene(s) (s0, s1, s2)**" in part
    row = cells(part.split("Scene set B")[1], "paper / full / τ=0")
    assert row[6] == "3.27 [0.1, 9.5]"  # objects m, mean: the catastrophe carries it
    assert row[7] == "**0.2** [0.1, 9.5]"  # objects m, median: the lowest, in bold
    assert row[8].startswith("33.3 [") and row[8].endswith("(1/3)")
    assert cells(part.split("Scene set B")[1], "ours / full / τ=0 (on 3 of its 5 scenes)")


def test_table1_groups_by_scene_set_and_names_the_merged_jobs(report):
    part = section(report, "## Table 1: metrics per method")
    assert part.count("| *n (paired scenes)* |") == 2
    assert ("`ours / full / τ=0`: one row for 3 jobs with the same resolved method, data and "
            "code (`data.suite_scenes=null`, `ablation=full,method=ours`, `method=ours`); 5 "
            "scenes in all") in part
    assert part.count("| ours / full / τ=0 |") == 1


def test_table2_gives_the_median_difference_and_the_catastrophe_difference(report):
    part = section(report, "## Table 2").split("E-metrics, paired", 1)[0]
    row = cells(part, "paper")
    # ours - paper on s0..s2: objects 0.05, 0.05, -9.15 -> mean -3.02, median +0.05
    # columns 10-15: people mean, objects mean, people median, people catastrophes,
    # objects median, objects catastrophes; then the scenes
    assert row[11].startswith("-3.02 [") and row[11].endswith("(n=3)")
    assert row[14].startswith("+0.05 [") and row[14].endswith("(n=3)")
    assert row[15].startswith("-33.3 [") and row[15].endswith("(n=3)")  # objects, pp
    assert row[12] == "-0.1 [-0.4, 0] (n=3)"  # people: 0, -0.4, -0.1
    assert row[13].startswith("-16.7 [")  # people: 0 of 6 against 1 of 6
    assert row[16] == "3 common of 5 / 3"


def test_objects_by_category(report):
    part = section(report, "## Objects by category")
    assert "### `bench` (5 scene(s))" in part
    row = cells(part.split("Scene set B")[1], "paper / full / τ=0")
    assert row[2] == "**0.2** [0.1, 9.5]" and row[3].endswith("(1/3)")


def test_per_scene_table_says_where_ours_loses(report):
    part = section(report, "## Per scene: where ours wins and loses")
    assert "objects: ours better / tied / worse (1 cm ties) against paper / full / τ=0: " \
           "1 / 0 / 2; phosa / full / τ=0: 3 / 0 / 0" in part
    assert "people: ours better / tied / worse (1 cm ties) against paper / full / τ=0: " \
           "2 / 1 / 0; phosa / full / τ=0: 3 / 0 / 0" in part
    s0, s2, s4 = (cells(part, s) for s in ("s0", "s2", "s4"))
    # ours, paper, phosa: people then objects, then whom ours loses to
    assert s0 == ["s0", "**0.200**", "**0.200**", "0.300", "0.150", "**0.100**", "0.500",
                  "objects: paper"]
    assert s2[4:] == ["**0.350**", "9.500", "0.700", "–"]
    assert s4 == ["s4", "0.200", "–", "–", "0.500", "–", "–", "–"]  # only ours has s4


def test_the_per_scene_tie_is_the_reports_option(sweep_dir, tmp_path):
    """recon-report --tie 0.1: differences up to 10 cm tie (ours - paper, people: 0, -0.4,
    -0.1; objects: 0.05, 0.05, -9.15), and ours loses to nobody on s0 any more."""
    out = tmp_path / "report.md"
    assert report_main([str(sweep_dir), "-o", str(out), "--pictures", "0", "--tie", "0.1"]) == 0
    part = section(out.read_text(), "## Per scene: where ours wins and loses")
    assert "people: ours better / tied / worse (10 cm ties) against paper / full / τ=0: " \
           "1 / 2 / 0" in part
    assert "objects: ours better / tied / worse (10 cm ties) against paper / full / τ=0: " \
           "1 / 2 / 0" in part
    assert cells(part, "s0")[-1] == "–"
    assert report_main([str(sweep_dir), "-o", str(out), "--tie", "-1"]) == 2


def test_table1b_says_so_when_the_catastrophe_counts_are_all_empty():
    """A photo sweep's jobs write the count rows without values (no ground truth): Table 1b
    is the one-line note, not a table of n/a."""
    from types import SimpleNamespace

    import pandas as pd

    from eval.report.robust import robust_section

    table = pd.DataFrame({"job": "j", "metric": ["n_matched_H", "n_matched_O", "E_H-col"],
                          "value": [np.nan, np.nan, 3.0], "scene": "s0"})
    assert robust_section(SimpleNamespace(table=table)).startswith("No catastrophe counts")


def test_table1b_is_a_table_where_the_counts_have_values(report):
    assert "No catastrophe counts" not in section(report, "## Table 1b")

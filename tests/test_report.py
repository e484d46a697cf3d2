"""`recon-report` on a small sweep with known values: sections, Table 1 and Table 3 numbers,
"n/a", failures, pictures and plots, relative links, bad input."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from test_aggregate_support import FAILED_ERROR, PARTIAL_ERROR, job_name, make_sweep, write_ok_job

from eval.aggregate import load_sweep
from eval.forced_choice import read_responses
from eval.report import ReportOptions, main, write_report
from eval.report.document import representative_job
from eval.report.plots import average_curves

BIN = Path(sys.executable).parent
SECTIONS = ("## What was run", "## Table 1: metrics per method (paired)",
            "## Table 1 by scene kind", "## Table 2: `ours` against each baseline",
            "## Table 3: ablations against", "## τ sweep", "## Loss curves per stage",
            "## Gallery: the worst scenes per headline metric", "## Timings",
            "## Failed jobs and problems", "## Metric definitions")
FAST = ReportOptions(pictures=1, picture_size=64)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    sweep = make_sweep(root)
    report = write_report(sweep, root / "reports" / "example" / "report.md",
                          ReportOptions(pictures=2, picture_size=64))
    return sweep, report, report.path.read_text()


def row(text: str, label: str, section: str = "## Table 1") -> list[str]:
    """The cells of the table row whose first cell is ``label``, in ``section``."""
    part = text.split(section, 1)[1].split("\n## ", 1)[0]
    (line,) = [ln for ln in part.splitlines() if ln.startswith(f"| {label} |")]
    return [c.strip() for c in line.strip().strip("|").split("|")]


def boot(values: list[float], low: float = 0.0, high: float = math.inf) -> str:
    """The percentile bootstrap interval as the report prints it (naive reference)."""
    v = np.asarray(values, float)
    means = v[np.random.default_rng(0).integers(0, len(v), size=(2000, len(v)))].mean(1)
    a, b = np.percentile(means, [2.5, 97.5])
    return f"[{max(a, low):.3g}, {min(b, high):.3g}]"


def test_every_section_is_there_with_the_command_and_versions(built):
    _, _, text = built
    for section in SECTIONS:
        assert section in text, section
    assert ("recon-run -m data.root=/data/toy ablation=full,no_depth,no_collision "
            "occlusion.iou_threshold=0.1,0.3") in text
    assert "- jobs: 5 (3 ok, 1 partial, 1 failed)" in text
    assert "- τ (occlusion.iou_threshold): 0.1, 0.3" in text
    assert "- code version: 0.1.0+toy" in text and "| torch | 2.13.0+cpu |" in text
    assert "percentile bootstrap" in text
    # each job's row names the code that computed it (a sweep may merge jobs of several)
    head = text.split("## What was run", 1)[1].split("\n## ", 1)[0]
    job_rows = [ln for ln in head.splitlines()
                if ln.startswith("| `")]
    assert sum("| `0.1.0+toy` |" in ln for ln in job_rows) >= 3  # the three ok jobs at least


def test_table1_is_paired_with_n_bootstrap_intervals_and_the_best_bold(built):
    _, _, text = built
    table = text.split("## Table 1: metrics per method")[1].split("\n## ")[0]
    # Only the full jobs (τ 0.3 and 0.1) are compared; each column over common scenes.
    assert "no_depth" not in table
    assert row(text, "*n (paired scenes)*") == ["*n (paired scenes)*", "3", "3", "0", "2", "3",
                                               "3", "0", "0", "3"]
    cells = row(text, "ours / full / τ=0.3")
    # columns: label, E_H-col, E_H-depth, E_HO-col, E_HO-depth, PCDR, trans, rot, rot_sym, v2v
    assert cells[1] == f"**20** {boot([10, 20, 30], 0, 100)}"
    assert cells[2] == "**5** [5, 5]"
    assert cells[4] == f"**3** {boot([2, 4], 0, 100)}"  # s1 has no value: paired over s0, s2
    assert cells[3] == "n/a" and cells[7] == "n/a"  # never 0
    other = row(text, "ours / full / τ=0.1")
    assert other[4] == "**3** [3, 3]" and other[1] == f"22 {boot([12, 22, 32], 0, 100)}"
    assert cells[5] == f"**90** {boot([80, 90, 100], 0, 100)}"  # PCDR: higher is better
    assert boot([80, 90, 100], 0, 100).endswith("100]")  # clipped at 100, never above


def test_table3_gives_paired_deltas_and_the_automatic_proxy_score(built):
    sweep, report, text = built
    (line,) = [ln for ln in text.splitlines() if ln.startswith("| ours | 0.3 | no_depth |")]
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    assert cells[3] == "+30 [30, 30] (n=3)" and cells[7] == "-30 [-30, -30] (n=3)"
    assert cells[5] == "n/a"
    z = stats.norm.ppf(0.975)
    low = (1 + z * z / 6 - z * math.sqrt(z * z / 36)) / (1 + z * z / 3)  # Wilson, 3 of 3
    # Ground truth exists, so the judge decides by the ground-truth errors, never E-metrics.
    assert cells[12:17] == ["proxy:ground-truth", "100.0", f"[{100 * low:.1f}, 100.0]",
                          "3 (3/0/0)", "0.25"]
    partial = [ln for ln in text.splitlines() if ln.startswith("| ours | 0.1 | no_depth |")]
    assert "-14 [" in partial[0] and "(n=2)" in partial[0] and "| 2 (0/0/2) |" in partial[0]
    assert "AUTOMATIC" in text and "proxy judge, not people" in text
    assert "### Table 3a: the paper's ablations" in text and "No extra ablations" in text
    (responses,) = [f for f in report.files if f.suffix == ".csv"]
    read = read_responses(responses)
    assert len(read.responses) == 5 and not read.problems
    assert all(r.automatic and r.rater == "proxy:ground-truth" for r in read.responses)


def test_failed_job_and_failed_scene_are_named_with_their_errors(built):
    _, _, text = built
    section = text.split("## Failed jobs and problems")[1]
    assert f"| `{job_name('no_collision', 0.3)}` | {FAILED_ERROR} |" in section
    assert f"| `{job_name('no_depth', 0.1)}` | s2 | {PARTIAL_ERROR} |" in section


def test_every_picture_is_a_relative_link_to_an_existing_png(built):
    _, report, text = built
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert {Path(p).name for p in links} == {"tau_sweep.png", "loss_humans.png",
                                             "loss_joint.png", "scene_s0.png", "scene_s1.png",
                                             "scene_s2.png"}
    for link in links:
        assert not Path(link).is_absolute() and link.startswith("report_files/")
        png = report.path.parent / link
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", link
    assert "Stages without a loss curve to draw: detect." in text
    assert "terms ≤ 0 throughout, not drawn: occ_sil" in text


def test_timings_per_job_stage_and_scene(built):
    _, _, text = built
    cells = row(text, "ours / no_depth / τ=0.1", "## Timings")
    assert cells[1:] == ["partial", "11", "2.5", "0.25", "0.5", "1"]
    assert row(text, "s2", "## Timings") == ["s2", "3", "4", "4", "ours / no_depth / τ=0.3"]


def test_losses_are_averaged_with_a_stage_at_rest_holding_its_last_value():
    # the second scene's stage stopped at rest after two steps: its 0.0 holds
    curves = average_curves("joint", [{"a": [4.0, 2.0, 1.0], "b": []}, {"a": [2.0, 0.0]}])
    assert list(curves.terms) == ["a"] and curves.drawable() == ["a"]
    np.testing.assert_allclose(curves.terms["a"], [3.0, 1.0, 0.5])
    once = average_curves("humans", [{"total": [5.0]}, {"total": [3.0, 2.0, 1.0, 1.0]}])
    np.testing.assert_allclose(once.terms["total"], [4.0, 3.5, 3.0, 3.0])


def test_the_representative_job_is_full_at_the_tau_nearest_the_default(built):
    sweep, _, _ = built
    assert representative_job(load_sweep(sweep)).name == job_name("full", 0.3)


def test_one_tau_no_plot_and_a_rerun_drops_stale_files(tmp_path):
    sweep = tmp_path / "sweep"
    write_ok_job(sweep, "full", 0.3)
    write_ok_job(sweep, "no_depth", 0.3)
    first = write_report(sweep, options=FAST)
    assert first.path == sweep / "report.md"
    assert (sweep / "report_files" / "scene_s0.png").is_file()
    again = write_report(sweep, options=ReportOptions(pictures=0))
    text = again.path.read_text()
    assert "among the jobs with results (τ: 0.3): no τ plot." in text
    assert "No pictures" in text and not (sweep / "report_files" / "scene_s0.png").exists()
    assert "No job failed." in text
    assert load_sweep(sweep).problems == ()  # the report files are not taken for jobs


def test_a_malformed_stages_json_is_reported_and_the_report_still_written(tmp_path):
    sweep = tmp_path / "sweep"
    job = write_ok_job(sweep, "full", 0.3)
    (job / "scenes" / "s1" / "stages.json").write_text('[{"name": "joint"}]')
    report = write_report(sweep, options=ReportOptions(pictures=0))
    text = report.path.read_text()
    stages = job / "scenes" / "s1" / "stages.json"
    assert any(str(stages) in p and "KeyError" in p for p in report.problems)
    assert str(stages) in text.split("## Failed jobs and problems")[1]
    assert "loss_joint.png" in text


def test_bad_input_exits_non_zero_without_traceback(tmp_path, capsys):
    assert main([str(tmp_path / "nope")]) == 2
    assert "sweep folder not found" in capsys.readouterr().err
    write_ok_job(tmp_path / "sweep", "full", 0.3)
    assert main([str(tmp_path / "sweep"), "-o", str(tmp_path / "r.html")]) == 2
    assert "expected a .md file" in capsys.readouterr().err
    done = subprocess.run([str(BIN / "recon-report"), str(tmp_path / "nope")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "recon-report: error:" in done.stderr


def test_a_job_without_status_json_still_reports_from_its_folders(tmp_path):
    sweep = tmp_path / "sweep"
    job = write_ok_job(sweep, "full", 0.3)
    (job / "status.json").unlink()
    report = write_report(sweep, tmp_path / "my report.md", FAST)
    text = report.path.read_text()
    assert f"{job / 'status.json'}: missing" in text
    assert row(text, "ours / full / τ=0.3")[1] == f"20 {boot([10, 20, 30], 0, 100)}"
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert "my%20report_files/scene_s0.png" in links
    assert (tmp_path / "my report_files" / "scene_s0.png").is_file()


def test_tau_sweep_lines_are_paired_over_their_common_scenes(built):
    from eval.report.plots import tau_lines, tau_table

    sweep, _, text = built
    lines = tau_lines(load_sweep(sweep))
    assert list(lines) == ["ours / full", "ours / no_depth"]
    assert [j.tau for j in lines["ours / full"]] == [0.1, 0.3]
    table = tau_table(load_sweep(sweep))
    rows = {r.split("|")[3].strip(): r for r in table.splitlines() if "`" in r}
    e_h_col = 4  # the first metric column after sweep, τ and job
    assert rows[f"`{job_name('full', 0.1)}`"].split("|")[e_h_col].strip() == "22"
    assert rows[f"`{job_name('full', 0.3)}`"].split("|")[e_h_col].strip() == "20"
    # no_depth at 0.1 has two scenes: its line is paired over them (s0, s1), not all three
    assert rows[f"`{job_name('no_depth', 0.3)}`"].split("|")[e_h_col].strip() == "45"
    assert rows[f"`{job_name('no_depth', 0.1)}`"].split("|")[e_h_col].strip() == "3"
    assert table.strip() in text

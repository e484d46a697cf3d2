"""`recon-report` on a real tiny sweep: `recon-synth` makes one scene of each kind, two
`recon-run -m` sweeps write into one multirun folder (three methods, then an ablation of
ours), and the report is checked against the jobs' own metrics.csv: both commands, the
paired n of Table 1, the per-kind blocks, Table 2's proxy judge on ground-truth errors, the
gallery of the worst scenes, and that no interval of a percentage leaves [0, 100]."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent
KINDS = ("hh", "ho", "mixed", "occluded")
METHODS = ("independent", "phosa", "ours")
TABLE1 = ("E_H-col", "E_H-depth", "E_HO-col", "E_HO-depth", "PCDR", "trans_err_m",
          "rot_err_deg", "rot_err_sym_deg", "v2v_err_m")


def run(args: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    done = subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    work = tmp_path_factory.mktemp("sweep")
    env = {**os.environ, "RECON_CACHE_DIR": str(work / "cache"), "OMP_NUM_THREADS": "1"}
    run(["recon-synth", "--out", str(work / "suite"), "--seed", "0", "--count", "4"], work, env)
    common = ["+experiment=smoke", f"data.root={work / 'suite'}", "data.limit=4", "tracker=none"]
    run(["recon-run", "-m", *common, "method=" + ",".join(METHODS)], work, env)
    run(["recon-run", "-m", *common, "method=ours", "ablation=no_depth"], work, env)
    folder = work / "multirun" / "smoke"
    run(["recon-report", str(folder), "-o", str(work / "out" / "report.md"), "--pictures", "1",
         "--picture-size", "96"], work, env)
    return work, folder, (work / "out" / "report.md").read_text()


def metrics(job: Path) -> dict[str, dict[str, float]]:
    """scene -> metric -> value (NaN when not available)."""
    out: dict[str, dict[str, float]] = {}
    with (job / "metrics.csv").open() as fh:
        for r in csv.DictReader(fh):
            out.setdefault(r["scene"], {})[r["metric"]] = float(r["value"] or "nan")
    return out


def full_job(folder: Path, method: str) -> Path:
    (job,) = [p for p in folder.iterdir() if f"method={method}" in p.name
              and "ablation=" not in p.name]
    return job


def section(text: str, title: str) -> str:
    return text.split(title, 1)[1].split("\n## ", 1)[0]


def table_row(part: str, label: str) -> list[str]:
    (line,) = [ln for ln in part.splitlines() if ln.startswith(f"| {label} |")]
    return [c.strip() for c in line.strip().strip("|").split("|")]


def paired_n(folder: Path, metric: str, scenes: set[str] | None = None) -> int:
    tables = [metrics(full_job(folder, m)) for m in METHODS]
    common = [s for s in tables[0] if all(math.isfinite(t.get(s, {}).get(metric, math.nan))
                                          for t in tables)]
    return sum(scenes is None or s in scenes for s in common)


def kinds(work: Path) -> dict[str, str]:
    return {p.name: json.loads((p / "gt" / "scene.json").read_text())["meta"]["kind"]
            for p in (work / "suite").iterdir() if p.is_dir()}


def test_every_command_of_both_sweeps_is_listed(report):
    work, _, text = report
    head = section(text, "## What was run")
    assert "tracker=none method=ours ablation=no_depth\n" in head  # the last sweep
    assert re.search(r"recon-run -m .*method=independent,ours,phosa", head)  # the first
    assert "recon-report " in head and "--pictures 1" in head


def test_table1_is_paired_with_n_over_the_common_scenes(report):
    _, folder, text = report
    part = section(text, "## Table 1: metrics per method (paired)")
    n_row = table_row(part, "*n (paired scenes)*")
    assert n_row[1:] == [str(paired_n(folder, m)) for m in TABLE1]
    assert any(int(n) > 0 for n in n_row[1:])
    for method in METHODS:
        assert table_row(part, f"{method} / full / τ=0")
    assert "no_depth" not in part  # ablations go to Table 3


def test_one_block_per_scene_kind_paired_within_it(report):
    work, folder, text = report
    part = section(text, "## Table 1 by scene kind")
    by_kind = kinds(work)
    assert sorted(by_kind.values()) == sorted(KINDS)
    blocks = part.split("### Kind ")[1:]
    assert [b.split("`")[1] for b in blocks] == sorted(KINDS)
    for block in blocks:
        kind = block.split("`")[1]
        scenes = {s for s, k in by_kind.items() if k == kind}
        assert f"({len(scenes)} scene(s))" in block.splitlines()[0]
        n_row = table_row(block, "*n (paired scenes)*")
        assert n_row[1:] == [str(paired_n(folder, m, scenes)) for m in TABLE1]


def test_table2_judges_ours_against_each_baseline_on_ground_truth_errors(report):
    _, folder, text = report
    part = section(text, "## Table 2").split("E-metrics, paired", 1)[0]
    ours = metrics(full_job(folder, "ours"))
    for baseline in ("independent", "phosa"):
        cells = table_row(part, baseline)
        assert cells[5] == "proxy:ground-truth"  # never the E-metrics: there is ground truth
        theirs = metrics(full_job(folder, baseline))
        wins = ties = losses = 0
        for scene in ours:
            basis = [m for m in ("trans_err_m", "v2v_err_m")
                     if math.isfinite(ours[scene][m]) and math.isfinite(theirs[scene][m])]
            if not basis:
                continue
            a = sum(ours[scene][m] for m in basis) / len(basis)
            b = sum(theirs[scene][m] for m in basis) / len(basis)
            if abs(a - b) <= 1e-6:
                ties += 1
            elif a < b:
                wins += 1
            else:
                losses += 1
        n = wins + ties + losses
        assert n > 0 and cells[8] == f"{n} ({wins}/{ties}/{losses})"
        assert cells[6] == f"{100 * (wins + ties / 2) / n:.1f}"
    assert "No user study given" in section(text, "## Table 2")


def test_gallery_shows_the_worst_scene_per_headline_metric(report):
    work, folder, text = report
    part = section(text, "## Gallery")
    ours = metrics(full_job(folder, "ours"))
    for metric, worst in (("v2v_err_m", max), ("trans_err_m", max), ("PCDR", min)):
        have = {s: v[metric] for s, v in ours.items() if math.isfinite(v[metric])}
        if not have:
            continue
        value = worst(have.values())
        scene = min(s for s, v in have.items() if v == value)
        assert f"| {metric} | 1 | {scene} | {kinds(work)[scene]} |" in part
        assert (work / "out" / "report_files" / f"scene_{scene}.png").is_file()
        assert f"![{scene}: init, final and ground truth](report_files/scene_{scene}.png)" in part


def test_no_interval_of_a_percentage_leaves_0_100(report):
    _, _, text = report
    checked = 0
    tables, current = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            current.append(line)
        elif current:
            tables, current = [*tables, current], []
    for lines in tables:
        head = [c.strip() for c in lines[0].strip("|").split("|")]
        for line in lines[2:]:
            cells = [c.strip() for c in line.strip("|").split("|")]
            for name, value in zip(head, cells, strict=False):
                percent = ("(%)" in name and not name.startswith("Δ")) or "Wilson" in name
                for low, high in re.findall(r"\[(-?[\d.e+-]+), (-?[\d.e+-]+)\]", value):
                    if percent:
                        assert 0 <= float(low) <= float(high) <= 100, (name, value)
                        checked += 1
    assert checked > 0


def test_the_ablation_is_in_the_paper_block(report):
    _, _, text = report
    part = section(text, "## Table 3")
    paper = part.split("### Table 3a")[1].split("### Table 3b")[0]
    assert "| ours | 0 | no_depth |" in paper and "proxy:ground-truth" in paper


def test_table2_gives_the_e_metrics_as_paired_differences(report):
    """Below Table 2: ours − baseline per scene for each E-metric, its mean (the naive paired
    mean over the scenes where both have a value) and the count."""
    _, folder, text = report
    part = section(text, "## Table 2").split("E-metrics, paired", 1)[1]
    ours = metrics(full_job(folder, "ours"))
    checked = 0
    for baseline in ("independent", "phosa"):
        cells = table_row(part, baseline)
        theirs = metrics(full_job(folder, baseline))
        for k, m in enumerate(("E_H-col", "E_H-depth", "E_HO-col", "E_HO-depth")):
            d = [ours[s][m] - theirs[s][m] for s in ours if s in theirs
                 and math.isfinite(ours[s].get(m, math.nan))
                 and math.isfinite(theirs[s].get(m, math.nan))]
            cell = cells[2 + k]
            if not d:
                assert cell == "n/a"
                continue
            mean = float(cell.split(" ")[0])
            assert mean == pytest.approx(sum(d) / len(d), rel=5e-3, abs=5e-3), (baseline, m)
            assert cell.endswith(f"(n={len(d)})")
            checked += 1
    assert checked >= 2

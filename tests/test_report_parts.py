"""Parts of the report with known answers: bounded intervals, the ablation blocks, loss-plot
colours and axis floor, the gallery's order and the picture colours."""

from __future__ import annotations

import colorsys
import shutil

import numpy as np
import yaml
from test_aggregate_support import job_name, write_ok_job

from eval.aggregate import load_sweep
from eval.forced_choice import wilson_interval
from eval.report import ReportOptions, write_report
from eval.report.pictures import METHOD_HUES, gt_rgb, method_rgb, worst_scenes
from eval.report.plots import StageCurves, loss_floor, term_colours
from eval.report.stats import summarise
from recon.categories import (
    BACKGROUND_MAX_SATURATION,
    CATEGORIES,
    PALETTE_SATURATION,
    category_rgb,
    person_rgb,
)


def test_bootstrap_interval_of_a_percentage_stays_in_0_100_where_t_does_not():
    values = [0.0, 100.0, 100.0]  # the t-interval: 66.7 ± 143, far outside [0, 100]
    s = summarise(values, (0.0, 100.0))
    assert 0.0 <= s.low <= s.mean <= s.high <= 100.0
    assert s.mean == np.mean(values) and s.n == 3
    # For a large sample the bootstrap agrees with the normal interval of the mean.
    rng = np.random.default_rng(1)
    x = rng.normal(10.0, 2.0, 400)
    big = summarise(x)
    half = 1.96 * x.std(ddof=1) / np.sqrt(len(x))
    assert abs((big.high - big.low) / 2 - half) < 0.15 * half
    assert not summarise([5.0]).has_interval and summarise([]).n == 0


def test_wilson_interval_stays_in_0_1():
    for k, n in ((0, 1), (1, 1), (3, 3), (2, 5)):
        low, high = wilson_interval(k, n)
        assert 0.0 <= low <= k / n <= high <= 1.0


def test_ablations_fall_into_paper_and_extra_blocks_by_config_group_else_by_name(tmp_path):
    sweep = tmp_path / "sweep"
    write_ok_job(sweep, "full", 0.3)
    base = write_ok_job(sweep, "no_depth", 0.3)
    for name, group in (("no_pair_depth", None), ("no_occ_sil", "extra")):
        copy = sweep / f"ablation={name},occlusion.iou_threshold=0.3"
        shutil.copytree(base, copy)
        config = yaml.safe_load((copy / ".hydra" / "config.yaml").read_text())
        config["ablation"] = {"name": name, **({"group": group} if group else {})}
        (copy / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    text = write_report(sweep, tmp_path / "r.md", ReportOptions(pictures=0)).path.read_text()
    paper = text.split("### Table 3a")[1].split("### Table 3b")[0]
    extra = text.split("### Table 3b")[1].split("\n## ")[0]
    assert "| ours | 0.3 | no_depth |" in paper
    assert "no_pair_depth" not in paper and "no_occ_sil" not in paper
    assert "| ours | 0.3 | no_pair_depth |" in extra  # not in the paper's list
    assert "| ours | 0.3 | no_occ_sil |" in extra  # its config says extra
    assert load_sweep(sweep).job(job_name("no_depth", 0.3)).group is None


def test_loss_plot_colours_are_distinct_and_a_tiny_value_does_not_set_the_axis():
    terms = ["total", "h_collision", "h_depth", "ho_depth", "occ_sil", "reprojection"]
    colours = term_colours(terms)
    assert len(set(colours.values())) == len(terms)
    curves = StageCurves("joint", {"total": np.array([10.0, 5.0, 1e-16]),
                                   "h_collision": np.array([2.0, 1.0, 0.5])}, 1)
    assert loss_floor(curves) == 10.0 * 1e-6  # six decades under the largest value


def test_gallery_orders_scenes_from_the_worst(tmp_path):
    sweep_dir = tmp_path / "sweep"
    write_ok_job(sweep_dir, "full", 0.3)
    sweep = load_sweep(sweep_dir)
    entries = worst_scenes(sweep, sweep.jobs[0], 2, ("trans_err_m", "PCDR", "E_HO-depth"))
    got = [(e.metric, e.scene, e.rank) for e in entries]
    # trans 0.1/0.2/0.3 -> s2, s1; PCDR 80/90/100 (higher is better) -> s0, s1;
    # E_HO-depth 2/None/4 -> s2, s0 (no value in s1).
    assert got == [("trans_err_m", "s2", 1), ("trans_err_m", "s1", 2), ("PCDR", "s0", 1),
                   ("PCDR", "s1", 2), ("E_HO-depth", "s2", 1), ("E_HO-depth", "s0", 2)]


def saturation(rgb) -> float:
    return colorsys.rgb_to_hsv(*(c / 255 for c in rgb))[1]


def test_picture_colours_are_not_the_images_palette():
    image = [category_rgb(c) for c in CATEGORIES] + [person_rgb(k) for k in range(4)]
    ours = [method_rgb(m, k) for m in [*METHOD_HUES, "other"] for k in (0, 1)]
    ours += [gt_rgb(0), gt_rgb(1)]
    for colour in ours:
        s = saturation(colour)
        assert abs(s - PALETTE_SATURATION) > 0.2 and s > BACKGROUND_MAX_SATURATION + 0.2
        assert colour not in image
    assert len({method_rgb(m) for m in METHOD_HUES}) == len(METHOD_HUES)


def test_table2_carries_the_peoples_tally_of_a_study(tmp_path):
    from test_study_support import make_two_runs

    from eval.report.versus import study_section
    from eval.study.build import BuildSettings, build_study
    from eval.study.runs import read_run
    from eval.study.store import DB_FILE, AnswerStore

    ours, base = make_two_runs(tmp_path, ["s1", "s2"])
    study = tmp_path / "study"
    build_study([(read_run(ours), read_run(base))], study,
                BuildSettings(catch_rate=0.0, seed=0, size=32))
    assert "no answers stored yet" in study_section((str(study),))
    key = yaml.safe_load((study / "key.json").read_text())["trials"]
    store = AnswerStore(study / DB_FILE)
    for trial, entry in key.items():  # always for "coherent/full"
        store.add("ann", trial, "left" if entry["left"] == "coherent/full" else "right", 900)
    store.close()
    text = study_section((str(study),))
    assert "| coherent/full vs independent | people | 1 | 2 | 2 | 0 | 0 | 100.0 |" in text

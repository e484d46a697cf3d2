"""Building studies from runs and sweeps, the fallback painter, and the CLI's error paths."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pandas as pd
import pytest
from test_study_support import make_run, make_two_runs, tiny_scene

from eval import forced_choice
from eval.study import cli
from eval.study.build import (
    BROKEN_SCALE,
    BuildSettings,
    broken_scene,
    build_study,
    plan_trials,
)
from eval.study.runs import read_run, sweep_pairs
from recon.errors import ReconError

SCENES = ["s1", "s2", "s3", "s4", "s5"]  # 5 real trials + 2 catch trials


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("build")
    ours, base = make_two_runs(root, SCENES)
    study = root / "study"
    build_study([(read_run(ours), read_run(base))], study,
                BuildSettings(catch_rate=0.4, seed=5, size=48))
    return root, study, json.loads((study / "key.json").read_text())["trials"]


def _png(study, trial, name):
    return cv2.imread(str(study / "public" / "trials" / trial / f"{name}.png"))


def test_trials_pair_every_scene_with_balanced_sides_and_catch_trials(built):
    _, study, key = built
    real = {t: v for t, v in key.items() if not v["catch"]}
    catch = {t: v for t, v in key.items() if v["catch"]}
    assert sorted(v["scene"] for v in real.values()) == SCENES
    assert all({v["left"], v["right"]} == {"coherent/full", "independent"}
               for v in real.values())
    assert sum(v["left"] == "coherent/full" for v in real.values()) == 3  # ceil(5 / 2)
    assert sorted(v["catch"].split("-")[0] for v in catch.values()) == ["broken", "identical"]
    info = json.loads((study / "study.json").read_text())
    assert (info["trials"], info["catch_trials"], info["seed"]) == (7, 2, 5)
    assert info["reference"] == "coherent/full"
    for trial, entry in catch.items():
        left, right = _png(study, trial, "left"), _png(study, trial, "right")
        assert entry["left"] == entry["right"]
        if entry["catch"] == "identical":
            assert np.array_equal(left, right)
            continue
        assert not np.array_equal(left, right)
        # The unbroken side's overlay is that run's overlay in the real trial (its side view
        # differs: it shares the framing with the broken side, which is larger).
        good = right if entry["catch"] == "broken-left" else left
        same = next(t for t, v in real.items() if v["scene"] == entry["scene"])
        side = "left" if real[same]["left"] == entry["left"] else "right"
        width = _png(study, trial, "input").shape[1]
        assert np.array_equal(good[:, :width], _png(study, same, side)[:, :width])


def test_public_folder_reveals_no_method(built):
    root, study, key = built
    public_text = b"".join(p.read_bytes() for p in (study / "public").rglob("*")
                           if p.is_file() and p.suffix != ".png")
    for secret in (b"coherent", b"independent", str(root).encode(), b"broken", b"identical"):
        assert secret not in public_text
    manifest = json.loads((study / "public" / "trials.json").read_text())
    assert sorted(t["id"] for t in manifest["trials"]) == sorted(key)
    assert set(manifest["trials"][0]) == {"id", "input", "left", "right"}


def test_same_seed_same_plan_and_scene_choice(built, tmp_path):
    root, _, key = built
    a, b = read_run(root / "ours"), read_run(root / "base")
    trials, _ = plan_trials([(a, b)], BuildSettings(catch_rate=0.4, seed=5))
    assert {t: (s.scene, s.left.label, s.right.label, s.catch)
            for t, s in trials.items()} == {
        t: (v["scene"], v["left"], v["right"], v["catch"]) for t, v in key.items()}
    other, _ = plan_trials([(a, b)], BuildSettings(catch_rate=0.4, seed=6))
    assert [(s.scene, s.left.label) for s in other.values()] != [
        (s.scene, s.left.label) for s in trials.values()]
    two, _ = plan_trials([(a, b)], BuildSettings(catch_rate=0, scenes=("s2", "s4")))
    assert sorted(s.scene for s in two.values()) == ["s2", "s4"]
    with pytest.raises(ReconError, match="no common scenes"):
        plan_trials([(a, b)], BuildSettings(scenes=("nope",)))
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "responses.sqlite").write_bytes(b"")
    with pytest.raises(ReconError, match="not empty"):
        build_study([(a, b)], tmp_path / "used", BuildSettings())


def test_sweep_reference_against_every_other_job(tmp_path):
    sweep = tmp_path / "sweep"
    make_run(sweep / "0", ["s1", "s2"], 0.0, {"status": "ok", "method": "m", "ablation": "full"})
    make_run(sweep / "1", ["s1", "s2"], 0.2, {"status": "ok", "method": "m",
                                              "ablation": "no_depth"})
    make_run(sweep / "2", ["s2"], 0.4, {"status": "ok", "method": "m", "ablation": "no_col"})
    make_run(sweep / "3", ["s1"], 0.1, {"status": "failed", "method": "m", "ablation": "x"})
    reference, others, notes = sweep_pairs(sweep, "full")
    assert reference.label == "full" and reference.path.name == "0"
    assert [(o.label, o.scenes) for o in others] == [("no_depth", ("s1", "s2")),
                                                     ("no_col", ("s2",))]
    assert len(notes) == 1 and "job 3" in notes[0]
    with pytest.raises(ReconError, match="reference ablation"):
        sweep_pairs(sweep, "everything")
    assert cli.main(["build", "--sweep", str(sweep), "--out", str(tmp_path / "st"),
                     "--catch-rate", "0", "--size", "40"]) == 0
    key = json.loads((tmp_path / "st" / "key.json").read_text())["trials"]
    pairs = sorted((v["scene"], *sorted((v["left"], v["right"]))) for v in key.values())
    assert pairs == [("s1", "full", "no_depth"), ("s2", "full", "no_col"),
                     ("s2", "full", "no_depth")]


def test_run_label_falls_back_to_folder_name(tmp_path):
    run = read_run(make_run(tmp_path / "plain-run", ["s1"], 0.0, None))
    assert (run.label, run.scenes) == ("plain-run", ("s1",))
    (tmp_path / "plain-run" / "status.json").write_text("{oops")
    with pytest.raises(ReconError, match="not valid JSON"):
        read_run(tmp_path / "plain-run")


def test_broken_scene_scales_one_instance_about_its_centre():
    scene = tiny_scene(0.0, seed=0)
    broken = broken_scene(scene, 1)
    before, after = scene.instances[1].vertices, broken.instances[1].vertices
    assert np.ptp(after, axis=0) == pytest.approx(BROKEN_SCALE * np.ptp(before, axis=0))
    assert np.array_equal(broken.instances[0].vertices, scene.instances[0].vertices)


def test_proxy_command_and_tally_of_csv(built, tmp_path, capsys):
    _, study, key = built
    real = {t: v for t, v in key.items() if not v["catch"]}
    scenes = sorted(v["scene"] for v in real.values())
    ours = pd.DataFrame({"scene": scenes, "metric": "E_H-col", "value": 1.0})
    base = pd.DataFrame({"scene": scenes, "metric": "E_H-col", "value": [2.0, 2.0, 1.0, 0.0, 3]})
    ours.to_csv(tmp_path / "ours.csv", index=False)
    base.to_parquet(tmp_path / "base.parquet")
    out = tmp_path / "proxy.csv"
    assert cli.main(["proxy", str(study), "--metrics", f"coherent/full={tmp_path / 'ours.csv'}",
                     f"independent={tmp_path / 'base.parquet'}", "-o", str(out)]) == 0
    parsed = forced_choice.read_responses(out)
    assert not parsed.problems and len(parsed.responses) == len(real)
    capsys.readouterr()
    assert cli.main(["tally", str(out), "--reference", "coherent/full"]) == 0
    table = capsys.readouterr().out
    # Ours wins s1, s2, s5 (lower), ties s3, loses s4.
    assert "| coherent/full vs independent | proxy:E-metrics (automatic) | 1 | 5 | 3 | 1 | 1 " \
        "| 70.0 |" in table


def test_export_to_stdout_of_an_unanswered_study(built, capsys):
    _, study, _ = built
    assert cli.main(["export", str(study), "-o", "-"]) == 0
    assert capsys.readouterr().out.strip() == ",".join(forced_choice.COLUMNS)


@pytest.mark.parametrize("argv, message", [
    (["build", "--a", "/nonexistent/a", "--b", "/nonexistent/b", "--out", "/tmp/x"],
     "run folder not found"),
    (["build", "--out", "/tmp/x"], "give --a RUN_A and --b RUN_B"),
    (["serve", "/nonexistent/study"], "not a study folder"),
    (["tally", "/nonexistent/r.csv"], "file not found"),
    (["export", "/nonexistent/study"], "not a study folder"),
])
def test_cli_errors_are_one_line_without_traceback(argv, message, capsys):
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_bad_port_and_no_common_scenes(tmp_path):
    a = make_run(tmp_path / "a", ["s1"], 0.0, {"method": "a"})
    b = make_run(tmp_path / "b", ["s2"], 0.0, {"method": "b"})
    for argv, code, message in [
            (["serve", str(tmp_path), "--port", "70000"], 2, "not a port number"),
            (["build", "--a", str(a), "--b", str(b), "--out", str(tmp_path / "s")], 1,
             "no common scenes")]:
        proc = subprocess.run([sys.executable, "-m", "eval.study.cli", *argv],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == code and message in proc.stderr
        assert "Traceback" not in proc.stderr


def test_trial_panel_is_the_renderers_views_side_by_side():
    from eval.study import views
    from recon.render import scene_views

    scene = tiny_scene(0.0, seed=0)
    pictures = scene_views(scene, size=64)
    panel = views.trial_panel(scene, 64, ("overlay", "top"))
    overlay, top = pictures["overlay"], pictures["top"]  # (48, 64) and (64, 64)
    assert panel.shape == (64, round(64 * 64 / 48) + views.GAP_PX + 64, 3)
    assert np.array_equal(panel[:, -64:], top)
    assert np.all(panel[:, 85:85 + views.GAP_PX] == 255)
    assert overlay.shape[:2] == (48, 64)
    with pytest.raises(ReconError, match="expected some of"):
        views.trial_panel(scene, 64, ("front",))


def test_serve_on_a_busy_port_is_a_clear_error(built, capsys):
    import socket

    _, study, _ = built
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert cli.main(["serve", str(study), "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{port}" in err and "Traceback" not in err

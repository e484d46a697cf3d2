"""recon-study screenshot: the first real trial page as a PNG, the study's responses untouched."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_study_support import make_two_runs

from eval.study import cli
from eval.study.build import BuildSettings, build_study
from eval.study.runs import read_run
from eval.study.screenshot import CHROMIUM
from eval.study.store import DB_FILE

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(),
                                reason="needs Debian's chromium: apt-get install -y chromium")


def test_screenshot_shows_a_trial_and_leaves_the_responses_alone(tmp_path: Path):
    pytest.importorskip("playwright.sync_api")
    import cv2

    ours, base = make_two_runs(tmp_path, ["s1", "s2"])
    study = tmp_path / "study"
    build_study([(read_run(ours), read_run(base))], study, BuildSettings(seed=1, size=64))
    out = tmp_path / "shot.png"
    assert cli.main(["screenshot", str(study), "-o", str(out)]) == 0
    image = cv2.imread(str(out))
    assert image is not None and image.shape[1] == 1400 and image.shape[0] >= 600
    # the trial's pictures are on the page: not a blank page of the background colour
    assert (np.abs(image.astype(int) - image[0, 0].astype(int)).sum(-1) > 60).mean() > 0.02
    assert not (study / DB_FILE).exists()


def test_screenshot_of_a_folder_that_is_no_study(tmp_path: Path, capsys):
    assert cli.main(["screenshot", str(tmp_path), "-o", str(tmp_path / "x.png")]) == 1
    assert "not a study folder" in capsys.readouterr().err

"""A real photo end to end: scikit-image's public-domain ``astronaut()`` (one person; no
object of the eight categories is in the photo, so the scene is person-only), a boxes file
written here -> `recon-prepare` -> `recon-run data=photos` (+experiment=smoke) -> an ok
status, the reconstruction drawn over the photo, finite metrics without ground truth."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent
PERSON_BOX = [15, 10, 368, 512]  # Eileen Collins, head to the bottom edge (suit cut off)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from skimage import data

    work = tmp_path_factory.mktemp("photo")
    env = {**os.environ, "RECON_CACHE_DIR": str(work / "cache"),
           "RECON_CODE_VERSION": "0.1.0+photos-e2e"}
    Image.fromarray(data.astronaut()).save(work / "astronaut.jpg", quality=92)
    (work / "boxes.json").write_text(json.dumps([{"category": "person",
                                                  "bbox": PERSON_BOX}]))
    scene = work / "photos" / "astronaut"
    done = subprocess.run([str(BIN / "recon-prepare"), str(work / "astronaut.jpg"), "--out",
                           str(scene), "--boxes", str(work / "boxes.json")], cwd=work,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([str(BIN / "recon-run"), "+experiment=smoke", "data=photos",
                           f"data.root={work / 'photos'}", "tracker=none",
                           "hydra.run.dir=job"], cwd=work, env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return work, scene, work / "job"


def test_the_job_is_ok_and_the_person_is_placed_over_the_mask(run):
    from recon.render.shaded import shade
    from recon.scene import decode_mask
    from recon.scene_io import read_scene

    work, scene, job = run
    status = json.loads((job / "status.json").read_text())
    assert status["status"] == "ok" and status["scenes"]["astronaut"]["status"] == "ok"
    result = read_scene(job / "scenes" / "astronaut" / "result")
    assert result.camera.f == 512.0 and len(result.humans()) == 1 and not result.objects()
    person = result.humans()[0]
    assert np.isfinite(person.vertices).all() and (person.vertices[:, 2] > 0.1).all()
    picture = shade([person.vertices], [person.faces], result.camera,
                    colours=[(80, 200, 120)], background=result.image, alpha=0.6,
                    return_ids=True)
    Image.fromarray(picture.image).save(work / "picture.png")
    drawn = picture.instance == 0
    entries = json.loads((scene / "detections.json").read_text())
    mask = decode_mask(entries[0]["segmentation"])
    assert (drawn & mask).sum() / (drawn | mask).sum() > 0.4
    assert (work / "picture.png").stat().st_size > 10_000


def test_metrics_are_written_without_ground_truth_and_are_finite(run):
    _, _, job = run
    with (job / "metrics.csv").open() as fh:
        rows = {r["metric"]: r["value"] for r in csv.DictReader(fh) if r["scene"] == "astronaut"}
    assert {"E_H-col", "E_HO-col", "E_H-depth", "E_HO-depth"} <= set(rows)
    values = {k: float(v) for k, v in rows.items() if v != ""}
    assert all(math.isfinite(v) for v in values.values())
    # one person and no object: no pair to score, so the E-metrics are empty, not made up
    assert values["n_pairs_H"] == 0.0 and values["n_pairs_HO"] == 0.0
    assert rows["E_H-col"] == "" and rows["trans_err_m"] == ""  # no ground truth either
    stages = json.loads((job / "scenes" / "astronaut" / "stages.json").read_text())
    losses = [v for s in stages for h in s["history"].values() for v in h]
    assert losses and all(math.isfinite(v) for v in losses)

"""A real photo end to end: scikit-image's public-domain ``astronaut()`` (one person; no
object of the eight categories is in the photo, so the scene is person-only), a boxes file
written here -> `recon-prepare` -> `recon-run data=photos` (+experiment=smoke) -> an ok
status, the reconstruction drawn over the photo, finite metrics without ground truth.

Beside it, a benchmark image of people in front of a bench (``recon-synth --kind occluded``)
goes the same photo path — its image and its instances' boxes only, the ground truth left
behind — so that the E-metrics have pairs to score."""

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


def prepare(work: Path, env: dict, image: Path, out: Path, boxes: Path) -> None:
    done = subprocess.run([str(BIN / "recon-prepare"), str(image), "--out", str(out),
                           "--boxes", str(boxes)], cwd=work, env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr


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
    prepare(work, env, work / "astronaut.jpg", scene, work / "boxes.json")
    done = subprocess.run([str(BIN / "recon-synth"), "--out", str(work / "synth"), "--seed",
                           "0", "--count", "1", "--kind", "occluded", "--version", "v1"],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    (synth,) = (work / "synth").iterdir()
    gt = json.loads((synth / "gt" / "scene.json").read_text())
    boxes = [{"category": i["category"], "bbox": i["bbox"]} for i in gt["instances"]]
    assert {b["category"] for b in boxes} == {"person", "bench"}
    (work / "synth_boxes.json").write_text(json.dumps(boxes))
    prepare(work, env, synth / "image.png", work / "photos" / "bench", work / "synth_boxes.json")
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
    assert status["status"] == "ok"
    assert {n: s["status"] for n, s in status["scenes"].items()} == \
        {"astronaut": "ok", "bench": "ok"}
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


def test_people_and_an_object_get_finite_e_metrics_without_ground_truth(run):
    _, _, job = run
    with (job / "metrics.csv").open() as fh:
        rows = {r["metric"]: r["value"] for r in csv.DictReader(fh) if r["scene"] == "bench"}
    assert float(rows["n_pairs_HO"]) >= 1.0
    for name in ("E_HO-col", "E_HO-depth", "E_HO-col_init", "HO-pen_cm"):
        assert math.isfinite(float(rows[name])), name
    assert rows["PCDR"] == "" and rows["trans_err_m"] == ""  # ground truth never read

"""Silhouette initialiser: anny drawn in perspective from its full mesh (an independent
drawing from the fitter's weak-perspective proxy) is recovered: preset, image position,
depth and the silhouette overlap."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import torch

from recon.bodies import BodyParams, load_body_model, pose_preset
from recon.inputs.humans_json import read_humans, write_humans
from recon.inputs.silhouette_init import fit_silhouette, rotation
from recon.scene import Camera, mask_bbox

CAMERA = Camera.default(640, 480)


@pytest.fixture(scope="module")
def model():
    torch.set_num_threads(1)
    return load_body_model("anny", device="cpu")


def _drawn(model, preset: str, yaw_deg: float, translation) -> np.ndarray:
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=model.pose_from_dict(pose_preset(preset))),
                                proxy=False)
    verts = body.vertices[0].numpy() @ rotation(math.radians(yaw_deg), 0.0).T + translation
    uv = CAMERA.project(verts)
    mask = np.zeros((CAMERA.height, CAMERA.width), np.uint8)
    for tri in np.round(uv[model.faces.numpy()] * 8).astype(np.int32):  # the faces' union
        cv2.fillConvexPoly(mask, tri, 1, shift=3)
    return mask.astype(bool)


@pytest.mark.parametrize(("preset", "yaw", "translation"), [
    ("walking", -60.0, (-0.5, 0.0, 5.0)), ("sitting", 30.0, (0.3, 0.2, 4.0))])
def test_recovers_preset_position_and_depth(model, preset, yaw, translation):
    mask = _drawn(model, preset, yaw, np.array(translation))
    human = fit_silhouette(model, mask, mask_bbox(mask), CAMERA, "h0", 0.9)
    assert human.extra["preset"] == preset and human.extra["init"] == "silhouette"
    assert human.extra["silhouette_iou"] > 0.8
    assert abs(human.extra["yaw_deg"] - yaw) < 25
    t = np.array(human.camera.translation(CAMERA.f))
    assert t[2] == pytest.approx(translation[2], rel=0.1)
    root = CAMERA.project(t[None])[0]
    assert np.linalg.norm(root - CAMERA.project(np.array([translation]))[0]) < 12
    assert human.phenotype == dict.fromkeys(model.phenotype_names, 0.5)
    assert human.pose == pose_preset(preset) and human.score == 0.9


def test_a_person_cut_by_the_border_is_fitted_by_what_is_in_view(model, tmp_path):
    mask = _drawn(model, "standing", 0.0, np.array([0.0, 0.9, 2.2]))  # legs below the frame
    assert mask[-1].any()
    human = fit_silhouette(model, mask, mask_bbox(mask), CAMERA, "h0")
    assert human.extra["silhouette_iou"] > 0.7
    assert human.camera.translation(CAMERA.f)[2] == pytest.approx(2.2, rel=0.15)
    write_humans(tmp_path / "humans.json", [human], CAMERA.width, CAMERA.height)
    back, _ = read_humans(tmp_path / "humans.json")  # a valid recon-humans/1 entry
    assert back[0].camera.sigma == pytest.approx(human.camera.sigma, rel=1e-5)

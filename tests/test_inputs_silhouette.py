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


def test_legs_cut_by_the_top_edge_are_a_whole_body_running_out_of_the_picture(model):
    """A walker's legs at 1 m, the body above the frame's top edge: the fit is a larger body
    than the box, its feet at the box's bottom, at the true depth. Without the starts for a
    cut person the search settles on a sitting body shrunk into the legs' box, 22 % too far."""
    from recon.inputs.silhouette_init import SilhouetteSettings

    mask = _drawn(model, "walking", 0.0, np.array([0.0, -0.7, 1.0]))
    box = mask_bbox(mask)
    assert mask[0].any() and not mask[-1].any()
    human = fit_silhouette(model, mask, box, CAMERA, "h0")
    assert human.extra["cut_by"] == ["top"]
    assert human.extra["preset"] == "walking" and human.extra["silhouette_iou"] > 0.75
    assert human.camera.translation(CAMERA.f)[2] == pytest.approx(1.0, rel=0.1)
    shrunk = fit_silhouette(model, mask, box, CAMERA, "h0", settings=SilhouetteSettings(
        cut_scales=()))
    assert shrunk.extra["silhouette_iou"] < human.extra["silhouette_iou"] - 0.1
    assert shrunk.camera.translation(CAMERA.f)[2] > 1.15


def test_cut_edges_are_the_edges_a_box_meets():
    from recon.inputs.silhouette_init import cut_edges

    assert cut_edges((10, 0, 50, 90), (100, 200)) == ("top",)
    assert cut_edges((0, 5, 199.5, 100), (100, 200)) == ("bottom", "left", "right")
    assert cut_edges((2, 2, 198, 98), (100, 200)) == ()


def test_the_drawn_silhouette_is_the_union_of_all_faces(model):
    """The fast drawing (front faces, one by one) against a naive point-in-triangle test of
    every face at every pixel centre: the same pixels up to a one-pixel rim (OpenCV fills
    the pixels a triangle's edge touches)."""
    from recon.inputs.silhouette_init import Silhouettes, SilhouetteSettings

    with torch.no_grad():
        pose = model.pose_from_dict(pose_preset("riding"))  # folded: faces overlap a lot
        verts = model.articulate(BodyParams(pose=pose), full=False).proxy_vertices.numpy()
    faces = model.proxy_faces.numpy()
    box = (100.0, 50.0, 300.0, 450.0)
    sil = Silhouettes(verts.astype(np.float64), faces, np.zeros((480, 640), bool), box,
                       SilhouetteSettings(work_side=96))
    params = (math.log(300.0), 200.0, 250.0, math.radians(30), 0.1)
    fast = sil.draw(0, params)
    uv, _ = sil.project(0, params)
    grid = (uv - (sil.wx0, sil.wy0)) * sil.scale  # (Vp, 2) grid pixels
    ys, xs = np.mgrid[: fast.shape[0], : fast.shape[1]]
    centres = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64)  # (P, 2)
    naive = np.zeros(len(centres), bool)
    for a, b, c in grid[faces]:  # every face, front or back
        d1 = (b[0] - a[0]) * (centres[:, 1] - a[1]) - (b[1] - a[1]) * (centres[:, 0] - a[0])
        d2 = (c[0] - b[0]) * (centres[:, 1] - b[1]) - (c[1] - b[1]) * (centres[:, 0] - b[0])
        d3 = (a[0] - c[0]) * (centres[:, 1] - c[1]) - (a[1] - c[1]) * (centres[:, 0] - c[0])
        naive |= ((d1 >= 0) & (d2 >= 0) & (d3 >= 0)) | ((d1 <= 0) & (d2 <= 0) & (d3 <= 0))
    naive = naive.reshape(fast.shape)
    assert naive.sum() > 500
    assert (naive & ~fast).sum() <= 0.005 * naive.sum()  # no holes
    rim = cv2.dilate(naive.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert (fast & ~rim).sum() < 0.01 * fast.sum()  # nothing beyond a one-pixel rim


def test_prepare_records_a_cut_person_and_says_only_what_was_tried(caplog):
    import logging

    from recon.inputs.humans_json import HumanInit, WeakPerspective
    from recon.inputs.prepare_people import _silhouette_record

    def person(cut):
        return HumanInit(id="h0", bbox=(0, 0, 10, 10), pose={}, phenotype={}, rotation=(0, 0, 0),
                         camera=WeakPerspective(1.0, 0.0, 0.0),
                         extra={"preset": "standing", "silhouette_iou": 0.8, "cut_by": cut})

    with caplog.at_level(logging.INFO, logger="recon.prepare"):
        assert _silhouette_record(person(["top"]))["cut_by"] == ["top"]
        assert "larger bodies" in caplog.text
        caplog.clear()
        assert _silhouette_record(person(["right"]))["cut_by"] == ["right"]
        assert "right edge" in caplog.text and "larger bodies" not in caplog.text
        assert "cut_by" not in _silhouette_record(person([]))

"""Regressor outputs -> recon-humans/1 people: the SMPL parameters on a (synthetic, real-format)
SMPL model placed exactly, the readers' joints and layouts, this project's own format, and one
clear error line for each bad input (the anny fit: test_inputs_anny_fit.py)."""

import pickle

import numpy as np
import pytest
import roma
import torch
from regressor_support import camera_facing_smpl, pixel, placed, write_romp

from recon.bodies import load_body_model
from recon.errors import ReconError
from recon.inputs.humans_json import read_humans, write_humans
from recon.inputs.regressors import FORMATS, read_people
from recon.inputs.regressors.people import refocus
from recon.inputs.regressors.romp import romp_camera
from recon.scene import Camera

smplx = pytest.importorskip("smplx")
from test_bodies_smplx import write_synthetic_smpl  # noqa: E402

W, H = 640, 480


@pytest.fixture(scope="module")
def smpl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl"
    write_synthetic_smpl(path)
    return path


def smpl_vertices(path, thetas, betas, pelvis=False):
    """(N, V, 3) SMPL meshes straight from smplx (no translation), float64; with ``pelvis``
    also (N, 3) their pelvis joints."""
    model = smplx.create(str(path), model_type="smpl", ext="pkl", dtype=torch.float64)
    t = torch.as_tensor(thetas)
    out = model(betas=torch.as_tensor(betas), global_orient=t[:, :3], body_pose=t[:, 3:])
    verts = out.vertices.detach().numpy()
    return (verts, out.joints[:, 0].detach().numpy()) if pelvis else verts


# -- SMPL parameters on the user's model: exact ------------------------------------------


def test_romp_with_the_smpl_model_reproduces_its_meshes(tmp_path, smpl_file):
    thetas, betas = camera_facing_smpl(2, seed=1)
    verts = smpl_vertices(smpl_file, thetas, betas)
    cam_trans = np.array([[-0.4, 0.2, 4.0], [0.6, 0.1, 5.5]])
    path = tmp_path / "image_0.npz"
    write_romp(path, None, None, W, H, verts=verts + cam_trans[:, None], thetas=thetas,
               betas=betas, cam_trans=cam_trans)
    camera = romp_camera(W, H)
    humans, body = read_people(path, "romp", camera, smpl_model=smpl_file)
    assert body == "smplx" and [h.id for h in humans] == ["h0", "h1"]
    assert humans[0].extra["f_assumed"] == pytest.approx(443.4 / 512 * 640, abs=1e-3)
    np.testing.assert_allclose(placed(humans, body, camera, smpl_file),
                               verts + cam_trans[:, None], atol=1e-4)


def test_a_different_scene_focal_keeps_the_pixels_and_scales_depth(tmp_path, smpl_file):
    thetas, betas = camera_facing_smpl(1, seed=2)
    verts, pelvis = smpl_vertices(smpl_file, thetas, betas, pelvis=True)
    cam_trans = np.array([[0.3, -0.1, 6.0]])
    path = tmp_path / "bev.npz"
    write_romp(path, None, None, W, H, fmt="bev", verts=verts + cam_trans[:, None],
               thetas=thetas, betas=np.concatenate([betas, [[0.1]]], 1), cam_trans=cam_trans)
    romp, photo = romp_camera(W, H), Camera.default(W, H)  # f 554.25 -> f 640
    humans, _ = read_people(path, "bev", photo, smpl_model=smpl_file)
    theirs, mine = verts[0] + cam_trans[0], placed(humans, "smplx", photo, smpl_file)[0]
    shift = mine - theirs
    np.testing.assert_allclose(shift, np.broadcast_to(shift.mean(0), shift.shape), atol=1e-5)
    before = pelvis[0] + cam_trans[0]
    after = before + shift.mean(0)
    assert after[2] == pytest.approx(before[2] * 640 / romp.f)
    np.testing.assert_allclose(pixel(photo, after), pixel(romp, before), atol=1e-4)
    assert humans[0].extra["age_offset"] == 0.1


def test_hmr2_rotation_matrices_and_full_image_translation(tmp_path, smpl_file):
    thetas, betas = camera_facing_smpl(2, seed=3)
    verts = smpl_vertices(smpl_file, thetas, betas)
    cam_t = np.array([[0.1, 0.3, 40.0], [-0.5, 0.2, 45.0]])  # HMR2's near-orthographic depth
    rot = roma.rotvec_to_rotmat(torch.as_tensor(thetas.reshape(2, 24, 3))).numpy()
    path = tmp_path / "hmr2.npz"
    np.savez(path, global_orient=rot[:, :1], body_pose=rot[:, 1:], betas=betas,
             pred_cam_t_full=cam_t)
    camera = Camera(f=5000 / 256 * 640, cx=320, cy=240, width=W, height=H)
    humans, body = read_people(path, "hmr2", camera, smpl_model=smpl_file)
    np.testing.assert_allclose(placed(humans, body, camera, smpl_file), verts + cam_t[:, None],
                               atol=1e-4)


@pytest.mark.parametrize("fmt", ["frankmocap", "eft"])
def test_crop_weak_perspective_becomes_the_exact_perspective(tmp_path, smpl_file, fmt):
    """x = s X + t on a crop of side c centred at C: the SMPL origin lands on the pixel
    t c / 2 + C, and a small offset dX spans s c / 2 dX pixels, for the photo's own focal."""
    thetas, betas = camera_facing_smpl(1, seed=4)
    s, t, side, centre = 0.9, np.array([0.05, -0.1]), 260.0, np.array([300.0, 250.0])
    if fmt == "frankmocap":
        path = tmp_path / "image_prediction_result.pkl"
        entry = {"pred_body_pose": thetas, "pred_betas": betas, "pred_camera": [s, *t],
                 "bbox_top_left": centre - side / 2, "bbox_scale_ratio": 224 / side}
        with open(path, "wb") as file:
            pickle.dump({"smpl_type": "smpl", "pred_output_list": [entry]}, file)
    else:
        path = tmp_path / "eft.json"
        rotmat = roma.rotvec_to_rotmat(torch.as_tensor(thetas.reshape(24, 3))).tolist()
        path.write_text(__import__("json").dumps({"data": [
            {"parm_pose": rotmat, "parm_shape": betas[0].tolist(), "parm_cam": [s, *t],
             "bbox_scale": side / 200, "bbox_center": centre.tolist()}]}))
    camera = Camera.default(W, H)
    humans, _ = read_people(path, fmt, camera, smpl_model=smpl_file)
    mine = placed(humans, "smplx", camera, smpl_file)[0]
    offset = (mine - smpl_vertices(smpl_file, thetas, betas)[0]).mean(0)  # T
    np.testing.assert_allclose(pixel(camera, offset), t * side / 2 + centre, atol=1e-3)
    assert camera.f / offset[2] == pytest.approx(s * side / 2, rel=1e-6)


def test_refocus_keeps_the_pixel_and_scales_depth():
    old, new = romp_camera(W, H), Camera(f=900.0, cx=330.0, cy=230.0, width=W, height=H)
    points = np.array([[0.5, -0.2, 4.0], [-1.0, 0.4, 7.0]])
    moved = refocus(points, old, new)
    np.testing.assert_allclose(pixel(new, moved), pixel(old, points), atol=1e-9)
    np.testing.assert_allclose(moved[:, 2], points[:, 2] * 900.0 / old.f)


# -- this project's own format, Multi-HMR's SMPL-X layout ---------------------------------


def test_recon_format_is_read_as_is(tmp_path):
    from recon.inputs.humans_json import HumanInit, WeakPerspective

    h = HumanInit("h0", (10, 20, 110, 300), {"upperarm01.L": (0.1, 0.0, 0.2)},
                  {"height": 0.7}, (0.0, 0.1, 0.0), WeakPerspective(120.0, 0.1, 0.2))
    write_humans(tmp_path / "humans.json", [h], W, H)
    humans, body = read_people(tmp_path / "humans.json", "recon", Camera.default(W, H))
    assert body == "anny" and humans == read_humans(tmp_path / "humans.json")[0]
    with pytest.raises(ReconError, match="width 800"):
        read_people(tmp_path / "humans.json", "recon", Camera.default(800, 600))


# -- bad input: one line naming the file, the field, the value and what was expected -----


def one_line(err) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_unknown_format_lists_the_known_names(tmp_path):
    with pytest.raises(ReconError) as err:
        read_people(tmp_path / "x.npz", "openpose", Camera.default(W, H))
    text = one_line(err)
    assert "openpose" in text and all(name in text for name in FORMATS)


def test_a_file_with_no_people(tmp_path):
    path = tmp_path / "empty.npz"
    np.savez(path, results={"smpl_thetas": np.zeros((0, 72)), "smpl_betas": np.zeros((0, 10)),
                            "cam_trans": np.zeros((0, 3))})
    with pytest.raises(ReconError) as err:
        read_people(path, "romp", Camera.default(W, H))
    text = one_line(err)
    assert str(path) in text and "smpl_thetas" in text and "at least one person" in text


def test_nans_name_the_field_and_the_entry(tmp_path):
    path = tmp_path / "nan.npz"
    cam_trans = np.array([[0.0, 0.0, 5.0], [0.0, np.nan, 5.0]])
    np.savez(path, results={"smpl_thetas": np.zeros((2, 72)), "smpl_betas": np.zeros((2, 10)),
                            "cam_trans": cam_trans})
    with pytest.raises(ReconError) as err:
        read_people(path, "romp", Camera.default(W, H))
    text = one_line(err)
    assert str(path) in text and "cam_trans[1, 1]" in text and "nan" in text.lower()


def test_a_file_that_is_not_an_smpl_model(tmp_path):
    thetas, betas = camera_facing_smpl(1)
    path = tmp_path / "romp.npz"
    write_romp(path, None, None, W, H, thetas=thetas, betas=betas,
               cam_trans=np.array([[0.0, 0.0, 5.0]]))
    bogus = tmp_path / "SMPL_NEUTRAL.pkl"
    with open(bogus, "wb") as file:
        pickle.dump({"weights": np.zeros(3)}, file)
    with pytest.raises(ReconError) as err:
        read_people(path, "romp", Camera.default(W, H), smpl_model=bogus)
    text = one_line(err)
    assert str(bogus) in text and "SMPL" in text


def test_not_a_results_file_and_missing_joints(tmp_path):
    text_file = tmp_path / "romp.npz"
    text_file.write_text("not a zip")
    with pytest.raises(ReconError) as err:
        read_people(text_file, "romp", Camera.default(W, H))
    assert str(text_file) in one_line(err)
    thetas, betas = camera_facing_smpl(1)
    path = tmp_path / "nojoints.npz"
    write_romp(path, None, None, W, H, thetas=thetas, betas=betas,
               cam_trans=np.array([[0.0, 0.0, 5.0]]))
    with pytest.raises(ReconError) as err:
        read_people(path, "romp", Camera.default(W, H))
    assert "joints" in one_line(err) and "--smpl-model" in str(err.value)


def test_the_pipeline_places_smplx_people_and_checks_the_body_model(tmp_path, smpl_file):
    from recon.pipeline import SceneInput
    from recon.pipeline_parts import build_people

    thetas, betas = camera_facing_smpl(1, seed=8)
    verts = smpl_vertices(smpl_file, thetas, betas)
    cam_trans = np.array([[0.2, 0.3, 5.0]])
    path = tmp_path / "romp.npz"
    write_romp(path, None, None, W, H, verts=verts + cam_trans[:, None], thetas=thetas,
               betas=betas, cam_trans=cam_trans)
    camera = romp_camera(W, H)
    humans, body = read_people(path, "romp", camera, smpl_model=smpl_file)
    inp = SceneInput("photo", tmp_path, np.zeros((H, W, 3), np.uint8), camera, None, humans,
                     body)
    model = load_body_model("smplx", model_path=smpl_file)
    people = build_people(inp, [], model, "cpu")
    with torch.no_grad():
        world = people[0].world("full").double().numpy()
    np.testing.assert_allclose(world, verts[0] + cam_trans[0], atol=1e-4)
    anny_inp = SceneInput("photo", tmp_path, inp.image, camera, None, humans, "anny")
    with pytest.raises(ReconError, match="body=anny"):
        build_people(anny_inp, [], model, "cpu")


def test_frankmocap_image_joints_and_hmr2_keypoints_become_metric_camera_points(tmp_path):
    """FrankMocap's pred_joints_img (x = (s X + t) c / 2 + C, z = s Z c / 2) and HMR2's
    untranslated pred_keypoints_3d come back as the camera-frame joints they were made from."""
    from recon.inputs.regressors import read_smpl_family
    from recon.inputs.regressors.joint_sets import ANNY_TARGETS, SPIN_44

    rng = np.random.default_rng(9)
    local = rng.normal(0, 0.4, (1, 49, 3))  # SMPL-frame joints, no translation
    s, t, side, centre = 0.8, np.array([0.1, 0.05]), 300.0, np.array([350.0, 220.0])
    img = np.concatenate([(s * local[..., :2] + t) * side / 2 + centre,
                          s * local[..., 2:] * side / 2], axis=-1)
    thetas, betas = camera_facing_smpl(1)
    entry = {"pred_body_pose": thetas, "pred_betas": betas, "pred_camera": [s, *t],
             "bbox_top_left": centre - side / 2, "bbox_scale_ratio": 224 / side,
             "pred_joints_img": img[0]}
    path = tmp_path / "mocap.pkl"
    with open(path, "wb") as file:
        pickle.dump({"smpl_type": "smpl", "pred_output_list": [entry, None]}, file)
    camera = Camera.default(W, H)
    people = read_smpl_family(path, "frankmocap", camera)
    expect = local + people.transl[:, None]
    used = [i for i, k in enumerate(SPIN_44) if k is not None]
    np.testing.assert_allclose(people.keypoints[:, used],
                               expect[:, [SPIN_44[i] for i in used]], atol=1e-9)
    assert ANNY_TARGETS[SPIN_44.index(38)] == "head_top"
    np.testing.assert_allclose(pixel(camera, people.transl)[0], t * side / 2 + centre, atol=1e-9)

    cam_t = np.array([[0.2, 0.1, 30.0]])
    rot = roma.rotvec_to_rotmat(torch.as_tensor(thetas.reshape(1, 24, 3))).numpy()
    path = tmp_path / "hmr2.npz"
    np.savez(path, global_orient=rot[:, :1], body_pose=rot[:, 1:], betas=betas,
             pred_cam_t_full=cam_t, pred_keypoints_3d=local[:, :44])
    people = read_smpl_family(path, "hmr2", camera)
    assert people.camera.f == pytest.approx(5000 / 256 * 640)
    np.testing.assert_allclose(people.keypoints[:, used],
                               local[:, [SPIN_44[i] for i in used]] + cam_t[:, None])
    np.testing.assert_allclose(people.body_pose, thetas[:, 3:].reshape(1, 23, 3), atol=1e-9)


def test_multihmr_smplx_layout(tmp_path):
    from recon.inputs.regressors import read_smpl_family

    rotvec = np.arange(2 * 53 * 3, dtype=float).reshape(2, 53, 3) / 1000
    path = tmp_path / "mhmr.npz"
    np.savez(path, rotvec=rotvec, shape=np.zeros((2, 10)), transl_pelvis=[[0, 0, 3.0]] * 2,
             K=romp_camera(W, H).K)
    people = read_smpl_family(path, "multihmr-smplx", Camera.default(W, H))
    assert people.model_type == "smplx" and people.body_pose.shape == (2, 54, 3)
    np.testing.assert_array_equal(people.global_orient, rotvec[:, 0])
    np.testing.assert_array_equal(people.body_pose[:, :21], rotvec[:, 1:22])  # body
    np.testing.assert_array_equal(people.body_pose[:, 21], rotvec[:, 52])  # jaw (joint 22)
    np.testing.assert_array_equal(people.body_pose[:, 24:39], rotvec[:, 22:37])  # left hand
    np.testing.assert_array_equal(people.body_pose[:, 39:54], rotvec[:, 37:52])  # right hand
    assert people.camera.f == pytest.approx(romp_camera(W, H).f)
    np.testing.assert_array_equal(people.pelvis, [[0, 0, 3.0]] * 2)


def test_an_smpl_file_for_smplx_output_is_refused(tmp_path, smpl_file):
    path = tmp_path / "mhmr.npz"
    np.savez(path, rotvec=np.zeros((1, 53, 3)), shape=np.zeros((1, 10)),
             transl_pelvis=[[0, 0, 3.0]], K=romp_camera(W, H).K)
    with pytest.raises(ReconError) as err:
        read_people(path, "multihmr-smplx", Camera.default(W, H), smpl_model=smpl_file)
    text = one_line(err)
    assert str(smpl_file) in text and "SMPL" in text and "SMPLX model file" in text

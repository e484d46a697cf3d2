"""anny from regressor output without SMPL files: the fit to ROMP's 71 joints round-trips a
benchmark person, Multi-HMR's anny export lands on this rig, the fast keypoint articulation
matches the full mesh."""

import math

import numpy as np
import pytest
import roma
import torch
from regressor_support import benchmark_people, pixel, placed, write_romp

from recon.bodies import BodyParams
from recon.inputs.regressors import read_people
from recon.inputs.regressors.anny_fit import standing_height, target_points
from recon.inputs.regressors.romp import romp_camera

W, H = 640, 480


@pytest.fixture(scope="module")
def romp_round_trip(tmp_path_factory, body_model):
    source = benchmark_people(body_model, ["standing", "sitting"], [4.0, 5.5], seed=5)
    path = tmp_path_factory.mktemp("romp") / "photo.npz"
    write_romp(path, body_model, source, W, H)
    camera = romp_camera(W, H)
    humans, body = read_people(path, "romp", camera)
    return source, camera, humans, body


def test_romp_joints_fit_anny_within_3cm_2cm_and_2px(romp_round_trip, body_model):
    source, camera, humans, body = romp_round_trip
    assert body == "anny" and len(humans) == 2
    points = target_points(body_model)
    for k, h in enumerate(humans):
        phen = torch.tensor([[h.phenotype[n] for n in body_model.phenotype_names]])
        params = BodyParams(
            pose=body_model.pose_from_dict({b: torch.tensor(v) for b, v in h.pose.items()}),
            phenotype=phen, rotation=torch.tensor([h.rotation]),
            translation=torch.tensor([h.camera.translation(camera.f)]))
        with torch.no_grad():
            fitted = body_model(params, proxy=False)
        joint_err = (points(fitted)[0] - source.keypoints[k]).norm(dim=-1)
        assert joint_err.max() < 0.03, (k, joint_err)
        bone_err = (fitted.joints[0] - source.joints[k]).norm(dim=-1)
        assert bone_err.mean() < 0.03, (k, bone_err.mean())
        height = standing_height(body_model, phen) - standing_height(
            body_model, source.params.phenotype[k : k + 1])
        assert abs(float(height)) < 0.02
        root = params.translation[0].numpy()
        true_root = source.params.translation[k].numpy()
        assert np.linalg.norm(pixel(camera, root) - pixel(camera, true_root)) < 2.0
        assert h.extra["fit_rmse_m"] < 0.02 and h.extra["source"] == "romp"
        box = pixel(camera, source.vertices[k].numpy())
        assert np.allclose(h.bbox, [*box.min(0), *box.max(0)], atol=6.0)


def test_multihmr_anny_export_is_read_onto_this_rig(tmp_path, body_model):
    import anny

    from recon.inputs.regressors.joint_sets import ANNY_KEYPOINTS
    from recon.inputs.regressors.multihmr import _full_body_model

    full = _full_body_model("cpu")
    names = list(full.bone_labels)
    rng = np.random.default_rng(6)
    rotvec = np.zeros((2, 163, 3))
    rotvec[:, 0] = [math.pi / 2, 0, 0]  # Multi-HMR's root: anny Z-up -> camera y-down
    for bone in ("upperarm01.L", "lowerarm01.R", "upperleg01.L", "lowerleg01.L", "spine03"):
        rotvec[:, names.index(bone)] = rng.normal(0, 0.3, (2, 3))
    shape = np.full((2, 11), 0.5)
    shape[:, :6] = rng.uniform(0.3, 0.7, (2, 6))
    transl = np.array([[-0.5, -0.6, 4.0], [0.6, -0.5, 5.0]])  # the head bones
    k_matrix = romp_camera(W, H).K
    path = tmp_path / "multihmr_anny.npz"
    np.savez(path, rotvec=rotvec, shape=shape, transl=transl, K=k_matrix)
    camera = romp_camera(W, H)
    humans, body = read_people(path, "multihmr-anny", camera)
    assert body == "anny"
    transforms = torch.eye(4).repeat(2, 163, 1, 1)
    transforms[..., :3, :3] = roma.rotvec_to_rotmat(torch.tensor(rotvec, dtype=torch.float32))
    phen = {full.phenotype_labels[p]: torch.tensor(shape[:, p], dtype=torch.float32)
            for p in range(6)}
    with torch.no_grad():
        out = full(pose_parameters=transforms, phenotype_kwargs=phen)
    head = out["bone_poses"][:, names.index("head"), :3, 3]
    theirs = anny.KeypointsRegressor.coco(full, labels=list(ANNY_KEYPOINTS))(
        {"vertices": out["vertices"]}) + (torch.tensor(transl, dtype=torch.float32) - head)[:, None]
    mine = placed(humans, "anny", camera)
    regress = body_model.keypoint_regressor(list(ANNY_KEYPOINTS))
    ours = regress(torch.as_tensor(mine, dtype=torch.float32))
    assert (ours - theirs).norm(dim=-1).max() < 0.02
    for k, h in enumerate(humans):
        for p in range(6):
            assert h.phenotype[full.phenotype_labels[p]] == pytest.approx(shape[k, p], abs=0.1)


def test_the_fast_keypoint_articulation_matches_the_full_mesh(body_model):
    from recon.bodies import pose_preset
    from recon.inputs.regressors.joint_sets import ANNY_KEYPOINTS

    pose = torch.cat([body_model.pose_from_dict(pose_preset(n))
                      for n in ("sitting", "swinging", "riding")])
    phen = torch.tensor([[0.1, 0.5, 0.9, 0.2, 0.8, 0.5], [0.9, 0.7, 0.3, 0.7, 0.2, 0.4],
                         [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]])
    fast = body_model.keypoint_articulation(list(ANNY_KEYPOINTS))
    with torch.no_grad():
        body = body_model.articulate(BodyParams(pose=pose, phenotype=phen), proxy=False)
        keys, joints = fast(pose, phen)
    full = body_model.keypoint_regressor(list(ANNY_KEYPOINTS))(body.vertices)
    assert (keys - full).norm(dim=-1).max() < 1e-3
    torch.testing.assert_close(joints, body.joints)

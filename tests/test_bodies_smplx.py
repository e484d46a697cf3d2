"""The smplx backend on a synthetic SMPL file written in the real format (the licensed files
are not available): a mannequin of joint spheres and bone capsules, rigidly skinned."""

import pickle

import numpy as np
import pytest
import roma
import torch
import trimesh

pytest.importorskip("smplx")

from recon.bodies import BODY_PARTS, COCO_KEYPOINT_NAMES, BodyModel, BodyParams  # noqa: E402
from recon.bodies.smplx_backend import SMPL_JOINT_NAMES, SmplxBody  # noqa: E402
from recon.errors import ReconError  # noqa: E402

PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
# SMPL native frame: Y up, facing +Z, the body's left at +X; T-pose, metres.
JOINTS = np.array([
    (0.0, 0.95, 0.0), (0.09, 0.87, 0.0), (-0.09, 0.87, 0.0), (0.0, 1.06, 0.0),
    (0.1, 0.5, 0.0), (-0.1, 0.5, 0.0), (0.0, 1.19, 0.0), (0.1, 0.09, 0.0), (-0.1, 0.09, 0.0),
    (0.0, 1.26, 0.0), (0.11, 0.03, 0.12), (-0.11, 0.03, 0.12), (0.0, 1.47, 0.0),
    (0.08, 1.4, 0.0), (-0.08, 1.4, 0.0), (0.0, 1.62, 0.02), (0.18, 1.42, 0.0),
    (-0.18, 1.42, 0.0), (0.44, 1.42, 0.0), (-0.44, 1.42, 0.0), (0.7, 1.42, 0.0),
    (-0.7, 1.42, 0.0), (0.78, 1.42, 0.0), (-0.78, 1.42, 0.0),
])  # fmt: skip
RADII = np.array(
    [
        0.12,
        0.08,
        0.08,
        0.11,
        0.06,
        0.06,
        0.12,
        0.05,
        0.05,
        0.13,
        0.04,
        0.04,
        0.05,
        0.05,
        0.05,
        0.1,
        0.05,
        0.05,
        0.04,
        0.04,
        0.035,
        0.035,
        0.04,
        0.04,
    ]
)


def write_synthetic_smpl(path):
    """An SMPL_*.pkl with v_template, f, J_regressor, kintree_table, weights, shapedirs and
    posedirs of the real shapes (V >= 6,788 so smplx's landmark vertex ids exist)."""
    parts, owners = [], []
    for j, (centre, radius) in enumerate(zip(JOINTS, RADII, strict=True)):
        parts.append(trimesh.creation.icosphere(2, radius=radius).apply_translation(centre))
        owners.append(j)
    for child, parent in enumerate(PARENTS[1:], start=1):
        start, end = JOINTS[parent], JOINTS[child]
        capsule = trimesh.creation.capsule(
            height=np.linalg.norm(end - start), radius=0.6 * RADII[child], count=[12, 12]
        )
        capsule.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], end - start))
        parts.append(capsule.apply_translation((start + end) / 2))
        owners.append(parent)
    counts = [len(p.vertices) for p in parts]
    vertices = np.concatenate([p.vertices for p in parts])
    offsets = np.cumsum([0] + counts[:-1])
    faces = np.concatenate([p.faces + o for p, o in zip(parts, offsets, strict=True)])
    weights = np.zeros((len(vertices), 24))
    regressor = np.zeros((24, len(vertices)))
    for j, (owner, offset, count) in enumerate(zip(owners, offsets, counts, strict=True)):
        weights[offset : offset + count, owner] = 1.0
        if j < 24:  # sphere j: its mean is the joint centre
            regressor[j, offset : offset + count] = 1.0 / count
    rng = np.random.default_rng(0)
    shapedirs = rng.normal(0.0, 1e-3, (len(vertices), 3, 10))
    shapedirs[:, :, 0] = 0.05 * (vertices - JOINTS[0])  # beta0 = 1: 5 % larger about the pelvis
    data = {
        "v_template": vertices, "f": faces.astype(np.uint32), "J_regressor": regressor,
        "kintree_table": np.array([[2**32 - 1] + PARENTS[1:], list(range(24))], dtype=np.int64),
        "weights": weights, "shapedirs": shapedirs,
        "posedirs": np.zeros((len(vertices), 3, 207), dtype=np.float32),
    }  # fmt: skip
    with open(path, "wb") as file:
        pickle.dump(data, file)
    return len(vertices)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("smpl") / "SMPL_NEUTRAL.pkl"
    count = write_synthetic_smpl(path)
    return SmplxBody(path), count


def test_loads_with_the_protocol_shapes(synthetic):
    model, count = synthetic
    assert isinstance(model, BodyModel)
    assert model.bone_names == SMPL_JOINT_NAMES and len(model.phenotype_names) == 10
    out = model(model.rest_params(2))
    assert out.vertices.shape == (2, count, 3) and out.vertices.dtype == torch.float32
    torch.testing.assert_close(out.proxy_vertices, out.vertices)  # its own mesh is the proxy
    assert out.keypoints.shape == (2, 17, 3) and out.joints.shape == (2, 24, 3)
    assert model.faces.dtype == torch.int64


def test_body_frame_origin_up_and_sides(synthetic):
    model, _ = synthetic
    with torch.no_grad():
        rest = model(BodyParams())
    torch.testing.assert_close(rest.root[0], torch.zeros(3))
    joints = rest.joints[0]
    # native +Y up -> body -y up; native +X (left) stays +x
    assert joints[SMPL_JOINT_NAMES.index("head"), 1] < -0.6
    assert joints[SMPL_JOINT_NAMES.index("left_ankle"), 1] > 0.8
    assert joints[SMPL_JOINT_NAMES.index("left_wrist"), 0] > 0.6
    torch.testing.assert_close(
        joints[SMPL_JOINT_NAMES.index("left_foot")],
        torch.tensor([0.11, 0.92, -0.12]),
        atol=1e-5,
        rtol=0,
    )
    wrist = COCO_KEYPOINT_NAMES.index("left_wrist")
    torch.testing.assert_close(rest.keypoints[0, wrist], joints[20])


def test_global_transform_and_pose(synthetic):
    model, _ = synthetic
    elbow = SMPL_JOINT_NAMES.index("left_elbow")
    pose = model.pose_from_dict({"left_elbow": (0.0, 0.0, np.pi / 2)})  # +90 deg about body z
    rotation = torch.tensor([[0.1, 0.7, -0.2]])
    translation = torch.tensor([[0.2, 0.1, 3.0]])
    with torch.no_grad():
        local = model.articulate(BodyParams(pose=pose))
        placed = model(
            BodyParams(
                pose=pose, rotation=rotation, translation=translation, scale=torch.tensor([2.0])
            )
        )
    # the forearm (elbow -> wrist, along +x) turns about +z to +y: downwards in the body frame
    forearm = local.joints[0, SMPL_JOINT_NAMES.index("left_wrist")] - local.joints[0, elbow]
    torch.testing.assert_close(forearm, torch.tensor([0.0, 0.26, 0.0]), atol=1e-5, rtol=0)
    expected = 2.0 * local.vertices[0] @ roma.rotvec_to_rotmat(rotation)[0].T + translation[0]
    torch.testing.assert_close(placed.vertices[0], expected, atol=1e-5, rtol=0)


def test_gradients_reach_the_global_transform_and_betas(synthetic):
    model, _ = synthetic
    params = model.rest_params(1)
    leaves = [params.rotation, params.translation, params.scale, params.phenotype]
    for leaf in leaves:
        leaf.requires_grad_()
    weights = torch.randn(
        1, model.faces.max().item() + 1, 3, generator=torch.Generator().manual_seed(0)
    )
    (model(params).vertices * weights).sum().backward()
    assert all(leaf.grad is not None and leaf.grad.abs().max() > 0 for leaf in leaves)


def test_parts_from_skinning_weights(synthetic):
    model, _ = synthetic
    with torch.no_grad():
        rest = model(BodyParams())
    points = rest.vertices[0]
    assert set(model.part_vertices) == set(BODY_PARTS)
    for side, sign in (("left", 1), ("right", -1)):
        assert (sign * points[model.part_vertices[f"{side}_hand"], 0] > 0.6).all()
        assert (points[model.part_vertices[f"{side}_palm"], 1] > -1.42 + 0.95).all()  # downside
        assert (sign * points[model.part_vertices[f"{side}_foot"], 0] > 0).all()
    assert (points[model.part_vertices["buttocks"], 2] > 0).all()
    assert (points[model.part_vertices["back"], 2] > 0).all()


def test_missing_file_names_the_path_and_the_download(tmp_path):
    missing = tmp_path / "SMPL_NEUTRAL.pkl"
    with pytest.raises(ReconError, match="smpl.is.tue.mpg.de") as info:
        SmplxBody(missing)
    assert str(missing) in str(info.value)

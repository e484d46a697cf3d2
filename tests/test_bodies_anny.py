"""The anny backend: frame, global transform, gradients, proxy, parts, keypoints, presets."""

import os

import numpy as np
import pytest
import roma
import torch
import trimesh

from recon.bodies import (
    BODY_PARTS,
    COCO_KEYPOINT_NAMES,
    POSE_PRESETS,
    BodyModel,
    BodyParams,
    load_body_model,
    pose_preset,
)
from recon.errors import ReconError

os.environ.setdefault("ANNY_CACHE_DIR", os.path.expanduser("~/.cache/anny"))


@pytest.fixture(scope="module")
def model():
    return load_body_model("anny", device="cpu")


@pytest.fixture(scope="module")
def rest(model):
    with torch.no_grad():
        return model(BodyParams())


def kp(posed, name):
    return posed.keypoints[0, COCO_KEYPOINT_NAMES.index(name)]


def test_shapes_types_and_protocol(model, rest):
    assert isinstance(model, BodyModel)
    assert load_body_model("anny", device="cpu") is model  # loaded once per process
    assert rest.vertices.shape == (1, 13718, 3) and rest.vertices.dtype == torch.float32
    assert rest.proxy_vertices.shape == (1, 615, 3)
    assert rest.keypoints.shape == (1, 17, 3)
    assert rest.joints.shape == (1, len(model.bone_names), 3) and len(model.bone_names) == 104
    assert model.faces.dtype == torch.int64 and model.faces.shape == (27420, 3)
    assert model.proxy_faces.shape == (1226, 3)
    assert {"gender", "age", "height", "weight", "muscle"} <= set(model.phenotype_names)
    params = model.rest_params(3)
    assert params.batch_size == 3 and params.pose.shape == (3, 104, 3)


def test_rest_frame_upright_facing_camera_left_at_plus_x(rest):
    vertices = rest.vertices[0]
    torch.testing.assert_close(rest.root[0], torch.zeros(3))
    assert kp(rest, "nose")[1] < kp(rest, "left_shoulder")[1] < kp(rest, "left_hip")[1]
    assert kp(rest, "left_hip")[1] < kp(rest, "left_knee")[1] < kp(rest, "left_ankle")[1]
    ears_z = (kp(rest, "left_ear")[2] + kp(rest, "right_ear")[2]) / 2
    assert kp(rest, "nose")[2] < ears_z - 0.05  # the face points to -z, towards the camera
    assert kp(rest, "left_shoulder")[0] > 0.1 and kp(rest, "right_shoulder")[0] < -0.1
    height = (vertices[:, 1].max() - vertices[:, 1].min()).item()
    assert 1.5 < height < 1.9
    assert rest.sole[0, 1].item() == pytest.approx(vertices[:, 1].max().item())


def test_global_transform_moves_vertices_as_applied_by_hand(model):
    pose = model.pose_from_dict(pose_preset("walking"))
    rotation = torch.tensor([[0.3, -1.1, 0.4]])
    translation = torch.tensor([[0.5, -0.2, 4.0]])
    scale = torch.tensor([1.1])
    with torch.no_grad():
        local = model.articulate(BodyParams(pose=pose))
        placed = model(
            BodyParams(pose=pose, rotation=rotation, translation=translation, scale=scale)
        )
    matrix = roma.rotvec_to_rotmat(rotation)[0]
    for name in ("vertices", "proxy_vertices", "keypoints", "joints"):
        expected = 1.1 * getattr(local, name)[0] @ matrix.T + translation[0]
        torch.testing.assert_close(getattr(placed, name)[0], expected, atol=1e-5, rtol=0)
    torch.testing.assert_close(placed.root[0], translation[0])
    with torch.no_grad():
        by_matrix = model(
            BodyParams(pose=pose, rotation=matrix[None], translation=translation, scale=scale)
        )
    torch.testing.assert_close(by_matrix.vertices, placed.vertices)


def test_batch_of_two_is_independent(model):
    params = BodyParams(
        pose=torch.stack(
            [model.pose_from_dict(pose_preset(n))[0] for n in ("standing", "sitting")]
        ),
        translation=torch.tensor([[0.0, 0.0, 3.0], [1.0, 0.0, 5.0]]),
    )
    with torch.no_grad():
        both = model(params)
        second = model(BodyParams(pose=params.pose[1:], translation=params.translation[1:]))
    torch.testing.assert_close(both.vertices[1], second.vertices[0], atol=1e-5, rtol=0)
    assert (both.vertices[0] - both.vertices[1]).abs().max() > 0.3


@pytest.fixture(scope="module")
def model64():
    return load_body_model("anny", device="cpu", dtype=torch.float64)


def central_difference(fn, x, eps=1e-6):
    grad = torch.zeros_like(x)
    flat = grad.view(-1)
    for i in range(x.numel()):
        step = torch.zeros_like(x).view(-1)
        step[i] = eps
        step = step.view_as(x)
        flat[i] = (fn(x + step) - fn(x - step)) / (2 * eps)
    return grad


def test_gradients_reach_transform_pose_and_phenotype_float64(model64):
    torch.manual_seed(0)
    base = model64.rest_params(1)
    weights = torch.randn(1, 13718, 3, dtype=torch.float64)
    proxy_weights = torch.randn(1, 615, 3, dtype=torch.float64)
    knee = model64.bone_names.index("lowerleg01.L")
    pose0 = base.pose.clone()
    pose0[0, knee] = torch.tensor([0.6, 0.1, 0.0])
    values = {
        "rotation": torch.tensor([[0.2, -0.4, 0.1]], dtype=torch.float64),
        "translation": torch.tensor([[0.1, 0.2, 3.0]], dtype=torch.float64),
        "scale": torch.tensor([0.9], dtype=torch.float64),
        "pose": pose0,
        # off the interpolation anchors (0, 0.5, 1), where the blend weights have kinks
        "phenotype": torch.linspace(0.31, 0.73, base.phenotype.shape[1], dtype=torch.float64)[None],
    }

    def loss(**override):
        out = model64(BodyParams(**{**values, **override}))
        return (out.vertices * weights).sum() + (out.proxy_vertices * proxy_weights).sum()

    for name in ("rotation", "translation", "scale", "phenotype"):
        x = values[name].clone().requires_grad_()
        (analytic,) = torch.autograd.grad(loss(**{name: x}), x)
        numeric = central_difference(lambda v, n=name: loss(**{n: v}).detach(), values[name])
        assert analytic.abs().max() > 1e-3, name
        torch.testing.assert_close(analytic, numeric, rtol=1e-4, atol=1e-5, msg=name)
    pose = values["pose"].clone().requires_grad_()
    (analytic,) = torch.autograd.grad(loss(pose=pose), pose)

    def knee_loss(rotvec):
        p = values["pose"].clone()
        p[0, knee] = rotvec
        return loss(pose=p).detach()

    numeric = central_difference(knee_loss, values["pose"][0, knee])
    torch.testing.assert_close(analytic[0, knee], numeric, rtol=1e-4, atol=1e-5)


def test_meshes_are_watertight_with_outward_winding(model, rest):
    proxy = trimesh.Trimesh(
        rest.proxy_vertices[0].numpy(), model.proxy_faces.numpy(), process=False
    )
    full = trimesh.Trimesh(rest.vertices[0].numpy(), model.faces.numpy(), process=False)
    for mesh in (proxy, full):
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.volume > 0.03  # positive: faces wind outward


@pytest.mark.parametrize("preset", ["rest", "swinging", "sitting", "walking"])
def test_proxy_stays_on_full_surface(model, preset):
    rotations = {} if preset == "rest" else pose_preset(preset)
    with torch.no_grad():
        posed = model.articulate(BodyParams(pose=model.pose_from_dict(rotations)))
    full = trimesh.Trimesh(posed.vertices[0].numpy(), model.faces.numpy(), process=False)
    _, distance, _ = trimesh.proximity.closest_point(full, posed.proxy_vertices[0].numpy())
    assert distance.max() < 0.02


@pytest.mark.parametrize("proxy", [False, True])
def test_part_sets_non_empty_disjoint_and_on_the_right_side(model, rest, proxy):
    parts = model.proxy_part_vertices if proxy else model.part_vertices
    points = (rest.proxy_vertices if proxy else rest.vertices)[0]
    faces = model.proxy_faces if proxy else model.faces
    mesh = trimesh.Trimesh(points.numpy(), faces.numpy(), process=False)
    normals = torch.tensor(np.array(mesh.vertex_normals), dtype=torch.float32)
    assert set(parts) == set(BODY_PARTS)
    sets = {name: set(ids.tolist()) for name, ids in parts.items()}
    assert all(sets.values())
    for a, b in [
        ("left_hand", "right_hand"),
        ("left_foot", "right_foot"),
        ("buttocks", "back"),
        ("left_hand", "left_foot"),
        ("buttocks", "left_hand"),
    ]:
        assert not sets[a] & sets[b], (a, b)
    for side, sign in (("left", 1), ("right", -1)):
        assert sets[f"{side}_palm"] < sets[f"{side}_hand"]
        assert (sign * points[parts[f"{side}_hand"], 0] > 0.3).all()
        assert (sign * points[parts[f"{side}_foot"], 0] > 0).all()
        assert (points[parts[f"{side}_foot"], 1] > 0.7).all()  # near the ground
        # the relaxed palm faces the thigh: inwards (towards x = 0)
        palm_normal = normals[parts[f"{side}_palm"]].mean(0)
        assert sign * palm_normal[0] < -0.3
        back_of_hand = sets[f"{side}_hand"] - sets[f"{side}_palm"]
        assert (sign * normals[sorted(back_of_hand)].mean(0)[0]) > sign * palm_normal[0]
    pelvis_front_z = points[(points[:, 1].abs() < 0.05) & (points[:, 0].abs() < 0.05), 2].min()
    buttocks, back = points[parts["buttocks"]], points[parts["back"]]
    assert (buttocks[:, 2] > pelvis_front_z + 0.1).all() and (buttocks[:, 2] > 0).all()
    assert (buttocks[:, 1] > 0).all()  # below the root joint
    spine_z = rest.joints[0, [model.bone_names.index(f"spine0{i}") for i in range(1, 5)], 2]
    # the spine joints lie ~3 cm under the skin of the back; the chest front is at z < -0.08
    assert back[:, 2].mean() > spine_z.mean() and (back[:, 2] > -0.02).all()
    assert (back[:, 1] < 0).all()  # above the root joint
    assert (normals[parts["back"], 2] > 0.5).all()


def test_keypoints_sit_on_their_body_parts(model, rest):
    vertices = rest.vertices[0]
    for side, sign in (("left", 1), ("right", -1)):
        wrist = kp(rest, f"{side}_wrist")
        assert sign * wrist[0] > 0.3
        hand = vertices[model.part_vertices[f"{side}_hand"]]
        assert (hand - wrist).norm(dim=1).min() < 0.05
        ankle = kp(rest, f"{side}_ankle")
        foot = vertices[model.part_vertices[f"{side}_foot"]]
        assert (foot - ankle).norm(dim=1).min() < 0.05


def test_bad_inputs_raise_recon_errors(model):
    with pytest.raises(ReconError, match="bone"):
        model.pose_from_dict({"elbow.L": (0.0, 0.0, 0.0)})
    with pytest.raises(ReconError, match="phenotype"):
        model(BodyParams(phenotype=torch.zeros(1, 2)))
    with pytest.raises(ReconError, match="pose"):
        model(BodyParams(pose=torch.zeros(1, 5, 3)))
    with pytest.raises(ReconError, match="name"):
        load_body_model("mano")
    with pytest.raises(ReconError, match="name"):
        pose_preset("dancing")


def test_height_phenotype_changes_stature(model):
    phenotype = torch.full((2, len(model.phenotype_names)), 0.5)
    phenotype[:, model.phenotype_names.index("height")] = torch.tensor([0.0, 1.0])
    with torch.no_grad():
        out = model(BodyParams(phenotype=phenotype), proxy=False)
    stature = out.vertices[..., 1].amax(1) - out.vertices[..., 1].amin(1)
    assert stature[1] > stature[0] + 0.15


def _posed(model, name):
    with torch.no_grad():
        return model.articulate(BodyParams(pose=model.pose_from_dict(pose_preset(name))))


def test_pose_presets_do_what_they_say(model, rest):
    assert set(POSE_PRESETS) == {"standing", "walking", "sitting", "riding", "holding", "swinging"}
    for name in POSE_PRESETS:
        model.pose_from_dict(pose_preset(name))  # every bone exists
    standing, sitting = _posed(model, "standing"), _posed(model, "sitting")

    def height_above_sole(posed, part):
        return (posed.sole[0, 1] - posed.vertices[0, model.part_vertices[part], 1].max()).item()

    for s in (standing, sitting):
        assert (s.vertices[0, model.part_vertices["buttocks"], 2] > 0).any()
    assert height_above_sole(sitting, "buttocks") < height_above_sole(standing, "buttocks") - 0.25
    knees, hips = kp(sitting, "left_knee"), kp(sitting, "left_hip")
    assert knees[2] < hips[2] - 0.3 and abs(knees[1] - hips[1]) < 0.1  # thighs forward, level
    assert kp(sitting, "left_ankle")[1] > knees[1] + 0.3  # shins down
    riding = _posed(model, "riding")
    assert kp(riding, "left_wrist")[2] < -0.4 and kp(riding, "right_wrist")[2] < -0.4
    assert kp(riding, "left_knee")[2] < kp(riding, "left_hip")[2] - 0.2
    holding = _posed(model, "holding")
    for side in ("left", "right"):
        wrist, elbow = kp(holding, f"{side}_wrist"), kp(holding, f"{side}_elbow")
        assert wrist[2] < elbow[2] - 0.15 and abs(wrist[1] - elbow[1]) < 0.1  # forearm forward
    swinging = _posed(model, "swinging")
    shoulders_y = kp(swinging, "right_shoulder")[1]
    for side in ("left", "right"):
        assert kp(swinging, f"{side}_wrist")[1] < shoulders_y
    assert (kp(swinging, "left_wrist") - kp(swinging, "right_wrist")).norm() < 0.3
    walking = _posed(model, "walking")
    assert kp(walking, "left_ankle")[2] < kp(walking, "right_ankle")[2] - 0.3
    straight = standing.vertices[0, model.part_vertices["left_hand"]].mean(0)
    assert straight[1] > rest.vertices[0, model.part_vertices["left_hand"], 1].mean() + 0.1
    assert torch.isfinite(walking.vertices).all()

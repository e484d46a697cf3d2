"""The global transform and frame changes of recon.bodies (no body model needed)."""

import math

import pytest
import roma
import torch

from recon.bodies import BodyParams, global_transform
from recon.bodies.transform import (
    ANNY_TO_BODY,
    SMPL_TO_BODY,
    change_rotmat_frame,
    change_rotvec_frame,
    rotation_matrix,
)
from recon.errors import ReconError


def test_global_transform_matches_hand_computation():
    points = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]])
    rotation = torch.tensor([[0.0, 0.0, math.pi / 2]])  # +90 degrees about z: x -> y
    out = global_transform(points, rotation, torch.tensor([[1.0, 2.0, 3.0]]), torch.tensor([2.0]))
    expected = torch.tensor([[[1.0, 4.0, 3.0], [-3.0, 2.0, 3.0]]])
    torch.testing.assert_close(out, expected, atol=1e-6, rtol=0)


def test_rotation_matrix_input_equals_axis_angle_input():
    rotvec = torch.tensor([[0.3, -0.2, 0.9], [1.0, 0.5, -0.4]])
    points = torch.randn(2, 5, 3)
    by_vec = global_transform(points, rotvec)
    by_mat = global_transform(points, roma.rotvec_to_rotmat(rotvec))
    torch.testing.assert_close(by_vec, by_mat)


def test_gradcheck_global_transform_float64():
    torch.manual_seed(0)
    points = torch.randn(2, 4, 3, dtype=torch.float64, requires_grad=True)
    rotation = torch.randn(2, 3, dtype=torch.float64, requires_grad=True)
    translation = torch.randn(2, 3, dtype=torch.float64, requires_grad=True)
    scale = (torch.rand(2, dtype=torch.float64) + 0.5).requires_grad_()
    assert torch.autograd.gradcheck(global_transform, (points, rotation, translation, scale))


@pytest.mark.parametrize("frame", [ANNY_TO_BODY, SMPL_TO_BODY])
def test_native_frames_are_proper_rotations(frame):
    matrix = torch.tensor(frame)
    torch.testing.assert_close(matrix @ matrix.T, torch.eye(3))
    assert torch.det(matrix).item() == pytest.approx(1.0)


def test_anny_frame_maps_up_and_facing():
    to_body = torch.tensor(ANNY_TO_BODY)
    torch.testing.assert_close(
        to_body @ torch.tensor([0.0, 0.0, 1.0]), torch.tensor([0.0, -1.0, 0.0])
    )
    torch.testing.assert_close(
        to_body @ torch.tensor([0.0, -1.0, 0.0]), torch.tensor([0.0, 0.0, -1.0])
    )


def test_change_frame_conjugates_rotations():
    frame = torch.tensor(ANNY_TO_BODY)
    rotvec_a = torch.tensor([0.2, -0.7, 0.4])
    point_a = torch.tensor([0.3, 0.1, -0.5])
    rotated_b = frame @ (roma.rotvec_to_rotmat(rotvec_a) @ point_a)
    via_vec = roma.rotvec_to_rotmat(change_rotvec_frame(rotvec_a, frame)) @ (frame @ point_a)
    via_mat = change_rotmat_frame(roma.rotvec_to_rotmat(rotvec_a), frame) @ (frame @ point_a)
    torch.testing.assert_close(via_vec, rotated_b)
    torch.testing.assert_close(via_mat, rotated_b)


def test_bad_shapes_raise_recon_error():
    with pytest.raises(ReconError, match="shape"):
        rotation_matrix(torch.zeros(2, 4))
    with pytest.raises(ReconError, match="scale"):
        global_transform(torch.zeros(1, 2, 3), scale=torch.ones(1, 1))
    with pytest.raises(ReconError, match="batch"):
        _ = BodyParams(translation=torch.zeros(2, 3), scale=torch.ones(3)).batch_size


def test_three_axis_angles_are_not_read_as_one_matrix():
    rotvec = torch.tensor([[0.0, 0.0, math.pi / 2], [math.pi / 2, 0.0, 0.0], [0.0, 0.0, 0.0]])
    points = torch.tensor([[[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]]])
    out = global_transform(points, rotvec)  # (3, 3): one axis-angle per body
    expected = torch.tensor([[[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]]])
    torch.testing.assert_close(out, expected, atol=1e-6, rtol=0)
    torch.testing.assert_close(rotation_matrix(rotvec, batch_dims=1),
                               roma.rotvec_to_rotmat(rotvec))
    assert rotation_matrix(rotvec) is rotvec  # without batch_dims a (3, 3) is one matrix
    with pytest.raises(ReconError, match=r"\(B, 3\) axis-angle or \(B, 3, 3\)"):
        rotation_matrix(torch.zeros(3, 3, 3, 3), "global rotation", batch_dims=1)

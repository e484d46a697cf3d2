"""Named joints of the regressors' 3-D joint sets, matched to anny's points.

The fit's 26 targets (:data:`ANNY_TARGETS`): the 23 keypoints anny ships vertex weights for
(``anny.KeypointsRegressor.coco``: COCO-17 plus the big toe, small toe and heel of each foot),
the two hip joint centres (anny's ``upperleg01.L/R`` bone heads, SMPL's kinematic ``left_hip``
/ ``right_hip``), which fix the pelvis better than COCO's surface hips, and the top of the
head (anny's highest rest-pose vertex, the LSP "head top" of ROMP and SPIN's joint sets), which
fixes the height. Each table gives, per target, the index of the same point in a regressor's
joint array (None where the set has no such point):

- ``ROMP_71`` (ROMP and BEV ``joints``): 24 SMPL joints, 30 extra joints, 17 H36M joints; the
  hips are the extra set's 2-D-dataset hips (45 R_Hip, 46 L_Hip), as ROMP itself maps COCO.
- ``SPIN_44``: HMR2's 44 ``pred_keypoints_3d`` and the first 44 of FrankMocap's 49
  ``pred_joints_img``: OpenPose BODY_25, then SPIN's extra joints (LSP, MPII, H36M; the LSP
  head top at 25 + 13).
- SMPL-X (Multi-HMR ``j3d``): looked up by name in ``smplx.joint_names.JOINT_NAMES``.
"""

from __future__ import annotations

import numpy as np

ANNY_KEYPOINTS: tuple[str, ...] = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
    "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle", "left_big_toe",
    "right_big_toe", "left_small_toe", "right_small_toe", "left_heel", "right_heel",
)  # fmt: skip
HIP_JOINT_BONES: tuple[str, ...] = ("upperleg01.L", "upperleg01.R")
ANNY_TARGETS: tuple[str, ...] = ANNY_KEYPOINTS + ("left_hip_joint", "right_hip_joint",
                                                   "head_top")

# SMPL_24 + SMPL_EXTRA_30 (ROMP's names), then 17 H36M joints (indices 54-70).
ROMP_NAMES: tuple[str, ...] = (
    "Pelvis_SMPL", "L_Hip_SMPL", "R_Hip_SMPL", "Spine_SMPL", "L_Knee", "R_Knee", "Thorax_SMPL",
    "L_Ankle", "R_Ankle", "Thorax_up_SMPL", "L_Toe_SMPL", "R_Toe_SMPL", "Neck", "L_Collar",
    "R_Collar", "Jaw", "L_Shoulder", "R_Shoulder", "L_Elbow", "R_Elbow", "L_Wrist", "R_Wrist",
    "L_Hand", "R_Hand", "Nose", "R_Eye", "L_Eye", "R_Ear", "L_Ear", "L_BigToe", "L_SmallToe",
    "L_Heel", "R_BigToe", "R_SmallToe", "R_Heel", "L_Hand_thumb", "L_Hand_index",
    "L_Hand_middle", "L_Hand_ring", "L_Hand_pinky", "R_Hand_thumb", "R_Hand_index",
    "R_Hand_middle", "R_Hand_ring", "R_Hand_pinky", "R_Hip", "L_Hip", "Neck_LSP", "Head_top",
    "Pelvis", "Thorax_MPII", "Spine_H36M", "Jaw_H36M", "Head",
) + tuple(f"H36M_{k}" for k in range(17))  # fmt: skip

ROMP_71: tuple[int | None, ...] = tuple(ROMP_NAMES.index(n) for n in (
    "Nose", "L_Eye", "R_Eye", "L_Ear", "R_Ear", "L_Shoulder", "R_Shoulder", "L_Elbow",
    "R_Elbow", "L_Wrist", "R_Wrist", "L_Hip", "R_Hip", "L_Knee", "R_Knee", "L_Ankle", "R_Ankle",
    "L_BigToe", "R_BigToe", "L_SmallToe", "R_SmallToe", "L_Heel", "R_Heel", "L_Hip_SMPL",
    "R_Hip_SMPL", "Head_top",
))  # fmt: skip

OPENPOSE_NAMES: tuple[str, ...] = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "MidHip",
    "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar",
    "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel",
)  # fmt: skip

SPIN_EXTRA_NAMES: tuple[str, ...] = (
    "Right Ankle", "Right Knee", "Right Hip", "Left Hip", "Left Knee", "Left Ankle",
    "Right Wrist", "Right Elbow", "Right Shoulder", "Left Shoulder", "Left Elbow", "Left Wrist",
    "Neck (LSP)", "Top of Head (LSP)", "Pelvis (MPII)", "Thorax (MPII)", "Spine (H36M)",
    "Jaw (H36M)", "Head (H36M)",
)  # fmt: skip

SPIN_44: tuple[int | None, ...] = tuple(OPENPOSE_NAMES.index(n) for n in (
    "Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow",
    "LWrist", "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "LBigToe",
    "RBigToe", "LSmallToe", "RSmallToe", "LHeel", "RHeel",
)) + (None, None, len(OPENPOSE_NAMES) + SPIN_EXTRA_NAMES.index("Top of Head (LSP)"))  # fmt: skip


def smplx_table() -> tuple[int | None, ...]:
    """Indices of the targets in smplx's joint output (``smplx.joint_names.JOINT_NAMES``):
    its hips are kinematic joints, so they serve the hip joint targets, not COCO's."""
    from smplx.joint_names import JOINT_NAMES

    names = [None if n.endswith("_hip") else n for n in ANNY_KEYPOINTS]
    names += ["left_hip", "right_hip", None]
    return tuple(JOINT_NAMES.index(n) if n in JOINT_NAMES else None for n in names)


def to_anny_keypoints(joints: np.ndarray, table: tuple[int | None, ...]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(N, K, D) joints of a set -> (N, 26, D) in ANNY_TARGETS order and a (26,) bool of
    the targets the set has (the others are zero)."""
    out = np.zeros((joints.shape[0], len(ANNY_TARGETS), joints.shape[2]))
    valid = np.array([k is not None and k < joints.shape[1] for k in table])
    for i, k in enumerate(table):
        if valid[i]:
            out[:, i] = joints[:, k]
    return out, valid

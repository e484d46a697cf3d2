"""Old import names of PHOSA's pose search: it is ``recon.optimize.pose_search`` (one search
for every method)."""

from recon.optimize.pose_search import (
    PoseSearchSettings,
    box_translation,
    matrix_to_rot6d,
    pose_search,
    random_rotations,
    rot6d_to_matrix,
)

PhosaObjectSettings = PoseSearchSettings

__all__ = ["PhosaObjectSettings", "PoseSearchSettings", "box_translation", "matrix_to_rot6d",
           "pose_search", "random_rotations", "rot6d_to_matrix"]

"""Body-part vertex sets from a model's own skinning weights and rest-pose geometry.

A vertex belongs to a bone group when its skinning weights on the group's bones sum to more
than one half, so disjoint groups give disjoint sets. Rules, all in the body frame at rest
(x = the body's left, y = down, z = the body's back):

- left_hand / right_hand: the wrist, metacarpal and finger bones of that side.
- left_palm / right_palm: hand vertices whose outward normal points to the palm side
  (``palm_directions``, the hand's palm normal at rest), within 70 degrees.
- left_foot / right_foot: the foot (and toe) bones of that side.
- buttocks: the pelvis and upper-thigh bones, facing backwards (normal within 60 degrees of +z),
  below the root joint and above ``buttocks_lowest_y`` (the gluteal fold).
- back: the spine bones above the pelvis, facing backwards (within 60 degrees of +z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import trimesh

from recon.categories import BODY_PARTS
from recon.errors import ReconError

PALM_COS = float(np.cos(np.radians(70.0)))
BACK_COS = float(np.cos(np.radians(60.0)))


@dataclass(frozen=True)
class PartBones:
    """Bone-name groups that define the parts of one rig."""

    left_hand: tuple[str, ...]
    right_hand: tuple[str, ...]
    left_foot: tuple[str, ...]
    right_foot: tuple[str, ...]
    hips: tuple[str, ...]
    spine: tuple[str, ...]


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) area-weighted unit vertex normals of a mesh with outward winding."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    return np.asarray(mesh.vertex_normals)


def palm_direction(
    hand_points: np.ndarray, knuckle: np.ndarray, fingertip: np.ndarray
) -> np.ndarray:
    """Unit palm normal of a hand: its thinnest principal axis, signed so that the finger
    curls towards it (a relaxed hand's fingertip lies on the palm side of its knuckle).

    hand_points: (N, 3); knuckle, fingertip: (3,) joint positions of one finger."""
    centred = hand_points - hand_points.mean(axis=0)
    thinnest = np.linalg.svd(centred, full_matrices=False)[2][-1]
    curl = float(np.dot(fingertip - knuckle, thinnest))
    if abs(curl) < 1e-4:
        raise ReconError("palm direction: the finger does not curl; give the palm side explicitly")
    return thinnest * np.sign(curl)


def group_mask(
    weights: np.ndarray, bone_names: tuple[str, ...], group: tuple[str, ...]
) -> np.ndarray:
    """(V,) bool: vertices whose weights (V, J) on the named bones sum to more than 0.5."""
    ids = [bone_names.index(name) for name in group]
    return weights[:, ids].sum(axis=1) > 0.5


def derive_part_vertices(
    rest_vertices: np.ndarray,
    faces: np.ndarray,
    weights: np.ndarray,
    bone_names: tuple[str, ...],
    bones: PartBones,
    palm_directions: dict[str, np.ndarray],
    root_y: float,
    buttocks_lowest_y: float,
    device: torch.device | str = "cpu",
) -> dict[str, torch.Tensor]:
    """Vertex ids of every body part.

    rest_vertices: (V, 3) body frame at rest; faces: (F, 3); weights: (V, J) dense skinning
    weights in ``bone_names`` order; palm_directions: {"left", "right": (3,) unit vectors};
    root_y, buttocks_lowest_y: heights (y down) bounding the buttocks.
    Returns {part: (n,) int64 tensor}; raises ReconError when a part comes out empty.
    """
    normals = vertex_normals(rest_vertices, faces)  # (V, 3)
    facing_back = normals[:, 2] > BACK_COS
    y = rest_vertices[:, 1]
    masks: dict[str, np.ndarray] = {}
    for side in ("left", "right"):
        hand = group_mask(weights, bone_names, getattr(bones, f"{side}_hand"))
        masks[f"{side}_hand"] = hand
        masks[f"{side}_palm"] = hand & (normals @ palm_directions[side] > PALM_COS)
        masks[f"{side}_foot"] = group_mask(weights, bone_names, getattr(bones, f"{side}_foot"))
    hips = group_mask(weights, bone_names, bones.hips)
    masks["buttocks"] = hips & facing_back & (y > root_y) & (y < buttocks_lowest_y)
    masks["back"] = group_mask(weights, bone_names, bones.spine) & facing_back & (y < root_y)
    parts = {}
    for name in BODY_PARTS:
        ids = np.flatnonzero(masks[name])
        if ids.size == 0:
            raise ReconError(f"body part '{name}' has no vertex; check the rig's bone names")
        parts[name] = torch.as_tensor(ids, dtype=torch.int64, device=device)
    return parts

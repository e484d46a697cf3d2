"""The body-model protocol and its small frozen value types.

Frames. Every backend returns points in the *body frame* or the *camera frame*, both with the
camera axis convention (x right, y down, z forward, metres):

- body frame: the posed body before the global transform. Its origin is the root joint (the
  pelvis) of the rest pose, which the body pose never moves; at rest the person stands upright
  (head towards -y), faces -z (towards a camera at the origin looking along +z) and has their
  left side at +x.
- camera frame: ``p_cam = scale * (R(rotation) @ p_body) + translation``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Protocol, runtime_checkable

import torch

from recon.bodies.transform import global_transform
from recon.errors import input_error

COCO_KEYPOINT_NAMES: tuple[str, ...] = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)


@dataclass(frozen=True)
class BodyParams:
    """Parameters of a batch of B bodies; ``None`` means the default of each field.

    pose: (B, J, 3) axis-angle per bone (J = ``model.bone_names``), each the bone's rotation
        relative to its parent, its axis in body-frame axes at rest; or (B, J, 3, 3) matrices.
        Default: the rest pose (all zeros).
    phenotype: (B, P) shape parameters (P = ``model.phenotype_names``); anny: values in [0, 1],
        0.5 the average; smplx: betas, 0 the average. Default: the average body.
    rotation: (B, 3) axis-angle or (B, 3, 3) matrix of the global rotation. Default: identity.
    translation: (B, 3) camera-frame position of the body-frame origin. Default: zeros.
    scale: (B,) global scale about the body-frame origin. Default: ones.
    """

    pose: torch.Tensor | None = None
    phenotype: torch.Tensor | None = None
    rotation: torch.Tensor | None = None
    translation: torch.Tensor | None = None
    scale: torch.Tensor | None = None

    @property
    def batch_size(self) -> int:
        """B, read from the first field given (1 when none is)."""
        sizes = {
            f.name: getattr(self, f.name).shape[0]
            for f in fields(self)
            if getattr(self, f.name) is not None
        }
        if len(set(sizes.values())) > 1:
            raise input_error("BodyParams", "batch sizes", sizes, "one batch size B for all fields")
        return next(iter(sizes.values()), 1)


@dataclass(frozen=True)
class PosedBody:
    """A posed batch of B bodies, all in one frame (body or camera).

    vertices: (B, V, 3) full mesh, or None when not computed.
    proxy_vertices: (B, Vp, 3) watertight low-resolution proxy, or None when not computed.
    keypoints: (B, 17, 3) COCO keypoints (``COCO_KEYPOINT_NAMES`` order), or None when the full
        mesh was not computed.
    joints: (B, J, 3) bone heads (joint centres) in ``model.bone_names`` order.
    root: (B, 3) the root joint (the body-frame origin).
    sole: (B, 3) the point below the root on the lowest plane the body reaches along its own
        down axis: in the body frame (0, max_y, 0) over the computed mesh vertices. To stand a
        person upright on a ground plane, place ``sole`` on it.
    """

    vertices: torch.Tensor | None
    proxy_vertices: torch.Tensor | None
    keypoints: torch.Tensor | None
    joints: torch.Tensor
    root: torch.Tensor
    sole: torch.Tensor

    def placed(
        self,
        rotation: torch.Tensor | None = None,
        translation: torch.Tensor | None = None,
        scale: torch.Tensor | None = None,
    ) -> PosedBody:
        """This body (in the body frame) moved by the global transform into the camera frame;
        gradients reach rotation (B, 3) or (B, 3, 3), translation (B, 3) and scale (B,)."""

        def move(points: torch.Tensor | None) -> torch.Tensor | None:
            if points is None:
                return None
            return global_transform(points, rotation, translation, scale)

        return replace(
            self,
            vertices=move(self.vertices),
            proxy_vertices=move(self.proxy_vertices),
            keypoints=move(self.keypoints),
            joints=move(self.joints),
            root=move(self.root[:, None])[:, 0],
            sole=move(self.sole[:, None])[:, 0],
        )


@runtime_checkable
class BodyModel(Protocol):
    """A parametric body with a full mesh, a watertight proxy, part sets and COCO keypoints.

    Attributes (tensors on ``device``):
        name: backend name ("anny", "smplx").
        device: torch.device the model runs on.
        faces: (F, 3) int64 full-mesh faces, outward winding.
        proxy_faces: (Fp, 3) int64 proxy faces, outward winding, watertight.
        part_vertices: {part in BODY_PARTS: (n,) int64 full-mesh vertex ids}.
        proxy_part_vertices: {part in BODY_PARTS: (n,) int64 proxy vertex ids}.
        bone_names: the J bones that ``BodyParams.pose`` indexes.
        phenotype_names: the P entries of ``BodyParams.phenotype``.
        keypoint_names: COCO_KEYPOINT_NAMES.
    """

    name: str
    device: torch.device
    faces: torch.Tensor
    proxy_faces: torch.Tensor
    part_vertices: dict[str, torch.Tensor]
    proxy_part_vertices: dict[str, torch.Tensor]
    bone_names: tuple[str, ...]
    phenotype_names: tuple[str, ...]
    keypoint_names: tuple[str, ...]

    def rest_params(self, batch_size: int = 1) -> BodyParams:
        """Explicit default parameters: rest pose, average body, identity transform."""
        ...

    def pose_from_dict(
        self, bone_rotations: dict[str, object], batch_size: int = 1
    ) -> torch.Tensor:
        """(B, J, 3) pose from {bone name: axis-angle (3,) or (B, 3)}, other bones at rest."""
        ...

    def articulate(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        """The posed body in the body frame (params' rotation/translation/scale ignored)."""
        ...

    def __call__(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        """The posed body in the camera frame: ``articulate(params).placed(...)``."""
        ...


def pose_tensor_from_dict(
    bone_rotations: dict[str, object],
    bone_names: tuple[str, ...],
    batch_size: int,
    dtype: torch.dtype,
    device: torch.device,
    source: str,
) -> torch.Tensor:
    """(B, J, 3) axis-angle pose from {bone: (3,) or (B, 3) axis-angle}; other bones zero."""
    pose = torch.zeros(batch_size, len(bone_names), 3, dtype=dtype, device=device)
    for bone, value in bone_rotations.items():
        if bone not in bone_names:
            raise input_error(source, "bone", bone, f"one of the model's bones {bone_names[:6]}...")
        rotvec = torch.as_tensor(value, dtype=dtype, device=device)
        if rotvec.shape not in ((3,), (batch_size, 3)):
            raise input_error(
                source,
                f"rotation of '{bone}'",
                tuple(rotvec.shape),
                f"(3,) or ({batch_size}, 3) axis-angle",
            )
        pose[:, bone_names.index(bone)] = rotvec
    return pose

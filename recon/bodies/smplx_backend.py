"""SMPL / SMPL-X behind the BodyModel protocol, through the optional ``smplx`` package.

The model files are licence-gated: download SMPL from https://smpl.is.tue.mpg.de or SMPL-X from
https://smpl-x.is.tue.mpg.de and pass the file (``SMPL_NEUTRAL.pkl``, ``SMPLX_NEUTRAL.npz``,
...) as ``model_path``. The phenotype is the betas; the pose covers every joint of the
kinematic tree (SMPL: 24, SMPL-X: 55, the root first; hands without PCA). The model's own mesh
serves as the proxy (``proxy_vertices`` is ``vertices``), and part sets come from its skinning
weights. SMPL's native frame (Y up, faces +Z) is turned to the body frame (y down, faces -z);
the body-frame origin is the rest-pose pelvis joint of the given betas.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import roma
import torch

from recon.bodies.parts import PartBones, derive_part_vertices
from recon.bodies.transform import SMPL_TO_BODY, change_rotvec_frame
from recon.bodies.types import (
    COCO_KEYPOINT_NAMES,
    BodyParams,
    PosedBody,
    pose_tensor_from_dict,
)
from recon.errors import ReconError, input_error

SMPL_JOINT_NAMES = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)  # fmt: skip
# Extra joints smplx appends after the kinematic ones, from mesh vertices, in this order.
FACE_KEYPOINTS = ("nose", "right_eye", "left_eye", "right_ear", "left_ear")
DOWNLOAD_HINT = (
    "an SMPL or SMPL-X model file (.pkl or .npz); download it after registering at "
    "https://smpl.is.tue.mpg.de (SMPL) or https://smpl-x.is.tue.mpg.de (SMPL-X)"
)
FINGERS = ("index", "middle", "pinky", "ring", "thumb")


class SmplxBody:
    """SMPL / SMPL-X via ``smplx``; see the module docstring for what differs from anny."""

    name = "smplx"

    def __init__(
        self,
        model_path: str | Path,
        device: torch.device | str = "cpu",
        dtype: torch.dtype = torch.float32,
        num_betas: int = 10,
    ):
        path = Path(model_path).expanduser()
        if not path.is_file():
            raise input_error(path, "model_path", str(path), DOWNLOAD_HINT)
        try:
            import smplx
            from smplx.joint_names import JOINT_NAMES
        except ImportError as error:
            raise ReconError(
                "the smplx backend needs the optional package: pip install smplx"
            ) from error
        self.device, self.dtype = torch.device(device), dtype
        try:
            model = smplx.create(
                str(path),
                num_betas=num_betas,
                use_pca=False,
                ext=path.suffix.lstrip("."),
                dtype=dtype,
            )
        except (ValueError, KeyError, AssertionError, OSError, AttributeError, TypeError,
                IndexError, EOFError, pickle.UnpicklingError) as error:
            raise input_error(
                path, "model file", type(error).__name__ + f": {error}", DOWNLOAD_HINT
            ) from error
        self._model = model.to(self.device)
        self.model_type = model.name().lower().replace("-", "")
        joint_count = int(model.J_regressor.shape[0])
        names = SMPL_JOINT_NAMES if self.model_type == "smpl" else tuple(JOINT_NAMES[:55])
        if len(names) != joint_count:
            raise input_error(path, "joint count", joint_count, f"{len(names)} ({self.model_type})")
        self.bone_names: tuple[str, ...] = names
        self.phenotype_names = tuple(f"beta{i}" for i in range(model.num_betas))
        self.keypoint_names = COCO_KEYPOINT_NAMES
        self._keypoint_index = torch.tensor(
            [joint_count + FACE_KEYPOINTS.index(k) if k in FACE_KEYPOINTS else names.index(k)
             for k in COCO_KEYPOINT_NAMES], device=self.device)  # fmt: skip
        self._to_body = torch.tensor(SMPL_TO_BODY, dtype=dtype, device=self.device)
        self.faces = model.faces_tensor.to(self.device)
        self.proxy_faces = self.faces
        self.part_vertices = self._derive_parts()
        self.proxy_part_vertices = self.part_vertices

    def native_origin(self, betas: torch.Tensor) -> torch.Tensor:
        """(B, 3) the rest-pose pelvis of ``betas`` (B, P) in the model's native frame: the
        body-frame origin, and the point smplx's global orientation turns about (an smplx
        ``transl`` t puts it at ``native_origin + t``)."""
        betas = betas.to(self.device, self.dtype)
        shaped = self._model.v_template + torch.einsum(
            "bl,vcl->bvc", betas, self._model.shapedirs[..., : betas.shape[1]])  # (B, V, 3)
        return torch.einsum("v,bvc->bc", self._model.J_regressor[0], shaped)

    @property
    def hand_pose_mean(self) -> torch.Tensor | None:
        """(30, 3) native-frame axis-angle that SMPL-X adds to the left then right hand
        pose (``flat_hand_mean=False``); None for SMPL."""
        if self.model_type != "smplx":
            return None
        mean = torch.cat([self._model.left_hand_mean, self._model.right_hand_mean])
        return mean.reshape(30, 3).to(self.device, self.dtype)

    def rest_params(self, batch_size: int = 1) -> BodyParams:
        kw = dict(dtype=self.dtype, device=self.device)
        return BodyParams(
            pose=torch.zeros(batch_size, len(self.bone_names), 3, **kw),
            phenotype=torch.zeros(batch_size, len(self.phenotype_names), **kw),
            rotation=torch.zeros(batch_size, 3, **kw),
            translation=torch.zeros(batch_size, 3, **kw),
            scale=torch.ones(batch_size, **kw),
        )

    def pose_from_dict(
        self, bone_rotations: dict[str, object], batch_size: int = 1
    ) -> torch.Tensor:
        return pose_tensor_from_dict(
            bone_rotations,
            self.bone_names,
            batch_size,
            self.dtype,
            self.device,
            f"{self.model_type} pose",
        )

    def _pose_kwargs(self, params: BodyParams, batch_size: int) -> dict[str, torch.Tensor]:
        """smplx keyword arguments: native-frame axis-angles, flattened to (B, n * 3)."""
        count = len(self.bone_names)
        if params.pose is None:
            rotvec = torch.zeros(batch_size, count, 3, dtype=self.dtype, device=self.device)
        else:
            pose = params.pose.to(device=self.device, dtype=self.dtype)
            if pose.shape[1:2] != (count,) or pose.shape[-1] != 3:
                raise input_error(
                    f"{self.model_type} pose",
                    "shape",
                    tuple(pose.shape),
                    f"(B, {count}, 3) axis-angle or (B, {count}, 3, 3)",
                )
            if pose.shape[-2:] == (3, 3):
                pose = roma.rotmat_to_rotvec(pose)
            rotvec = change_rotvec_frame(pose, self._to_body.T)
        spans = {"global_orient": (0, 1), "body_pose": (1, count if count == 24 else 22)}
        if count == 55:
            spans |= {
                "jaw_pose": (22, 23),
                "leye_pose": (23, 24),
                "reye_pose": (24, 25),
                "left_hand_pose": (25, 40),
                "right_hand_pose": (40, 55),
            }
        return {key: rotvec[:, a:b].reshape(batch_size, -1) for key, (a, b) in spans.items()}

    def articulate(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        batch_size = params.batch_size
        betas = params.phenotype
        if betas is None:
            betas = torch.zeros(
                batch_size, len(self.phenotype_names), dtype=self.dtype, device=self.device
            )
        elif betas.shape != (batch_size, len(self.phenotype_names)):
            raise input_error(
                f"{self.model_type} phenotype",
                "shape",
                tuple(betas.shape),
                f"({batch_size}, {len(self.phenotype_names)}) betas",
            )
        kwargs = self._pose_kwargs(params, batch_size)
        if self.model_type == "smplx":
            kwargs["expression"] = torch.zeros(
                batch_size, self._model.num_expression_coeffs, dtype=self.dtype, device=self.device
            )
        out = self._model(
            betas=betas.to(self.device, self.dtype),
            pose2rot=True,
            transl=torch.zeros(batch_size, 3, dtype=self.dtype, device=self.device),
            **kwargs,
        )
        origin = out.joints[:, :1]  # (B, 1, 3) the pelvis, fixed by the pose

        def to_body(points: torch.Tensor) -> torch.Tensor:
            return (points - origin) @ self._to_body.T

        vertices = to_body(out.vertices)  # (B, V, 3)
        all_joints = to_body(out.joints)  # (B, J + extra, 3)
        lowest = vertices[..., 1].amax(dim=1)
        zero = torch.zeros_like(lowest)
        return PosedBody(
            vertices=vertices if full else None,
            proxy_vertices=vertices if proxy else None,
            keypoints=all_joints[:, self._keypoint_index] if full else None,
            joints=all_joints[:, : len(self.bone_names)],
            root=all_joints[:, 0],
            sole=torch.stack([zero, lowest, zero], dim=-1),
        )

    def __call__(self, params: BodyParams, full: bool = True, proxy: bool = True) -> PosedBody:
        posed = self.articulate(params, full=full, proxy=proxy)
        return posed.placed(params.rotation, params.translation, params.scale)

    def _derive_parts(self) -> dict[str, torch.Tensor]:
        with torch.no_grad():
            rest = self.articulate(BodyParams())
        names = self.bone_names

        def hand(side: str) -> tuple[str, ...]:
            return tuple(
                n
                for n in names
                if n in (f"{side}_wrist", f"{side}_hand")
                or (n.startswith(f"{side}_") and n[len(side) + 1 : -1] in FINGERS)
            )

        bones = PartBones(
            left_hand=hand("left"), right_hand=hand("right"),
            left_foot=("left_ankle", "left_foot"), right_foot=("right_ankle", "right_foot"),
            hips=("pelvis", "left_hip", "right_hip"), spine=("spine1", "spine2", "spine3"),
        )  # fmt: skip
        joints = rest.joints[0].double().cpu().numpy()
        hip_y, knee_y = joints[names.index("left_hip"), 1], joints[names.index("left_knee"), 1]
        down = np.array([0.0, 1.0, 0.0])  # the rest T-pose holds the palms facing down
        return derive_part_vertices(
            rest.vertices[0].double().cpu().numpy(), self.faces.cpu().numpy(),
            self._model.lbs_weights.double().cpu().numpy(), names, bones,
            {"left": down, "right": down}, root_y=0.0,
            buttocks_lowest_y=float(hip_y + 0.45 * (knee_y - hip_y)), device=self.device,
        )  # fmt: skip

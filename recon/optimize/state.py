"""What the optimisation stages move: people and objects as rigid meshes with a similarity.

A person keeps the pose and shape the regressor gave (pose never changes here); a person
moves as ``world = s * (R(omega) @ R0 @ v_body + t0 + dt)``: the rotation residual ``omega``
turns the body about its own origin, ``dt`` shifts it, and the scale ``s = exp(log_s)`` scales
the whole placed body about the camera centre — PHOSA's intrinsic scale, which slides the
person along the viewing rays without changing its projection. An object is
``world = exp(log_s) * R(omega) @ R0 @ v_exemplar + t`` (scale about its own centre).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import Tensor


def axis_angle_matrix(omega: Tensor) -> Tensor:
    """(..., 3) axis-angle -> (..., 3, 3) rotation, differentiable (also at omega = 0)."""
    import roma

    return roma.rotvec_to_rotmat(omega)


@dataclass
class Person:
    """A person to place. Body-frame meshes are constant; parameters require grad."""

    id: str
    body_full: Tensor  # (V, 3) body frame
    body_proxy: Tensor  # (Vp, 3) body frame
    faces: Tensor  # (F, 3)
    proxy_faces: Tensor  # (Fp, 3)
    R0: Tensor  # (3, 3)
    t0: Tensor  # (3,)
    mask: np.ndarray | None  # (H, W) visible mask at full resolution, None when undetected
    part_ids: dict[str, Tensor] = field(default_factory=dict)  # proxy vertex ids per body part
    detection: int | None = None  # index of its detection (None when undetected)
    # the intrinsic scale the person-scale prior holds it to: the regressor's (1), or where
    # evidence placed it before the stages (ours' ground_first)
    scale_ref: float = 1.0
    omega: Tensor = None  # (3,)
    dt: Tensor = None  # (3,)
    log_s: Tensor = None  # ()

    def __post_init__(self) -> None:
        like = self.t0
        self.omega = torch.zeros(3, dtype=like.dtype, device=like.device)
        self.dt = torch.zeros(3, dtype=like.dtype, device=like.device)
        self.log_s = torch.zeros((), dtype=like.dtype, device=like.device)

    def rotation(self) -> Tensor:
        return axis_angle_matrix(self.omega) @ self.R0

    def similarity(self) -> tuple[Tensor, Tensor, Tensor]:
        """(R, T, s) with world = s * R @ v + T for body-frame v."""
        s = torch.exp(self.log_s)
        return self.rotation(), s * (self.t0 + self.dt), s

    def world(self, which: str = "proxy") -> Tensor:
        v = self.body_proxy if which == "proxy" else self.body_full
        R, T, s = self.similarity()
        return s * v @ R.T + T


def ray_direction(p: Person) -> Tensor:
    """(3,) unit direction from the camera centre through the person's origin now: a shift
    of ``dt`` along it keeps the origin's pixel (ours' along_rays); no gradient."""
    with torch.no_grad():
        offset = p.t0 + p.dt
        return offset / offset.norm()


def similarities(people: list[Person]) -> list[tuple[Tensor, Tensor, Tensor]]:
    """Every person's ``similarity()``, their rotation residuals turned in one batched call."""
    if not people:
        return []
    turns = axis_angle_matrix(torch.stack([p.omega for p in people]))  # (N, 3, 3)
    out = []
    for p, turn in zip(people, turns, strict=True):
        s = torch.exp(p.log_s)
        out.append((turn @ p.R0, s * (p.t0 + p.dt), s))
    return out


@dataclass
class Placed:
    """An object pose: ``world = exp(log_s) * R(omega) @ R0 @ v + t(uvl)``.

    The translation is parametrised by where it projects and how far it is,
    ``t = exp(l) * ((u - cx) / f, (v - cy) / f, 1)`` with ``uvl = (u, v, l)`` (pixels, pixels,
    log metres), which keeps a fit's step sizes meaningful at any depth.
    """

    R0: Tensor  # (3, 3)
    omega: Tensor  # (3,)
    uvl: Tensor  # (3,)
    log_s: Tensor  # ()
    intrinsics: tuple[float, float, float]  # f, cx, cy of the full image

    def rotation(self) -> Tensor:
        return axis_angle_matrix(self.omega) @ self.R0

    def translation(self) -> Tensor:
        f, cx, cy = self.intrinsics
        z = torch.exp(self.uvl[2])
        return torch.stack([(self.uvl[0] - cx) / f * z, (self.uvl[1] - cy) / f * z, z])

    def apply(self, v: Tensor) -> Tensor:
        return torch.exp(self.log_s) * v @ self.rotation().T + self.translation()

    def detached(self) -> Placed:
        return Placed(self.rotation().detach(), torch.zeros_like(self.omega),
                      self.uvl.detach().clone(), self.log_s.detach().clone(), self.intrinsics)

    @staticmethod
    def project(t: Tensor, intrinsics: tuple[float, float, float]) -> Tensor:
        """(3,) uvl of a translation t (3,): the one conversion translation -> (u, v, log z)."""
        f, cx, cy = intrinsics
        return torch.stack([f * t[0] / t[2] + cx, f * t[1] / t[2] + cy, torch.log(t[2])])

    @staticmethod
    def from_translation(R0: Tensor, t: Tensor, log_s: Tensor,
                         intrinsics: tuple[float, float, float]) -> Placed:
        return Placed(R0, torch.zeros_like(t), Placed.project(t, intrinsics), log_s, intrinsics)


@dataclass
class ObjectFit:
    """An object after fitting: the chosen exemplar, occluder subset, target and pose."""

    id: str
    category: str
    exemplar: str
    vertices: Tensor  # (V, 3) exemplar canonical frame
    faces: Tensor  # (F, 3)
    part_ids: dict[str, Tensor]
    contacts: dict[str, tuple[str, ...]]
    scale_mean: float
    scale_std: float
    pose: Placed
    target: np.ndarray  # (H, W) full-resolution mask the fit used (refined or occluded)
    eta: np.ndarray  # (H, W) no-occlusion indicator used with it
    visible_mask: np.ndarray  # (H, W) the detector's visible mask
    subset: tuple[int, ...] = ()  # the removed occluders (indices into the detections)
    loss: float = float("nan")
    # ids of the people among the removed occluders: in front of the object where they overlap
    occluders: tuple[str, ...] = ()
    extent: float = 2.0  # longest dimension of the exemplar at scale 1 (m): PHOSA's units
    # ours' subset_energy: the object stage's next-best fits of this object (ObjectFit, each
    # with no alternatives), its rule's order; the joint energy chooses among them and this
    alternatives: tuple = ()

    def world(self) -> Tensor:
        return self.pose.apply(self.vertices)

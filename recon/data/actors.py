"""Posed people and placed objects of a synthetic scene, in the level world frame.

The level frame has the camera axis convention with the camera at the origin looking
horizontally: x right, y down (gravity), z forward; the ground is the plane y = camera height.
The generator later tilts everything into the (pitched) camera frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import trimesh

from recon.bodies import BodyParams
from recon.data.contact import rotation_y


@dataclass
class Actor:
    """One instance being composed: a mesh in the level frame plus what made it."""

    id: str
    kind: str  # "human" | "object"
    category: str
    vertices: np.ndarray  # (V, 3) level frame
    faces: np.ndarray  # (F, 3)
    collider: trimesh.Trimesh  # watertight mesh used for fast contact checks (proxy for people)
    parts: dict[str, np.ndarray] = field(default_factory=dict)  # vertex ids of named parts
    meta: dict[str, Any] = field(default_factory=dict)

    def translate(self, offset: np.ndarray) -> None:
        self.vertices = self.vertices + offset
        self.collider.apply_translation(offset)
        self._full = None
        if "translation" in self.meta:
            self.meta["translation"] = (np.asarray(self.meta["translation"]) + offset).tolist()

    def set_vertices(self, vertices: np.ndarray, collider_vertices: np.ndarray) -> None:
        """Replace the mesh and collider positions (a rotation applied by the caller)."""
        self.vertices = vertices
        self.collider.vertices = collider_vertices
        self._full = None

    @property
    def full_mesh(self) -> trimesh.Trimesh:
        """The full mesh as placed now (for the exact contact check)."""
        if getattr(self, "_full", None) is None:
            self._full = trimesh.Trimesh(self.vertices, self.faces, process=False)
        return self._full

    def part_points(self, part: str) -> np.ndarray:
        return self.vertices[self.parts[part]]

    @property
    def centroid(self) -> np.ndarray:
        return self.vertices.mean(axis=0)


@dataclass(frozen=True)
class PersonSpec:
    slot: int
    pose_name: str
    pose: dict[str, tuple[float, float, float]]
    phenotype: dict[str, float]
    yaw: float  # radians about the vertical axis; 0 faces the camera


def pose_person(model, spec: PersonSpec, actor_id: str) -> Actor:
    """Pose a body (in its body frame: upright, facing -z), turn it by ``spec.yaw`` and stand
    it with its sole at the level-frame origin; move it into place afterwards."""
    phen = torch.tensor([[spec.phenotype.get(n, 0.5) for n in model.phenotype_names]],
                        dtype=torch.float32, device=model.device)
    pose = model.pose_from_dict({k: torch.tensor(v, dtype=torch.float32)
                                 for k, v in spec.pose.items()})
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=pose, phenotype=phen))
    rot = rotation_y(spec.yaw)
    sole = body.sole[0].cpu().numpy().astype(np.float64)
    translation = -rot @ sole
    full = body.vertices[0].cpu().numpy().astype(np.float64) @ rot.T + translation
    proxy = body.proxy_vertices[0].cpu().numpy().astype(np.float64) @ rot.T + translation
    collider = trimesh.Trimesh(proxy, model.proxy_faces.cpu().numpy(), process=False)
    parts = {name: ids.cpu().numpy() for name, ids in model.part_vertices.items()}
    meta = {"slot": spec.slot, "pose_name": spec.pose_name, "pose": spec.pose,
            "phenotype": spec.phenotype, "rotation_level": rot.tolist(),
            "translation": translation.tolist(), "yaw": spec.yaw}
    keypoints = body.keypoints[0].cpu().numpy().astype(np.float64) @ rot.T + translation
    actor = Actor(actor_id, "human", "person", full, model.faces.cpu().numpy(), collider,
                  parts, meta)
    actor.meta["keypoints"] = keypoints
    return actor


def place_object(exemplar, actor_id: str, yaw: float, scale: float = 1.0,
                 rotation: np.ndarray | None = None) -> Actor:
    """An exemplar turned by ``yaw`` (or an explicit level-frame rotation), scaled, with its
    ground contact at the level-frame origin."""
    rot = rotation if rotation is not None else rotation_y(yaw)
    verts = np.asarray(exemplar.vertices, np.float64) * scale @ rot.T
    translation = np.array([0.0, -verts[:, 1].max(), 0.0])
    verts = verts + translation
    collider = trimesh.Trimesh(verts, np.asarray(exemplar.faces), process=False)
    meta = {"exemplar": exemplar.name, "rotation_level": rot.tolist(),
            "translation": translation.tolist(), "scale": scale}
    return Actor(actor_id, "object", exemplar.category, verts, np.asarray(exemplar.faces),
                 collider, {k: np.asarray(v) for k, v in exemplar.parts.items()}, meta)

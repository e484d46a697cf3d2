"""The exemplar mesh of an object category and the per-category scale prior.

Object frame (camera axis convention, metres): x right, y down (up is -y, gravity +y),
z forward, so the side of the object meant to be seen faces -z, toward a camera at the
origin looking along +z. The origin is the centre of the mesh's bounding box. Upright on a
ground plane, the object touches it at its largest y, ``ground_y``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import trimesh


@dataclass(frozen=True)
class ScalePrior:
    """Gaussian prior on an object's intrinsic scale, a factor on its exemplar.

    ``std`` is the spread of real sizes in log units (the standard deviation of log s); for
    spreads of 0.2 and less it is also the relative spread of s itself.
    """

    mean: float
    std: float


@dataclass(frozen=True, eq=False)
class Exemplar:
    """One watertight, outward-wound exemplar mesh with labelled parts.

    Attributes:
        name: ``"<category>/<variant>"``, e.g. ``"bicycle/road"``.
        category: one of ``recon.categories.OBJECT_CATEGORIES``.
        vertices: (V, 3) float32, object frame, metres (read-only).
        faces: (F, 3) int64 vertex ids, counter-clockwise seen from outside (read-only).
        parts: part name -> sorted vertex ids (K,) int64 of the vertices on that part.
        part_anchors: part name -> (3,) float32 point where a person meets the part, on its
            surface (a seat's top, a backrest's front, a deck's top) or at its core (a handle,
            a grip), in the object frame.
        contacts: part name -> names from ``BODY_PARTS`` that touch it; only parts a person
            touches appear (others, such as wheels or grips, are there for posing and
            placement).
        description: one line on what the exemplar models and how it is oriented.
    """

    name: str
    category: str
    vertices: np.ndarray
    faces: np.ndarray
    parts: dict[str, np.ndarray]
    part_anchors: dict[str, np.ndarray]
    contacts: dict[str, tuple[str, ...]]
    description: str

    @property
    def ground_y(self) -> float:
        """Largest y of the mesh: where it meets a ground plane when standing upright."""
        return float(self.vertices[:, 1].max())

    @property
    def extents(self) -> np.ndarray:
        """(3,) bounding-box edge lengths along x, y, z in metres."""
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    @property
    def longest_dimension(self) -> float:
        """Largest bounding-box edge, in metres (what the size ranges bound)."""
        return float(self.extents.max())

    def to_trimesh(self) -> trimesh.Trimesh:
        """A new ``trimesh.Trimesh`` (float64 copy, not re-processed)."""
        return trimesh.Trimesh(
            self.vertices.astype(np.float64), self.faces.copy(), process=False
        )


def scaled(exemplar: Exemplar, factor: float | np.ndarray,
           name: str | None = None) -> Exemplar:
    """``exemplar`` scaled about its bounding-box centre (the origin) by ``factor`` (a number,
    or (3,) factors along x, y, z), renamed ``name`` when given."""
    def frozen(a):
        a = np.ascontiguousarray(a)
        a.setflags(write=False)
        return a

    return replace(exemplar, name=exemplar.name if name is None else name,
                   vertices=frozen((exemplar.vertices * factor).astype(np.float32)),
                   part_anchors={k: frozen((v * factor).astype(np.float32))
                                 for k, v in exemplar.part_anchors.items()})

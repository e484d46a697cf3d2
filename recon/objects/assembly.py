"""From named solids and part rules to an ``Exemplar``.

A builder describes an exemplar as ``Piece`` solids in the modelling frame of
``recon.objects.shapes`` and ``PartRule`` labels. The pieces are united with manifold3d,
which records from which piece every output triangle came, so part vertex ids are read off
the united mesh itself, optionally narrowed by a region box and by the direction a face
looks. The mesh is then turned into the object frame by a half turn about x (y up becomes
y down; the side that faced the viewer now faces -z, the camera) and centred on its
bounding box.
"""

from __future__ import annotations

from dataclasses import dataclass

import manifold3d as mf
import numpy as np
import trimesh

from recon.categories import BODY_PARTS
from recon.errors import ReconError
from recon.objects.exemplar import Exemplar

# Modelling frame (x fwd, y up, z to viewer) -> object frame (x right, y down, z away).
MODEL_TO_OBJECT = np.diag([1.0, -1.0, -1.0])
ANCHOR_KINDS = ("centre", "top", "front")
FACING_COSINE = 0.5


@dataclass(frozen=True)
class Piece:
    """A named solid of the exemplar, in the modelling frame."""

    name: str
    solid: mf.Manifold


@dataclass(frozen=True)
class PartRule:
    """How to find a labelled part on the united mesh (all in the modelling frame).

    pieces: the part's vertices lie on triangles that came from these pieces.
    region: optional ((x0, y0, z0), (x1, y1, z1)) box the vertices must lie in.
    facing: optional direction; only triangles whose normal is within 60 degrees count.
    anchor: "centre" (bounding-box centre of the part), "top" (where a vertical line through
        the part's centre meets its upper surface) or "front" (where a line toward the camera
        through its centre meets the side facing the viewer).
    contacts: body parts that touch this part.
    """

    name: str
    pieces: tuple[str, ...]
    anchor: str = "centre"
    region: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    facing: tuple[float, float, float] | None = None
    contacts: tuple[str, ...] = ()


@dataclass(frozen=True)
class Design:
    """Everything needed to build one exemplar."""

    category: str
    variant: str
    description: str
    pieces: tuple[Piece, ...]
    parts: tuple[PartRule, ...]


def _unite(pieces: tuple[Piece, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """United mesh: vertices (V, 3) float64, faces (F, 3) int64, piece index per face (F,)."""
    originals = [p.solid.as_original() for p in pieces]
    piece_of_id = {solid.original_id(): i for i, solid in enumerate(originals)}
    mesh = mf.Manifold.batch_boolean(originals, mf.OpType.Add).to_mesh()
    vertices = np.asarray(mesh.vert_properties, np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, np.int64)
    run_start = np.asarray(mesh.run_index, np.int64) // 3  # run_index counts triangle corners
    face_piece = np.empty(len(faces), np.int64)
    for run, original in enumerate(np.asarray(mesh.run_original_id)):
        face_piece[run_start[run] : run_start[run + 1]] = piece_of_id[int(original)]
    return vertices, faces, face_piece


def _part_faces(rule, pieces, vertices, faces, face_piece) -> np.ndarray:
    """Ids of the faces of the part's pieces (optionally only those facing ``rule.facing``)."""
    wanted = [i for i, p in enumerate(pieces) if p.name in rule.pieces]
    selected = np.isin(face_piece, wanted)
    if rule.facing is not None:
        tri = vertices[faces]
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        facing = np.asarray(rule.facing, float) / np.linalg.norm(rule.facing)
        selected &= normals @ facing > FACING_COSINE
    return np.flatnonzero(selected)


def _part_vertices(rule: PartRule, vertices: np.ndarray, faces: np.ndarray, face_ids):
    ids = np.unique(faces[face_ids])
    if rule.region is not None:
        lo, hi = (np.asarray(c, float) for c in rule.region)
        inside = np.all((vertices[ids] >= lo) & (vertices[ids] <= hi), axis=1)
        ids = ids[inside]
    return ids


def _anchor(kind: str, part_mesh: trimesh.Trimesh, part_points: np.ndarray) -> np.ndarray:
    """Anchor point (3,) in the modelling frame."""
    lo, hi = part_points.min(axis=0), part_points.max(axis=0)
    centre = (lo + hi) / 2
    if kind == "centre":
        return centre
    if kind == "top":
        origin, direction = centre + [0.0, hi[1] - lo[1] + 1.0, 0.0], [0.0, -1.0, 0.0]
    else:
        origin, direction = centre + [0.0, 0.0, hi[2] - lo[2] + 1.0], [0.0, 0.0, -1.0]
    hits, _, _ = part_mesh.ray.intersects_location([origin], [direction])
    if len(hits) == 0:  # the line misses (a gap): fall back to the nearest part vertex
        across = [0, 2] if kind == "top" else [0, 1]
        nearest = np.argmin(np.linalg.norm((part_points - centre)[:, across], axis=1))
        return part_points[nearest]
    return hits[np.argmax(hits @ -np.asarray(direction))]


def assemble(design: Design) -> Exemplar:
    """Unite the pieces, label the parts, move to the object frame."""
    name = f"{design.category}/{design.variant}"
    vertices, faces, face_piece = _unite(design.pieces)
    parts, anchors, contacts = {}, {}, {}
    for rule in design.parts:
        if rule.anchor not in ANCHOR_KINDS:
            raise ReconError(f"{name}: part '{rule.name}' anchor {rule.anchor!r}; "
                             f"expected one of {ANCHOR_KINDS}")
        missing = sorted(set(rule.pieces) - {p.name for p in design.pieces})
        if missing:
            raise ReconError(f"{name}: part '{rule.name}' names pieces {missing}; expected "
                             f"some of {[p.name for p in design.pieces]}")
        unknown = sorted(set(rule.contacts) - set(BODY_PARTS))
        if unknown:
            raise ReconError(f"{name}: part '{rule.name}' contacts {unknown}; "
                             f"expected names from {BODY_PARTS}")
        face_ids = _part_faces(rule, design.pieces, vertices, faces, face_piece)
        ids = _part_vertices(rule, vertices, faces, face_ids)
        if len(ids) == 0:
            raise ReconError(f"{name}: part '{rule.name}' selects no vertex")
        part_mesh = trimesh.Trimesh(vertices, faces[face_ids], process=False)
        parts[rule.name] = ids
        anchors[rule.name] = _anchor(rule.anchor, part_mesh, vertices[ids])
        if rule.contacts:
            contacts[rule.name] = tuple(rule.contacts)
    object_vertices = vertices @ MODEL_TO_OBJECT.T
    centre = (object_vertices.min(axis=0) + object_vertices.max(axis=0)) / 2
    return Exemplar(
        name=name,
        category=design.category,
        vertices=_frozen((object_vertices - centre).astype(np.float32)),
        faces=_frozen(faces),
        parts={k: _frozen(v) for k, v in parts.items()},
        part_anchors={
            k: _frozen((MODEL_TO_OBJECT @ a - centre).astype(np.float32))
            for k, a in anchors.items()
        },
        contacts=contacts,
        description=design.description,
    )


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array

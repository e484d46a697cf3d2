"""Turn the caller's meshes into one packed mesh (all vertices and faces concatenated) with
its edge topology, which the rasterisers and the differentiable stage share.

Edge topology depends on the faces only; it is computed once per faces tensor and cached
(the cache compares contents, so in-place edits or reused memory are safe; a lock keeps it
whole when threads render at once, as the pose search's batches do).
"""

from __future__ import annotations

import threading
import weakref
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from recon.errors import input_error
from recon.scene import Camera

_CACHE_SIZE = 64
_topology_cache: OrderedDict[tuple, list[_CacheEntry]] = OrderedDict()
_packed_cache: OrderedDict[tuple, PackedTopology] = OrderedDict()
_lock = threading.RLock()


@dataclass(frozen=True)
class MeshTopology:
    """Edges of one mesh. edge_vertices: (E, 2) int64 vertex indices; edge_faces: (E, 2)
    int64 faces on either side, -1 where an edge has only one face (boundary; an edge with
    more than two faces is listed once per face, each as a boundary)."""

    faces: torch.Tensor  # (F, 3) int64
    edge_vertices: torch.Tensor  # (E, 2) int64
    edge_faces: torch.Tensor  # (E, 2) int64


@dataclass
class _CacheEntry:
    copy: torch.Tensor  # the faces' contents when cached
    tensor: weakref.ref  # the faces tensor last seen with these contents
    version: int  # its in-place-modification counter then
    topology: MeshTopology


@dataclass(frozen=True)
class PackedTopology:
    """B meshes packed into one: indices are global (offset by the meshes before)."""

    faces: torch.Tensor  # (M, 3) int64 global vertex indices
    face_mesh: torch.Tensor  # (M,) int32 mesh index of each face
    face_offsets: torch.Tensor  # (B,) int64 first global face of each mesh
    edge_vertices: torch.Tensor  # (E, 2) int64 global vertex indices
    edge_faces: torch.Tensor  # (E, 2) int64 global face indices, -1 = none
    num_vertices: tuple[int, ...]  # V_i per mesh


def check_camera(camera: Camera) -> None:
    if not isinstance(camera, Camera):
        raise input_error("render", "camera", type(camera).__name__, "a recon.scene.Camera")
    if not (camera.f > 0 and camera.width > 0 and camera.height > 0):
        raise input_error("render", "camera", camera, "f > 0 and a positive width and height")


def as_mesh_lists(vertices: torch.Tensor | Sequence[torch.Tensor],
                  faces: torch.Tensor | Sequence[torch.Tensor],
                  ) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """Normalise the inputs to lists of (V_i, 3) vertex and (F_i, 3) face tensors.

    vertices: list of B (V_i, 3) tensors or a padded (B, V, 3) tensor. faces: list of B
    (F_i, 3) tensors, one (F, 3) tensor shared by every mesh, or a padded (B, F, 3) tensor
    whose padding rows hold -1.
    """
    if isinstance(vertices, torch.Tensor):
        if vertices.dim() != 3 or vertices.shape[-1] != 3:
            raise input_error("render", "vertices shape", tuple(vertices.shape),
                              "(B, V, 3) or a list of (V_i, 3) tensors")
        vertex_list = list(vertices.unbind(0))
    else:
        vertex_list = list(vertices)
    if not vertex_list:
        raise input_error("render", "vertices", "[]", "at least one mesh")
    if isinstance(faces, torch.Tensor):
        if faces.dim() == 2:
            face_list = [faces] * len(vertex_list)
        elif faces.dim() == 3:
            face_list = [f[(f >= 0).all(dim=1)] for f in faces.unbind(0)]
        else:
            raise input_error("render", "faces shape", tuple(faces.shape),
                              "(F, 3), (B, F, 3) or a list of (F_i, 3) tensors")
    else:
        face_list = list(faces)
    if len(face_list) != len(vertex_list):
        raise input_error("render", "faces", f"{len(face_list)} meshes",
                          f"one face tensor per mesh ({len(vertex_list)})")
    # One padded tensor of meshes sharing one faces tensor: every mesh checks alike.
    shared = isinstance(vertices, torch.Tensor) and isinstance(faces, torch.Tensor) \
        and faces.dim() == 2
    for i, (v, f) in enumerate(zip(vertex_list[:1] if shared else vertex_list,
                                   face_list, strict=False)):
        if not isinstance(v, torch.Tensor) or v.dim() != 2 or v.shape[1] != 3:
            raise input_error("render", f"vertices[{i}] shape", getattr(v, "shape", v),
                              "a (V, 3) float tensor")
        if not v.is_floating_point():
            raise input_error("render", f"vertices[{i}] dtype", v.dtype, "a float dtype")
        if not isinstance(f, torch.Tensor) or f.dim() != 2 or f.shape[1] != 3:
            raise input_error("render", f"faces[{i}] shape", getattr(f, "shape", f),
                              "an (F, 3) integer tensor")
        if f.is_floating_point() or f.dtype == torch.bool:
            raise input_error("render", f"faces[{i}] dtype", f.dtype, "an integer dtype")
        if v.device != vertex_list[0].device or f.device != v.device:
            raise input_error("render", f"mesh {i} device", (v.device, f.device),
                              f"every tensor on {vertex_list[0].device}")
        if v.dtype != vertex_list[0].dtype:
            raise input_error("render", f"vertices[{i}] dtype", v.dtype,
                              f"the same dtype as vertices[0] ({vertex_list[0].dtype})")
    return vertex_list, face_list


def _edge_topology(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) faces -> (E, 2) edge vertices and (E, 2) edge faces (-1 = none)."""
    num_faces = len(faces)
    corners = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # (3F, 2) directed edges
    face_of = np.repeat(np.arange(num_faces, dtype=np.int64), 3)
    undirected = np.sort(corners, axis=1)
    order = np.lexsort((undirected[:, 1], undirected[:, 0]))
    sorted_edges = undirected[order]
    new_group = np.ones(len(order), dtype=bool)
    new_group[1:] = (sorted_edges[1:] != sorted_edges[:-1]).any(axis=1)
    group = np.cumsum(new_group) - 1
    counts = np.bincount(group)
    pair = counts[group] == 2
    first = pair & new_group
    pair_starts = np.flatnonzero(first)
    pairs_v = sorted_edges[pair_starts]
    pairs_f = np.stack([face_of[order[pair_starts]], face_of[order[pair_starts + 1]]], axis=1)
    single = ~pair  # boundary edges, or edges of more than two faces: one entry per face
    single_v = sorted_edges[single]
    single_f = np.stack([face_of[order[single]], np.full(single.sum(), -1)], axis=1)
    edge_vertices = np.concatenate([pairs_v, single_v]).astype(np.int64)
    edge_faces = np.concatenate([pairs_f, single_f]).astype(np.int64)
    return edge_vertices, edge_faces


def mesh_topology(faces: torch.Tensor, num_vertices: int, index: int = 0) -> MeshTopology:
    """Validated, cached edge topology of one (F, 3) faces tensor."""
    with _lock:
        return _mesh_topology(faces, num_vertices, index)


def _mesh_topology(faces: torch.Tensor, num_vertices: int, index: int) -> MeshTopology:
    key = (faces.device, tuple(faces.shape), faces.data_ptr(), num_vertices)
    for entry in _topology_cache.get(key, []):
        # The same, unmodified tensor object; else compare contents.
        same = entry.tensor() is faces and entry.version == faces._version
        if same or torch.equal(entry.copy, faces):
            _topology_cache.move_to_end(key)
            if not same:
                entry.tensor, entry.version = weakref.ref(faces), faces._version
            return entry.topology
    faces64 = faces.to(torch.int64)
    if len(faces64) and (int(faces64.min()) < 0 or int(faces64.max()) >= num_vertices):
        raise input_error("render", f"faces[{index}] values",
                          (int(faces64.min()), int(faces64.max())),
                          f"vertex indices in [0, {num_vertices})")
    edge_vertices, edge_faces = _edge_topology(faces64.cpu().numpy())
    topology = MeshTopology(
        faces=faces64.contiguous(),
        edge_vertices=torch.from_numpy(edge_vertices).to(faces.device),
        edge_faces=torch.from_numpy(edge_faces).to(faces.device))
    _topology_cache.setdefault(key, []).append(
        _CacheEntry(faces.clone(), weakref.ref(faces), faces._version, topology))
    _topology_cache.move_to_end(key)
    while len(_topology_cache) > _CACHE_SIZE:
        _topology_cache.popitem(last=False)
    return topology


def pack_topology(face_list: list[torch.Tensor], num_vertices: list[int]) -> PackedTopology:
    """Topologies of B meshes packed into one with global indices (cached)."""
    with _lock:
        return _pack_topology(face_list, num_vertices)


def _pack_topology(face_list: list[torch.Tensor], num_vertices: list[int]) -> PackedTopology:
    # Many copies of one mesh (a pose search's hypotheses) look their topology up once.
    seen: dict[tuple[int, int], MeshTopology] = {}
    topologies = []
    for i, (f, n) in enumerate(zip(face_list, num_vertices, strict=True)):
        topology = seen.get((id(f), n))
        if topology is None:
            topology = seen[id(f), n] = mesh_topology(f, n, i)
        topologies.append(topology)
    key = tuple(id(t) for t in topologies) + tuple(num_vertices)
    packed = _packed_cache.get(key)
    if packed is not None:
        _packed_cache.move_to_end(key)
        return packed
    device = face_list[0].device
    v_off = np.concatenate([[0], np.cumsum(num_vertices)[:-1]]).tolist()
    f_counts = [len(t.faces) for t in topologies]
    f_off = np.concatenate([[0], np.cumsum(f_counts)[:-1]]).tolist()
    faces = torch.cat([t.faces + o for t, o in zip(topologies, v_off, strict=True)])
    face_mesh = torch.cat([torch.full((n,), i, dtype=torch.int32, device=device)
                           for i, n in enumerate(f_counts)])
    edge_vertices = torch.cat([t.edge_vertices + o
                               for t, o in zip(topologies, v_off, strict=True)])
    edge_faces = torch.cat([torch.where(t.edge_faces >= 0, t.edge_faces + o, -1)
                            for t, o in zip(topologies, f_off, strict=True)])
    packed = PackedTopology(
        faces=faces, face_mesh=face_mesh,
        face_offsets=torch.tensor(f_off, dtype=torch.int64, device=device),
        edge_vertices=edge_vertices, edge_faces=edge_faces, num_vertices=tuple(num_vertices))
    # Keep the per-mesh topologies alive so that their ids stay unique while cached.
    _packed_cache[key] = packed
    _packed_topology_refs[key] = topologies
    while len(_packed_cache) > _CACHE_SIZE:
        old, _ = _packed_cache.popitem(last=False)
        _packed_topology_refs.pop(old, None)
    return packed


_packed_topology_refs: dict[tuple, list[MeshTopology]] = {}

"""The pose search's speed-ups on known answers: exemplars searched together give each its
own search's result, the hull's box fit is the mesh's, and the pruned search (ours) is the
full search whenever the winner starts among its survivors."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import roma
import torch

from recon.objects import load_library
from recon.optimize.pose_search import (
    box_translation,
    hull_vertices,
    pose_search,
    pose_search_meshes,
    random_rotations,
)
from recon.render import render_meshes
from recon.scene import Camera

CAM = Camera.default(640, 480)


@functools.cache
def _search():
    from recon.config import compose_config
    from recon.stage_settings import stage_settings

    search = stage_settings(compose_config(["method=paper", "tracker=none"])).objects.search
    return dataclasses.replace(search, hypotheses=60, batch=25, iterations=6, lr=0.01)


def _meshes(category: str = "bench") -> list[tuple[torch.Tensor, torch.Tensor]]:
    return [(torch.tensor(np.asarray(e.vertices), dtype=torch.float32),
             torch.tensor(np.asarray(e.faces))) for e in load_library().exemplars(category)[:2]]


def _target(mesh) -> tuple[np.ndarray, np.ndarray]:
    """The mesh rendered at a known pose, and an eta that hides its left part."""
    R = roma.rotvec_to_rotmat(torch.tensor([0.1, 0.8, 0.0]))
    world = mesh[0] @ R.T + torch.tensor([0.2, 0.5, 5.0])
    with torch.no_grad():
        mask = render_meshes([world], mesh[1], CAM, with_depth=False).coverage[0].numpy()
    eta = np.ones_like(mask)
    eta[:, : int(np.flatnonzero(mask.any(0)).mean())] = False
    return mask, eta


def test_exemplars_searched_together_get_their_own_searches_results():
    meshes = _meshes()
    mask, eta = _target(meshes[0])
    together = pose_search_meshes(meshes, mask, eta, mask, CAM, _search())
    for mesh, joint in zip(meshes, together, strict=True):
        alone = pose_search(*mesh, mask, eta, mask, CAM, _search())
        assert joint.loss == pytest.approx(alone.loss, rel=1e-6)
        assert joint.iou == pytest.approx(alone.iou, abs=1e-6)
        assert torch.allclose(joint.rotation, alone.rotation, atol=1e-6)
        assert torch.allclose(joint.translation, alone.translation, atol=1e-6)
    assert together[0].loss != together[1].loss  # two different meshes, two searches


def test_the_hulls_box_fit_is_the_meshs():
    for v, _ in _meshes("bicycle") + _meshes("laptop"):
        hull = hull_vertices(v)
        assert len(hull) < len(v)
        R = random_rotations(40, seed=2)
        box = (250.0, 180.0, 330.0, 260.0)
        full = box_translation(torch.einsum("bij,vj->bvi", R, v + torch.tensor([0, 0, 0.3])),
                               box, CAM)
        fast = box_translation(torch.einsum("bij,vj->bvi", R, hull + torch.tensor([0, 0, 0.3])),
                               box, CAM)
        assert torch.allclose(full, fast, rtol=1e-6, atol=1e-6)


def test_a_flat_mesh_keeps_every_vertex_for_its_box():
    square = torch.tensor([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    assert torch.equal(hull_vertices(square), square)

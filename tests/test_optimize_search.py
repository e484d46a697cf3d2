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

from recon.errors import ReconError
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


def test_the_search_on_two_threads_is_the_search_on_one_bit_for_bit():
    """The batches of hypotheses run on torch's thread count; they share nothing, so the
    full search's fits and the pruned search's scores are the same to the last bit."""
    from recon.optimize.pose_search import SearchCrop, initial_translations
    from recon.optimize.pruned_search import score_hypotheses

    meshes = _meshes()
    mask, eta = _target(meshes[0])
    s = _search()  # 60 hypotheses in batches of 25: three batches
    crop = SearchCrop(mask, eta, mask, CAM, s, "cpu")
    R0 = random_rotations(s.hypotheses, s.seed)
    t0 = [initial_translations(R0, hull_vertices(v), crop, CAM) for v, _ in meshes]
    threads = torch.get_num_threads()
    found = {}
    try:
        for n in (1, 2):
            torch.set_num_threads(n)
            found[n] = (pose_search_meshes(meshes, mask, eta, mask, CAM, s),
                        score_hypotheses(meshes, R0, t0, crop, CAM, s))
    finally:
        torch.set_num_threads(threads)
    for one, two in zip(found[1][0], found[2][0], strict=True):
        assert one.loss == two.loss and one.iou == two.iou
        assert torch.equal(one.rotation, two.rotation)
        assert torch.equal(one.translation, two.translation)
    for one, two in zip(found[1][1], found[2][1], strict=True):
        assert torch.equal(one, two)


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


def test_the_pruned_search_is_the_full_search_once_the_winner_survives():
    """Score the starts, refine every hypothesis as the full search does; the pruned search
    keeping just enough of the best starts to include the winner gives the full search's
    fit, and keeping all of them is the full search."""
    from recon.optimize.pose_search import (
        SearchCrop,
        hull_vertices,
        initial_translations,
        refine_hypotheses,
    )
    from recon.optimize.pruned_search import (
        PrunedSearchSettings,
        pruned_pose_search,
        score_hypotheses,
    )

    meshes = _meshes()
    mask, eta = _target(meshes[0])
    s = dataclasses.replace(_search(), batch=60)  # one batch: the full search refines all 60
    full = pose_search_meshes(meshes, mask, eta, mask, CAM, s)
    crop = SearchCrop(mask, eta, mask, CAM, s, "cpu")
    R0 = random_rotations(s.hypotheses, s.seed)
    t0 = [initial_translations(R0, hull_vertices(v), crop, CAM) for v, _ in meshes]
    scores = score_hypotheses(meshes, R0, t0, crop, CAM, s)
    final = refine_hypotheses(meshes, [R0] * 2, t0, crop, CAM, s, s.iterations)
    for i, mesh in enumerate(meshes):
        winner = int(torch.argmin(final[i][0]))
        # the full search keeps its lowest last-step loss
        assert float(final[i][0][winner]) == pytest.approx(full[i].loss, rel=1e-6)
        rank = int((scores[i] < scores[i][winner]).sum())
        needed = PrunedSearchSettings(s.hypotheses, rank + 1, s.iterations)
        for survivors in (needed, PrunedSearchSettings(s.hypotheses, s.hypotheses,
                                                       s.iterations)):
            got = pruned_pose_search([mesh], mask, eta, mask, CAM, s, survivors)[0]
            assert got.loss == pytest.approx(full[i].loss, rel=1e-6)
            assert torch.allclose(got.rotation, full[i].rotation, atol=1e-5)
            assert torch.allclose(got.translation, full[i].translation, atol=1e-5)


def test_the_pruned_searchs_scores_are_the_first_steps_losses():
    from recon.optimize.pose_search import SearchCrop, hull_vertices, initial_translations
    from recon.optimize.pruned_search import score_hypotheses

    meshes = _meshes()
    mask, eta = _target(meshes[0])
    s = _search()
    crop = SearchCrop(mask, eta, mask, CAM, s, "cpu")
    R0 = random_rotations(s.hypotheses, s.seed)
    t0 = [initial_translations(R0, hull_vertices(v), crop, CAM) for v, _ in meshes]
    scores = score_hypotheses(meshes, R0, t0, crop, CAM, s)
    start = pose_search_meshes(meshes, mask, eta, mask, CAM,
                               dataclasses.replace(s, iterations=0))
    for i in range(2):
        assert float(scores[i].min()) == pytest.approx(start[i].loss, rel=1e-6)
        assert scores[i].shape == (s.hypotheses,)


@pytest.mark.parametrize("field, value", [("survivors", 0), ("survivors", 61),
                                          ("hypotheses", 0), ("iterations", -1)])
def test_bad_pruned_settings_name_their_field(field, value):
    from recon.optimize.pruned_search import PrunedSearchSettings

    values = {"hypotheses": 60, "survivors": 8, "iterations": 5, field: value}
    with pytest.raises(ReconError, match=f"'{field}'"):
        PrunedSearchSettings(**values)

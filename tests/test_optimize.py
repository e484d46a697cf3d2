"""The object stage on known answers: an object's own mask gives back its pose; searches of one
target are shared; the visible rotation orients an inpainted target. And the stages' common
checks: non-finite terms stop a stage by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import roma
import torch
from optimize_support import CAM, ours_settings

from recon.errors import ReconError
from recon.objects import load_library
from recon.optimize.common import StageRecord, check_parameters, weighted_total
from recon.optimize.objects import Candidate, best_fit, object_fit
from recon.render import render_meshes


def test_object_stage_recovers_a_known_pose():
    torch.manual_seed(0)
    ex = load_library().get("bench/park")
    R = roma.rotvec_to_rotmat(torch.tensor([0.15, 0.6, 0.0]))
    t = torch.tensor([0.3, 0.6, 5.0])
    v = torch.tensor(ex.vertices)
    world = v @ R.T + t
    with torch.no_grad():
        mask = render_meshes([world], torch.tensor(ex.faces), CAM,
                             with_depth=False).coverage[0].numpy()
    record = StageRecord("objects")
    settings = dataclasses.replace(ours_settings().objects, search=dataclasses.replace(
        ours_settings().objects.search, hypotheses=480, batch=240, iterations=25, lr=0.01))
    result = best_fit("bench", [ex], [Candidate((), mask, None)], mask, CAM, 1.0,
                      settings, record, "cpu")
    fit = object_fit("o0", "bench", ex, result, mask, CAM, 1.0, 0.25, "cpu")
    with torch.no_grad():
        sil = render_meshes([fit.world()], fit.faces, CAM, with_depth=False).coverage[0].numpy()
    iou = (sil & mask).sum() / (sil | mask).sum()
    t_err = float(torch.linalg.norm(fit.pose.translation() - t))
    # 480 of PHOSA's 2000 rotations: the silhouette is fitted (a mirrored pose explains it
    # as well, so the rotation is not asserted) and the depth follows
    assert iou > 0.5, iou  # 0.56 here (test_optimize_phosa: 0.60 on the same budget)
    assert t_err < 0.1 * float(t[2]), t_err



def test_non_finite_term_names_the_term():
    terms = {"h_collision": torch.tensor(1.0), "h_depth": torch.tensor(float("nan"))}
    with pytest.raises(ReconError, match="'h_depth' is not finite"):
        weighted_total(terms, {"h_collision": 1.0, "h_depth": 1.0}, "humans")
    with pytest.raises(ReconError, match="non-finite"):
        check_parameters([torch.tensor([0.0, float("inf")])], "joint")


def test_zero_weights_leave_nothing_to_optimise():
    with pytest.raises(ReconError, match="weight 0"):
        weighted_total({"h_depth": torch.tensor(1.0)}, {"h_depth": 0.0}, "humans")


def test_candidates_with_the_same_target_are_searched_once_with_the_same_result(monkeypatch):
    """Removing an occluder that does not touch the object re-detects the same mask: the
    duplicate takes the earlier search's fit, as searching again would give."""
    import recon.optimize.objects as objects

    ex = load_library().get("bench/park")
    world = torch.tensor(ex.vertices) + torch.tensor([0.2, 0.5, 5.0])
    with torch.no_grad():
        mask = render_meshes([world], torch.tensor(ex.faces), CAM,
                             with_depth=False).coverage[0].numpy()
    eta = np.ones_like(mask)
    eta[:, :300] = False
    settings = dataclasses.replace(  # the full search on every candidate (the paper's)
        ours_settings().objects, exemplars=1, pruned=None, visible_rotation=None,
        search=dataclasses.replace(
            ours_settings().objects.search, hypotheses=16, batch=16, iterations=3, lr=0.01))
    calls = []
    search = objects.pose_search_meshes
    monkeypatch.setattr(objects, "pose_search_meshes",
                        lambda *a, **k: calls.append(1) or search(*a, **k))
    plain, same, other = (Candidate((), mask, eta, 0), Candidate((3,), mask.copy(), eta.copy(), 1),
                          Candidate((4,), mask, np.ones_like(mask), 2))
    fits = objects.fit_candidates("bench", [ex], [plain, same, other], mask, CAM, 1.0, settings,
                                  StageRecord("objects"), "cpu")
    assert len(calls) == 2  # plain and other; same reuses plain's
    assert all(f.candidate is c for f, c in zip(fits, (plain, same, other), strict=True))
    alone = objects.fit_candidates("bench", [ex], [same], mask, CAM, 1.0, settings,
                                   StageRecord("objects"), "cpu")[0]
    assert fits[1].loss == alone.loss and fits[1].iou == alone.iou
    assert torch.equal(fits[1].rotation, alone.rotation) and torch.equal(fits[1].uvl, alone.uvl)


def test_visible_rotation_orients_an_inpainted_target_by_the_plain_fit(monkeypatch):
    """Ours' visible_rotation extra: the plain candidate is searched, an inpainted one is not;
    it starts from the plain fit's rotation and finds the translation its own target implies
    (the box fit), here the true one for a plain fit given the true rotation 0.58 m off."""
    import recon.optimize.objects as objects
    from recon.optimize.pose_search import SearchCrop, SearchResult, refine_hypotheses
    from recon.optimize.visible_rotation import refit_from_visible

    ex = load_library().get("bench/park")
    R_true = roma.rotvec_to_rotmat(torch.tensor([0.1, 0.9, -0.05]))
    t_true = torch.tensor([0.2, 0.5, 5.0])
    v, faces = torch.tensor(ex.vertices), torch.tensor(ex.faces)
    with torch.no_grad():
        full = render_meshes([v @ R_true.T + t_true], faces, CAM,
                             with_depth=False).coverage[0].numpy()
    eta = np.ones_like(full)
    eta[:, :300] = False  # the left of the image hidden by an occluder
    visible = full & eta
    search = dataclasses.replace(ours_settings().objects.search, hypotheses=16, batch=16,
                                 iterations=3, lr=0.01)
    off = SearchResult(0.0, R_true, t_true + torch.tensor([0.3, 0.0, 0.5]), 0.0)
    refit = refit_from_visible([(v, faces)], [off], full, None, visible, CAM, search, 10)[0]
    assert float((refit.translation - t_true).norm()) < 0.15
    assert float(roma.rotmat_geodesic_distance(refit.rotation, R_true)) < 0.15  # no turn
    crop = SearchCrop(full, None, visible, CAM, search, "cpu")
    start = refine_hypotheses([(v, faces)], [R_true[None]], [off.translation[None]], crop, CAM,
                              search, 0)[0][0]
    assert refit.loss < float(start[0])

    settings = dataclasses.replace(ours_settings().objects, exemplars=1, pruned=None, search=search,
                                   visible_rotation=10)
    calls = []
    searched = objects.pose_search_meshes
    monkeypatch.setattr(objects, "pose_search_meshes",
                        lambda *a, **k: calls.append(1) or searched(*a, **k))
    plain, inpainted = Candidate((), visible, eta, 0), Candidate((2,), full, np.ones_like(full), 1)
    record = StageRecord("objects")
    fits = objects.fit_candidates("bench", [ex], [plain, inpainted], visible, CAM, 1.0,
                                  settings, record, "cpu")
    assert len(calls) == 1 and record.meta == {"searches": 1, "refits": 1}
    turn = roma.rotmat_geodesic_distance(fits[1].rotation, fits[0].rotation)
    assert float(turn) < 0.15  # 10 steps at lr 0.01 turn a rotation by about 0.1 rad at most

    # Two exemplars: both refits start from the plain candidate's chosen fit, not each
    # exemplar's own plain fit (which may be turned half a turn).
    starts = []
    refit = objects.refit_from_visible
    monkeypatch.setattr(objects, "refit_from_visible",
                        lambda meshes, plain, *a: starts.append(plain) or refit(meshes, plain, *a))
    two = [ex, load_library().get("bench/backless")]
    fits = objects.fit_candidates("bench", two, [plain, inpainted], visible, CAM, 1.0,
                                  dataclasses.replace(settings, exemplars=2),
                                  StageRecord("objects"), "cpu")
    (start,) = starts
    assert len(start) == 2 and start[0] is start[1]
    assert torch.equal(start[0].rotation, fits[0].rotation)

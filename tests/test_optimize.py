"""The optimisation stages on known answers: an object's own mask gives back its pose; two
people planted inside each other end apart; non-finite terms stop a stage by name."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
import roma
import torch

from recon.errors import ReconError
from recon.objects import load_library
from recon.optimize.common import StageRecord, check_parameters, weighted_total
from recon.optimize.humans import optimise_humans
from recon.optimize.objects import Candidate, best_fit, object_fit
from recon.optimize.state import Person
from recon.render import render_meshes, scene_visibility
from recon.scene import Camera, Instance, Scene

CAM = Camera.default(640, 480)


@functools.cache
def _ours():
    """The stage settings of the composed default method (ours)."""
    from recon.config import compose_config
    from recon.pipeline_parts import stage_settings

    return stage_settings(compose_config(["tracker=none"]))


def _joint(**changes):
    """Ours' joint stage settings, 100 steps, with ``changes`` to it or to its loss."""
    base = _ours().joint
    loss = {k: changes.pop(k) for k in list(changes) if hasattr(base.loss, k)}
    return dataclasses.replace(base, iterations=changes.pop("iterations", 100),
                               loss=dataclasses.replace(base.loss, **loss), **changes)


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
    settings = dataclasses.replace(_ours().objects, search=dataclasses.replace(
        _ours().objects.search, hypotheses=480, batch=240, iterations=25, lr=0.01))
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


def _people(model, gap: float) -> list[Person]:
    from recon.bodies import BodyParams

    people = []
    pose = model.pose_from_dict({})
    with torch.no_grad():
        body = model.articulate(BodyParams(pose=pose))
    for k, x in enumerate((-gap / 2, gap / 2)):
        people.append(Person(id=f"h{k}", body_full=body.vertices[0],
                             body_proxy=body.proxy_vertices[0], faces=model.faces,
                             proxy_faces=model.proxy_faces, R0=torch.eye(3),
                             t0=torch.tensor([x, 0.2, 4.0 + 0.05 * k]), mask=None,
                             part_ids=dict(model.proxy_part_vertices)))
    return people


def test_human_stage_removes_a_planted_interpenetration():
    from eval import metrics
    from recon.bodies import load_body_model
    from recon.pipeline_parts import grids_for_people

    model = load_body_model("anny")
    people = _people(model, gap=0.25)  # rest arms reach ~0.5 m sideways: deep overlap
    with torch.no_grad():
        verts = [p.world("full") for p in people]
        vis = scene_visibility(render_meshes(verts, [model.faces] * 2, CAM)).instance.numpy()
    for k, p in enumerate(people):
        p.mask = vis == k

    def scene() -> Scene:
        with torch.no_grad():
            return Scene(CAM, [Instance(p.id, "human", "person", p.world("full").numpy(),
                                        p.faces.numpy(), mask=p.mask) for p in people])

    before = metrics.score_scene(scene())
    assert before["n_colliding_H"] == 1
    record = optimise_humans(people, grids_for_people(people, None), CAM,
                             dataclasses.replace(_ours().humans, iterations=80, lr=0.02))
    after = metrics.score_scene(scene())
    assert after["n_colliding_H"] == 0, after["H-pen_max_cm"]
    assert record.history["h_collision"][-1] < 0.1 * record.history["h_collision"][0]


def test_non_finite_term_names_the_term():
    terms = {"h_collision": torch.tensor(1.0), "h_depth": torch.tensor(float("nan"))}
    with pytest.raises(ReconError, match="'h_depth' is not finite"):
        weighted_total(terms, {"h_collision": 1.0, "h_depth": 1.0}, "humans")
    with pytest.raises(ReconError, match="non-finite"):
        check_parameters([torch.tensor([0.0, float("inf")])], "joint")


def test_zero_weights_leave_nothing_to_optimise():
    with pytest.raises(ReconError, match="weight 0"):
        weighted_total({"h_depth": torch.tensor(1.0)}, {"h_depth": 0.0}, "humans")


def _surfboard_in_front(model, start_depth: float = 4.7):
    """A person at 4 m and an upright surfboard between them and the camera (3.4 m), with the
    visible masks of that truth; the board is then placed at ``start_depth`` (default behind
    the person) with the same projection, as a silhouette fit that got the depth wrong would."""
    from recon.objects import load_library
    from recon.optimize.state import ObjectFit, Placed

    person = _people(model, gap=0.0)[0]
    ex = load_library().get("surfboard/shortboard")
    v = torch.tensor(ex.vertices, dtype=torch.float32)
    faces = torch.tensor(ex.faces, dtype=torch.int64)
    R0 = torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # long axis up
    intr = (CAM.f, CAM.cx, CAM.cy)
    truth = Placed.from_translation(R0, torch.tensor([0.0, 0.3, 3.4]), torch.tensor(0.0), intr)
    with torch.no_grad():
        vis = scene_visibility(render_meshes([person.world("full"), truth.apply(v)],
                                             [person.faces, faces], CAM)).instance.numpy()
    person.mask = vis == 0
    k = start_depth / 3.4
    uvl = truth.uvl.clone()
    uvl[2] = math.log(start_depth)
    pose = Placed(R0, torch.zeros(3), uvl, torch.tensor(math.log(k)), intr)
    parts = {n: torch.tensor(np.asarray(ids)) for n, ids in ex.parts.items()}
    with torch.no_grad():
        target = render_meshes([pose.apply(v)], faces, CAM, with_depth=False).coverage[0].numpy()
    board = ObjectFit(id="o0", category="surfboard", exemplar=ex.name, vertices=v, faces=faces,
                      part_ids=parts, contacts=dict(ex.contacts), scale_mean=1.0,
                      scale_std=0.25, pose=pose, target=target, eta=np.ones_like(target),
                      visible_mask=vis == 1)
    return person, board


@pytest.mark.parametrize("people_slide", [False, True])
def test_joint_stage_brings_an_object_to_its_observed_side_of_a_person(people_slide):
    """The depth search slides the board in front of the person (or, when people take part,
    the person behind the board) along the viewing rays — gradient steps alone stop at the
    person's back, the collision term walls the board off: the order becomes right, they do
    not interpenetrate, and the board's silhouette stays where the image has it."""
    from eval import metrics
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    model = load_body_model("anny")
    person, board = _surfboard_in_front(model)

    def scene() -> Scene:
        with torch.no_grad():
            return Scene(CAM, [
                Instance("h0", "human", "person", person.world("full").numpy(),
                         person.faces.numpy(), mask=person.mask),
                Instance("o0", "object", "surfboard", board.world().numpy(),
                         board.faces.numpy(), mask=board.visible_mask)])

    before = metrics.score_scene(scene())
    assert before["E_HO-depth"] > 90
    settings = _joint(depth_weights=(10.0, 10.0), depth_prior=0.0, depth_reduction="pair",
                      collision_ramp=20.0, depth_search=9, depth_search_people=people_slide)
    record = optimise_joint([person], [board], grids_for_people([person], None),
                            grids_for_objects([board], None), CAM, settings)
    moved = record.meta["depth_search"]
    assert moved["o0"] < 0.85 or moved.get("h0", 1.0) > 1.15, moved  # board 4.7 m -> 3.5 m
    assert ("h0" in moved) == people_slide
    with torch.no_grad():
        assert float(board.world()[:, 2].mean()) < float(person.world("full")[:, 2].mean())
    after = metrics.score_scene(scene())
    assert after["E_HO-depth"] < 10, after["E_HO-depth"]
    assert after["n_colliding_HO"] == 0, after["HO-pen_max_cm"]
    with torch.no_grad():
        sil = render_meshes([board.world()], board.faces, CAM,
                            with_depth=False).coverage[0].numpy()
    iou = (sil & board.target).sum() / (sil | board.target).sum()
    assert iou > 0.85, iou  # 0.89: PHOSA's interaction and scale terms pull it a little


def test_depth_search_leaves_a_right_order_alone_and_the_collision_weights_ramp():
    from recon.bodies import load_body_model
    from recon.optimize.collision_ramp import collision_factor
    from recon.optimize.joint import optimise_joint, weighted_sum
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    person, board = _surfboard_in_front(load_body_model("anny"), start_depth=3.4)
    settings = _joint(iterations=1, depth_search=9)
    record = optimise_joint([person], [board], grids_for_people([person], None),
                            grids_for_objects([board], None), CAM, settings)
    assert record.meta["depth_search"] == {"h0": 1.0, "o0": 1.0}
    assert collision_factor(16.0, 0, 5) == 1.0
    assert collision_factor(16.0, 4, 5) == pytest.approx(16.0)
    assert collision_factor(16.0, 2, 5) == pytest.approx(4.0)
    assert collision_factor(1.0, 3, 5) == 1.0
    terms = {"ho_collision": torch.tensor(2.0), "h_collision": torch.tensor(1.0),
             "depth": torch.tensor(5.0)}
    assert float(weighted_sum(terms, 4.0)) == pytest.approx(4 * 3 + 5)


def test_subset_rules_compare_what_they_say():
    """The paper's rule takes the lowest L_occ-sil; the IoU rule the best-explained target,
    whatever its size."""
    from recon.optimize.objects import Candidate, FitResult, _better

    cand = Candidate((), np.zeros((2, 2), bool), None)
    small_target = FitResult("a", cand, torch.eye(3), torch.zeros(3), 0.0, loss=0.01, iou=0.70)
    recovered = FitResult("a", cand, torch.eye(3), torch.zeros(3), 0.0, loss=0.03, iou=0.90)
    assert _better(small_target, recovered, "loss") and not _better(recovered, small_target,
                                                                     "loss")
    assert _better(recovered, small_target, "iou") and not _better(small_target, recovered,
                                                                    "iou")


@pytest.mark.parametrize("certain", ["person", "board", "person, board's fit uncertain"])
def test_the_depth_prior_moves_the_instance_whose_depth_is_least_certain(certain):
    """The board placed behind the person against the masks: the depth search fixes the order
    by sliding whichever of the two has the looser depth uncertainty. A board of a tight size
    spread whose fit is uncertain (object_fit_sigma, added in quadrature) is the loose one."""
    from recon.bodies import load_body_model
    from recon.optimize.joint import optimise_joint
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    person, board = _surfboard_in_front(load_body_model("anny"))
    board.scale_std = (0.5 if certain == "person" else 0.01) * board.scale_mean
    # PHOSA's person scale prior (weight 1e3 in the surfboard row) also holds people's depth:
    # off here, so that the depth prior alone decides
    settings = _joint(iterations=1, depth_prior=5.0, person_scale_weight=0.0,
                      people_depth_sigma=0.5 if certain == "board" else 0.01,
                      object_fit_sigma=0.5 if certain.endswith("uncertain") else 0.0)
    # the extra is off in ours by default: switch its term on
    settings = dataclasses.replace(settings, loss=dataclasses.replace(
        settings.loss, terms=settings.loss.terms | {"depth_prior"}))
    record = optimise_joint([person], [board], grids_for_people([person], None),
                            grids_for_objects([board], None), CAM, settings)
    moved = record.meta["depth_search"]
    if certain.startswith("person"):
        assert moved["h0"] == 1.0 and moved["o0"] < 0.85, moved
    else:
        assert moved["o0"] == 1.0 and moved["h0"] > 1.15, moved


def _surfboard_behind(model, start_depth: float):
    """A person at 4 m seen in front of an upright surfboard 4.8 m away (its visible mask is
    what the person leaves of it), the board then placed at ``start_depth`` with the same
    projection and named as seen through the person (its chosen subset removed them)."""
    from recon.optimize.state import ObjectFit, Placed

    person = _people(model, gap=0.0)[0]
    ex = load_library().get("surfboard/shortboard")
    v = torch.tensor(ex.vertices, dtype=torch.float32)
    faces = torch.tensor(ex.faces, dtype=torch.int64)
    R0 = torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    intr = (CAM.f, CAM.cx, CAM.cy)
    truth = Placed.from_translation(R0, torch.tensor([0.0, 0.3, 4.8]), torch.tensor(0.0), intr)
    with torch.no_grad():
        vis = scene_visibility(render_meshes([person.world("full"), truth.apply(v)],
                                             [person.faces, faces], CAM)).instance.numpy()
        amodal = render_meshes([truth.apply(v)], faces, CAM).coverage[0].numpy()
    person.mask = vis == 0
    uvl = truth.uvl.clone()
    uvl[2] = math.log(start_depth)
    pose = Placed(R0, torch.zeros(3), uvl, torch.tensor(math.log(start_depth / 4.8)), intr)
    board = ObjectFit(id="o0", category="surfboard", exemplar=ex.name, vertices=v, faces=faces,
                      part_ids={}, contacts={}, scale_mean=1.0, scale_std=0.25, pose=pose,
                      target=amodal, eta=np.ones_like(amodal), visible_mask=vis == 1,
                      subset=(0,), occluders=("h0",))
    return person, board


def _order_ratios(person, board, cam) -> torch.Tensor:
    """(z_person + 0.1) / z_board on the pixels where the person is seen and both render."""
    from recon.optimize.common import resample_mask

    with torch.no_grad():
        out = render_meshes([board.world(), person.world("full")], [board.faces, person.faces],
                            cam, with_silhouette=False)
    seen = torch.as_tensor(resample_mask(person.mask, cam, CAM))
    both = seen & out.coverage[0] & out.coverage[1]
    return (out.depth[1][both] + 0.1) / out.depth[0][both]


def test_an_object_seen_through_a_person_slides_behind_them_keeping_its_silhouette():
    """Fitted in front of the person it was seen through (3.4 m), the board slides back along
    its viewing rays until 90 % of the shared pixels have it 0.1 m behind the person: the
    quantile of the ratio is then 1 exactly (depths scale with k), its silhouette the same."""
    from recon.bodies import load_body_model
    from recon.optimize.common import loss_camera
    from recon.optimize.occluder_order import push_behind_occluders

    person, board = _surfboard_behind(load_body_model("anny"), start_depth=3.4)
    cam = loss_camera(CAM, 160)
    before = _order_ratios(person, board, cam)
    assert float(torch.quantile(before, 0.9)) > 1.1  # in front: the order is wrong
    with torch.no_grad():
        sil0 = render_meshes([board.world()], board.faces, CAM).coverage[0].numpy()
    moved = push_behind_occluders([person], [board], CAM, cam, margin=0.1, quantile=0.9)
    expected = float(torch.quantile(before, 0.9))
    assert moved["o0"] == pytest.approx(expected, rel=1e-4)
    assert float(torch.quantile(_order_ratios(person, board, cam), 0.9)) == \
        pytest.approx(1.0, abs=2e-3)
    with torch.no_grad():
        sil1 = render_meshes([board.world()], board.faces, CAM).coverage[0].numpy()
    assert (sil0 & sil1).sum() / (sil0 | sil1).sum() > 0.99


@pytest.mark.parametrize("case", ["already behind", "no occluders", "unknown occluder"])
def test_the_occluder_push_leaves_a_consistent_object_alone(case):
    from recon.bodies import load_body_model
    from recon.optimize.common import loss_camera
    from recon.optimize.occluder_order import push_behind_occluders

    person, board = _surfboard_behind(load_body_model("anny"),
                                      start_depth=5.0 if case == "already behind" else 3.4)
    if case == "no occluders":
        board.occluders = ()
    if case == "unknown occluder":
        board.occluders = ("h7",)
    uvl, log_s = board.pose.uvl.clone(), board.pose.log_s.clone()
    moved = push_behind_occluders([person], [board], CAM, loss_camera(CAM, 160), 0.1, 0.9)
    assert moved == {}
    assert torch.equal(board.pose.uvl, uvl) and torch.equal(board.pose.log_s, log_s)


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
        _ours().objects, exemplars=1, pruned=None, visible_rotation=None,
        search=dataclasses.replace(
            _ours().objects.search, hypotheses=16, batch=16, iterations=3, lr=0.01))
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
    search = dataclasses.replace(_ours().objects.search, hypotheses=16, batch=16,
                                 iterations=3, lr=0.01)
    off = SearchResult(0.0, R_true, t_true + torch.tensor([0.3, 0.0, 0.5]), 0.0)
    refit = refit_from_visible([(v, faces)], [off], full, None, visible, CAM, search, 10)[0]
    assert float((refit.translation - t_true).norm()) < 0.15
    assert float(roma.rotmat_geodesic_distance(refit.rotation, R_true)) < 0.15  # no turn
    crop = SearchCrop(full, None, visible, CAM, search, "cpu")
    start = refine_hypotheses([(v, faces)], [R_true[None]], [off.translation[None]], crop, CAM,
                              search, 0)[0][0]
    assert refit.loss < float(start[0])

    settings = dataclasses.replace(_ours().objects, exemplars=1, pruned=None, search=search,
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


def test_human_stage_stops_exactly_when_nothing_can_move(monkeypatch):
    """Two people 1.5 m apart, each seen where it renders: no term pulls, so the first step
    moves nothing and the stage stops there. The full 60 steps (the stop switched off) give
    the same people and a history that repeats its first value."""
    import recon.optimize.humans as humans_stage
    from recon.bodies import load_body_model
    from recon.pipeline_parts import grids_for_people

    model = load_body_model("anny")

    def run(stop: bool):
        people = _people(model, gap=1.5)
        with torch.no_grad():
            verts = [p.world("full") for p in people]
            vis = scene_visibility(render_meshes(verts, [model.faces] * 2, CAM)).instance
        for k, p in enumerate(people):
            p.mask = vis.numpy() == k
        if not stop:
            monkeypatch.setattr(humans_stage, "at_rest", lambda *a: False)
        record = optimise_humans(people, grids_for_people(people, None), CAM,
                                 dataclasses.replace(_ours().humans, iterations=60, lr=0.02))
        monkeypatch.undo()
        return people, record

    stopped, short = run(True)
    full, long = run(False)
    assert short.meta["at_rest"] == 0 and len(short.history["total"]) == 1
    assert "at_rest" not in long.meta and len(long.history["total"]) == 60
    assert set(long.history["total"]) == {short.history["total"][0]}
    for a, b in zip(stopped, full, strict=True):
        assert torch.equal(a.world("full"), b.world("full"))
    # and a pair that does collide is not stopped
    people = _people(model, gap=0.25)
    for p in people:
        p.mask = np.zeros((CAM.height, CAM.width), bool)
    record = optimise_humans(people, grids_for_people(people, None), CAM,
                             dataclasses.replace(_ours().humans, iterations=5, lr=0.02))
    assert "at_rest" not in record.meta and len(record.history["total"]) == 5


def test_the_human_stage_batches_the_rotations_of_the_same_poses():
    """people_poses turns every person in one call: the same R, T, s as person_pose, and
    the same gradient on each person's rotation residual."""
    from recon.optimize.humans import people_poses
    from recon.optimize.joint_loss import person_pose
    from recon.optimize.state import Person

    gen = torch.Generator().manual_seed(3)
    people = []
    for k in range(3):
        R0 = roma.rotvec_to_rotmat(torch.randn(3, generator=gen))
        p = Person(id=f"h{k}", body_full=torch.randn(20, 3, generator=gen),
                   body_proxy=torch.randn(8, 3, generator=gen),
                   faces=torch.zeros(0, 3, dtype=torch.int64),
                   proxy_faces=torch.zeros(0, 3, dtype=torch.int64), R0=R0,
                   t0=torch.randn(3, generator=gen), mask=None)
        p.omega = (0.5 * torch.randn(3, generator=gen)).requires_grad_(True)
        p.dt = (0.1 * torch.randn(3, generator=gen)).requires_grad_(True)
        p.log_s = torch.tensor(0.05 * (k - 1), requires_grad=True)
        people.append(p)
    grads = []
    for poses in (people_poses(people), [person_pose(p) for p in people]):
        loss = sum((q.place(p.body_proxy) ** 2).sum() for p, q in zip(people, poses, strict=True))
        grads.append(torch.autograd.grad(loss, [p.omega for p in people]))
        for p, q in zip(people, poses, strict=True):
            R, T, s = p.similarity()
            assert torch.allclose(q.R, R, atol=1e-6) and torch.allclose(q.T, T, atol=1e-6)
            assert torch.allclose(q.s, s)
    for a, b in zip(*grads, strict=True):
        assert torch.allclose(a, b, rtol=1e-5, atol=1e-6) and bool(a.abs().sum() > 0)

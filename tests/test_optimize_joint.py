"""The joint stage on known answers: an object brought to its observed side of a person, the
depth search and collision ramp, the depth prior moving the least certain instance, the
occluder push."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from optimize_support import CAM, joint_settings_with, planted_people, surfboard_in_front

from recon.objects import load_library
from recon.optimize.objects import Candidate
from recon.render import render_meshes, scene_visibility
from recon.scene import Instance, Scene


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
    person, board = surfboard_in_front(model)

    def scene() -> Scene:
        with torch.no_grad():
            return Scene(CAM, [
                Instance("h0", "human", "person", person.world("full").numpy(),
                         person.faces.numpy(), mask=person.mask),
                Instance("o0", "object", "surfboard", board.world().numpy(),
                         board.faces.numpy(), mask=board.visible_mask)])

    before = metrics.score_scene(scene())
    assert before["E_HO-depth"] > 90
    settings = joint_settings_with(depth_weights=(10.0, 10.0), depth_prior=0.0,
                                   depth_reduction="pair", collision_ramp=20.0, depth_search=9,
                                   depth_search_people=people_slide)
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

    person, board = surfboard_in_front(load_body_model("anny"), start_depth=3.4)
    settings = joint_settings_with(iterations=1, depth_search=9)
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
    from recon.optimize.objects import FitResult, _better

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

    person, board = surfboard_in_front(load_body_model("anny"))
    board.scale_std = (0.5 if certain == "person" else 0.01) * board.scale_mean
    # PHOSA's person scale prior (weight 1e3 in the surfboard row) also holds people's depth:
    # off here, so that the depth prior alone decides
    settings = joint_settings_with(iterations=1, depth_prior=5.0, person_scale_weight=0.0,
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

    person = planted_people(model, gap=0.0)[0]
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


@pytest.mark.parametrize("case", ["back only", "forward", "size-gated"])
def test_forward_brings_an_object_far_behind_its_occluder_to_just_behind_them(case):
    """Fitted at 7 m (s 1.46: true 4.8 m, s 1) behind the person it was seen through: the push
    alone leaves it; ``forward`` brings it to where 90 % of the shared pixels have it 0.1 m
    behind the person (the same place the push gives one in front), its silhouette the same;
    a size prior that allows no less than 1.1 (mean 1.6, spread 0.25, gate 2) stops it there."""
    from recon.bodies import load_body_model
    from recon.optimize.common import loss_camera
    from recon.optimize.occluder_order import push_behind_occluders

    person, board = _surfboard_behind(load_body_model("anny"), start_depth=7.0)
    if case == "size-gated":
        board.scale_mean = 1.6
    cam = loss_camera(CAM, 160)
    before = float(torch.quantile(_order_ratios(person, board, cam), 0.9))
    assert 0.5 < before < 0.8  # far behind
    s0 = float(board.pose.log_s.exp())
    with torch.no_grad():
        sil0 = render_meshes([board.world()], board.faces, CAM).coverage[0].numpy()
    moved = push_behind_occluders([person], [board], CAM, cam, 0.1, 0.9,
                                  forward=case != "back only", size_gate=2.0)
    if case == "back only":
        assert moved == {} and float(board.pose.log_s.exp()) == s0
        return
    s1 = float(board.pose.log_s.exp())
    if case == "forward":
        assert moved["o0"] == pytest.approx(before, rel=1e-4)
        assert float(torch.quantile(_order_ratios(person, board, cam), 0.9)) == \
            pytest.approx(1.0, abs=2e-3)
    else:
        assert moved["o0"] == pytest.approx(1.1 / s0, rel=1e-5) and s1 == pytest.approx(1.1)
        assert float(torch.quantile(_order_ratios(person, board, cam), 0.9)) < 0.95
    with torch.no_grad():
        sil1 = render_meshes([board.world()], board.faces, CAM).coverage[0].numpy()
    assert (sil0 & sil1).sum() / (sil0 | sil1).sum() > 0.99


def test_exemplar_rule_reaches_the_object_stage():
    """ours' iou_subset.exemplar_rule sets how exemplars fitted to one target are chosen; the
    paper chooses everything by its loss; an unknown rule is refused by name."""
    from recon.config import compose_config
    from recon.errors import ReconError
    from recon.optimize.objects import FitResult
    from recon.optimize.subset_rule import choose_fit
    from recon.stage_settings import stage_settings

    ours = stage_settings(compose_config(["tracker=none"])).objects
    assert (ours.subset_rule, ours.exemplar_rule) == ("iou", "iou")
    loss = stage_settings(compose_config(
        ["tracker=none", "method.extras.iou_subset.exemplar_rule=loss"])).objects
    assert (loss.subset_rule, loss.exemplar_rule) == ("iou", "loss")
    paper = stage_settings(compose_config(["method=paper", "tracker=none"])).objects
    assert (paper.subset_rule, paper.exemplar_rule) == ("loss", None)
    cand = Candidate((), np.zeros((2, 2), bool), None)
    tight = FitResult("a", cand, torch.eye(3), torch.zeros(3), 0.0, loss=0.01, iou=0.70)
    wide = FitResult("b", cand, torch.eye(3), torch.zeros(3), 0.0, loss=0.03, iou=0.90)
    assert choose_fit([tight, wide], "loss") is tight
    assert choose_fit([tight, wide], "iou") is wide
    with pytest.raises(ReconError, match="expected one of loss, iou"):
        choose_fit([tight, wide], "area")
    with pytest.raises(ReconError, match="exemplar_rule 'area': expected one of loss, iou"):
        stage_settings(compose_config(["tracker=none",
                                       "method.extras.iou_subset.exemplar_rule=area"]))


def test_the_new_settings_refuse_values_that_mean_nothing():
    from recon.config import compose_config
    from recon.errors import ReconError
    from recon.stage_settings import stage_settings

    with pytest.raises(ReconError, match="uncertain_steps people_sigma / object_sigma"):
        stage_settings(compose_config(["tracker=none", "method.extras.uncertain_steps.enabled=true",
                                       "method.extras.uncertain_steps.object_sigma=0"]))
    on = ["tracker=none", "method.extras.occluders_hold.enabled=true"]
    with pytest.raises(ReconError, match="occluders_hold.rate: 'slow'; expected hold or uncertain"):
        stage_settings(compose_config([*on, "method.extras.occluders_hold.rate=slow"]))
    with pytest.raises(ReconError, match="occluders_hold people_sigma / object_sigma: 0.0"):
        stage_settings(compose_config([*on, "method.extras.occluders_hold.rate=uncertain",
                                       "method.extras.occluders_hold.people_sigma=0"]))
    slowed = compose_config([*on, "method.extras.occluders_hold.rate=uncertain"])
    joint = stage_settings(slowed).joint
    assert joint.hold_occluders and joint.occluder_sigmas == (0.06, 0.1)
    assert stage_settings(compose_config(on)).joint.occluder_sigmas is None
    with pytest.raises(ReconError, match="ground_first.min_people: 0"):
        stage_settings(compose_config(["tracker=none", "method.extras.ground_first.min_people=0"]))
    with pytest.raises(ReconError, match="occluder_order.size_gate: -1"):
        stage_settings(compose_config(["tracker=none", "method.extras.occluder_order.forward=true",
                                       "method.extras.occluder_order.size_gate=-1"]))
    s = stage_settings(compose_config(["tracker=none", "method.extras.occluder_order.forward=true",
                                       "method.extras.occluder_order.size_gate=1.5"]))
    assert s.joint.occluder_forward == 1.5
    assert stage_settings(compose_config(["tracker=none"])).joint.occluder_forward is None
    with pytest.raises(ReconError, match=r"near_person.offsets: \[-0.5\]"):
        stage_settings(compose_config(["tracker=none", "method.extras.near_person.enabled=true",
                                       "method.extras.near_person.offsets=[-0.5]"]))
    s = stage_settings(compose_config(["tracker=none", "method.extras.near_person.enabled=true"]))
    assert s.joint.near_person == ((0.0, 0.25, 0.5, 0.75), 0.15, 0.2, False)


@pytest.mark.parametrize("case", ["moves to the best", "stays", "person not nearer",
                                  "masks apart", "min_move", "keep_order", "bounded"])
def test_near_person_tries_depths_just_behind_the_person_at_the_objects_own_size(case):
    """The board at 7 m at its true size (it renders smaller than it is), behind the person
    at 4 m whose mask overlaps its box: near_person tries the person's depth plus each offset
    (its pixel and size kept) and keeps the lowest energy (here, a stand-in energy that is
    least at 4.8 m, the truth: the candidate 4.0 + 0.75 wins); it stays when its place is
    lowest, when the person is not nearer by min_gap, or when their masks' boxes are apart."""
    from recon.bodies import load_body_model
    from recon.optimize.near_person import search_near_people

    person, board = _surfboard_behind(load_body_model("anny"),
                                      start_depth=9.2 if case == "bounded" else 7.0)
    board.pose.log_s = torch.tensor(0.0)
    if case == "masks apart":
        person.mask = np.zeros_like(person.mask)
        person.mask[:5, :5] = True
    with torch.no_grad():
        z_p = float(person.world("proxy").mean(0)[2])
        c0 = board.world().mean(0)
    pixel = board.pose.uvl[:2].clone()

    def centroid_depth() -> float:
        with torch.no_grad():
            return float(board.world().mean(0)[2])

    energy = (lambda: abs(centroid_depth() - float(c0[2]))) if case == "stays" else \
        (lambda: abs(centroid_depth() - (4.0 if case == "bounded" else 4.8)))
    min_gap = 0.5 if case == "person not nearer" else 0.15
    min_move = 0.38 if case == "min_move" else 0.0

    def order() -> float:  # a stand-in depth-order term: only the candidate at 4.75 raises it
        return 1.0 if 4.6 < centroid_depth() < 6.0 else 0.0
    moved = search_near_people([person], [board], lambda: (energy(), order()),
                               (0.0, 0.25, 0.5, 0.75), min_gap, min_move,
                               keep_order=case == "keep_order")
    if case == "bounded":  # from 9.2 m only the candidate 0.75 m behind is within 2x
        assert moved["o0"] == pytest.approx((z_p + 0.75) / float(c0[2]), rel=1e-6)
        assert moved["o0"] >= 0.5
        return
    if case == "keep_order":  # the best candidate that keeps the order: 0.5 m behind
        assert centroid_depth() == pytest.approx(z_p + 0.5, abs=0.02)
        assert moved["o0"] == pytest.approx((z_p + 0.5) / float(c0[2]), rel=1e-6)
        return
    if case == "min_move":  # only the candidates at least 38 % nearer: the best of them
        allowed = [z_p + d for d in (0.0, 0.25, 0.5, 0.75) if (z_p + d) / float(c0[2]) <= 0.62]
        assert 0 < len(allowed) < 4
        best = min(allowed, key=lambda z: abs(z - 4.8))
        assert moved["o0"] == pytest.approx(best / float(c0[2]), rel=1e-6)
        return
    if case != "moves to the best":
        assert moved == {} and centroid_depth() == pytest.approx(float(c0[2]), rel=1e-6)
        return
    assert 3.9 < z_p < 4.1
    assert moved["o0"] == pytest.approx((z_p + 0.75) / float(c0[2]), rel=1e-6)
    assert abs(centroid_depth() - (z_p + 0.75)) < 0.02  # the board's centroid near its t
    assert torch.equal(board.pose.uvl[:2], pixel) and float(board.pose.log_s) == 0.0

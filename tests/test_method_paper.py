"""The paper's method is PHOSA's release plus the paper's additions on one code path: its
PHOSA parts are the very settings and loss terms `phosa` runs, and its additions are on."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
import roma
import torch

from recon.objects import load_library
from recon.render import render_meshes, scene_visibility
from recon.scene import Camera

CAM = Camera.default(640, 480)


@functools.cache
def _settings(method: str):
    from recon.config import compose_config
    from recon.stage_settings import stage_settings

    return stage_settings(compose_config([f"method={method}", "tracker=none"]))


def test_the_paper_runs_phosas_object_search_and_joint_constants():
    phosa, paper = _settings("phosa"), _settings("paper")
    assert paper.objects.search == phosa.objects.search  # one search, the same constants
    assert paper.objects.subset_rule == phosa.objects.subset_rule == "loss"
    shared = ("rows", "z_threshold", "max_gap", "resolution", "silhouette_resolution",
              "crop_expansion", "use_eta", "depth_reduction", "depth_weights")
    for key in shared:
        assert getattr(paper.joint.loss, key) == getattr(phosa.joint.loss, key), key
    assert (paper.joint.iterations, paper.joint.lr) == (phosa.joint.iterations, phosa.joint.lr)
    assert phosa.joint.loss.terms < paper.joint.loss.terms
    assert paper.joint.loss.terms - phosa.joint.loss.terms == {"h_collision", "ho_collision",
                                                              "h_interaction"}
    assert type(paper.objects) is type(phosa.objects)
    assert type(paper.joint) is type(phosa.joint)


def test_the_papers_additions_are_on():
    paper, phosa = _settings("paper"), _settings("phosa")
    assert paper.humans_enabled and not phosa.humans_enabled
    assert paper.humans.optimise == ("rotation", "translation", "scale")
    assert paper.humans.loss.terms == {"h_collision", "depth", "h_interaction"}
    assert paper.inpainting and not phosa.inpainting
    assert (paper.objects.exemplars, phosa.objects.exemplars) == (2, 1)
    assert paper.joint.optimise_humans == ("translation", "scale")
    assert phosa.joint.optimise_humans == ("scale",)


def _person_and_laptop(body_model, overlap: bool):
    """A rest-pose person at 4 m and a laptop placed into (or beside) their belly, with the
    visible masks that truth renders."""
    from recon.bodies import BodyParams
    from recon.optimize.state import ObjectFit, Person, Placed

    with torch.no_grad():
        body = body_model.articulate(BodyParams(pose=body_model.pose_from_dict({})))
    person = Person(id="h0", body_full=body.vertices[0], body_proxy=body.proxy_vertices[0],
                    faces=body_model.faces, proxy_faces=body_model.proxy_faces,
                    R0=torch.eye(3), t0=torch.tensor([0.0, 0.2, 4.0]), mask=None,
                    part_ids=dict(body_model.proxy_part_vertices))
    ex = load_library().get("laptop/13in")
    v = torch.tensor(np.asarray(ex.vertices), dtype=torch.float32)
    faces = torch.tensor(np.asarray(ex.faces), dtype=torch.int64)
    with torch.no_grad():
        centre = person.world("proxy").mean(0)
    t = centre + torch.tensor([0.0 if overlap else 0.9, 0.0, -0.05])
    pose = Placed.from_translation(roma.rotvec_to_rotmat(torch.tensor([0.3, 0.2, 0.0])), t,
                                   torch.tensor(0.0), (CAM.f, CAM.cx, CAM.cy))
    with torch.no_grad():
        vis = scene_visibility(render_meshes([person.world("full"), pose.apply(v)],
                                             [person.faces, faces], CAM)).instance.numpy()
    person.mask = vis == 0
    laptop = ObjectFit(id="o0", category="laptop", exemplar=ex.name, vertices=v, faces=faces,
                       part_ids={k: torch.tensor(np.asarray(i)) for k, i in ex.parts.items()},
                       contacts=dict(ex.contacts), scale_mean=1.0, scale_std=0.1, pose=pose,
                       target=vis == 1, eta=~(vis == 0), visible_mask=vis == 1,
                       extent=float(np.ptp(np.asarray(ex.vertices), axis=0).max()))
    return person, laptop


def _terms(method, person, laptop):
    from recon.optimize.joint_loss import JointEvidence, joint_loss, object_pose, person_pose
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    ev = JointEvidence([person], [laptop], grids_for_people([person], None),
                       grids_for_objects([laptop], None), CAM, _settings(method).joint.loss,
                       "cpu")
    with torch.no_grad():
        return joint_loss(ev, [person_pose(person)], [object_pose(laptop)])


def test_the_papers_joint_loss_is_phosas_plus_the_collision_terms(body_model):
    """The same scene through both methods' joint loss: every PHOSA term has the same value
    in the paper's, which adds the person-object collision of the laptop planted in the
    body (PHOSA's laptop row's lw_collision 10 times the penetration)."""
    person, laptop = _person_and_laptop(body_model, overlap=True)
    phosa, paper = _terms("phosa", person, laptop), _terms("paper", person, laptop)
    assert set(phosa) == {"sil", "scale", "scale_person", "depth", "inter", "inter_part"}
    for name, value in phosa.items():
        assert float(paper[name]) == pytest.approx(float(value), rel=1e-6), name
    assert float(paper["ho_collision"]) > 0.0
    assert "h_collision" not in paper  # one person: no person pair
    beside = _terms("paper", *_person_and_laptop(body_model, overlap=False))
    assert float(beside["ho_collision"]) < 1e-6


def test_the_scale_prior_is_phosas_in_its_units(body_model):
    """PHOSA's intrinsic scale is half the object's size in metres: at 1.2 x the mean size,
    the laptop's scale term is lw_scale (1e3) x (extent / 2 x 0.2)^2."""
    person, laptop = _person_and_laptop(body_model, overlap=False)
    laptop.pose.log_s = torch.tensor(math.log(1.2))
    got = float(_terms("phosa", person, laptop)["scale"])
    assert got == pytest.approx(1e3 * (laptop.extent / 2 * 0.2) ** 2, rel=1e-5)


def test_ablating_a_paper_term_removes_only_it_from_the_loss(body_model):
    from recon.config import compose_config
    from recon.optimize.joint_loss import JointEvidence, joint_loss, object_pose, person_pose
    from recon.stage_settings import stage_settings

    person, laptop = _person_and_laptop(body_model, overlap=True)
    loss = stage_settings(compose_config(["method=paper", "ablation=no_collision"])).joint.loss
    ev = JointEvidence([person], [laptop], [None], [None], CAM, loss, "cpu")
    with torch.no_grad():
        terms = joint_loss(ev, [person_pose(person)], [object_pose(laptop)])
    assert "ho_collision" not in terms
    full = _terms("paper", person, laptop)
    assert {k: float(v) for k, v in terms.items()} == pytest.approx(
        {k: float(v) for k, v in full.items() if k != "ho_collision"}, rel=1e-6)


def test_pair_and_image_reductions_of_the_ordinal_depth():
    """One wrong pixel of gap 1 between two people overlapping on two pixels: PHOSA's form
    is the sum / 4 overlapping ordered pairs; "pair" the sum / the pair's 3 contested pixels;
    "image" the sum / the image's 3 pixels."""
    from recon.losses import pairwise_ordinal_depth

    depth = torch.full((2, 1, 3), 100.0)
    coverage = torch.zeros(2, 1, 3, dtype=torch.bool)
    depth[0, 0, :2], coverage[0, 0, :2] = 3.0, True
    depth[1, 0, 1:], coverage[1, 0, 1:] = 2.0, True
    masks = torch.tensor([[[True, True, False]], [[False, False, True]]])
    cost = math.log(1 + math.e)
    assert float(pairwise_ordinal_depth(depth, coverage, masks)) == pytest.approx(cost / 4)
    # contested pixels of (0, 1): observed as either where both render: pixel 1 only
    assert float(pairwise_ordinal_depth(depth, coverage, masks, reduction="pair")) == \
        pytest.approx(cost / 1)
    assert float(pairwise_ordinal_depth(depth, coverage, masks, reduction="image")) == \
        pytest.approx(cost / 3)


def test_the_extras_losses_on_known_values():
    from recon.losses import depth_prior, reprojection, scale_prior

    z0 = torch.log(torch.tensor([4.0, 5.0]))
    z = torch.log(torch.tensor([4.4, 5.0]))
    assert float(depth_prior(z, z0, torch.tensor([0.1, 0.2]))) == \
        pytest.approx((math.log(1.1) / 0.1) ** 2)
    c0 = torch.tensor([[0.0, 0.0, 4.0]])
    c = torch.tensor([[0.4, 0.0, 4.0]])  # 0.4 m at 4 m, f 640: 64 px of a 640-px side
    assert float(reprojection(c, c0, 640.0, 640.0)) == pytest.approx(0.1 ** 2)
    assert float(reprojection(c0 * 1.5, c0, 640.0, 640.0)) == 0.0  # along the ray: free
    s = torch.tensor([1.2, 0.9])
    assert float(scale_prior(s, 1.0, None, torch.tensor([10.0, 100.0]))) == \
        pytest.approx(10 * 0.04 + 100 * 0.01)


def test_the_human_stage_runs_the_joint_loss_of_the_people(body_model):
    """Two people planted 0.25 m apart: the paper's human stage (its terms, PHOSA's default
    row) ends with a fifth of the collision it started with (0.19 here: the person-person
    interaction, PHOSA's centroid pull at the default row's weight 20, holds them together)."""
    from recon.bodies import BodyParams
    from recon.optimize.humans import optimise_humans
    from recon.optimize.state import Person
    from recon.pipeline_parts import grids_for_people

    with torch.no_grad():
        body = body_model.articulate(BodyParams(pose=body_model.pose_from_dict({})))
    people = [Person(id=f"h{k}", body_full=body.vertices[0], body_proxy=body.proxy_vertices[0],
                     faces=body_model.faces, proxy_faces=body_model.proxy_faces,
                     R0=torch.eye(3), t0=torch.tensor([x, 0.2, 4.0 + 0.05 * k]), mask=None,
                     part_ids=dict(body_model.proxy_part_vertices))
              for k, x in enumerate((-0.125, 0.125))]
    with torch.no_grad():
        vis = scene_visibility(render_meshes([p.world("full") for p in people],
                                             [body_model.faces] * 2, CAM)).instance.numpy()
    for k, p in enumerate(people):
        p.mask = vis == k
    settings = dataclasses.replace(_settings("paper").humans, iterations=80, lr=0.02)
    record = optimise_humans(people, grids_for_people(people, None), CAM, settings)
    assert set(record.history) >= {"h_collision", "depth", "total"}
    assert record.history["h_collision"][-1] < 0.25 * record.history["h_collision"][0]


def test_a_person_turned_once_gives_the_same_joint_loss_and_gradient(body_model):
    """The joint stage turns each person's meshes once (fixed_person_pose): with a rotated,
    shifted person, every term and the gradient on the person's scale and shift match the
    pose computed afresh each step, to float rounding."""
    from recon.optimize.joint_loss import (
        JointEvidence,
        fixed_person_pose,
        joint_loss,
        object_pose,
        person_pose,
    )
    from recon.pipeline_parts import grids_for_objects, grids_for_people

    person, laptop = _person_and_laptop(body_model, overlap=True)
    with torch.no_grad():
        person.omega += torch.tensor([0.1, -0.4, 0.05])
        person.dt += torch.tensor([0.05, 0.0, -0.1])
    ev = JointEvidence([person], [laptop], grids_for_people([person], None),
                       grids_for_objects([laptop], None), CAM, _settings("ours").joint.loss,
                       "cpu")
    fixed = fixed_person_pose(person)
    out = []
    for how in ("afresh", "fixed"):
        scale = torch.tensor(1.02, requires_grad=True)
        shift = torch.tensor([0.01, -0.02, 0.03], requires_grad=True)
        pose = person_pose(person, scale, shift, fixed if how == "fixed" else None)
        terms = joint_loss(ev, [pose], [object_pose(laptop)])
        sum(terms.values()).backward()
        out.append(({k: float(v.detach()) for k, v in terms.items()}, scale.grad.clone(),
                    shift.grad.clone()))
    (t0, gs0, gd0), (t1, gs1, gd1) = out
    assert set(t0) == set(t1) and len(t0) > 3
    for name in t0:
        assert t1[name] == pytest.approx(t0[name], rel=1e-4, abs=1e-7), name
    assert torch.allclose(gs1, gs0, rtol=1e-3, atol=1e-6)
    assert torch.allclose(gd1, gd0, rtol=1e-3, atol=1e-6)
    assert float(gs0.abs()) > 0  # the terms do pull on the person

"""The human stage on known answers: two people planted inside each other end apart; the stage
stops exactly when nothing can move; batched rotations give the same poses."""

from __future__ import annotations

import dataclasses

import numpy as np
import roma
import torch
from optimize_support import CAM, ours_settings, planted_people

from recon.optimize.humans import optimise_humans
from recon.optimize.state import Person
from recon.render import render_meshes, scene_visibility
from recon.scene import Instance, Scene


def test_human_stage_removes_a_planted_interpenetration():
    from eval import metrics
    from recon.bodies import load_body_model
    from recon.pipeline_parts import grids_for_people

    model = load_body_model("anny")
    people = planted_people(model, gap=0.25)  # rest arms reach ~0.5 m sideways: deep overlap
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
                             dataclasses.replace(ours_settings().humans, iterations=80, lr=0.02))
    after = metrics.score_scene(scene())
    assert after["n_colliding_H"] == 0, after["H-pen_max_cm"]
    assert record.history["h_collision"][-1] < 0.1 * record.history["h_collision"][0]


def test_people_shifted_along_their_rays_part_in_depth_and_keep_their_pixels():
    """Ours' along_rays in the human stage: two people planted inside each other, only their
    rotation and a shift along each one's ray free: they end apart, each body origin at the
    pixel it had (to float rounding), at its own size, the pair's depth gap opened."""
    from eval import metrics
    from recon.bodies import load_body_model
    from recon.pipeline_parts import grids_for_people

    model = load_body_model("anny")
    people = planted_people(model, gap=0.25)

    def origin_pixel(p: Person) -> np.ndarray:
        with torch.no_grad():
            T = p.similarity()[1].double().numpy()
        return np.array([CAM.f * T[0] / T[2] + CAM.cx, CAM.f * T[1] / T[2] + CAM.cy])

    with torch.no_grad():
        verts = [p.world("full") for p in people]
        vis = scene_visibility(render_meshes(verts, [model.faces] * 2, CAM)).instance.numpy()
    for k, p in enumerate(people):
        p.mask = vis == k
    before = [origin_pixel(p) for p in people]
    gap0 = float(people[1].similarity()[1][2] - people[0].similarity()[1][2])
    settings = dataclasses.replace(ours_settings().humans, iterations=80, lr=0.02,
                                   optimise=("rotation", "ray"))
    optimise_humans(people, grids_for_people(people, None), CAM, settings)
    with torch.no_grad():
        scene = Scene(CAM, [Instance(p.id, "human", "person", p.world("full").numpy(),
                                     p.faces.numpy(), mask=p.mask) for p in people])
    assert metrics.score_scene(scene)["n_colliding_H"] == 0
    for p, pixel in zip(people, before, strict=True):
        assert np.abs(origin_pixel(p) - pixel).max() < 1e-3
        assert float(p.log_s) == 0.0 and not p.dt.requires_grad
    gap1 = float(people[1].similarity()[1][2] - people[0].similarity()[1][2])
    assert abs(gap1) > abs(gap0) + 0.05, (gap0, gap1)


def test_human_stage_stops_exactly_when_nothing_can_move(monkeypatch):
    """Two people 1.5 m apart, each seen where it renders: no term pulls, so the first step
    moves nothing and the stage stops there. The full 60 steps (the stop switched off) give
    the same people and a history that repeats its first value."""
    import recon.optimize.humans as humans_stage
    from recon.bodies import load_body_model
    from recon.pipeline_parts import grids_for_people

    model = load_body_model("anny")

    def run(stop: bool):
        people = planted_people(model, gap=1.5)
        with torch.no_grad():
            verts = [p.world("full") for p in people]
            vis = scene_visibility(render_meshes(verts, [model.faces] * 2, CAM)).instance
        for k, p in enumerate(people):
            p.mask = vis.numpy() == k
        if not stop:
            monkeypatch.setattr(humans_stage, "at_rest", lambda *a: False)
        settings = dataclasses.replace(ours_settings().humans, iterations=60, lr=0.02)
        record = optimise_humans(people, grids_for_people(people, None), CAM, settings)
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
    people = planted_people(model, gap=0.25)
    for p in people:
        p.mask = np.zeros((CAM.height, CAM.width), bool)
    record = optimise_humans(people, grids_for_people(people, None), CAM,
                             dataclasses.replace(ours_settings().humans, iterations=5, lr=0.02))
    assert "at_rest" not in record.meta and len(record.history["total"]) == 5


def test_placing_a_person_repeats_person_world_exactly():
    """The human stage places people with Pose.place while its reprojection anchor is taken
    from Person.world: the two must agree to the last bit, or that term starts a hair above
    zero and a stage with nothing to do never comes to rest (one COCO sub-scene of 8 people
    took 4.6 s instead of 0.03 when people were placed with one addmm)."""
    from recon.bodies import load_body_model
    from recon.optimize.joint_loss import fixed_person_pose, person_pose

    for k, p in enumerate(planted_people(load_body_model("anny"), gap=1.5)):
        # moved off the plant's round numbers, as a stage leaves them
        p.omega = torch.tensor([0.11, -0.27, 0.05 + 0.1 * k])
        p.dt = torch.tensor([0.013, -0.021, 0.037])
        p.log_s = torch.tensor(0.043)
        for which, mesh in (("proxy", p.body_proxy), ("full", p.body_full)):
            assert torch.equal(person_pose(p).place(mesh), p.world(which))
            # the joint stage's meshes turned once: s (v R^T) + T, to rounding only
            assert torch.allclose(fixed_person_pose(p).place(mesh, which), p.world(which),
                                  atol=1e-6, rtol=0)


def test_the_human_stage_batches_the_rotations_of_the_same_poses():
    """people_poses turns every person in one call: the same R, T, s as person_pose, and
    the same gradient on each person's rotation residual."""
    from recon.optimize.humans import people_poses
    from recon.optimize.joint_loss import person_pose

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

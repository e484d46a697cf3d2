"""Shared by the optimisation-stage tests: ours' stage settings, a joint-stage settings
maker, two people planted at a known gap, a person with a surfboard fitted behind them."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import torch

from recon.optimize.state import Person
from recon.render import render_meshes, scene_visibility
from recon.scene import Camera

CAM = Camera.default(640, 480)


@functools.cache
def ours_settings():
    """The stage settings of the composed default method (ours)."""
    from recon.config import compose_config
    from recon.pipeline_parts import stage_settings

    return stage_settings(compose_config(["tracker=none"]))


def joint_settings_with(**changes):
    """Ours' joint stage settings, 100 steps, with ``changes`` to it or to its loss."""
    base = ours_settings().joint
    loss = {k: changes.pop(k) for k in list(changes) if hasattr(base.loss, k)}
    return dataclasses.replace(base, iterations=changes.pop("iterations", 100),
                               loss=dataclasses.replace(base.loss, **loss), **changes)




def planted_people(model, gap: float) -> list[Person]:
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


def surfboard_in_front(model, start_depth: float = 4.7):
    """A person at 4 m and an upright surfboard between them and the camera (3.4 m), with the
    visible masks of that truth; the board is then placed at ``start_depth`` (default behind
    the person) with the same projection, as a silhouette fit that got the depth wrong would."""
    from recon.objects import load_library
    from recon.optimize.state import ObjectFit, Placed

    person = planted_people(model, gap=0.0)[0]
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

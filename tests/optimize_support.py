"""Shared by the optimisation-stage tests: ours' stage settings, a joint-stage settings
maker, two people planted at a known gap."""

from __future__ import annotations

import dataclasses
import functools

import torch

from recon.optimize.state import Person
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



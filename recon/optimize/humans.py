"""Stage 1 (the paper's): human-human optimisation on L_HHI.

Each person keeps the regressor's pose and shape; the stage moves people rigidly — rotation
residual, translation and scale (``recon.optimize.state.Person``) — with Adam on the joint
loss of the people alone (``recon.optimize.joint_loss``):

    L_HHI = h_collision + depth + h_interaction  (+ reprojection + scale_person: ours' extras)

with the person row of PHOSA's class table for the weights (``default``: the stage sees no
objects) and PHOSA's ordinal depth form. The stage ends early, exactly, when a step leaves
every gradient and Adam's momentum at zero (``recon.optimize.common.at_rest``: e.g. people
apart, in the right order and where the regressor put them); the record's ``at_rest`` says at
which iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from recon.optimize.common import (
    IterationCallback,
    StageRecord,
    Timer,
    at_rest,
    record_iteration,
)
from recon.optimize.joint import weighted_sum
from recon.optimize.joint_loss import JointEvidence, LossSettings, Pose, joint_loss
from recon.optimize.state import Person, similarities
from recon.scene import Camera

HUMAN_DOF = {"rotation": "omega", "translation": "dt", "scale": "log_s"}


@dataclass(frozen=True)
class HumanStageSettings:
    iterations: int
    lr: float
    optimise: tuple[str, ...]  # of HUMAN_DOF
    loss: LossSettings
    log_every: int


def parameters(people: list[Person], optimise: tuple[str, ...]) -> list[torch.Tensor]:
    params = []
    for p in people:
        for key in optimise:
            t = getattr(p, HUMAN_DOF[key])
            t.requires_grad_(True)
            params.append(t)
    return params


def people_poses(people: list[Person]) -> list[Pose]:
    """Every person's pose (``person_pose``), their rotations turned in one batched call."""
    return [Pose(R, T, s) for R, T, s in similarities(people)]


def optimise_humans(people: list[Person], grids, camera: Camera, settings: HumanStageSettings,
                    callback: IterationCallback | None = None) -> StageRecord:
    """Run stage 1 in place on ``people``; returns the loss history."""
    record = StageRecord("humans")
    if len(people) < 2 or settings.iterations == 0:
        return record
    ev = JointEvidence(people, [], grids, [], camera, settings.loss, people[0].t0.device)
    params = parameters(people, settings.optimise)
    # foreach: one multi-tensor update for the people's many small parameters (the same
    # update as the per-tensor loop)
    optimiser = torch.optim.Adam(params, lr=settings.lr, foreach=True)
    with Timer() as timer:
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            terms = joint_loss(ev, people_poses(people), [])
            total = weighted_sum(terms, stage="humans")
            total.backward()
            optimiser.step()
            rest = at_rest(params, optimiser)
            record_iteration("humans", it, it + 1 if rest else settings.iterations,
                             settings.log_every, terms, total, params, record, callback,
                             lambda: {p.id: p.world("full").detach().cpu().numpy()
                                      for p in people})
            if rest:  # nothing moves any more: the remaining steps would repeat this one
                record.meta["at_rest"] = it
                break
    for p in params:
        p.requires_grad_(False)
    record.seconds = timer.seconds
    return record

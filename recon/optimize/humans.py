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
from recon.optimize.joint_loss import (
    JointEvidence,
    LossSettings,
    Pose,
    joint_loss,
    weighted_sum,
)
from recon.optimize.state import Person, ray_direction, similarities
from recon.scene import Camera

HUMAN_DOF = {"rotation": "omega", "translation": "dt", "scale": "log_s"}
# "ray" (ours' along_rays): a shift of dt along the person's viewing ray, at its own size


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
            if key == "ray":
                continue  # RayShifts
            t = getattr(p, HUMAN_DOF[key])
            t.requires_grad_(True)
            params.append(t)
    return params


class RayShifts:
    """Ours' along_rays in the human stage: each person's ``dt`` is its value at the start
    plus ``l * u``, ``u`` the unit ray through its origin then, ``l`` (metres) optimised."""

    def __init__(self, people: list[Person]):
        self.people = people
        self.base = [p.dt.detach().clone() for p in people]
        self.ray = [ray_direction(p) for p in people]
        self.shift = [torch.zeros((), dtype=p.dt.dtype, device=p.dt.device,
                                  requires_grad=True) for p in people]

    def apply(self) -> None:
        """Set every person's dt from the shifts (with gradient to them)."""
        for p, base, u, shift in zip(self.people, self.base, self.ray, self.shift, strict=True):
            p.dt = base + shift * u

    def settle(self) -> None:
        with torch.no_grad():
            self.apply()
        for p in self.people:
            p.dt = p.dt.detach()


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
    rays = RayShifts(people) if "ray" in settings.optimise else None
    if rays is not None:
        params += rays.shift
    # foreach: one multi-tensor update for the people's many small parameters (the same
    # update as the per-tensor loop)
    optimiser = torch.optim.Adam(params, lr=settings.lr, foreach=True)
    with Timer() as timer:
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            if rays is not None:
                rays.apply()
            terms = joint_loss(ev, people_poses(people), [])
            total = weighted_sum(terms, stage="humans")
            total.backward()
            optimiser.step()
            if rays is not None:
                with torch.no_grad():
                    rays.apply()  # the state the step left, for the record
            rest = at_rest(params, optimiser)
            record_iteration("humans", it, it + 1 if rest else settings.iterations,
                             settings.log_every, terms, total, params, record, callback,
                             lambda: {p.id: p.world("full").detach().cpu().numpy()
                                      for p in people})
            if rest:  # nothing moves any more: the remaining steps would repeat this one
                record.meta["at_rest"] = it
                break
    if rays is not None:
        rays.settle()
    for p in params:
        p.requires_grad_(False)
    record.seconds = timer.seconds
    return record

"""Ours' subset energy (extra ``subset_energy``): the occluder subset of each object is chosen
by the scene's joint energy among the object stage's best fits, not by the object stage's rule
alone.

The object stage fits every occluder subset's inpainted target and keeps the one its rule
prefers (``recon.optimize.subset_rule``). That rule sees one object and its own target: an
inpainted outline explained by a pose that puts the object through the person it was seen
through, or in front of them, wins as readily as one that does not. Here the object stage's
``keep`` best fits of each object (the winner first) are scored, after the human stage and
before the joint stage, by the joint loss of the whole scene (people where the human stage
left them, every other object at its own choice) with one yardstick for the silhouette: each
fit's render against the detected mask on the plain candidate's eta (the pixels no other
instance hides), so that fits to different targets compare on the same pixels. The fit of
lowest energy is adopted (exemplar, pose, target, eta, subset and the people it was seen
through); on a tie the object stage's winner stays. Objects are decided one at a time, in
their order, each against the others' current choice.

Scored ``at="start"`` the energy is the scene's as the human stage left it (one loss
evaluation per fit); ``at="end"`` the joint stage runs from each fit and its final state is
scored (the collision terms at their last weight), the others' state restored between
fits: the energy the joint stage itself would end at, for a joint stage per fit.

Off in ours: on the tuning splits neither form chose better than the object stage's IoU rule
(docs/results.md, "Occluded objects").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import torch

from recon.optimize.joint_loss import (
    JointEvidence,
    LossSettings,
    joint_loss,
    object_pose,
    person_pose,
    weighted_sum,
)
from recon.optimize.state import ObjectFit, Person, Placed
from recon.scene import Camera


def yardstick(o: ObjectFit) -> tuple:
    """The detected mask and the plain candidate's eta of ``o`` (from its options, which
    hold the plain fit; ``o``'s own target and eta when none is plain)."""
    for fit in (o, *o.alternatives):
        if not fit.subset:
            return fit.target, fit.eta
    return o.target, o.eta


def scored(fit: ObjectFit, on: tuple) -> ObjectFit:
    """``fit`` with the yardstick's target and eta ``on``, for scoring only."""
    return replace(fit, target=on[0], eta=on[1])


def scene_energy(people: list[Person], objects: list[ObjectFit],
                 grid_of: Callable[[ObjectFit], object], person_grids, camera: Camera,
                 settings: LossSettings, device, collision: float = 1.0) -> float:
    """The joint loss of the scene as it is, every object's silhouette on its yardstick,
    the collision terms times ``collision``."""
    fits = [scored(o, yardstick(o)) for o in objects]
    with torch.no_grad():
        ev = JointEvidence(people, fits, person_grids, [grid_of(o) for o in objects], camera,
                           settings, device)
        terms = joint_loss(ev, [person_pose(p) for p in people],
                           [object_pose(o) for o in fits])
        return float(weighted_sum(terms, collision))


def choose_by_energy(people: list[Person], objects: list[ObjectFit],
                     energy: Callable[[], float],
                     run_joint: Callable[[], None] | None = None) -> dict[str, dict]:
    """In place: each object of ``objects`` with alternatives (``ObjectFit.alternatives``)
    takes the fit of lowest ``energy()`` (the scene's, :func:`scene_energy`) among itself and
    them: scored as the scene is, or, with ``run_joint``, after running it (the joint stage,
    in place) from each fit, the people and objects then put back. Returns, per object with
    alternatives, the energies (its own fit first, then its alternatives) and the index
    chosen."""
    chosen: dict[str, dict] = {}
    for o in objects:
        options = [replace(o, alternatives=()), *o.alternatives]
        if len(options) < 2:
            continue
        energies = []
        for fit in options:
            saved = _saved(people, objects)
            adopt(o, fit)
            if run_joint is not None:
                run_joint()
            energies.append(energy())
            _put_back(saved, people, objects)
        best = min(range(len(options)), key=lambda i: (energies[i], i))
        chosen[o.id] = {"energies": energies, "chosen": best,
                        "subsets": [list(f.subset) for f in options]}
        adopt(o, options[best])
        o.alternatives = tuple(f for i, f in enumerate(options) if i != best)
    return chosen


def _saved(people: list[Person], objects: list[ObjectFit]) -> tuple:
    return ([(p.omega.clone(), p.dt.clone(), p.log_s.clone()) for p in people],
            [replace(o, pose=_copy(o.pose)) for o in objects])


def _put_back(saved: tuple, people: list[Person], objects: list[ObjectFit]) -> None:
    for p, (omega, dt, log_s) in zip(people, saved[0], strict=True):
        p.omega, p.dt, p.log_s = omega, dt, log_s
    for o, copy in zip(objects, saved[1], strict=True):
        adopt(o, copy)


def _copy(pose: Placed) -> Placed:
    return Placed(pose.R0, pose.omega.clone(), pose.uvl.clone(), pose.log_s.clone(),
                  pose.intrinsics)


def adopt(o: ObjectFit, fit: ObjectFit) -> None:
    """``o`` becomes ``fit`` (every field but its id), in place: callers holding ``o`` see the
    adopted fit."""
    for name in ("category", "exemplar", "vertices", "faces", "part_ids", "contacts",
                 "scale_mean", "scale_std", "pose", "target", "eta", "visible_mask",
                 "subset", "loss", "occluders", "extent"):
        setattr(o, name, getattr(fit, name))
    o.pose = _copy(fit.pose)  # the joint stage moves the pose in place: the fit's stays

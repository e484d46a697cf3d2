"""Stage 1: human-human optimisation (L_HHI = collision + depth order + interaction).

Each person keeps the regressor's pose and shape; the stage moves people rigidly — rotation
residual, translation and scale (see ``recon.optimize.state.Person``) — with Adam on

    L_HHI = w_c L_H-collision + w_d L_H-depth + w_i L_H-interaction
            + w_r L_reprojection + w_s L_scale

where the reprojection term keeps each person's centroid where the image put it (a person
may slide along its viewing ray freely) and the scale prior keeps s near 1: both are ours'
extras (weight 0 in the paper's method, then not computed).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from recon.losses import PlacedGrid, scale_prior
from recon.optimize.common import (
    IterationCallback,
    StageRecord,
    Timer,
    loss_camera,
    observed_map,
    record_iteration,
    weighted_total,
)
from recon.optimize.state import Person
from recon.optimize.terms import (
    SceneView,
    collision_terms,
    depth_terms,
    interaction_terms,
    reprojection_term,
    stack_centroids,
)
from recon.scene import Camera


@dataclass(frozen=True)
class HumanStageSettings:
    """The stage as ``recon.pipeline_parts.stage_settings`` reads it from the config.

    weights: h_collision, h_depth, h_interaction, reprojection, scale_prior (0: not computed);
    depth_normalisation: "phosa" (the paper, PHOSA's pixel sums) or "image" (ours).
    """

    iterations: int
    lr: float
    optimise: tuple[str, ...]
    weights: dict[str, float]
    depth_normalisation: str
    resolution: int  # long side of the depth-order render
    log_every: int


def person_view(people: list[Person], grids) -> SceneView:
    worlds = [p.world("proxy") for p in people]
    placed = []
    for p, grid in zip(people, grids, strict=True):
        R, T, s = p.similarity()
        placed.append(PlacedGrid(grid, R, T, s))
    return SceneView(kinds=["human"] * len(people), categories=["person"] * len(people),
                     collision_vertices=worlds, grids=placed,
                     render_vertices=[p.world("full") for p in people],
                     render_faces=[p.faces for p in people])


def parameters(people: list[Person], optimise: tuple[str, ...]) -> list[torch.Tensor]:
    names = {"rotation": "omega", "translation": "dt", "scale": "log_s"}
    params = []
    for p in people:
        for key in optimise:
            t = getattr(p, names[key])
            t.requires_grad_(True)
            params.append(t)
    return params


def optimise_humans(people: list[Person], grids, camera: Camera, settings: HumanStageSettings,
                    callback: IterationCallback | None = None) -> StageRecord:
    """Run stage 1 in place on ``people``; returns the loss history."""
    record = StageRecord("humans")
    if len(people) < 2 or settings.iterations == 0:
        return record
    w = settings.weights
    cam = loss_camera(camera, settings.resolution)
    device = people[0].t0.device
    observed = observed_map([p.mask for p in people], cam, device)
    with torch.no_grad():
        reference = stack_centroids([p.world("proxy") for p in people])
    params = parameters(people, settings.optimise)
    optimiser = torch.optim.Adam(params, lr=settings.lr)
    with Timer() as timer:
        for it in range(settings.iterations):
            optimiser.zero_grad(set_to_none=True)
            view = person_view(people, grids)
            terms = {}
            terms.update(collision_terms(view, w.get("h_collision", 0) > 0, False))
            terms.update(depth_terms(view, observed, cam, w.get("h_depth", 0) > 0, False,
                                     reduction=settings.depth_normalisation))
            terms.update(interaction_terms(view, [], w.get("h_interaction", 0) > 0,
                                           False, False))
            if w.get("reprojection", 0) > 0:
                terms["reprojection"] = reprojection_term(
                    stack_centroids(view.collision_vertices), reference, camera)
            if w.get("scale_prior", 0) > 0:
                terms["scale_prior"] = scale_prior(torch.stack([p.log_s for p in people]).exp())
            total = weighted_total(terms, w, "humans")
            total.backward()
            optimiser.step()
            record_iteration("humans", it, settings.iterations, settings.log_every, terms,
                             total, params, record, callback,
                             lambda: {p.id: p.world("full").detach().cpu().numpy()
                                      for p in people})
    for p in params:
        p.requires_grad_(False)
    record.seconds = timer.seconds
    return record

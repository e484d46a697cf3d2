"""Ours' pruned pose search: PHOSA's search with the refinement spent on the hypotheses that
start best.

Per mesh, ``hypotheses`` rotations drawn as PHOSA's search draws them (the same seed), each
with its per-rotation box fit, are scored with one forward render each (no gradient; in
batches of the search's ``batch``, every mesh of the target together) at the search's
resolution, by the search's own loss; the ``survivors`` lowest-scoring of each mesh are
refined by ``iterations`` Adam steps exactly as PHOSA's search refines every hypothesis
(``recon.optimize.pose_search``), and the lowest final loss wins.

Each hypothesis is refined on its own loss alone, so a survivor's trajectory is the one it
has in the full search: whenever the full search's winner starts among the ``survivors``
best, the pruned search returns the same fit. At lr 1e-3, 50 steps move a hypothesis little,
so the winner nearly always starts near the top (``benchmarks/pruned_search.py`` measures
its starting rank).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from recon.errors import input_error
from recon.optimize.pose_search import (
    PoseSearchSettings,
    SearchCrop,
    SearchResult,
    best_hypothesis,
    finish,
    hull_vertices,
    in_parallel,
    initial_translations,
    placed,
    random_rotations,
    refine_hypotheses,
    search_losses,
)
from recon.scene import Camera


@dataclass(frozen=True)
class PrunedSearchSettings:
    hypotheses: int  # rotations scored per mesh
    survivors: int  # the best-scoring kept for the refinement, per mesh
    iterations: int  # Adam steps on the survivors

    def __post_init__(self) -> None:
        if self.hypotheses < 1:
            raise input_error("pruned_search", "hypotheses", self.hypotheses, "an integer >= 1")
        if not 1 <= self.survivors <= self.hypotheses:
            raise input_error("pruned_search", "survivors", self.survivors,
                              f"an integer in [1, hypotheses={self.hypotheses}]")
        if self.iterations < 0:
            raise input_error("pruned_search", "iterations", self.iterations, "an integer >= 0")


def score_hypotheses(meshes: Sequence[tuple[Tensor, Tensor]], R0: Tensor,
                     t0: Sequence[Tensor], crop: SearchCrop, camera: Camera,
                     settings: PoseSearchSettings) -> list[Tensor]:
    """Per mesh, (N,) the search loss of each starting hypothesis (R0 (N, 3, 3), t0[i]
    (N, 3)): one forward render per hypothesis, ``settings.batch`` per mesh at a time."""
    def batch(start: int) -> list[Tensor]:
        part = slice(start, start + settings.batch)
        with torch.no_grad():
            worlds = [placed(R0[part], v, t[part]) for (v, _), t in zip(meshes, t0, strict=True)]
            loss = search_losses(worlds, [f for _, f in meshes], crop, camera, settings)
        return list(torch.split(loss, [len(w) for w in worlds]))

    found = in_parallel(batch, range(0, len(R0), settings.batch), meshes)
    return [torch.cat([f[i] for f in found]) for i in range(len(meshes))]


def survivors(scores: Tensor, count: int) -> Tensor:
    """Indices of the ``count`` lowest scores, ties by index (deterministic)."""
    order = np.lexsort((np.arange(len(scores)), scores.cpu().double().numpy()))
    return torch.as_tensor(np.sort(order[:count]), device=scores.device)


def pruned_pose_search(meshes: Sequence[tuple[Tensor, Tensor]], target: np.ndarray,
                       keep: np.ndarray | None, visible: np.ndarray, camera: Camera,
                       settings: PoseSearchSettings, pruned: PrunedSearchSettings
                       ) -> list[SearchResult]:
    """Per mesh, the best refined survivor (module docstring); arguments as
    ``recon.optimize.pose_search.pose_search_meshes``."""
    device = meshes[0][0].device
    crop = SearchCrop(target, keep, visible, camera, settings, device)
    R0 = random_rotations(pruned.hypotheses, settings.seed).to(device)
    t0 = [initial_translations(R0, hull_vertices(v), crop, camera) for v, _ in meshes]
    kept = [survivors(s, pruned.survivors)
            for s in score_hypotheses(meshes, R0, t0, crop, camera, settings)]
    found = refine_hypotheses(meshes, [R0[k] for k in kept],
                              [t[k] for t, k in zip(t0, kept, strict=True)], crop, camera,
                              settings, pruned.iterations)
    return [finish(mesh, best_hypothesis(f), crop)
            for mesh, f in zip(meshes, found, strict=True)]

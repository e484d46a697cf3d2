"""Ours' extra ``visible_rotation``: the visible pixels orient an occluded object, the
inpainted target sizes and places it.

An occluder subset's inpainted, re-detected mask recovers the outline of the hidden part but
none of the shading or inner edges that tell which way the object is turned. Searched afresh
over all of SO(3) (the paper's rule: one pose search per subset), its best fit is often the
outline's other explanation, the object turned half a turn. With this extra the pose search
over PHOSA's random rotations runs once, on the detected mask with eta (the plain candidate,
subset ()); the fit chosen there (exemplar and pose) orients every inpainted candidate: each
exemplar starts from that fit's rotation (the library's exemplars of a category share one
canonical frame) and refines rotation and translation by the same search loss on the
candidate's own target for ``iterations`` steps, from two translations: the box fit to the
inpainted target (as PHOSA initialises) and the chosen fit's own. The lower search loss of
the two is the candidate's fit; the candidates are then chosen among as before
(``recon.optimize.subset_rule``). Each exemplar's own plain fit is not used: an exemplar
whose search turned it half a turn would carry that turn into the inpainted fits (seen on
two scenes of a further occluded set, a road bicycle and a sport motorcycle chosen on the
inpainted target at 178 and 163 degrees where the plain fit's other exemplar was at 17).

It also replaces a search of 2000 hypotheses per subset and exemplar by two refinements.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor

from recon.optimize.pose_search import (
    PoseSearchSettings,
    SearchCrop,
    SearchResult,
    best_hypothesis,
    finish,
    hull_vertices,
    initial_translations,
    refine_hypotheses,
)
from recon.scene import Camera


def refit_from_visible(meshes: Sequence[tuple[Tensor, Tensor]],
                       plain: Sequence[SearchResult], target: np.ndarray,
                       keep: np.ndarray | None, visible: np.ndarray, camera: Camera,
                       settings: PoseSearchSettings, iterations: int) -> list[SearchResult]:
    """Per mesh (vertices at the size to fit, faces), the plain fit ``plain[i]`` refined on
    ``target`` (H, W) bool counting ``keep``'s pixels (None: all); ``visible``: the detected
    mask (the crop covers it too)."""
    device = meshes[0][0].device
    crop = SearchCrop(target, keep, visible, camera, settings, device)
    R0, t0 = [], []
    for (vertices, _), fit in zip(meshes, plain, strict=True):
        R = fit.rotation.to(device)[None]
        boxed = initial_translations(R, hull_vertices(vertices), crop, camera)[0]
        R0.append(R.expand(2, 3, 3))
        t0.append(torch.stack([boxed, fit.translation.to(device)]))
    found = refine_hypotheses(meshes, R0, t0, crop, camera, settings, iterations)
    return [finish(mesh, best_hypothesis(f), crop) for mesh, f in zip(meshes, found,
                                                                      strict=True)]

"""BlazePose's fitted person refined against the detection's mask.

The landmark fit fixes the pose and the body proportions but places the body only as well as
BlazePose's fixed average-adult scale and the focal length allow. Against a mask the
placement is searched again, the body itself unchanged: under the weak-perspective reading
of ``recon-humans/1`` (``u = sigma * x + u0``), log sigma (the depth along the viewing ray
through the body's origin), u0 and v0 (across it) and optionally a yaw about the camera's
vertical through the body's origin, by the silhouette fit's coordinate search
(``silhouette_init.Silhouettes`` and ``refine_placement``) from the fitted placement. The
result is kept only where the full mesh, drawn under the photo's pinhole camera, overlaps
the mask better than the unrefined fit's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import roma
import torch

from recon.inputs.humans_json import HumanInit, WeakPerspective
from recon.inputs.silhouette_init import (
    PlacementFit,
    Silhouettes,
    SilhouetteSettings,
    draw_human,
    human_params,
    placement_score,
    refine_placement,
    rotation,
    rotvec,
)
from recon.scene import Camera, mask_bbox


@dataclass(frozen=True)
class RefineSettings:
    search: SilhouetteSettings = SilhouetteSettings(rounds=30)
    yaw: bool = True  # search the yaw too (else scale and position only)


@dataclass(frozen=True)
class Refined:
    """The outcome: ``human`` is the refined fit where ``kept``, else the one given."""

    human: HumanInit
    iou_before: float
    iou_after: float
    kept: bool


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def _proxy(model, human: HumanInit, camera: Camera) -> np.ndarray:
    """(1, Vp, 3) the person's posed proxy in the body frame turned by its rotation."""
    from recon.bodies import BodyParams

    params = human_params(model, human, camera)
    with torch.no_grad():
        posed = model.articulate(BodyParams(pose=params.pose, phenotype=params.phenotype),
                                 full=False, proxy=True)
    turn = roma.rotvec_to_rotmat(torch.tensor(human.rotation, dtype=torch.float64)).numpy()
    return (posed.proxy_vertices[0].double().cpu().numpy() @ turn.T)[None]


def refine_to_mask(model, human: HumanInit, mask: np.ndarray, camera: Camera,
                   settings: RefineSettings = RefineSettings()) -> Refined:
    """``human`` (a BlazePose fit) placed again against ``mask`` ((H, W) bool)."""
    box = mask_bbox(mask)
    before = _iou(draw_human(model, human, camera), mask)
    if box is None:
        return Refined(human, before, before, False)
    sil = Silhouettes(_proxy(model, human, camera), model.proxy_faces.cpu().numpy(), mask, box,
                      settings.search)
    cam = human.camera
    start = (math.log(cam.sigma), cam.sigma * cam.tx + camera.cx,
             cam.sigma * cam.ty + camera.cy, 0.0, 0.0)
    fit = PlacementFit(placement_score(sil, 0, start, settings.search), 0, start)
    free = (0, 1, 2, 3) if settings.yaw else (0, 1, 2)
    best = refine_placement(sil, fit, box, settings.search, free)
    log_s, u0, v0, yaw, _ = best.params
    sigma = math.exp(log_s)
    moved = human
    if best.params != start:
        turned = rotation(yaw, 0.0) @ roma.rotvec_to_rotmat(
            torch.tensor(human.rotation, dtype=torch.float64)).numpy()
        moved = replace(human, rotation=rotvec(turned),
                        camera=WeakPerspective(sigma, (u0 - camera.cx) / sigma,
                                               (v0 - camera.cy) / sigma))
    after = _iou(draw_human(model, moved, camera), mask) if moved is not human else before
    kept = after > before
    extra = dict(human.extra)
    extra["mask_refit"] = {"iou_before": round(before, 4), "iou_after": round(after, 4),
                           "kept": kept, "depth_m": round(camera.f / sigma, 3),
                           "yaw_deg": round(math.degrees(yaw), 1)}
    return Refined(replace(moved if kept else human, extra=extra), before, after, kept)

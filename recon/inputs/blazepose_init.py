"""People from BlazePose landmarks: anny fitted to each person's 33 metric world landmarks and
their pixels, or, where the landmarks look implausible, nothing (the caller falls back).

Targets: the BlazePose landmarks that name one of anny's fitted points (``joint_sets.
ANNY_TARGETS``: the face points, shoulders, elbows, wrists, hips, knees, ankles, heels; the
foot tip as the big toe), each weighted by its visibility. Placement: the world landmarks
are hip-centred, so the translation T that best puts their projections on the image
landmarks (pinhole, the photo's focal length) is solved in closed form, linear in T:
``(u - cx)(Z + Tz) = f (X + Tx)`` and the same in v, weighted by visibility. The fit
(``regressors.anny_fit.fit_anny``, the ROMP path's) then starts from the pose preset
rigidly aligned to W + T (root orientation from the 3-D landmarks) and refines pose, body
proportions, rotation and translation against W + T and the pixels. Depth thus follows
from the focal length and BlazePose's fixed average-adult scale.

Implausible (the caller uses the silhouette initialiser instead), in order: no person found
in the box; fewer than ``min_visible`` of the 13 body landmarks visible; fewer than
``min_inside`` of the visible ones on the person's own region (its mask, grown a little, or
its box: a neighbour's limbs); the ankles above the nose; a limb (upper arm, forearm,
thigh, shin) outside its length range; the body at or behind the camera; the fit's RMS
residual above ``max_rmse_m`` or above ``max_rmse_box`` of the box's long side in pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from recon.bodies import BodyParams
from recon.errors import ReconError
from recon.inputs.blazepose import LANDMARK_NAMES, PoseLandmarks
from recon.inputs.humans_json import HumanInit
from recon.inputs.regressors.anny_fit import FitSettings
from recon.inputs.regressors.joint_sets import ANNY_TARGETS
from recon.scene import Camera

_SAME_POINT = {"left_big_toe": "left_foot_index", "right_big_toe": "right_foot_index"}
TARGET_LANDMARKS: tuple[int | None, ...] = tuple(
    LANDMARK_NAMES.index(_SAME_POINT.get(t, t)) if _SAME_POINT.get(t, t) in LANDMARK_NAMES
    else None for t in ANNY_TARGETS)
BODY_LANDMARKS = tuple(LANDMARK_NAMES.index(n) for n in (
    "nose", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist",
    "right_wrist", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle",
    "right_ankle"))  # fmt: skip
LIMBS: dict[str, tuple[str, str, float, float]] = {  # name: ends, length range (m)
    "upper arm": ("shoulder", "elbow", 0.15, 0.45),
    "forearm": ("elbow", "wrist", 0.12, 0.40),
    "thigh": ("hip", "knee", 0.20, 0.60),
    "shin": ("knee", "ankle", 0.20, 0.60),
}


@dataclass(frozen=True)
class BlazePoseSettings:
    min_visible: int = 6  # of the 13 body landmarks
    visible_at: float = 0.5  # visibility from which a landmark counts as seen
    min_weight: float = 0.02  # a landmark's weight in the fit: its visibility, at least this
    max_rmse_m: float = 0.08  # the fit's weighted RMS 3-D residual
    max_rmse_box: float = 0.08  # ... and 2-D residual, as a fraction of the box's long side
    min_inside: float = 0.9  # share of the visible body landmarks inside the person's region
    region_margin: float = 0.1  # the region: the box grown by this per side, or the mask
    # grown by this times half the box's long side
    # the keypoint fit's schedule: two thirds of the regressor path's steps (the placement
    # against the mask follows); on the 24 COCO photos the mesh IoU after it stayed within
    # 0.004 of the full schedule's
    fit: FitSettings = FitSettings(iterations=100, polish=20)


def _side(name: str, side: str) -> int:
    return LANDMARK_NAMES.index(f"{side}_{name}")


def person_region(box: tuple[float, float, float, float], shape: tuple[int, int],
                  mask: np.ndarray | None, settings: BlazePoseSettings) -> np.ndarray:
    """(H, W) bool: where this person's landmarks may fall: ``mask`` (the detection's own,
    when it has one) grown by ``region_margin`` of half the box's long side, else the box
    grown by ``region_margin`` per side."""
    x0, y0, x1, y1 = box
    if mask is not None and mask.any():
        import cv2

        r = max(round(0.5 * settings.region_margin * max(x1 - x0, y1 - y0)), 1)
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return cv2.dilate(mask.astype(np.uint8), disc).astype(bool)
    gx, gy = settings.region_margin * (x1 - x0), settings.region_margin * (y1 - y0)
    h, w = shape
    region = np.zeros((h, w), bool)
    region[max(math.floor(y0 - gy), 0):max(math.ceil(y1 + gy), 0),
           max(math.floor(x0 - gx), 0):max(math.ceil(x1 + gx), 0)] = True
    return region


def share_inside(marks: PoseLandmarks, region: np.ndarray, settings: BlazePoseSettings
                 ) -> float:
    """The share of the visible body landmarks in the photo whose pixel lies in ``region``
    (those beyond the photo's border, of a person it cuts, do not count; 0 without any)."""
    body = list(BODY_LANDMARKS)
    h, w = region.shape
    px = np.floor(marks.image[body][marks.visibility[body] >= settings.visible_at]).astype(int)
    px = px[(px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)]
    return float(region[px[:, 1], px[:, 0]].mean()) if len(px) else 0.0


def implausible(marks: PoseLandmarks | None, settings: BlazePoseSettings,
                region: np.ndarray | None = None) -> str | None:
    """Why ``marks`` cannot be this person (the module docstring's signs; outside
    ``region``, the person's own from :func:`person_region`, where given), or None."""
    if marks is None:
        return "no person found in the box"
    seen = int((marks.visibility[list(BODY_LANDMARKS)] >= settings.visible_at).sum())
    if seen < settings.min_visible:
        return f"{seen} of 13 body landmarks visible (< {settings.min_visible})"
    if region is not None:
        inside = share_inside(marks, region, settings)
        if inside < settings.min_inside:
            return (f"{100 * inside:.0f} % of the visible landmarks on the person "
                    f"(< {100 * settings.min_inside:.0f} %)")
    w = marks.world
    ankles = 0.5 * (w[_side("ankle", "left"), 1] + w[_side("ankle", "right"), 1])
    if ankles < w[LANDMARK_NAMES.index("nose"), 1]:
        return "ankles above the nose"
    for limb, (a, b, lo, hi) in LIMBS.items():
        for side in ("left", "right"):
            length = float(np.linalg.norm(w[_side(a, side)] - w[_side(b, side)]))
            if not lo <= length <= hi:
                return f"{side} {limb} {length:.2f} m (expected {lo}-{hi} m)"
    return None


def targets(marks: PoseLandmarks, settings: BlazePoseSettings
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(26, 3) world landmarks, (26, 2) pixels and (26,) weights in ANNY_TARGETS order
    (weight 0 for the targets BlazePose has no landmark for)."""
    world, pix, weight = np.zeros((26, 3)), np.zeros((26, 2)), np.zeros(26)
    for i, k in enumerate(TARGET_LANDMARKS):
        if k is not None:
            world[i], pix[i] = marks.world[k], marks.image[k]
            weight[i] = max(float(marks.visibility[k]), settings.min_weight)
    return world, pix, weight


def solve_translation(world: np.ndarray, pix: np.ndarray, weight: np.ndarray,
                      camera: Camera) -> np.ndarray:
    """(3,) T such that the pinhole projections of ``world`` + T best match ``pix``
    (weighted linear least squares of the projection equations multiplied out)."""
    du, dv = pix[:, 0] - camera.cx, pix[:, 1] - camera.cy
    f, zeros, ones = camera.f, np.zeros(len(world)), np.ones(len(world))
    a = np.concatenate([np.stack([f * ones, zeros, -du], 1), np.stack([zeros, f * ones, -dv], 1)])
    b = np.concatenate([du * world[:, 2] - f * world[:, 0], dv * world[:, 2] - f * world[:, 1]])
    sw = np.sqrt(np.concatenate([weight, weight]))[:, None]
    return np.linalg.lstsq(a * sw, b * sw[:, 0], rcond=None)[0]


@dataclass(frozen=True)
class PersonFit:
    """One person's outcome: the HumanInit, or why there is none (``reason``)."""

    human: HumanInit | None
    reason: str | None


def fit_people(model, marks: list[PoseLandmarks | None], boxes: list[tuple], camera: Camera,
               ids: list[str], scores: list[float | None],
               settings: BlazePoseSettings = BlazePoseSettings(),
               regions: list[np.ndarray | None] | None = None) -> list[PersonFit]:
    """anny fitted to each person's landmarks (one batched fit for the plausible ones), in
    the order of ``marks``; HumanInit ids from ``ids``, bbox the person's box; ``regions``
    (:func:`person_region`, per person or None) where their landmarks must fall."""
    from recon.inputs.regressors.anny_fit import fit_anny, standing_height
    from recon.inputs.regressors.humans import to_humans

    regions = regions or [None] * len(marks)
    reasons = [implausible(m, settings, r) for m, r in zip(marks, regions, strict=True)]
    todo = [k for k, r in enumerate(reasons) if r is None]
    out: list[PersonFit] = [PersonFit(None, r) for r in reasons]
    rows = []
    for k in todo:
        world, pix, weight = targets(marks[k], settings)
        trans = solve_translation(world, pix, weight, camera)
        if trans[2] <= 0.1:
            out[k] = PersonFit(None, f"depth {trans[2]:.2f} m from the landmarks")
        else:
            rows.append((k, world + trans, pix, weight))
    if not rows:
        return out
    dtype = model.dtype
    fit = fit_anny(model, torch.tensor(np.stack([r[1] for r in rows]), dtype=dtype),
                   torch.tensor(np.stack([r[3] for r in rows]), dtype=dtype), camera,
                   torch.tensor(np.stack([r[2] for r in rows]), dtype=dtype),
                   settings=settings.fit)
    heights = standing_height(model, fit.phenotype).cpu().numpy()
    for j, (k, *_) in enumerate(rows):
        x0, y0, x1, y1 = boxes[k]
        rmse_m, rmse_px = float(fit.rmse_3d[j]), float(fit.rmse_2d[j])
        limit_px = settings.max_rmse_box * max(x1 - x0, y1 - y0)
        if rmse_m > settings.max_rmse_m or rmse_px > limit_px:
            out[k] = PersonFit(None, f"fit residual {100 * rmse_m:.1f} cm, {rmse_px:.1f} px "
                               f"(limits {100 * settings.max_rmse_m:.0f} cm, {limit_px:.1f} px)")
            continue
        params = BodyParams(pose=fit.pose[j : j + 1], phenotype=fit.phenotype[j : j + 1],
                            rotation=fit.rotation[j : j + 1],
                            translation=fit.translation[j : j + 1])
        seen = int((marks[k].visibility[list(BODY_LANDMARKS)] >= settings.visible_at).sum())
        extra = {"init": "blazepose", "fit_rmse_m": round(rmse_m, 5),
                 "fit_rmse_px": round(rmse_px, 3), "visible_landmarks": seen,
                 "standing_height_m": round(float(heights[j]), 4),
                 "f_assumed": round(camera.f, 3)}
        try:
            human = to_humans(model, params, camera, "blazepose", None, [extra])[0]
        except ReconError:  # part of the body at or behind the camera
            out[k] = PersonFit(None, "fitted body reaches behind the camera")
            continue
        out[k] = PersonFit(HumanInit(
            id=ids[k], bbox=tuple(float(v) for v in boxes[k]), pose=human.pose,
            phenotype=human.phenotype, rotation=human.rotation, camera=human.camera,
            score=scores[k], extra=extra), None)
    return out


def person_mask(marks: PoseLandmarks, box: tuple, threshold: float = 0.5) -> np.ndarray:
    """(H, W) bool: BlazePose's person mask above ``threshold`` inside ``box`` (the pixels
    whose centres lie in it)."""
    h, w = marks.mask.shape
    inside = np.zeros((h, w), bool)
    x0, y0 = max(math.ceil(box[0] - 0.5), 0), max(math.ceil(box[1] - 0.5), 0)
    x1, y1 = min(math.ceil(box[2] - 0.5), w), min(math.ceil(box[3] - 0.5), h)
    inside[y0:y1, x0:x1] = True
    return (marks.mask > threshold) & inside

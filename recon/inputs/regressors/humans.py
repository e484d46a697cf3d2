"""Fitted or converted bodies -> ``HumanInit`` entries of ``recon-humans/1``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from recon.bodies import BodyParams
from recon.errors import input_error
from recon.inputs.humans_json import HumanInit, WeakPerspective
from recon.scene import Camera


def to_humans(model, params: BodyParams, camera: Camera, source: Path,
              scores: np.ndarray | None, extra: list[dict[str, Any]]) -> list[HumanInit]:
    """N people posed by ``params`` (pose (N, J, 3) body-frame axis-angle, phenotype (N, P),
    rotation (N, 3), translation (N, 3) camera frame) as HumanInit, ids ``h0``, ``h1``, ...;
    the box of each is its projected mesh. The root bone's rotation must be in ``rotation``
    (its pose entry zero); bones at rest are left out of the pose dict."""
    with torch.no_grad():
        body = model(params, proxy=False)
    verts = body.vertices.double().cpu().numpy()  # (N, V, 3)
    pose = params.pose.double().cpu().numpy()
    phen = params.phenotype.double().cpu().numpy()
    rot = params.rotation.double().cpu().numpy()
    trans = params.translation.double().cpu().numpy()
    out = []
    for k in range(len(verts)):
        z = verts[k, :, 2]
        if trans[k, 2] <= 0 or z.min() <= 0:
            raise input_error(source, f"person {k} depth", round(float(z.min()), 3),
                              "a body in front of the camera (z > 0 m)")
        u = camera.f * verts[k, :, 0] / z + camera.cx
        v = camera.f * verts[k, :, 1] / z + camera.cy
        bones = {name: tuple(float(a) for a in pose[k, j])
                 for j, name in enumerate(model.bone_names) if np.abs(pose[k, j]).max() > 0}
        out.append(HumanInit(
            id=f"h{k}", bbox=(float(u.min()), float(v.min()), float(u.max()), float(v.max())),
            pose=bones,
            phenotype={n: float(phen[k, i]) for i, n in enumerate(model.phenotype_names)},
            rotation=tuple(float(a) for a in rot[k]),
            camera=WeakPerspective(camera.f / float(trans[k, 2]), float(trans[k, 0]),
                                   float(trans[k, 1])),
            score=None if scores is None else float(scores[k]), extra=extra[k]))
    return out

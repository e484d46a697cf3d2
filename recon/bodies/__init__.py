"""Parametric human bodies behind one protocol (``BodyModel``).

Usage::

    from recon.bodies import load_body_model, BodyParams, pose_preset
    model = load_body_model("anny", device="cpu")        # or ("smplx", model_path=...)
    pose = model.pose_from_dict(pose_preset("sitting"))  # (1, J, 3)
    out = model(BodyParams(pose=pose, translation=torch.tensor([[0.0, 0.0, 4.0]])))
    out.vertices        # (B, V, 3) full mesh, camera frame (anny: V = 13,718)
    out.proxy_vertices  # (B, Vp, 3) watertight proxy posed identically (anny: Vp = 615)
    out.keypoints       # (B, 17, 3) COCO keypoints
    out.joints, out.root, out.sole   # (B, J, 3), (B, 3), (B, 3)
    model.faces, model.proxy_faces   # (F, 3) int64, outward winding
    model.part_vertices["left_palm"], model.proxy_part_vertices["buttocks"]  # vertex ids

Frames (camera axis convention: x right, y down, z forward, metres):

- body frame: origin at the root joint (the pelvis) of the rest pose; the body pose rotates
  bones about it and never moves it. At rest the person stands upright (head towards -y),
  faces -z (a camera at the origin looking along +z sees their front) and has their left side
  at +x (camera right). ``model.articulate(params)`` returns this frame.
- camera frame: ``p = scale * (R(rotation) @ p_body) + translation``, applied outside the
  model so that gradients reach rotation (B, 3) axis-angle or (B, 3, 3), translation (B, 3)
  and scale (B,); ``model(params)`` == ``model.articulate(params).placed(rotation, ...)``.
  The pose-fixed stages articulate once and call ``placed`` per step.
- standing on the ground: ``sole`` is the point below the root on the lowest plane the body
  reaches along its own down axis; with an upright rotation put ``sole`` on the ground plane.

Pose: (B, J, 3) axis-angle per bone in ``model.bone_names`` order (or (B, J, 3, 3)); each is
the bone's rotation relative to its parent with the axis in body-frame axes at rest, so e.g.
bending a knee is a rotation about +x. Presets for the anny rig: ``recon.bodies.poses``.
Phenotype: (B, P) in ``model.phenotype_names`` order (anny: gender, age, muscle, weight,
height, proportions in [0, 1], 0.5 average; smplx: betas). Body parts: ``BODY_PARTS``.

Backends: ``anny`` (``recon.bodies.anny_backend``; the cache folder is ``cache_dir`` or env
ANNY_CACHE_DIR) and ``smplx`` (``recon.bodies.smplx_backend``; optional package, user-supplied
licence-gated model file). Nothing is downloaded at run time.
"""

from recon.bodies.loader import load_body_model
from recon.bodies.poses import POSE_PRESETS, pose_preset
from recon.bodies.transform import global_transform
from recon.bodies.types import (
    COCO_KEYPOINT_NAMES,
    BodyModel,
    BodyParams,
    PosedBody,
)
from recon.categories import BODY_PARTS

__all__ = [
    "BODY_PARTS",
    "COCO_KEYPOINT_NAMES",
    "POSE_PRESETS",
    "BodyModel",
    "BodyParams",
    "PosedBody",
    "global_transform",
    "load_body_model",
    "pose_preset",
]

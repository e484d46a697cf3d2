"""Pose presets for the anny rig, for scene generation: {bone name: axis-angle (radians)}.

Each rotation is a bone's rotation relative to its parent, its axis in body-frame axes at rest
(x = the body's left, y = down, z = the body's back); see ``recon.bodies``. Bones not named
stay at rest. The values were solved once so that limb segments point in chosen directions
(e.g. sitting: thighs forward and horizontal, shins vertical, feet flat) and rounded.

- standing: arms relaxed at the sides.
- walking: left leg forward, right leg back with the knee bent, arms swinging opposite.
- sitting: hips and knees bent ~90 degrees (benches); forearms resting forward.
- riding: sitting with the torso leaning forward and both arms reaching forward-down
  (bicycle / motorcycle handlebars).
- holding: upper arms down, forearms forward, hands in front of the belly (laptop, board).
- swinging: both hands raised together over the right shoulder (bat, racket).
"""

from __future__ import annotations

Rotations = dict[str, tuple[float, float, float]]

_STANDING: Rotations = {
    "upperarm01.L": (0.036, -0.018, 0.535),
    "lowerarm01.L": (0.479, -0.309, 0.122),
    "upperarm01.R": (0.036, 0.018, -0.535),
    "lowerarm01.R": (0.479, 0.309, -0.122),
}
_WALKING: Rotations = {
    "upperleg01.L": (-0.319, 0.031, 0.074),
    "lowerleg01.L": (0.199, -0.02, 0.02),
    "foot.L": (0.107, -0.056, -0.008),
    "upperleg01.R": (0.38, 0.024, -0.077),
    "lowerleg01.R": (0.149, 0.015, -0.011),
    "foot.R": (-0.078, -0.154, -0.045),
    "upperarm01.L": (0.283, -0.239, 0.562),
    "lowerarm01.L": (0.425, -0.285, 0.101),
    "upperarm01.R": (-0.241, -0.232, -0.559),
    "lowerarm01.R": (0.411, 0.323, -0.06),
}
_SITTING: Rotations = {
    "upperleg01.L": (-1.476, 0.108, -0.118),
    "lowerleg01.L": (1.4, -0.146, 0.22),
    "foot.L": (0.057, -0.071, -0.018),
    "upperleg01.R": (-1.476, -0.108, 0.118),
    "lowerleg01.R": (1.4, 0.146, -0.22),
    "foot.R": (0.057, 0.071, 0.018),
    "upperarm01.L": (0.06, -0.038, 0.583),
    "lowerarm01.L": (-0.311, 0.344, 0.029),
    "upperarm01.R": (0.06, 0.038, -0.583),
    "lowerarm01.R": (-0.311, -0.344, -0.029),
}
_RIDING: Rotations = {
    "upperleg01.L": (-1.14, 0.082, -0.108),
    "lowerleg01.L": (0.821, -0.091, 0.202),
    "foot.L": (0.298, -0.105, -0.005),
    "upperleg01.R": (-1.14, -0.082, 0.108),
    "lowerleg01.R": (0.821, 0.091, -0.202),
    "foot.R": (0.298, 0.105, 0.005),
    "spine04": (0.2, 0.0, 0.0),
    "spine03": (0.15, 0.0, 0.0),
    "upperarm01.L": (-0.857, 0.775, 0.175),
    "lowerarm01.L": (0.202, -0.295, -0.074),
    "upperarm01.R": (-0.857, -0.775, -0.175),
    "lowerarm01.R": (0.202, 0.295, 0.074),
}
_HOLDING: Rotations = {
    "upperarm01.L": (0.061, -0.038, 0.633),
    "lowerarm01.L": (-0.469, 0.739, 0.212),
    "upperarm01.R": (0.061, 0.038, -0.633),
    "lowerarm01.R": (-0.469, -0.739, -0.212),
}
_SWINGING: Rotations = {
    "foot.R": (0.0, -0.186, -0.064),
    "spine03": (0.0, -0.25, 0.0),
    "upperarm01.L": (-1.168, 1.079, 1.056),
    "lowerarm01.L": (-0.346, 0.859, 0.395),
    "upperarm01.R": (0.262, 0.248, 0.466),
    "lowerarm01.R": (-1.847, -0.073, 1.322),
}

POSE_PRESETS: dict[str, Rotations] = {
    "standing": _STANDING,
    "walking": _WALKING,
    "sitting": _SITTING,
    "riding": _RIDING,
    "holding": _HOLDING,
    "swinging": _SWINGING,
}


def pose_preset(name: str) -> Rotations:
    """A copy of the named preset (one of POSE_PRESETS), for ``model.pose_from_dict``."""
    from recon.errors import input_error

    if name not in POSE_PRESETS:
        raise input_error("pose presets", "name", name, f"one of {sorted(POSE_PRESETS)}")
    return dict(POSE_PRESETS[name])

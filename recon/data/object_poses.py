"""Object poses of synth-v2 that lie off the object stage's hypothesis grid.

synth-v1 places objects upright at a yaw, or on end: exactly the rotations the object stage
enumerates. synth-v2 draws what photographs show (each a template variant, chosen by the
template in ``recon.data.templates`` when the context is v2):

- every object at any yaw;
- bicycles and motorcycles leaning by up to +-15 degrees about their long axis (a rider leans
  with the vehicle, a parked one leans on its stand);
- skateboards ridden flat, or lying beside the person on a rail or flipped wheels-up;
- surfboards carried upright beside the body, under the arm (horizontal, on a rail) or on the
  head (flat);
- bats and rackets at any swing angle: 30-120 degrees from the forearm at any angle about
  it, and turned about their own long axis.

Rotations act in the level frame (x right, y down, z forward; see ``recon.data.actors``).
"""

from __future__ import annotations

import numpy as np

from recon.data.actors import Actor
from recon.data.contact import rotation_between, rotation_x, rotation_y

MAX_LEAN = np.deg2rad(15.0)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about ``axis`` (right-handed)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def turn(actor: Actor, rotation: np.ndarray, pivot: np.ndarray) -> None:
    """Turn ``actor`` rigidly about ``pivot``, keeping its recorded pose (rotation and
    translation of its canonical frame, keypoints) consistent."""
    pivot = np.asarray(pivot, float)
    verts = (actor.vertices - pivot) @ rotation.T + pivot
    collider = (np.asarray(actor.collider.vertices) - pivot) @ rotation.T + pivot
    actor.set_vertices(verts, collider)
    meta = actor.meta
    meta["rotation_level"] = (rotation @ np.asarray(meta["rotation_level"])).tolist()
    meta["translation"] = (rotation @ (np.asarray(meta["translation"]) - pivot) + pivot).tolist()
    if "keypoints" in meta:
        meta["keypoints"] = (np.asarray(meta["keypoints"]) - pivot) @ rotation.T + pivot


def lean_group(actors: list[Actor], vehicle: Actor, lean: float) -> None:
    """Lean ``actors`` (a vehicle and its rider) by ``lean`` radians about the line where the
    vehicle meets the ground, along its long (horizontal) axis."""
    pts = vehicle.vertices
    flat = pts[:, [0, 2]] - pts[:, [0, 2]].mean(0)
    _, _, vt = np.linalg.svd(flat, full_matrices=False)
    axis = np.array([vt[0, 0], 0.0, vt[0, 1]])
    ground = pts[:, 1].max()
    pivot = np.array([pts[:, 0].mean(), ground, pts[:, 2].mean()])
    rotation = rotation_about(axis, lean)
    for actor in actors:
        turn(actor, rotation, pivot)


def vehicle_lean(rng: np.random.Generator) -> float:
    return float(rng.uniform(-MAX_LEAN, MAX_LEAN))


def board_on_ground(yaw: float, mode: str) -> np.ndarray:
    """Level-frame rotation of a skateboard lying ``mode`` = flat | side | flipped at ``yaw``
    (boards are modelled flat, deck up, long axis x)."""
    roll = {"flat": 0.0, "side": np.pi / 2, "flipped": np.pi}[mode]
    return rotation_y(yaw) @ rotation_x(roll)


def surfboard_carry(yaw: float, mode: str) -> np.ndarray:
    """Level-frame rotation of a surfboard carried ``mode`` = upright | under_arm | on_head by
    a person turned by ``yaw``."""
    if mode == "upright":  # long axis up, as synth-v1
        return rotation_y(yaw) @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    # long axis along the person's facing direction (-z at yaw 0: modelled along x)
    along = rotation_y(yaw) @ rotation_y(np.pi / 2)
    if mode == "under_arm":  # on a rail, deck facing the person's side
        return along @ rotation_x(np.pi / 2)
    return along  # on_head: flat, deck up


def swing_direction(rng: np.random.Generator, forearm: np.ndarray) -> np.ndarray:
    """A tool direction at any swing angle: 30-120 degrees from the forearm (the wrist's
    range when gripping a handle), at any angle about it."""
    f = np.asarray(forearm, float) / np.linalg.norm(forearm)
    helper = np.array([0.0, -1.0, 0.0]) if abs(f[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    perp = np.cross(f, np.cross(helper, f))
    perp = rotation_about(f, rng.uniform(-np.pi, np.pi)) @ (perp / np.linalg.norm(perp))
    angle = np.deg2rad(rng.uniform(30.0, 120.0))
    return np.cos(angle) * f + np.sin(angle) * perp


def tool_rotation(rng: np.random.Generator, direction_now: np.ndarray,
                  direction: np.ndarray) -> np.ndarray:
    """Rotation taking a tool's handle-to-tip direction to ``direction``, rolled about its own
    long axis by a uniform angle."""
    roll = rotation_about(direction_now, rng.uniform(-np.pi, np.pi))
    return rotation_between(direction_now, direction) @ roll

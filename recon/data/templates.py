"""Interaction templates: small groups of people and objects posed against each other.

Each template builds its actors around the level-frame point (x, ground, z) and resolves
contacts so the group has no interpenetration deeper than ``GT_TOLERANCE``; it raises
``Reject`` when a draw cannot be made clean, and the generator draws again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from recon.bodies.poses import pose_preset
from recon.data import object_poses as P
from recon.data.actors import Actor, PersonSpec, place_object, pose_person
from recon.data.contact import (
    GT_TOLERANCE,
    penetration_depth,
    rotation_between,
    rotation_y,
    separate,
)

PHENOTYPE_RANGES = {"gender": (0.0, 1.0), "age": (0.45, 0.8), "muscle": (0.3, 0.7),
                    "weight": (0.3, 0.7), "height": (0.1, 0.95), "proportions": (0.5, 0.5)}


class Reject(Exception):
    """This draw of a template cannot be made free of interpenetration."""


@dataclass
class Context:
    rng: np.random.Generator
    model: object  # recon.bodies BodyModel
    library: object  # recon.objects library
    ground: float  # level-frame y of the ground plane
    next_slot: int = 0
    next_object: int = 0
    # synth-v2: objects from held-out families (category, rng) -> exemplar, poses off the
    # hypothesis grid (recon.data.object_poses); None / False: synth-v1
    draw_object: Callable | None = None
    v2: bool = False

    def free_yaw(self, v1_yaw: float) -> float:
        """An object's yaw: ``v1_yaw`` (already drawn) in synth-v1, any yaw in synth-v2."""
        return float(self.rng.uniform(-np.pi, np.pi)) if self.v2 else v1_yaw

    def person(self, pose_name: str, yaw: float) -> Actor:
        slot = self.next_slot
        self.next_slot += 1
        phen = {k: float(self.rng.uniform(*r)) for k, r in PHENOTYPE_RANGES.items()}
        pose = {k: tuple(float(a) + float(self.rng.normal(0, 0.05)) for a in v)
                for k, v in pose_preset(pose_name).items()}
        return pose_person(self.model, PersonSpec(slot, pose_name, pose, phen, yaw), f"h{slot}")

    def object(self, category: str, yaw: float, rotation: np.ndarray | None = None) -> Actor:
        if self.draw_object is not None:
            exemplar = self.draw_object(category, self.rng)
        else:
            exemplars = self.library.built_exemplars(category)  # synth-v1: nominal sizes
            exemplar = exemplars[int(self.rng.integers(len(exemplars)))]
        k = self.next_object
        self.next_object += 1
        actor = place_object(exemplar, f"o{k}", yaw, rotation=rotation)
        actor.meta["canonical"] = np.asarray(exemplar.vertices, np.float64)
        return actor


def stand(actor: Actor, ctx: Context, x: float, z: float) -> Actor:
    actor.translate(np.array([x, ctx.ground, z]))
    return actor


def resolve(moving: Actor, fixed: list[Actor], direction, max_distance: float = 0.4) -> None:
    """Slide ``moving`` along ``direction`` until it penetrates none of ``fixed``: first by
    the fast colliders (body proxies), then on to the full meshes in 1 cm steps."""
    direction = np.asarray(direction, float)
    direction = direction / np.linalg.norm(direction)
    offset = separate(moving.collider, [a.collider for a in fixed], direction,
                      max_distance=max_distance)
    if offset is None:
        raise Reject(f"{moving.id} stays inside {[a.id for a in fixed]}")
    moving.translate(offset)
    travelled = float(np.linalg.norm(offset))
    while any(penetration_depth(moving.full_mesh, a.full_mesh) > GT_TOLERANCE for a in fixed):
        if travelled > max_distance:
            raise Reject(f"{moving.id} stays inside {[a.id for a in fixed]} (full meshes)")
        moving.translate(0.01 * direction)
        travelled += 0.01


def facing_direction(yaw: float) -> np.ndarray:
    return rotation_y(yaw) @ np.array([0.0, 0.0, -1.0])


def _yaw_facing(direction: np.ndarray) -> float:
    return float(np.arctan2(-direction[0], -direction[2]))


# ---------------------------------------------------------------- people only

def side_by_side(ctx: Context, x: float, z: float, count: int) -> list[Actor]:
    actors: list[Actor] = []
    spacing = ctx.rng.uniform(0.5, 0.85)
    for k in range(count):
        a = stand(ctx.person("standing" if ctx.rng.random() < 0.6 else "walking",
                             ctx.rng.uniform(-0.45, 0.45)), ctx,
                  x + (k - (count - 1) / 2) * spacing, z + ctx.rng.uniform(-0.25, 0.25))
        if actors:
            resolve(a, actors, [1.0, 0.0, 0.0])
        actors.append(a)
    return actors


def facing_pair(ctx: Context, x: float, z: float) -> list[Actor]:
    gap = ctx.rng.uniform(0.4, 0.8)
    left = stand(ctx.person("standing", -np.pi / 2 + ctx.rng.uniform(-0.3, 0.3)), ctx,
                 x - gap / 2, z)
    right = stand(ctx.person("holding" if ctx.rng.random() < 0.5 else "standing",
                             np.pi / 2 + ctx.rng.uniform(-0.3, 0.3)), ctx, x + gap / 2, z)
    resolve(right, [left], [1.0, 0.0, 0.0])
    return [left, right]


def staggered(ctx: Context, x: float, z: float, count: int) -> list[Actor]:
    actors: list[Actor] = []
    for k in range(count):
        a = stand(ctx.person("standing" if ctx.rng.random() < 0.5 else "walking",
                             ctx.rng.uniform(-0.5, 0.5)), ctx,
                  x + ctx.rng.uniform(-0.35, 0.35), z + k * ctx.rng.uniform(0.45, 0.9))
        if actors:
            resolve(a, actors, [0.0, 0.0, 1.0])
        actors.append(a)
    return actors


# ---------------------------------------------------------------- people with objects

def _seat_person(ctx: Context, person: Actor, seat: Actor, part: str) -> None:
    """Put the person's buttocks on the top of ``seat``'s ``part``."""
    seat_pts = seat.part_points(part)
    bottom = person.part_points("buttocks")
    target = np.array([seat_pts[:, 0].mean(), seat_pts[:, 1].min() - 0.004, seat_pts[:, 2].mean()])
    current = np.array([bottom[:, 0].mean(), bottom[:, 1].max(), bottom[:, 2].mean()])
    person.translate(target - current)
    resolve(person, [seat], [0.0, -1.0, 0.0], max_distance=0.25)


def sit_on_bench(ctx: Context, x: float, z: float) -> list[Actor]:
    yaw = ctx.free_yaw(ctx.rng.uniform(-0.5, 0.5))
    bench = stand(ctx.object("bench", yaw), ctx, x, z)
    person = ctx.person("sitting", yaw)
    _seat_person(ctx, person, bench, "seat")
    return [bench, person]


def ride(ctx: Context, x: float, z: float, category: str) -> list[Actor]:
    yaw = ctx.free_yaw(ctx.rng.choice([0.0, np.pi]) + ctx.rng.uniform(-0.5, 0.5))
    vehicle = stand(ctx.object(category, yaw), ctx, x, z)
    forward = vehicle.part_points("handlebar").mean(0) - vehicle.part_points("seat").mean(0)
    forward[1] = 0.0
    person = ctx.person("riding", _yaw_facing(forward / np.linalg.norm(forward)))
    _seat_person(ctx, person, vehicle, "seat")
    if ctx.v2:  # rider and vehicle lean together
        P.lean_group([vehicle, person], vehicle, P.vehicle_lean(ctx.rng))
    return [vehicle, person]


def beside_vehicle(ctx: Context, x: float, z: float, category: str) -> list[Actor]:
    yaw = ctx.free_yaw(ctx.rng.choice([0.0, np.pi]) + ctx.rng.uniform(-0.4, 0.4))
    vehicle = stand(ctx.object(category, yaw), ctx, x, z)
    if ctx.v2:  # parked on its stand
        P.lean_group([vehicle], vehicle, P.vehicle_lean(ctx.rng))
    grip = vehicle.part_points("handlebar").mean(0)
    side = rotation_y(yaw) @ np.array([0.0, 0.0, -1.0])  # towards the camera side of the vehicle
    person = stand(ctx.person("holding", ctx.rng.uniform(-0.4, 0.4)), ctx,
                   grip[0] + side[0] * 0.35, grip[2] + side[2] * 0.35)
    resolve(person, [vehicle], side)
    return [vehicle, person]


def skate(ctx: Context, x: float, z: float, mode: str | None = None) -> list[Actor]:
    """A person standing on a skateboard; synth-v2 draws the board ``mode`` (flat: ridden;
    side or flipped: lying beside the person) unless it is given."""
    if ctx.v2:
        mode = mode or str(ctx.rng.choice(["flat", "side", "flipped"]))
        if mode != "flat":
            return _board_beside(ctx, x, z, mode)
    board = stand(ctx.object("skateboard", ctx.free_yaw(ctx.rng.uniform(-0.6, 0.6))), ctx, x, z)
    person = ctx.person("standing", ctx.rng.uniform(-0.5, 0.5))
    deck = board.part_points("deck")
    sole = np.array([person.vertices[:, 0].mean(), person.vertices[:, 1].max(),
                     person.vertices[:, 2].mean()])
    person.translate(np.array([deck[:, 0].mean(), deck[:, 1].min() - 0.003, deck[:, 2].mean()])
                     - sole)
    resolve(person, [board], [0.0, -1.0, 0.0], max_distance=0.2)
    return [board, person]


def _board_beside(ctx: Context, x: float, z: float, mode: str) -> list[Actor]:
    """A person standing beside a skateboard lying on a rail or wheels-up (synth-v2)."""
    yaw = ctx.rng.uniform(-0.5, 0.5)
    person = stand(ctx.person("standing", yaw), ctx, x, z)
    board_yaw = float(ctx.rng.uniform(-np.pi, np.pi))
    rotation = P.board_on_ground(board_yaw, mode)
    board = stand(ctx.object("skateboard", board_yaw, rotation=rotation), ctx, x, z)
    side = rotation_y(yaw) @ np.array([ctx.rng.choice([-1.0, 1.0]), 0.0, -0.3])
    resolve(board, [person], side, max_distance=0.8)
    return [person, board]


def carry_board(ctx: Context, x: float, z: float) -> list[Actor]:
    yaw = ctx.rng.uniform(-0.5, 0.5)
    person = stand(ctx.person("standing", yaw), ctx, x, z)
    mode = str(ctx.rng.choice(["upright", "under_arm", "on_head"])) if ctx.v2 else "upright"
    if mode != "upright":
        return _carry_board_flat(ctx, person, yaw, mode, x, z)
    upright = rotation_y(yaw) @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])  # long axis up
    board = stand(ctx.object("surfboard", 0.0, rotation=upright), ctx, x, z)
    side = rotation_y(yaw) @ np.array([-1.0, 0.0, 0.0])  # the person's right
    hand = person.part_points("right_hand").mean(0)
    board.translate(np.array([hand[0] - board.centroid[0], 0.0, hand[2] - board.centroid[2]]))
    resolve(board, [person], side, max_distance=0.6)
    return [person, board]


def _carry_board_flat(ctx: Context, person: Actor, yaw: float, mode: str, x: float,
                      z: float) -> list[Actor]:
    """A surfboard under the person's right arm or on their head (synth-v2)."""
    board = stand(ctx.object("surfboard", 0.0, rotation=P.surfboard_carry(yaw, mode)), ctx, x, z)
    if mode == "on_head":
        top = person.vertices[:, 1].min()
        head = person.vertices[np.argmin(person.vertices[:, 1])]
        bottom = board.vertices[:, 1].max()
        board.translate(np.array([head[0] - board.centroid[0], top - 0.005 - bottom,
                                  head[2] - board.centroid[2]]))
        resolve(board, [person], [0.0, -1.0, 0.0], max_distance=0.3)
        return [person, board]
    hand = person.part_points("right_hand").mean(0)
    side = rotation_y(yaw) @ np.array([-1.0, 0.0, 0.0])  # the person's right
    board.translate(np.array([hand[0], hand[1] - 0.25, hand[2]]) - board.centroid)
    resolve(board, [person], side, max_distance=0.6)
    return [person, board]


def use_laptop(ctx: Context, x: float, z: float) -> list[Actor]:
    yaw = ctx.rng.uniform(-0.5, 0.5)
    person = stand(ctx.person("holding", yaw), ctx, x, z)
    laptop = ctx.object("laptop", yaw + np.pi)
    hands = np.concatenate([person.part_points("left_hand"), person.part_points("right_hand")])
    keys = laptop.part_points("keyboard")
    target = np.array([hands[:, 0].mean(), hands[:, 1].max() + 0.01, hands[:, 2].mean()])
    laptop.translate(target - np.array([keys[:, 0].mean(), keys[:, 1].min(), keys[:, 2].mean()]))
    resolve(laptop, [person], facing_direction(yaw), max_distance=0.5)
    return [person, laptop]


def swing(ctx: Context, x: float, z: float, category: str) -> list[Actor]:
    person = stand(ctx.person("swinging", ctx.rng.uniform(-0.6, 0.6)), ctx, x, z)
    tool = ctx.object(category, 0.0)
    handle = tool.part_points("handle").mean(0)
    far = tool.vertices[np.argmax(np.linalg.norm(tool.vertices - handle, axis=1))]
    kp = person.meta["keypoints"]
    forearm = kp[10] - kp[8]  # right elbow -> right wrist
    if ctx.v2:
        rot = P.tool_rotation(ctx.rng, far - handle, P.swing_direction(ctx.rng, forearm))
    else:
        rot = rotation_between(far - handle, forearm + np.array([0.0, -0.5, 0.0]) *
                               np.linalg.norm(forearm))
    turned = (tool.vertices - handle) @ rot.T
    tool.set_vertices(turned, turned.copy())
    palm = person.part_points("right_palm").mean(0)
    hand = person.part_points("right_hand").mean(0)
    out = palm - hand
    out = out / (np.linalg.norm(out) + 1e-9)
    tool.translate(palm + 0.02 * out)
    resolve(tool, [person], out, max_distance=0.3)
    return [person, tool]


def occluded_object(ctx: Context, x: float, z: float) -> list[Actor]:
    """An object behind one or two people: seen end-on behind one person, or side-on behind
    two standing side by side."""
    category = str(ctx.rng.choice(["bench", "bicycle", "motorcycle"]))
    end_on = bool(ctx.rng.random() < 0.5)
    yaw = (np.pi / 2 if end_on else 0.0) + ctx.rng.choice([0.0, np.pi])
    yaw = ctx.free_yaw(yaw + ctx.rng.uniform(-0.25, 0.25))
    obj = stand(ctx.object(category, yaw), ctx, x, z)
    front = z - ctx.rng.uniform(0.6, 1.0)
    people: list[Actor] = []
    offsets = [ctx.rng.uniform(-0.1, 0.1)] if end_on else [-0.3, 0.3]
    for dx in offsets:
        person = stand(ctx.person("standing", ctx.rng.uniform(-0.4, 0.4)), ctx, x + dx, front)
        resolve(person, [obj, *people], [0.0, 0.0, -1.0])
        people.append(person)
    return [obj, *people]

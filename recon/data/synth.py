"""The synthetic ground-truth benchmark: scenes of people and objects with exact 3D truth.

A scene is drawn from a seed: one or more interaction templates (people side by side or
facing, a person on a bench, riding or beside a bicycle/motorcycle, on a skateboard,
carrying a surfboard, using a laptop, swinging a bat or racket, standing in front of an
object) on a ground plane, seen by a slightly pitched camera. It is rendered (shaded RGB,
textured background, palette colours with texture noise), its visible masks come from the
same rasterisation, and a simulated regressor (``recon.data.regressor``) writes the per-person
initialisation. Scenes whose truth interpenetrates deeper than 5 mm, or that miss their
kind's occlusion requirement, are drawn again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from recon.data import templates as T
from recon.data.actors import Actor
from recon.data.contact import GT_TOLERANCE, penetration_depth, rotation_x
from recon.data.regressor import simulate_regressor
from recon.errors import ReconError
from recon.inputs.humans_json import HumanInit
from recon.scene import Camera

KINDS = ("hh", "ho", "mixed", "occluded")
HO_TEMPLATES = ("bench", "ride_bicycle", "ride_motorcycle", "beside_bicycle", "skate",
                "surfboard", "laptop", "bat", "tennis_racket")


@dataclass(frozen=True)
class SynthSettings:
    width: int = 640
    height: int = 480
    camera_height: tuple[float, float] = (1.3, 1.7)  # metres above the ground
    pitch_deg: tuple[float, float] = (6.0, 12.0)  # camera looking down
    depth: tuple[float, float] = (4.2, 5.6)  # distance of a group from the camera
    min_visible_pixels: int = 250
    occluded_min_hidden: float = 0.4
    max_attempts: int = 40


@dataclass
class ComposedScene:
    """A drawn scene in the camera frame, before rendering."""

    kind: str
    camera: Camera
    actors: list[Actor]  # vertices in the camera frame
    pitch: np.ndarray  # (3, 3) level -> camera rotation
    templates: list[str]


def _ho_group(ctx: T.Context, name: str, x: float, z: float) -> list[Actor]:
    build = {
        "bench": lambda: T.sit_on_bench(ctx, x, z),
        "ride_bicycle": lambda: T.ride(ctx, x, z, "bicycle"),
        "ride_motorcycle": lambda: T.ride(ctx, x, z, "motorcycle"),
        "beside_bicycle": lambda: T.beside_vehicle(ctx, x, z, "bicycle"),
        "skate": lambda: T.skate(ctx, x, z),
        "surfboard": lambda: T.carry_board(ctx, x, z),
        "laptop": lambda: T.use_laptop(ctx, x, z),
        "bat": lambda: T.swing(ctx, x, z, "bat"),
        "tennis_racket": lambda: T.swing(ctx, x, z, "tennis_racket"),
    }
    return build[name]()


def _hh_group(ctx: T.Context, x: float, z: float, max_people: int) -> tuple[str, list[Actor]]:
    choice = ctx.rng.choice(["side_by_side", "facing", "staggered"])
    if choice == "facing" or max_people < 3:
        if choice == "side_by_side":
            return "side_by_side", T.side_by_side(ctx, x, z, 2)
        if choice == "staggered":
            return "staggered", T.staggered(ctx, x, z, 2)
        return "facing", T.facing_pair(ctx, x, z)
    count = int(ctx.rng.integers(2, max_people + 1))
    if choice == "side_by_side":
        return choice, T.side_by_side(ctx, x, z, count)
    return choice, T.staggered(ctx, x, z, count)


def _groups(kind: str, ctx: T.Context, z: float) -> tuple[list[str], list[list[Actor]]]:
    rng = ctx.rng
    if kind == "hh":
        name, group = _hh_group(ctx, rng.uniform(-0.3, 0.3), z, 3)
        return [name], [group]
    if kind == "ho":
        names = list(rng.choice(HO_TEMPLATES, size=int(rng.integers(1, 3)), replace=False))
        xs = [0.0] if len(names) == 1 else [-0.9, 0.9]
        groups = [_ho_group(ctx, n, x, z + rng.uniform(-0.3, 0.3))
                  for n, x in zip(names, xs, strict=True)]
        return names, groups
    if kind == "mixed":
        ho = str(rng.choice(HO_TEMPLATES))
        side = rng.choice([-1.0, 1.0])
        hh_name, hh = _hh_group(ctx, side * 0.9, z, 2)
        return [hh_name, ho], [hh, _ho_group(ctx, ho, -side * 0.9, z + rng.uniform(-0.4, 0.4))]
    if kind == "occluded":
        groups = [T.occluded_object(ctx, rng.uniform(-0.3, 0.3), z)]
        return ["occluded_object"], groups
    raise ReconError(f"unknown scene kind '{kind}'; expected one of {KINDS}")


def _separate_groups(groups: list[list[Actor]]) -> list[Actor]:
    """Slide later groups sideways until no group penetrates another."""
    placed: list[Actor] = []
    for group in groups:
        direction = np.sign(np.mean([a.centroid[0] for a in group]) or 1.0)
        for _ in range(40):
            worst = max((penetration_depth(a.full_mesh, b.full_mesh)
                         for a in group for b in placed), default=0.0)
            if worst <= GT_TOLERANCE:
                break
            for a in group:
                a.translate(np.array([0.05 * direction, 0.0, 0.0]))
        else:
            raise T.Reject("groups overlap")
        placed.extend(group)
    return placed


def compose_scene(kind: str, rng: np.random.Generator, model, library,
                  settings: SynthSettings = SynthSettings()) -> ComposedScene:
    """Draw one scene of ``kind`` (people and objects in the camera frame)."""
    height = rng.uniform(*settings.camera_height)
    pitch = rotation_x(np.deg2rad(rng.uniform(*settings.pitch_deg)))
    ctx = T.Context(rng=rng, model=model, library=library, ground=height)
    names, groups = _groups(kind, ctx, rng.uniform(*settings.depth))
    actors = _separate_groups(groups)
    for actor in actors:
        actor.set_vertices(actor.vertices @ pitch.T, actor.collider.vertices @ pitch.T)
        if "keypoints" in actor.meta:
            actor.meta["keypoints"] = actor.meta["keypoints"] @ pitch.T
    camera = Camera(f=float(max(settings.width, settings.height)), cx=settings.width / 2,
                    cy=settings.height / 2, width=settings.width, height=settings.height)
    _rename(actors)
    return ComposedScene(kind, camera, actors, pitch, names)


def _rename(actors: list[Actor]) -> None:
    """Ids in a stable order: people h0.. then objects o0.. by creation order."""
    humans = [a for a in actors if a.kind == "human"]
    objects = [a for a in actors if a.kind == "object"]
    for k, a in enumerate(humans):
        a.id = f"h{k}"
        a.meta["slot"] = k
    for k, a in enumerate(objects):
        a.id = f"o{k}"


def regressor_outputs(composed: ComposedScene, model, rng: np.random.Generator,
                      amodal_boxes: dict[str, tuple], visible_boxes: dict[str, tuple]
                      ) -> list[HumanInit]:
    out = []
    for actor in composed.actors:
        if actor.kind != "human":
            continue
        rotation = composed.pitch @ np.asarray(actor.meta["rotation_level"])
        out.append(simulate_regressor(model, rng, actor.id, actor.meta["pose"],
                                      actor.meta["phenotype"], rotation,
                                      amodal_boxes[actor.id], visible_boxes[actor.id],
                                      composed.camera))
    return out

"""The synthetic ground-truth benchmark: scenes of people and objects with exact 3D truth.

Three versions, chosen by :class:`SynthSettings` (``SYNTH_V1``, ``SYNTH_V2``, ``SYNTH_V3``):

- synth-v1: the method's own library exemplars at their category's mean size, upright yaws or
  on end, one camera (f = 640 px, 640x480), 1-4 people, a regressor whose camera is fitted to
  each person's amodal box.
- synth-v2: held-out object shapes from procedural families at sizes drawn from
  real-world ranges, children's and youth sizes included (``recon.data.object_families``),
  poses off the hypothesis grid
  (``recon.data.object_poses``), focal lengths over a 45-75 degree field of view with camera
  height and pitch varied, 1-6 people, people cut by the image border, distractor objects of
  other categories, and a regressor that sees only each person's visible box
  (``recon.data.regressor``).
- synth-v3: synth-v2 with every object's size drawn from its category's real adult range, the
  distribution the method's size prior is (``recon.objects.sizes``); everything else as
  synth-v2.

A scene is drawn from a seed: one or more interaction templates (people side by side or
facing, a person on a bench, riding or beside a bicycle/motorcycle, on a skateboard,
carrying a surfboard, using a laptop, swinging a bat or racket, standing in front of an
object) on a ground plane, seen by a slightly pitched camera. The uneven kind, drawn only by
name (``EXTRA_KINDS``), puts one group off that plane: on a kerb, seated, riding or in the
air, the ground sometimes sloping (``recon.data.uneven``). It is rendered (shaded RGB,
textured background, palette colours with texture noise), its visible masks come from the
same rasterisation, and a simulated regressor (``recon.data.regressor``) writes the per-person
initialisation. Scenes whose truth interpenetrates deeper than 5 mm, or that miss their
kind's occlusion requirement, are drawn again.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from recon.data import templates as T
from recon.data import uneven as U
from recon.data.actors import Actor, place_object
from recon.data.contact import GT_TOLERANCE, penetration_depth, rotation_x
from recon.data.regressor import simulate_regressor
from recon.errors import ReconError
from recon.inputs.humans_json import HumanInit
from recon.scene import Camera

KINDS = ("hh", "ho", "mixed", "occluded")  # the kinds a suite without a fixed kind cycles through
# kinds drawn only when asked for by name (recon-synth --kind, a split's kind), so the suites
# that cycle through KINDS stay as they were: uneven (recon.data.uneven) does not stand
# everything on one flat ground
EXTRA_KINDS = ("uneven",)
ALL_KINDS = KINDS + EXTRA_KINDS
HO_TEMPLATES = ("bench", "ride_bicycle", "ride_motorcycle", "beside_bicycle", "skate",
                "surfboard", "laptop", "bat", "tennis_racket")


@dataclass(frozen=True)
class SynthSettings:
    version: str = "v1"
    width: int = 640
    height: int = 480
    camera_height: tuple[float, float] = (1.3, 1.7)  # metres above the ground
    pitch_deg: tuple[float, float] = (6.0, 12.0)  # camera looking down
    depth: tuple[float, float] = (4.2, 5.6)  # distance of a group from the camera
    # horizontal field of view of the long image side, degrees (None: f = long side)
    fov_deg: tuple[float, float] | None = None
    max_group_people: int = 3  # people in a people-only group
    bystander: float = 0.0  # probability of a person cut by the image border
    distractor: float = 0.0  # probability of an object of a category outside the 8
    min_inside: float = 0.85  # share of an instance's vertices that must project inside
    min_inside_person: float = 0.85  # ... of a person (v2 lets people leave the frame)
    min_visible_pixels: int = 250
    occluded_min_hidden: float = 0.4
    max_attempts: int = 40
    # synth-v2 and later: the table object sizes are drawn from (v2, or v3: real adult sizes;
    # recon.data.object_families.SIZE_TABLES)
    object_sizes: str = "v2"

    @property
    def v2(self) -> bool:
        """synth-v2's scene model (held-out shapes, varied cameras, the visible-box regressor,
        bystanders, distractors): on in synth-v2 and later versions."""
        return self.version != "v1"


SYNTH_V1 = SynthSettings()
SYNTH_V2 = SynthSettings(version="v2", camera_height=(1.0, 2.2), pitch_deg=(0.0, 18.0),
                         depth=(3.6, 6.0), fov_deg=(45.0, 75.0), max_group_people=5,
                         bystander=0.35, distractor=0.5, min_inside_person=0.45,
                         max_attempts=60)
SYNTH_V3 = replace(SYNTH_V2, version="v3", object_sizes="v3")
SETTINGS = {"v1": SYNTH_V1, "v2": SYNTH_V2, "v3": SYNTH_V3}


@dataclass
class ComposedScene:
    """A drawn scene in the camera frame, before rendering."""

    kind: str
    camera: Camera
    actors: list[Actor]  # vertices in the camera frame
    pitch: np.ndarray  # (3, 3) level -> camera rotation
    templates: list[str]
    # the uneven kind: what was uneven and where the main ground is (recon.data.uneven.describe)
    support: dict | None = None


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


def _groups(kind: str, ctx: T.Context, z: float,
            settings: SynthSettings) -> tuple[list[str], list[list[Actor]]]:
    rng = ctx.rng
    if kind == "hh":
        name, group = _hh_group(ctx, rng.uniform(-0.3, 0.3), z, settings.max_group_people)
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
        hh_name, hh = _hh_group(ctx, side * 0.9, z, 3 if settings.v2 else 2)
        return [hh_name, ho], [hh, _ho_group(ctx, ho, -side * 0.9, z + rng.uniform(-0.4, 0.4))]
    if kind == "occluded":
        groups = [T.occluded_object(ctx, rng.uniform(-0.3, 0.3), z)]
        return ["occluded_object"], groups
    raise ReconError(f"unknown scene kind '{kind}'; expected one of {ALL_KINDS}")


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


def _focal(settings: SynthSettings, rng: np.random.Generator) -> float:
    long_side = max(settings.width, settings.height)
    if settings.fov_deg is None:
        return float(long_side)
    fov = np.deg2rad(rng.uniform(*settings.fov_deg))
    return float(0.5 * long_side / np.tan(0.5 * fov))


def _extras(ctx: T.Context, settings: SynthSettings, f: float,
            z: float) -> tuple[list[str], list[list[Actor]]]:
    """synth-v2's extra groups: a bystander cut by the left or right image border, and a
    distractor object of a category outside the eight."""
    from recon.data.distractors import draw_distractor

    rng, names, groups = ctx.rng, [], []
    if rng.random() < settings.bystander:
        side = rng.choice([-1.0, 1.0])
        depth = z + rng.uniform(-0.8, 0.8)
        # the level-frame x whose ray meets the image border at this depth, plus a shift that
        # leaves 30-70 % of the person's width inside
        edge = side * 0.5 * settings.width / f * depth
        person = T.stand(ctx.person("standing" if rng.random() < 0.6 else "walking",
                                    rng.uniform(-1.0, 1.0)), ctx,
                         edge + side * rng.uniform(-0.15, 0.1), depth)
        names.append("bystander")
        groups.append([person])
    if rng.random() < settings.distractor:
        exemplar = draw_distractor(rng)
        k = ctx.next_object
        ctx.next_object += 1
        actor = place_object(exemplar, f"d{k}", float(rng.uniform(-np.pi, np.pi)))
        actor.meta["distractor"] = True
        half = 0.4 * settings.width / f * z
        names.append(f"distractor:{exemplar.category}")
        groups.append([T.stand(actor, ctx, rng.uniform(-half, half), z + rng.uniform(-1.0, 1.5))])
    return names, groups


def compose_scene(kind: str, rng: np.random.Generator, model, library,
                  settings: SynthSettings = SYNTH_V1) -> ComposedScene:
    """Draw one scene of ``kind`` (people and objects in the camera frame)."""
    height = rng.uniform(*settings.camera_height)
    pitch = rotation_x(np.deg2rad(rng.uniform(*settings.pitch_deg)))
    f = _focal(settings, rng)
    ctx = T.Context(rng=rng, model=model, library=library, ground=height, v2=settings.v2)
    if settings.v2:
        from recon.data.object_families import draw_object

        ctx.draw_object = partial(draw_object, sizes=settings.object_sizes)
    depth = rng.uniform(*settings.depth) * (f / max(settings.width, settings.height)
                                            if settings.v2 else 1.0)
    plan = None
    if kind == "uneven":
        names, groups, plan = U.draw_uneven(ctx, depth)
    else:
        names, groups = _groups(kind, ctx, depth, settings)
    if settings.v2:
        extra_names, extra_groups = _extras(ctx, settings, f, depth)
        names, groups = names + extra_names, groups + extra_groups
    actors = _separate_groups(groups)
    if plan is not None:
        U.apply_slope(plan, groups)
    for actor in actors:
        actor.set_vertices(actor.vertices @ pitch.T, actor.collider.vertices @ pitch.T)
        if "keypoints" in actor.meta:
            actor.meta["keypoints"] = actor.meta["keypoints"] @ pitch.T
    camera = Camera(f=f, cx=settings.width / 2, cy=settings.height / 2, width=settings.width,
                    height=settings.height)
    _rename(actors)
    support = U.describe(plan, pitch, actors) if plan is not None else None
    return ComposedScene(kind, camera, actors, pitch, names, support)


def _rename(actors: list[Actor]) -> None:
    """Ids in a stable order: people h0.. then objects o0.. then distractors d0.., each by
    creation order."""
    humans = [a for a in actors if a.kind == "human"]
    objects = [a for a in actors if a.kind == "object" and not a.meta.get("distractor")]
    distractors = [a for a in actors if a.meta.get("distractor")]
    for k, a in enumerate(humans):
        a.id = f"h{k}"
        a.meta["slot"] = k
    for k, a in enumerate(objects):
        a.id = f"o{k}"
    for k, a in enumerate(distractors):
        a.id = f"d{k}"


def regressor_outputs(composed: ComposedScene, model, rng: np.random.Generator,
                      amodal_boxes: dict[str, tuple], visible_boxes: dict[str, tuple],
                      settings: SynthSettings = SYNTH_V1) -> list[HumanInit]:
    """The simulated regressor's output per person: synth-v1 fits its camera to the amodal
    box with v1's noise; synth-v2 sees only the visible box (cut by occluders and the image
    border, as a detector's) with noise calibrated to published regressors."""
    from recon.data.regressor import NOISE_V1, NOISE_V2

    out = []
    for actor in composed.actors:
        if actor.kind != "human":
            continue
        rotation = composed.pitch @ np.asarray(actor.meta["rotation_level"])
        fit_box = visible_boxes[actor.id] if settings.v2 else amodal_boxes[actor.id]
        out.append(simulate_regressor(model, rng, actor.id, actor.meta["pose"],
                                      actor.meta["phenotype"], rotation, fit_box,
                                      visible_boxes[actor.id], composed.camera,
                                      NOISE_V2 if settings.v2 else NOISE_V1))
    return out

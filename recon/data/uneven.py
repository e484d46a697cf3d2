"""The ``uneven`` scene kind: people and objects that do not all stand on one flat ground.

A method that fits one support plane to standing people's feet and slides people onto it
gets every other kind right by construction (all of them stand on one plane). An uneven
scene always holds standing people on the main ground (one to three, so such a fit has
something to fit) and one more group that such a plane gets wrong:

- standing people on a kerb or step 0.15-0.5 m above the main ground (probability 0.25);
- a person sitting on a bench (0.2), riding a bicycle (0.15) or a motorcycle (0.15): feet
  off the ground, touching the seat; the bench or vehicle group stands on a kerb with
  probability 0.4;
- a skateboarder in the air (0.25): person and board lifted together 0.2-0.5 m.

(A motorcycle often cannot seat its rider cleanly; the draw is made again, so motorcycles are
rarer among the scenes than drawn.)

With probability 0.4 the whole ground slopes by 2-6 degrees in any direction (a roll about
the forward axis and a pitch in the level frame): standing people stay upright (gravity) with
their soles on the slope, so their bodies are no longer perpendicular to the ground, while a
bench, a vehicle or a board and the person on it tilt with the ground under them. No ground
is rendered (the background is painted), so only the actors show the support.

:func:`draw_uneven` builds the groups and lifts them; :func:`apply_slope` tilts the ground
once the groups are separated; :func:`describe` says in the scene's metadata what the
uneven elements were and where the main ground is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from recon.data import object_poses as P
from recon.data import templates as T
from recon.data.actors import Actor

SECOND_GROUPS = {"kerb_people": 0.25, "bench": 0.2, "ride_bicycle": 0.15,
                 "ride_motorcycle": 0.15, "jump": 0.25}
KERB_UNDER_OBJECT_GROUP = 0.4  # a bench or a vehicle group stands on a kerb
SLOPE = 0.4  # the whole ground slopes
KERB_M = (0.15, 0.5)
JUMP_M = (0.2, 0.5)
SLOPE_DEG = (2.0, 6.0)
# groups whose support is an object (a bench's legs, wheels, a board): they tilt with a
# sloping ground as one rigid body; standing people stay upright
CARRIED = ("bench", "ride_bicycle", "ride_motorcycle", "jump")


@dataclass
class UnevenPlan:
    """What was drawn for an uneven scene, in the level frame, before the ids are final."""

    ground: float  # level-frame y of the main ground under the camera
    pivot: np.ndarray  # (3,) level-frame point on the main ground the slope turns about
    tilt: np.ndarray = field(default_factory=lambda: np.eye(3))  # level-frame ground rotation
    slope_deg: float = 0.0
    # (label, actors) in drawing order: "kerb 0.32 m", "jump 0.35 m", "sitting", "riding"
    elements: list[tuple[str, list[Actor]]] = field(default_factory=list)

    @property
    def up(self) -> np.ndarray:
        """The main ground's unit up normal in the level frame."""
        return self.tilt @ np.array([0.0, -1.0, 0.0])


def _lift(group: list[Actor], metres: float) -> None:
    for actor in group:
        actor.translate(np.array([0.0, -metres, 0.0]))
        actor.meta["lift"] = actor.meta.get("lift", 0.0) + metres


def _standing_people(ctx: T.Context, x: float, z: float) -> tuple[str, list[Actor]]:
    """One to three people standing at (x, z): alone, side by side, staggered or facing."""
    rng = ctx.rng
    count = int(rng.integers(1, 4))
    if count == 1:
        pose = "standing" if rng.random() < 0.6 else "walking"
        return "standing", [T.stand(ctx.person(pose, rng.uniform(-0.6, 0.6)), ctx, x, z)]
    choice = str(rng.choice(["side_by_side", "staggered", "facing"]))
    if choice == "facing" and count == 2:
        return choice, T.facing_pair(ctx, x, z)
    if choice == "staggered":
        return choice, T.staggered(ctx, x, z, count)
    return "side_by_side", T.side_by_side(ctx, x, z, count)


def draw_uneven(ctx: T.Context, z: float) -> tuple[list[str], list[list[Actor]], UnevenPlan]:
    """The groups of an uneven scene around depth ``z``: standing people on the main ground
    and one group off it (on a kerb, seated, riding or in the air), the slope drawn."""
    rng = ctx.rng
    plan = UnevenPlan(ground=ctx.ground, pivot=np.array([0.0, ctx.ground, z]))
    side = float(rng.choice([-1.0, 1.0]))
    main_name, main = _standing_people(ctx, side * 0.9, z + rng.uniform(-0.3, 0.3))
    second = str(rng.choice(list(SECOND_GROUPS), p=list(SECOND_GROUPS.values())))
    x, z2 = -side * 0.9, z + rng.uniform(-0.4, 0.4)
    if second == "kerb_people":
        name, group = _standing_people(ctx, x, z2)
    elif second == "jump":
        name, group = "jump", T.skate(ctx, x, z2, mode="flat")
    elif second == "bench":
        name, group = "bench", T.sit_on_bench(ctx, x, z2)
    else:
        name, group = second, T.ride(ctx, x, z2, second.removeprefix("ride_"))
    if second == "kerb_people" or (second != "jump" and rng.random() < KERB_UNDER_OBJECT_GROUP):
        height = float(rng.uniform(*KERB_M))
        _lift(group, height)
        plan.elements.append((f"kerb {height:.2f} m", group))
    if second == "jump":
        height = float(rng.uniform(*JUMP_M))
        _lift(group, height)
        plan.elements.append((f"jump {height:.2f} m", group))
    elif second != "kerb_people":
        plan.elements.append(("sitting" if second == "bench" else "riding", group))
    for actor in group:
        actor.meta["carried"] = second in CARRIED
    if rng.random() < SLOPE:
        plan.slope_deg = float(rng.uniform(*SLOPE_DEG))
        azimuth = rng.uniform(-np.pi, np.pi)  # the horizontal axis the ground turns about
        axis = np.array([np.cos(azimuth), 0.0, np.sin(azimuth)])
        plan.tilt = P.rotation_about(axis, np.deg2rad(plan.slope_deg))
    return [main_name, name], [main, group], plan


def _slope_y(plan: UnevenPlan, x: float, z: float) -> float:
    """Level-frame y of the main (sloping) ground at (x, z)."""
    n = plan.up
    return float(plan.pivot[1] - (n[0] * (x - plan.pivot[0]) + n[2] * (z - plan.pivot[2])) / n[1])


def apply_slope(plan: UnevenPlan, groups: list[list[Actor]]) -> None:
    """Put every group on the sloping ground (a no-op when it is flat): a group carried by an
    object (a bench, a vehicle, a board; a distractor object) turns with the ground about
    the point under its centre and keeps its lift above it; a standing person moves straight
    up or down onto the slope under them, staying upright."""
    if plan.slope_deg == 0.0:
        return
    for group in groups:
        if all(a.meta.get("carried") or a.kind == "object" for a in group):
            centre = np.mean([a.centroid for a in group], axis=0)
            lift = max(a.meta.get("lift", 0.0) for a in group)
            pivot = np.array([centre[0], plan.ground - lift, centre[2]])
            rise = _slope_y(plan, centre[0], centre[2]) - plan.ground
            for actor in group:
                P.turn(actor, plan.tilt, pivot)
                actor.translate(np.array([0.0, rise, 0.0]))
            continue
        for actor in group:
            sole = actor.centroid
            actor.translate(np.array([0.0, _slope_y(plan, sole[0], sole[2]) - plan.ground, 0.0]))


def describe(plan: UnevenPlan, pitch: np.ndarray, actors: list[Actor]) -> dict:
    """The scene metadata of an uneven scene (ids final): ``uneven``, what was drawn
    (e.g. ``["kerb 0.32 m: h2,h3", "jump 0.35 m: h1,o0", "slope 4.1 deg (roll 3.0, pitch
    -2.8)"]``; roll and pitch: how far the ground's up leans to the right and away from the
    camera, degrees), and ``support``: gravity's up direction and the main ground
    plane ``normal . x + height = 0`` (normal up, unit; height: the camera's above it) in the
    camera frame, each instance's ``lift`` above the main ground along gravity (m) and the
    people ``standing`` on their level's ground (not seated, riding or on a board)."""
    def ids(group: list[Actor]) -> str:
        return ",".join(sorted(a.id for a in group if not a.meta.get("distractor")))

    notes = []
    for label, group in plan.elements:
        if label in ("sitting", "riding"):
            people = [a for a in group if a.kind == "human"]
            seats = [a for a in group if a.kind == "object"]
            notes.append(f"{label}: {ids(people)} on {ids(seats)}")
        else:
            notes.append(f"{label}: {ids(group)}")
    if plan.slope_deg:
        n = plan.up
        roll = np.degrees(np.arctan2(n[0], -n[1]))
        pitch_deg = np.degrees(np.arctan2(n[2], -n[1]))
        notes.append(f"slope {plan.slope_deg:.1f} deg (roll {roll:.1f}, pitch {pitch_deg:.1f})")
    normal = pitch @ plan.up
    support = {
        "gravity_up": (pitch @ np.array([0.0, -1.0, 0.0])).tolist(),
        "ground": {"normal": normal.tolist(), "height": float(-plan.up @ plan.pivot)},
        "lift": {a.id: round(float(a.meta.get("lift", 0.0)), 6) for a in actors
                 if not a.meta.get("distractor")},
        "standing": [a.id for a in actors if a.kind == "human" and not a.meta.get("carried")],
    }
    return {"uneven": notes, "support": support}

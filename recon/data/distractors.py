"""Distractor objects: things of COCO categories outside the eight that a scene may hold and
the method must ignore (chairs, backpacks, suitcases, balls, umbrellas, potted plants,
bottles).

``draw_distractor(rng)`` returns an ``Exemplar`` (object frame of ``recon.objects.exemplar``,
watertight, outward-wound) whose ``category`` is one of ``DISTRACTOR_CATEGORIES``, upright
with ``ground_y`` its largest y: standing things (chair, suitcase, backpack, ball, plant,
bottle) rest on the ground there; an umbrella, held open, ends at the bottom of its handle.
Parts: every distractor has a ``"body"``; those a hand can carry also have a ``"handle"``
(anchor at its centre), listed in ``HELD``. Sizes are drawn log-normal (spread 0.15) about
typical sizes and redrawn until within the ``SIZES`` bounds (longest dimension, metres): dining and
office chairs 0.75-1.10 m tall, day and school backpacks 0.35-0.60 m, cabin to large
check-in suitcases 0.50-0.80 m (airline cabin limit 55 cm plus wheels), balls from a tennis
ball (67 mm, ITF) to a basketball (0.24 m, FIBA size 7), umbrellas 0.85-1.30 m across,
potted plants 0.25-1.20 m, bottles 0.18-0.35 m.

They are painted with ``recon.categories.category_rgb`` like any object, in colours the
colour-key segmenter keys to no category (see ``recon.categories.DISTRACTOR_HUES``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from recon.categories import DISTRACTOR_HUES
from recon.data.object_families import SizeRange, parameter_hash, sample_size, scaled
from recon.errors import input_error
from recon.objects.assembly import Design, PartRule, Piece, assemble
from recon.objects.exemplar import Exemplar
from recon.objects.shapes import box, ellipsoid, hull_of, revolved_x, rod, rotated, union

DISTRACTOR_CATEGORIES: tuple[str, ...] = tuple(DISTRACTOR_HUES)
HELD = ("backpack", "suitcase", "umbrella", "bottle")
SIZE_SIGMA = 0.15
SIZES: dict[str, SizeRange] = {
    "chair": SizeRange(0.75, 0.90, 1.10, SIZE_SIGMA),
    "backpack": SizeRange(0.35, 0.48, 0.60, SIZE_SIGMA),
    "suitcase": SizeRange(0.50, 0.66, 0.80, SIZE_SIGMA),
    "sports_ball": SizeRange(0.067, 0.20, 0.24, 0.5),
    "umbrella": SizeRange(0.85, 1.05, 1.30, SIZE_SIGMA),
    "potted_plant": SizeRange(0.25, 0.50, 1.20, 0.35),
    "bottle": SizeRange(0.18, 0.25, 0.35, SIZE_SIGMA),
}
UP = (0.0, 0.0, 1.0)


def _upright(profile, segments: int = 16):
    """Solid of revolution about the vertical (y) axis; ``profile`` is (height, radius)."""
    return rotated(revolved_x(profile, segments), UP, 90.0, (0.0, 0.0, 0.0))


def _body_parts(handle: bool) -> tuple[PartRule, ...]:
    return (PartRule("body", ("body",)),) + ((PartRule("handle", ("handle",)),) if handle
                                             else ())


def chair(rng):
    w, d, h = rng.uniform(0.40, 0.52), rng.uniform(0.40, 0.50), rng.uniform(0.43, 0.48)
    back = rng.uniform(0.35, 0.50)
    legs = [box((0.035, h, 0.035), (sx * (w / 2 - 0.03), h / 2, sz * (d / 2 - 0.03)))
            for sx in (-1, 1) for sz in (-1, 1)]
    body = union([box((w, 0.04, d), (0.0, h, 0.0)), *legs,
                  box((w, back, 0.03), (0.0, h + back / 2, -d / 2 + 0.015))])
    return {"w": w, "d": d, "h": h, "back": back}, (Piece("body", body),), False


def backpack(rng):
    w, h, d = rng.uniform(0.26, 0.34), rng.uniform(0.38, 0.50), rng.uniform(0.14, 0.24)
    body = hull_of([ellipsoid((w / 2, 0.06, d / 2), (0.0, 0.06, 0.0), 10),
                    ellipsoid((0.8 * w / 2, 0.08, 0.8 * d / 2), (0.0, h - 0.08, 0.0), 10)])
    pocket = ellipsoid((0.35 * w, 0.25 * h, 0.08), (0.0, 0.3 * h, d / 2), 10)
    handle = rod((-0.04, h + 0.005, -0.02), (0.04, h + 0.005, -0.02), 0.012, 6)
    return ({"w": w, "h": h, "d": d},
            (Piece("body", body + pocket), Piece("handle", handle)), True)


def suitcase(rng):
    w, h, d = rng.uniform(0.36, 0.50), rng.uniform(0.50, 0.72), rng.uniform(0.20, 0.30)
    wheel_r = 0.03
    shell = box((w, h, d), (0.0, 2 * wheel_r + h / 2, 0.0))
    wheels = [rod((sx * (w / 2 - 0.04), wheel_r, sz * (d / 2 - 0.04) - 0.015),
                  (sx * (w / 2 - 0.04), wheel_r, sz * (d / 2 - 0.04) + 0.015), wheel_r, 8)
              for sx in (-1, 1) for sz in (-1, 1)]
    top = 2 * wheel_r + h
    extend = rng.uniform(0.0, 0.35)
    rails = [rod((sx * 0.1, top - 0.02, -d / 2 + 0.03), (sx * 0.1, top + 0.02 + extend,
                                                          -d / 2 + 0.03), 0.01, 6)
             for sx in (-1, 1)]
    grip = box((0.24, 0.03, 0.03), (0.0, top + 0.03 + extend, -d / 2 + 0.03))
    return ({"w": w, "h": h, "d": d, "extend": extend},
            (Piece("body", union([shell, *wheels, *rails])), Piece("handle", grip)), True)


def sports_ball(rng):
    r = 0.1
    return {"r": r}, (Piece("body", ellipsoid((r, r, r), (0.0, r, 0.0), 20)),), False


def umbrella(rng):
    radius, shaft = rng.uniform(0.45, 0.62), rng.uniform(0.70, 0.85)
    dome = rng.uniform(0.18, 0.30)
    top = shaft + 0.12
    outer = ellipsoid((radius, dome, radius), (0.0, top - dome, 0.0), 20)
    inner = ellipsoid((radius - 0.01, dome - 0.01, radius - 0.01), (0.0, top - dome - 0.012, 0),
                      20)
    cut = box((3 * radius, dome, 3 * radius), (0.0, top - 1.5 * dome, 0.0))
    canopy = (outer - inner) - cut
    body = union([canopy, rod((0.0, 0.12, 0.0), (0.0, top + 0.03, 0.0), 0.008, 6)])
    handle = union([rod((0.0, 0.0, 0.0), (0.0, 0.13, 0.0), 0.015, 8),
                    rod((0.0, 0.0, 0.0), (0.05, 0.03, 0.0), 0.012, 6)])
    return ({"radius": radius, "shaft": shaft, "dome": dome},
            (Piece("body", body), Piece("handle", handle)), True)


def potted_plant(rng):
    pot_r, pot_h = rng.uniform(0.08, 0.16), rng.uniform(0.12, 0.28)
    pot = _upright([(0.0, 0.0), (0.0, 0.75 * pot_r), (pot_h, pot_r), (pot_h, 0.0)])
    leaves = [ellipsoid(tuple(rng.uniform(0.6, 1.4, 3) * pot_r),
                        (rng.uniform(-0.6, 0.6) * pot_r, pot_h + rng.uniform(0.4, 2.0) * pot_r,
                         rng.uniform(-0.6, 0.6) * pot_r), 10) for _ in range(5)]
    stem = rod((0.0, pot_h - 0.02, 0.0), (0.0, pot_h + 1.5 * pot_r, 0.0), 0.015, 6)
    return ({"pot_r": pot_r, "pot_h": pot_h, "seed": int(rng.integers(1 << 30))},
            (Piece("body", union([pot, stem, *leaves])),), False)


def bottle(rng):
    r, h = rng.uniform(0.03, 0.045), rng.uniform(0.20, 0.32)
    shoulder, neck_r = rng.uniform(0.55, 0.75), rng.uniform(0.011, 0.016)
    body = _upright([(0.0, 0.0), (0.0, r), (shoulder * h, r), (0.85 * h, neck_r),
                     (0.85 * h, 0.0)])
    neck = _upright([(0.85 * h - 0.005, 0.0), (0.85 * h - 0.005, neck_r), (h, neck_r),
                     (h, 0.0)], 12)
    return ({"r": r, "h": h, "shoulder": shoulder, "neck_r": neck_r},
            (Piece("body", body), Piece("handle", neck)), True)


BUILDERS: dict[str, Callable] = {"chair": chair, "backpack": backpack, "suitcase": suitcase,
                                 "sports_ball": sports_ball, "umbrella": umbrella,
                                 "potted_plant": potted_plant, "bottle": bottle}


def draw_distractor(rng: np.random.Generator, category: str | None = None) -> Exemplar:
    """A distractor of ``category`` (default: drawn uniformly from
    ``DISTRACTOR_CATEGORIES``), named ``"<category>/d-<hash of its parameters>"``."""
    if category is None:
        category = str(rng.choice(DISTRACTOR_CATEGORIES))
    if category not in BUILDERS:
        raise input_error("distractors", "category", category,
                          "one of " + ", ".join(DISTRACTOR_CATEGORIES))
    size = sample_size(SIZES[category], rng)
    parameters, pieces, handle = BUILDERS[category](rng)
    variant = "d-" + parameter_hash({**parameters, "size": size})
    design = Design(category, variant, f"distractor {category}, upright", pieces,
                    _body_parts(handle))
    built = assemble(design)
    return scaled(built, size / built.longest_dimension, built.name)

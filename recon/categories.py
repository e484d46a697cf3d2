"""The object categories (PHOSA's eight), their COCO ids, interaction facts and the colour
palette the synthetic benchmark paints with and the colour-key segmenter reads (and the
colours of distractor categories, which it keys to nothing).

Colours are chosen by hue so that Lambert shading under white light (which scales
brightness but keeps hue and saturation) does not move a pixel to another class.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

PERSON = "person"

# Body parts that touch objects (fine interaction), named the same by body models and exemplars.
BODY_PARTS: tuple[str, ...] = ("left_hand", "right_hand", "left_palm", "right_palm",
                               "left_foot", "right_foot", "buttocks", "back")
COCO_PERSON_ID = 1  # COCO category id (not the contiguous index)


@dataclass(frozen=True)
class CategoryInfo:
    name: str
    coco_id: int  # official COCO category id
    body_parts: tuple[str, ...]  # body parts used by the coarse interaction test (PHOSA)
    bbox_expansion: float  # coarse interaction box expansion (PHOSA)
    part_bbox_expansion: float  # fine (part) interaction box expansion (PHOSA)
    hue: float  # palette hue in degrees, for the synthetic images


CATEGORIES: dict[str, CategoryInfo] = {c.name: c for c in [
    CategoryInfo("bat", 39, ("left_palm", "right_palm"), 0.5, 2.5, 0.0),
    CategoryInfo("bench", 15, ("back", "buttocks"), 0.3, 0.5, 30.0),
    CategoryInfo("bicycle", 2, ("left_hand", "right_hand", "buttocks"), 0.0, 0.7, 60.0),
    CategoryInfo("laptop", 73, ("left_hand", "right_hand"), 0.2, 0.0, 90.0),
    CategoryInfo("motorcycle", 4, ("left_hand", "right_hand", "buttocks"), 0.0, 0.7, 180.0),
    CategoryInfo("skateboard", 41, ("left_foot", "right_foot", "left_hand", "right_hand"),
                 0.8, 0.5, 210.0),
    CategoryInfo("surfboard", 42, ("left_foot", "right_foot", "left_hand", "right_hand"),
                 0.0, 0.2, 240.0),
    CategoryInfo("tennis_racket", 43, ("left_palm", "right_palm"), 0.4, 2.0, 300.0),
]}

OBJECT_CATEGORIES: tuple[str, ...] = tuple(CATEGORIES)

# Person clothing hues, one per person slot (up to four people per synthetic scene);
# they sit between the object hues.
PERSON_HUES: tuple[float, ...] = (120.0, 150.0, 270.0, 330.0)
PALETTE_SATURATION = 0.85
PALETTE_VALUE = 0.9
# Skin: an orange-ish hue at low saturation, told apart from the saturated object hues.
SKIN_HSV: tuple[float, float, float] = (20.0, 0.35, 0.85)
# Background and ground stay below this saturation.
BACKGROUND_MAX_SATURATION = 0.2

# Distractors (COCO categories outside the eight, which the method must ignore) are painted
# at a saturation between the background's cap and the palette's, at hues at least 45
# degrees from skin: the colour-key segmenter keys them to no category, yet they are
# foreground (they can join an occluded object's pieces, as any occluder can).
DISTRACTOR_HUES: dict[str, float] = {"chair": 195.0, "backpack": 105.0, "suitcase": 255.0,
                                     "sports_ball": 165.0, "umbrella": 285.0,
                                     "potted_plant": 135.0, "bottle": 315.0}
DISTRACTOR_SATURATION = 0.38
DISTRACTOR_VALUE = 0.85


def hsv_to_rgb(h_deg: float, s: float, v: float) -> tuple[int, int, int]:
    r, g, b = colorsys.hsv_to_rgb((h_deg % 360.0) / 360.0, s, v)
    return round(r * 255), round(g * 255), round(b * 255)


def category_rgb(category: str) -> tuple[int, int, int]:
    """Base paint colour of an object category or of a distractor category."""
    if category in DISTRACTOR_HUES:
        return hsv_to_rgb(DISTRACTOR_HUES[category], DISTRACTOR_SATURATION, DISTRACTOR_VALUE)
    return hsv_to_rgb(CATEGORIES[category].hue, PALETTE_SATURATION, PALETTE_VALUE)


def person_rgb(slot: int) -> tuple[int, int, int]:
    """Clothing colour of person slot ``slot`` (0-based)."""
    return hsv_to_rgb(PERSON_HUES[slot % len(PERSON_HUES)], PALETTE_SATURATION, PALETTE_VALUE)


def skin_rgb() -> tuple[int, int, int]:
    return hsv_to_rgb(*SKIN_HSV)


def coco_id_to_category() -> dict[int, str]:
    table = {c.coco_id: c.name for c in CATEGORIES.values()}
    table[COCO_PERSON_ID] = PERSON
    return table

"""Laptop exemplars, open: a 13-inch at 110 degrees and a 15-inch opened wide to 135.

Modelling frame (see ``shapes``): the base lies on the ground plane, width along x; the user
(and the viewer) is at +z, so the hinge is at the back (-z) and the display faces +z.
"""

from __future__ import annotations

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, rod, rotated, union

BASE_THICKNESS = 0.018
LID_THICKNESS = 0.006


def _laptop(variant: str, width: float, depth: float, lid_height: float, hinge_deg: float,
            description: str) -> Design:
    top = BASE_THICKNESS
    back = -depth / 2
    keyboard_depth = 0.42 * depth
    base = union([
        box((width, top, depth), (0.0, top / 2, 0.0)),
        box((0.35 * width, 0.002, 0.3 * depth),
            (0.0, top, depth / 2 - 0.02 - 0.15 * depth)),  # touchpad
        rod((-width / 2 + 0.03, 0.011, back + 0.004), (width / 2 - 0.03, 0.011, back + 0.004),
            0.009, 8),  # hinge barrel
    ])
    keyboard = box((width - 0.04, 0.002, keyboard_depth),
                   (0.0, top, back + 0.02 + keyboard_depth / 2))
    hinge = (0.0, 0.011, back)
    recline = hinge_deg - 90.0  # the lid leans back (toward -z) by this much past vertical
    lid = rotated(box((width, lid_height, LID_THICKNESS),
                      (0.0, 0.011 + lid_height / 2, back - LID_THICKNESS / 2 + 0.002)),
                  (1.0, 0.0, 0.0), -recline, hinge)
    display = rotated(box((width - 0.03, lid_height - 0.035, 0.002),
                          (0.0, 0.011 + lid_height / 2 + 0.005, back + 0.002)),
                      (1.0, 0.0, 0.0), -recline, hinge)
    pieces = (Piece("base", base), Piece("keyboard", keyboard), Piece("lid", lid),
              Piece("display", display))
    parts = (
        PartRule("keyboard", ("keyboard",), "top", facing=(0.0, 1.0, 0.0),
                 contacts=("left_hand", "right_hand")),
        PartRule("screen", ("display", "lid"), "front"),
        PartRule("base", ("base", "keyboard")),
    )
    return Design("laptop", variant, description, pieces, parts)


def thirteen_inch() -> Design:
    """13-inch laptop, 0.30 x 0.21 m base, opened to 110 degrees."""
    return _laptop("13in", 0.304, 0.212, 0.200, 110.0,
                   "13-inch laptop open at 110 degrees, display toward -z (the camera), "
                   "hinge at +z")


def fifteen_inch() -> Design:
    """15-inch laptop, 0.36 x 0.245 m base, opened wide to 135 degrees."""
    return _laptop("15in", 0.357, 0.245, 0.235, 135.0,
                   "15-inch laptop open at 135 degrees, display toward -z (the camera), "
                   "hinge at +z")

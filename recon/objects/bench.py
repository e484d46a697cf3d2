"""Bench exemplars: a slatted park bench with backrest and armrests, and a backless bench.

Modelling frame (see ``shapes``): the bench runs along x; a sitter faces the viewer (+z),
so the seat's front edge is at +z and the backrest behind it at -z.
"""

from __future__ import annotations

import numpy as np

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, rod, rotated, union

SEAT_HEIGHT = 0.45


def park() -> Design:
    """Park bench 1.50 m long: three seat slats at 0.45 m, three backrest slats reclined
    15 degrees up to 0.85 m, two cast side frames with armrests."""
    slat_length = 1.50
    seat = union([box((slat_length, 0.03, 0.12), (0.0, SEAT_HEIGHT - 0.015, z))
                  for z in (0.14, 0.0, -0.14)])
    recline = 15.0
    pivot = (0.0, 0.47, -0.22)
    backrest = union([
        rotated(box((slat_length, 0.10, 0.03), (0.0, y, pivot[2])), (1.0, 0.0, 0.0), -recline,
                pivot)
        for y in (0.55, 0.68, 0.81)
    ])
    # The uprights run behind the slats along the reclined line, up to the top slat.
    rise = 0.87 - pivot[1]
    upright_top = (0.87, pivot[2] - 0.03 - rise * np.tan(np.radians(recline)))
    sides = []
    for x in (-0.66, 0.66):
        sides += [
            box((0.05, 0.65, 0.05), (x, 0.325, 0.17)),  # front leg up to the armrest
            box((0.05, 0.48, 0.05), (x, 0.24, -0.245)),  # rear leg
            rod((x, 0.46, -0.245), (x, *upright_top), 0.03, 4),  # backrest upright
            box((0.05, 0.05, 0.46), (x, SEAT_HEIGHT - 0.055, -0.02)),  # seat rail
            box((0.07, 0.03, 0.40), (x, 0.665, 0.0)),  # armrest
        ]
    frame = union(sides)
    pieces = (Piece("seat", seat), Piece("backrest", backrest), Piece("frame", frame))
    parts = (
        PartRule("seat", ("seat",), "top", contacts=("buttocks",)),
        PartRule("backrest", ("backrest",), "front", contacts=("back",)),
        PartRule("frame", ("frame",)),
    )
    return Design("bench", "park", "park bench with backrest, 1.50 m long, seat front toward "
                  "-z (the camera), backrest at +z", pieces, parts)


def backless() -> Design:
    """Backless bench 1.20 m long: a 0.36 m deep plank at 0.45 m on two panel legs joined by
    a stretcher."""
    seat = box((1.20, 0.05, 0.36), (0.0, SEAT_HEIGHT - 0.025, 0.0))
    legs = union([box((0.06, 0.41, 0.30), (x, 0.205, 0.0)) for x in (-0.48, 0.48)]
                 + [box((1.0, 0.06, 0.04), (0.0, 0.15, 0.0))])
    pieces = (Piece("seat", seat), Piece("legs", legs))
    parts = (
        PartRule("seat", ("seat",), "top", contacts=("buttocks",)),
        PartRule("legs", ("legs",)),
    )
    return Design("bench", "backless", "backless bench, 1.20 m long, long side toward -z "
                  "(the camera)", pieces, parts)

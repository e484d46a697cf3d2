"""Motorcycle exemplars: a faired sport bike and a long, low cruiser.

Modelling frame (see ``shapes``): the motorcycle travels along +x, front wheel at +x; its
right side (exhaust side) faces the viewer (+z). The rider's right hand is on the +z grip.
"""

from __future__ import annotations

import numpy as np

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, ellipsoid, hull, hull_of, rod, union
from recon.objects.vehicle_parts import fender, filled_wheel


def _mirrored(points) -> np.ndarray:
    """(x, y, half_width) rows -> points (2N, 3) on both sides of the mid plane."""
    p = np.asarray(points, float)
    return np.concatenate([p * [1, 1, 1], p * [1, 1, -1]])


def _parts() -> tuple[PartRule, ...]:
    return (
        PartRule("seat", ("seat",), "top", contacts=("buttocks",)),
        PartRule("handlebar", ("handlebar", "left_grip", "right_grip"),
                 contacts=("left_hand", "right_hand")),
        PartRule("left_grip", ("left_grip",)),
        PartRule("right_grip", ("right_grip",)),
        PartRule("left_footpeg", ("left_footpeg",), "top"),
        PartRule("right_footpeg", ("right_footpeg",), "top"),
        PartRule("front_wheel", ("front_wheel",)),
        PartRule("rear_wheel", ("rear_wheel",)),
        PartRule("body", ("body",)),
    )


def _controls(bar_centre, grip_inner, grip_outer, peg_centre, peg_half):
    """Handlebar (both halves from the clamp to the grips), grips and footpegs, keyed by
    piece name. ``grip_*`` and ``peg_centre`` are given for the viewer (+z) side."""
    pieces = {}
    bar = []
    for side, name in ((1.0, "right"), (-1.0, "left")):
        inner = (grip_inner[0], grip_inner[1], side * grip_inner[2])
        outer = (grip_outer[0], grip_outer[1], side * grip_outer[2])
        bar.append(rod(bar_centre, inner, 0.012, 6))
        pieces[f"{name}_grip"] = rod(inner, outer, 0.018, 6)
        px, py, pz = peg_centre
        pieces[f"{name}_footpeg"] = rod((px, py, side * (pz - peg_half)),
                                         (px, py, side * (pz + peg_half)), 0.012, 6)
    pieces["handlebar"] = union(bar)
    return pieces


def sport() -> Design:
    """Sport motorcycle: full fairing with windscreen, 17-inch wheels (0.62 m), 1.40 m
    wheelbase, clip-on bars, high tail and a side silencer."""
    rear_axle, front_axle = (-0.70, 0.31, 0.0), (0.70, 0.31, 0.0)
    fairing_and_tank = hull(_mirrored([
        (0.66, 0.74, 0.10), (0.60, 0.92, 0.14), (0.42, 1.08, 0.10), (0.30, 1.00, 0.18),
        (0.05, 0.99, 0.16), (-0.12, 0.90, 0.12), (0.50, 0.52, 0.17), (-0.05, 0.50, 0.16),
    ]))
    tail = hull(_mirrored([(-0.05, 0.76, 0.13), (-0.05, 0.84, 0.12), (-0.45, 0.84, 0.10),
                           (-0.72, 0.97, 0.04), (-0.72, 0.91, 0.03), (-0.40, 0.76, 0.10)]))
    body = union([
        fairing_and_tank, tail,
        box((0.46, 0.32, 0.30), (0.08, 0.42, 0.0)),  # engine
        rod((0.52, 0.92, 0.10), (0.70, 0.31, 0.10), 0.026, 6),  # fork legs
        rod((0.52, 0.92, -0.10), (0.70, 0.31, -0.10), 0.026, 6),
        rod((-0.10, 0.42, 0.12), (rear_axle[0], rear_axle[1], 0.12), 0.03, 6),  # swing arm
        rod((-0.10, 0.42, -0.12), (rear_axle[0], rear_axle[1], -0.12), 0.03, 6),
        rod((0.22, 0.30, 0.14), (-0.30, 0.42, 0.17), 0.03, 6),  # exhaust header
        rod((-0.28, 0.42, 0.17), (-0.62, 0.60, 0.17), 0.055, 8),  # silencer
        box((0.10, 0.05, 0.26), (0.52, 0.93, 0.0)),  # top clamp
    ])
    seat = hull(_mirrored([(-0.46, 0.82, 0.11), (-0.46, 0.88, 0.09), (-0.10, 0.82, 0.14),
                           (-0.10, 0.89, 0.12)]))
    controls = _controls((0.52, 0.93, 0.0), (0.47, 0.93, 0.22), (0.44, 0.925, 0.34),
                         (-0.12, 0.42, 0.19), 0.06)
    pieces = (
        Piece("body", body),
        Piece("rear_wheel", filled_wheel(rear_axle, 0.31, 0.18, 0.018, 0.14, 0.11)),
        Piece("front_wheel", filled_wheel(front_axle, 0.31, 0.12, 0.018, 0.12, 0.09)),
        Piece("seat", seat),
        *(Piece(name, solid) for name, solid in controls.items()),
    )
    return Design("motorcycle", "sport", "faired sport motorcycle, front wheel "
                  "at +x, exhaust side toward -z (the camera)", pieces, _parts())


def cruiser() -> Design:
    """Cruiser: raked fork, 1.65 m wheelbase, teardrop tank, V-twin, low saddle with a
    backrest hump, deep mudguards, wide pulled-back bars and forward footpegs."""
    rear_axle, front_axle = (-0.82, 0.32, 0.0), (0.86, 0.33, 0.0)
    body = union([
        ellipsoid((0.30, 0.11, 0.16), (0.22, 0.90, 0.0), 12),  # tank
        rod((0.50, 0.98, 0.0), (-0.30, 0.70, 0.0), 0.03, 6),  # backbone
        rod((0.50, 0.95, 0.0), (0.28, 0.30, 0.0), 0.03, 6),  # down tube
        box((0.40, 0.22, 0.26), (0.02, 0.33, 0.0)),  # crankcase
        rod((0.02, 0.36, 0.0), (0.22, 0.76, 0.0), 0.075, 8),  # front cylinder
        rod((0.02, 0.36, 0.0), (-0.18, 0.72, 0.0), 0.075, 8),  # rear cylinder
        hull(_mirrored([(-0.30, 0.62, 0.12), (-0.30, 0.72, 0.10), (-0.05, 0.55, 0.12),
                        (-0.05, 0.66, 0.10)])),  # frame under the seat
        rod((0.52, 1.00, 0.08), (front_axle[0], front_axle[1], 0.08), 0.024, 6),  # fork
        rod((0.52, 1.00, -0.08), (front_axle[0], front_axle[1], -0.08), 0.024, 6),
        box((0.10, 0.05, 0.28), (0.52, 1.01, 0.0)),  # top clamp
        ellipsoid((0.07, 0.09, 0.09), (0.62, 0.95, 0.0), 8),  # headlamp
        rod((-0.25, 0.56, 0.14), (rear_axle[0], rear_axle[1], 0.14), 0.028, 6),  # swing arm
        rod((-0.25, 0.56, -0.14), (rear_axle[0], rear_axle[1], -0.14), 0.028, 6),
        rod((0.12, 0.34, 0.16), (-0.95, 0.36, 0.18), 0.045, 8),  # exhaust
        fender(rear_axle, 0.32, 0.012, 0.12, 10.0, 150.0),  # the swing arm joins it
        fender(front_axle, 0.33, 0.01, 0.09, 30.0, 120.0),  # the fork legs pass through it
        rod((0.31, 0.36, -0.2), (0.31, 0.36, 0.2), 0.015, 6),  # footpeg mount
    ])
    seat = hull_of([ellipsoid((0.20, 0.05, 0.17), (-0.22, 0.70, 0.0), 8),
                    ellipsoid((0.07, 0.07, 0.12), (-0.45, 0.76, 0.0), 8)])
    controls = _controls((0.50, 1.02, 0.0), (0.38, 1.12, 0.30), (0.30, 1.12, 0.42),
                         (0.31, 0.36, 0.24), 0.06)
    pieces = (
        Piece("body", body),
        Piece("rear_wheel", filled_wheel(rear_axle, 0.32, 0.15, 0.02, 0.16, 0.11)),
        Piece("front_wheel", filled_wheel(front_axle, 0.33, 0.10, 0.02, 0.13, 0.09)),
        Piece("seat", seat),
        *(Piece(name, solid) for name, solid in controls.items()),
    )
    return Design("motorcycle", "cruiser", "cruiser motorcycle, front wheel at "
                  "+x, exhaust side toward -z (the camera)", pieces, _parts())

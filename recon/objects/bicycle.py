"""Bicycle exemplars: a road bicycle and a step-through city bicycle.

Modelling frame (see ``shapes``): the bicycle travels along +x with its front wheel at +x;
its right (drive) side, with the chainring, faces the viewer (+z), as in the usual side
photograph. The rider's right hand is on the +z grip.
"""

from __future__ import annotations

import numpy as np

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, ellipsoid, hull_of, rod, union, wheel
from recon.objects.vehicle_parts import fender, filled_wheel

HUB_HALF = 0.055  # half the spacing of the fork and stay ends at the axles


def _stays_and_fork(rear_axle, front_axle, bottom_bracket, seat_top, head_bottom):
    """Chain stays, seat stays and fork blades on both sides of the wheels."""
    rods = []
    for side in (-1.0, 1.0):
        z = side * HUB_HALF
        rear = (rear_axle[0], rear_axle[1], z)
        rods.append(rod((*bottom_bracket[:2], side * 0.02), rear, 0.009, 4))
        rods.append(rod((*seat_top[:2], side * 0.01), rear, 0.008, 4))
        rods.append(rod((*head_bottom[:2], side * 0.015), (front_axle[0], front_axle[1], z),
                        0.011, 6))
    crown = box((0.04, 0.03, 0.05), head_bottom)
    return union(rods + [crown])


def _towards(start, end, distance: float) -> tuple[float, float, float]:
    """The point ``distance`` from ``start`` on the way to ``end``."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    return tuple(a + distance * (b - a) / np.linalg.norm(b - a))


def _drivetrain(bottom_bracket, crank: float):
    """Spindle, chainring (viewer side), cranks and pedals; returns (drivetrain, right pedal,
    left pedal). The right crank points forward, the left one back."""
    bx, by, _ = bottom_bracket
    spindle = rod((bx, by, -0.075), (bx, by, 0.075), 0.018, 8)
    ring = wheel((bx, by, 0.045), [(0.0, -0.003), (0.1, -0.003), (0.1, 0.003), (0.0, 0.003)],
                 12)
    right = rod((bx, by, 0.07), (bx + crank, by, 0.07), 0.011, 6)
    left = rod((bx, by, -0.07), (bx - crank, by, -0.07), 0.011, 6)
    right_pedal = box((0.09, 0.022, 0.085), (bx + crank, by, 0.115))
    left_pedal = box((0.09, 0.022, 0.085), (bx - crank, by, -0.115))
    return union([spindle, ring, right, left]), right_pedal, left_pedal


def _parts() -> tuple[PartRule, ...]:
    return (
        PartRule("seat", ("saddle",), "top", contacts=("buttocks",)),
        PartRule("handlebar", ("handlebar", "left_grip", "right_grip"),
                 contacts=("left_hand", "right_hand")),
        PartRule("left_grip", ("left_grip",)),
        PartRule("right_grip", ("right_grip",)),
        PartRule("left_pedal", ("left_pedal",), "top"),
        PartRule("right_pedal", ("right_pedal",), "top"),
        PartRule("front_wheel", ("front_wheel",)),
        PartRule("rear_wheel", ("rear_wheel",)),
        PartRule("frame", ("frame",)),
    )


def _pieces(frame, bb, rear_axle, front_axle, radius: float, tyre: float, saddle, bar,
            grips) -> tuple[Piece, ...]:
    """The named pieces every bicycle design is made of."""
    drivetrain, right_pedal, left_pedal = _drivetrain(bb, 0.17)
    return (
        Piece("frame", frame + drivetrain),
        Piece("rear_wheel", filled_wheel(rear_axle, radius, tyre, 0.005, HUB_HALF + 0.01)),
        Piece("front_wheel", filled_wheel(front_axle, radius, tyre, 0.005, HUB_HALF + 0.01)),
        Piece("saddle", saddle),
        Piece("handlebar", bar),
        Piece("left_grip", grips[-1.0]),
        Piece("right_grip", grips[1.0]),
        Piece("left_pedal", left_pedal),
        Piece("right_pedal", right_pedal),
    )


def road() -> Design:
    """Road bicycle: 700c wheels (0.67 m), 0.98 m wheelbase, diamond frame, drop bars."""
    radius = 0.335
    rear_axle, front_axle = (-0.49, radius, 0.0), (0.49, radius, 0.0)
    bb, seat_top = (-0.08, 0.27, 0.0), (-0.23, 0.79, 0.0)
    head_top, head_bottom = (0.33, 0.80, 0.0), (0.37, 0.65, 0.0)
    frame = union([
        rod(bb, seat_top, 0.016, 6),
        rod(seat_top, head_top, 0.016, 6),
        rod(bb, head_bottom, 0.02, 6),
        rod(head_bottom, head_top, 0.02, 8),
        rod(seat_top, (-0.26, 0.89, 0.0), 0.0135, 6),
        rod(head_top, (0.42, 0.835, 0.0), 0.016, 6),
        _stays_and_fork(rear_axle, front_axle, bb, seat_top, head_bottom),
    ])
    saddle = hull_of([ellipsoid((0.07, 0.025, 0.07), (-0.30, 0.915, 0.0), 8),
                      ellipsoid((0.05, 0.018, 0.022), (-0.17, 0.915, 0.0), 8)])
    bar = union([rod((0.42, 0.835, -0.21), (0.42, 0.835, 0.21), 0.012, 8)]
                 + [rod((0.50, 0.81, s * 0.2), (0.48, 0.72, s * 0.2), 0.012, 6)
                    for s in (-1.0, 1.0)])
    grips = {s: rod((0.42, 0.835, s * 0.2), (0.51, 0.81, s * 0.2), 0.017, 8)
             for s in (-1.0, 1.0)}
    pieces = _pieces(frame, bb, rear_axle, front_axle, radius, 0.028, saddle, bar, grips)
    return Design("bicycle", "road", "road bicycle, front wheel at +x, drive side toward -z "
                  "(the camera)", pieces, _parts())


def city() -> Design:
    """City bicycle: 28-inch wheels with mudguards, step-through frame, swept-back upright
    handlebar and a wide saddle; 1.10 m wheelbase."""
    radius = 0.34
    rear_axle, front_axle = (-0.55, radius, 0.0), (0.55, radius, 0.0)
    bb, seat_top = (-0.10, 0.28, 0.0), (-0.27, 0.80, 0.0)
    head_top, head_bottom = (0.36, 0.90, 0.0), (0.42, 0.70, 0.0)
    low_bend = (0.05, 0.36, 0.0)
    frame = union([
        rod(bb, seat_top, 0.018, 6),
        rod(bb, low_bend, 0.022, 6),
        rod(low_bend, head_bottom, 0.022, 6),
        rod(head_bottom, head_top, 0.022, 8),
        rod(seat_top, (-0.30, 0.92, 0.0), 0.0135, 6),
        rod(head_top, (0.34, 1.02, 0.0), 0.016, 6),
        _stays_and_fork(rear_axle, front_axle, bb, seat_top, head_bottom),
        fender(rear_axle, radius, 0.01, 0.03, 5.0, 165.0),  # the seat stays pass through it
        fender(front_axle, radius, 0.01, 0.03, 15.0, 150.0),
        rod(_towards(front_axle, head_bottom, radius), head_bottom, 0.012, 4),
    ])
    saddle = hull_of([ellipsoid((0.08, 0.04, 0.11), (-0.34, 0.955, 0.0), 8),
                      ellipsoid((0.05, 0.025, 0.03), (-0.20, 0.96, 0.0), 8)])
    bar = union([rod((0.34, 1.02, -0.14), (0.34, 1.02, 0.14), 0.012, 6)]
                 + [rod((0.34, 1.02, s * 0.14), (0.24, 1.03, s * 0.26), 0.012, 6)
                    for s in (-1.0, 1.0)])
    grips = {s: rod((0.25, 1.03, s * 0.25), (0.17, 1.035, s * 0.31), 0.018, 6)
             for s in (-1.0, 1.0)}
    pieces = _pieces(frame, bb, rear_axle, front_axle, radius, 0.042, saddle, bar, grips)
    return Design("bicycle", "city", "step-through city bicycle with mudguards, front wheel at "
                  "+x, drive side toward -z (the camera)", pieces, _parts())

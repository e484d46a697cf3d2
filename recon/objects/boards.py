"""Board exemplars: skateboards (street deck with kicktails, flat longboard) and
surfboards (thruster shortboard, single-fin longboard).

Modelling frame (see ``shapes``): boards lie flat, deck up, long axis x, nose at +x; the
viewer (+z) sees a rail. Wheels or fins are underneath, so they are the ground contact.
"""

from __future__ import annotations

import numpy as np

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, prism_xy, prism_xz, rod, stadium, union

UP = (0.0, 1.0, 0.0)


def _deck_parts(extra: tuple[PartRule, ...]) -> tuple[PartRule, ...]:
    deck = PartRule("deck", ("deck",), "top", facing=UP, contacts=("left_foot", "right_foot"))
    return (deck, *extra)


def _skateboard(variant, length, width, kick_length, kick_rise, bottom, wheel_radius,
                wheel_width, truck_x, description) -> Design:
    """Deck of 12 mm ply whose underside is ``bottom`` above the ground, bent up by
    ``kick_rise`` over the last ``kick_length`` at each end; two trucks and four wheels."""
    ply = 0.012
    half = length / 2
    flat = half - kick_length
    if kick_length > 0:
        xs = [flat, flat + 0.4 * kick_length, flat + 0.75 * kick_length, half]
        rise = [0.0, 0.12 * kick_rise, 0.45 * kick_rise, kick_rise]
    else:
        xs, rise = [half], [0.0]
    lower = [(-x, bottom + r) for x, r in zip(xs[::-1], rise[::-1], strict=True)] + \
        [(x, bottom + r) for x, r in zip(xs, rise, strict=True)]
    upper = [(x, y + ply) for x, y in lower[::-1]]
    side = prism_xy(lower + upper, -width, width)
    plan = prism_xz(stadium(length, width, 8), 0.0, bottom + kick_rise + 2 * ply)
    deck = side ^ plan
    trucks = []
    axle_y = wheel_radius
    for x in (-truck_x, truck_x):
        trucks += [
            box((0.07, 0.012, 0.06), (x, bottom - 0.006 + 0.001, 0.0)),  # base plate
            box((0.04, bottom - axle_y, 0.05), (x, (bottom + axle_y) / 2, 0.0)),  # kingpin
            rod((x, axle_y, -width / 2), (x, axle_y, width / 2), 0.012, 6),  # hanger
        ]
    wheels = []
    for x in (-truck_x, truck_x):
        for side_z in (-1.0, 1.0):
            z_in = side_z * (width / 2 - 0.02)
            wheels.append(rod((x, axle_y, z_in), (x, axle_y, z_in + side_z * wheel_width),
                              wheel_radius, 12))
    pieces = (Piece("deck", deck), Piece("trucks", union(trucks)),
              Piece("wheels", union(wheels)))
    parts = _deck_parts((PartRule("trucks", ("trucks",)), PartRule("wheels", ("wheels",))))
    return Design("skateboard", variant, description, pieces, parts)


def street_skateboard() -> Design:
    """Street skateboard: 0.81 x 0.205 m popsicle deck with kicktails, 54 mm wheels."""
    return _skateboard("street", 0.81, 0.205, 0.13, 0.05, 0.10, 0.027, 0.032, 0.22,
                       "street skateboard, 0.81 m, deck up (-y), nose at +x, wheels down")


def longboard_skateboard() -> Design:
    """Longboard skateboard: flat 1.00 x 0.24 m deck, 70 mm wheels."""
    return _skateboard("longboard", 1.00, 0.24, 0.0, 0.0, 0.115, 0.035, 0.05, 0.33,
                       "longboard skateboard, 1.00 m, deck up (-y), nose at +x, wheels down")


def _half_width(u: np.ndarray, width: float, tail: float, widest: float, nose_power: float):
    """Plan half-width along the board, ``u`` = 0 at the tail, 1 at the nose."""
    behind = tail + (1 - tail) * np.sin(0.5 * np.pi * np.clip(u / widest, 0, 1))
    ahead = np.cos(0.5 * np.pi * np.clip((u - widest) / (1 - widest), 0, 1)) ** nose_power
    return 0.5 * width * np.where(u <= widest, behind, ahead)


def _surfboard(variant, length, width, thickness, tail, nose_power, nose_rocker, fins,
               description) -> Design:
    """Surfboard from a plan outline and a side profile (rocker, foil) intersected; ``fins``
    are (u, z, height) triples."""
    u = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, 17))  # denser at the tail and nose
    x = (u - 0.5) * length
    half = _half_width(u, width, tail, 0.45, nose_power)
    plan_pts = np.concatenate([np.stack([x, half], 1), np.stack([x[::-1], -half[::-1]], 1)])
    plan_pts = plan_pts[np.r_[0:16, 17:len(plan_pts)]]  # the nose tip once
    rocker = nose_rocker * np.clip((u - 0.55) / 0.45, 0, 1) ** 2 \
        + 0.35 * nose_rocker * np.clip((0.3 - u) / 0.3, 0, 1) ** 2
    foil = thickness * np.maximum(np.sqrt(4 * u * (1 - u)), 0.25)
    side_pts = np.concatenate([np.stack([x, rocker], 1),
                               np.stack([x[::-1], (rocker + foil)[::-1]], 1)])
    board = prism_xz(plan_pts, -0.1, nose_rocker + thickness + 0.1) ^ \
        prism_xy(side_pts, -width, width)
    fin_solids = []
    for fu, fz, height in fins:
        fx = (fu - 0.5) * length
        base = float(np.interp(fu, u, rocker)) + 0.006
        chord = 0.9 * height
        outline = [(fx - chord / 2, base), (fx + chord / 2, base),
                   (fx - 0.05 * chord, base - height), (fx - 0.3 * chord, base - height)]
        fin_solids.append(prism_xy(outline, fz - 0.004, fz + 0.004))
    pieces = (Piece("deck", board), Piece("fins", union(fin_solids)))
    parts = _deck_parts((PartRule("fins", ("fins",)),))
    return Design("surfboard", variant, description, pieces, parts)


def shortboard() -> Design:
    """Thruster shortboard 6'0" (1.83 m) x 0.49 m x 62 mm, pointed nose, three fins."""
    return _surfboard("shortboard", 1.83, 0.49, 0.062, 0.55, 0.9, 0.11,
                      ((0.06, 0.0, 0.11), (0.14, 0.17, 0.11), (0.14, -0.17, 0.11)),
                      "shortboard surfboard, 1.83 m, deck up (-y), nose at +x, fins down")


def longboard_surfboard() -> Design:
    """Longboard 9'0" (2.74 m) x 0.57 m x 75 mm, round nose, single fin."""
    return _surfboard("longboard", 2.74, 0.57, 0.075, 0.6, 0.45, 0.10,
                      ((0.08, 0.0, 0.2),),
                      "longboard surfboard, 2.74 m, deck up (-y), nose at +x, fin down")

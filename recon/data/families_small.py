"""Procedural families of benches, laptops, boards, bats and rackets for the benchmark's
ground truth, with proportions drawn afresh.

Laptops, skateboards, surfboards and rackets reuse the library's parametrised builders
(``recon.objects.laptop._laptop``, ``boards._skateboard``, ``boards._surfboard``,
``handheld._racket``) with drawn parameters; benches and bats have their own builders here,
with the library's piece and part names. Every ``draw_*`` returns the drawn parameters and
a ``Design`` (modelling frame of ``recon.objects.shapes``, nominal size; see
``recon.data.object_families`` for the real-world size).
"""

from __future__ import annotations

import numpy as np

from recon.objects import boards, handheld, laptop
from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import box, revolved_x, rod, rotated, union

LAPTOP_ASPECTS = (16 / 9, 16 / 10, 3 / 2)  # display width : height
SEAT_PARTS = (PartRule("seat", ("seat",), "top", contacts=("buttocks",)),)


def draw_bench(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A bench: slatted or plank seat, with or without a reclined backrest, on panel legs or
    posts, optionally with armrests."""
    p = {"length": size, "depth": rng.uniform(0.30, 0.52),
         "height": rng.uniform(0.40, 0.48), "back": bool(rng.random() < 0.6),
         "slats": int(rng.integers(1, 5)), "back_height": rng.uniform(0.30, 0.50),
         "recline": rng.uniform(5.0, 22.0), "posts": bool(rng.random() < 0.5),
         "arms": bool(rng.random() < 0.5), "leg_inset": rng.uniform(0.05, 0.25)}
    length, depth, h = p["length"], p["depth"], p["height"]
    n = p["slats"]
    gap = 0.015 if n > 1 else 0.0
    slat = (depth - (n - 1) * gap) / n
    thick = 0.05 if n == 1 else 0.03
    seat = union([box((length, thick, slat), (0.0, h - thick / 2,
                                                -depth / 2 + slat / 2 + i * (slat + gap)))
                  for i in range(n)])
    leg_x = length / 2 - p["leg_inset"] * min(length, 1.2) / 1.2
    legs = []
    for x in (-leg_x, leg_x):
        if p["posts"]:
            legs += [box((0.05, h - thick, 0.05), (x, (h - thick) / 2, z))
                     for z in (-depth / 2 + 0.04, depth / 2 - 0.04)]
            legs.append(box((0.05, 0.05, depth - 0.02), (x, h - thick - 0.025, 0.0)))
        else:
            legs.append(box((0.06, h - thick, depth * 0.85), (x, (h - thick) / 2, 0.0)))
        if p["arms"]:
            legs += [box((0.05, 0.22, 0.05), (x, h + 0.11, depth / 2 - 0.04)),
                     box((0.07, 0.03, depth * 0.8), (x, h + 0.235, 0.0))]
    legs.append(box((2 * leg_x, 0.05, 0.04), (0.0, 0.16, 0.0)))
    pieces = [Piece("seat", seat)]
    parts = list(SEAT_PARTS)
    frame_name = "legs"
    if p["back"]:
        frame_name = "frame"
        pivot = (0.0, h + 0.02, -depth / 2 - 0.02)
        top = p["back_height"]
        rails = [box((length, 0.09, 0.025), (0.0, h + 0.06 + f * (top - 0.09), pivot[2]))
                 for f in (0.0, 0.5, 1.0)]
        pieces.append(Piece("backrest", rotated(union(rails), (1.0, 0.0, 0.0), -p["recline"],
                                                pivot)))
        lean = np.tan(np.radians(p["recline"]))
        for x in (-leg_x, leg_x):
            legs.append(rod((x, 0.0, pivot[2] - 0.03), (x, h + top, pivot[2] - 0.03 - top * lean),
                            0.025, 4))
        parts.append(PartRule("backrest", ("backrest",), "front", contacts=("back",)))
    pieces.append(Piece(frame_name, union(legs)))
    parts.append(PartRule(frame_name, (frame_name,)))
    return p, Design("bench", "", "procedural bench, seat front toward -z (the camera)"
                     + (", backrest at +z" if p["back"] else ""), tuple(pieces), tuple(parts))


def draw_laptop(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A laptop of drawn width, display aspect, base depth and opening angle (70-130);
    ``size`` is left to the final scaling."""
    p = {"width": rng.uniform(0.27, 0.40), "aspect": float(rng.choice(LAPTOP_ASPECTS)),
         "depth_ratio": rng.uniform(0.62, 0.74), "hinge_deg": rng.uniform(70.0, 130.0)}
    width = p["width"]
    lid = (width - 0.02) / p["aspect"] + 0.03
    return p, laptop._laptop("", width, p["depth_ratio"] * width, lid, p["hinge_deg"],
                             f"procedural laptop open at {p['hinge_deg']:.0f} degrees, display "
                             "toward -z (the camera), hinge at +z")


def draw_skateboard(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A skateboard from a mini cruiser to a longboard: deck length and width, kicktails
    (none, low, steep), deck height, wheel size and truck spacing."""
    length = size
    kick = rng.random() < 0.65
    p = {"length": length, "width": rng.uniform(0.18, 0.26),
         "kick_length": rng.uniform(0.08, 0.17) if kick else 0.0,
         "kick_rise": rng.uniform(0.025, 0.075) if kick else 0.0,
         "bottom": rng.uniform(0.085, 0.13), "wheel_r": rng.uniform(0.024, 0.038),
         "wheel_w": rng.uniform(0.03, 0.055), "truck": rng.uniform(0.26, 0.36)}
    bottom = max(p["bottom"], 2 * p["wheel_r"] + 0.03)
    truck_x = p["truck"] * length - (0.0 if not kick else 0.0)
    truck_x = min(truck_x, length / 2 - p["kick_length"] - 0.04)
    return p, boards._skateboard("", length, p["width"], p["kick_length"], p["kick_rise"],
                                 bottom, p["wheel_r"], p["wheel_w"], truck_x,
                                 "procedural skateboard, deck up (-y), nose at +x, wheels down")


FIN_SETUPS = {
    "single": ((0.08, 0.0, 0.2),),
    "twin": ((0.12, 0.16, 0.12), (0.12, -0.16, 0.12)),
    "thruster": ((0.06, 0.0, 0.11), (0.14, 0.17, 0.11), (0.14, -0.17, 0.11)),
    "quad": ((0.07, 0.13, 0.1), (0.07, -0.13, 0.1), (0.14, 0.18, 0.11), (0.14, -0.18, 0.11)),
}


def draw_surfboard(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A surfboard from a fish to a longboard: outline (width, tail and nose shape),
    thickness, nose rocker and fin setup."""
    p = {"length": size, "width_ratio": rng.uniform(0.18, 0.32),
         "thickness": rng.uniform(0.05, 0.085), "tail": rng.uniform(0.35, 0.75),
         "nose_power": rng.uniform(0.35, 1.1), "rocker": rng.uniform(0.06, 0.17),
         "fins": str(rng.choice(list(FIN_SETUPS)))}
    width = min(p["width_ratio"] * p["length"], 0.6)
    fins = tuple((u, z * width / 0.49, h) for u, z, h in FIN_SETUPS[p["fins"]])
    return p, boards._surfboard("", p["length"], width, p["thickness"], p["tail"],
                                p["nose_power"], p["rocker"], fins,
                                "procedural surfboard, deck up (-y), nose at +x, fins down")


def draw_bat(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A baseball or softball bat: knob size, handle thickness, taper start and length,
    barrel radius and length, end cap (rounded or cupped)."""
    p = {"length": size, "barrel_r": rng.uniform(0.026, 0.034),
         "handle_r": rng.uniform(0.0105, 0.016), "knob_r": rng.uniform(0.017, 0.026),
         "taper_start": rng.uniform(0.22, 0.40), "taper_end": rng.uniform(0.50, 0.72),
         "cupped": bool(rng.random() < 0.4)}
    L = p["length"]
    hr, br, kr = p["handle_r"], p["barrel_r"], p["knob_r"]
    t0, t1 = p["taper_start"] * L, p["taper_end"] * L
    end = 0.6 * br if p["cupped"] else 0.75 * br
    profile = [(0.0, 0.0), (0.0, kr), (0.008, kr + 0.002), (0.018, hr + 0.002), (0.03, hr),
               (t0, hr * 1.08), (0.5 * (t0 + t1), 0.55 * (hr + br)), (t1, br),
               (L - 0.03, br), (L - 0.01, 0.5 * (br + end)), (L, end), (L, 0.0)]
    bat = revolved_x(profile, 16).translate((-L / 2, 0.0, 0.0))
    handle = ((-L / 2 + 0.01, -1.0, -1.0), (-L / 2 + max(t0, 0.25 * L), 1.0, 1.0))
    barrel = ((-L / 2 + t1, -1.0, -1.0), (L / 2, 1.0, 1.0))
    parts = (
        PartRule("handle", ("bat",), region=handle, contacts=("left_palm", "right_palm")),
        PartRule("barrel", ("bat",), region=barrel),
    )
    return p, Design("bat", "", "procedural bat, horizontal along x, knob and handle at -x",
                     (Piece("bat", bat),), parts)


def draw_racket(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A tennis racket of length ``size``: head length and width as fractions of it (adult
    heads from about 85 to 135 square inches), handle length; the ITF rules bound the head
    to 0.394 x 0.292 m."""
    length = size
    p = {"length": length, "head": rng.uniform(0.42, 0.57), "head_aspect": rng.uniform(0.68, 0.88),
         "handle": rng.uniform(0.24, 0.31)}
    head_length = min(p["head"] * length, 0.394)
    head_width = min(p["head_aspect"] * head_length, 0.292)
    return p, handheld._racket("", length, head_length, head_width, p["handle"] * length,
                               "procedural tennis racket, long axis x, handle at -x, string "
                               "face toward -z (the camera)")

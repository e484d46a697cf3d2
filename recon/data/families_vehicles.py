"""Procedural families of two-wheelers for the benchmark's ground truth: bicycles and
motorcycles with their proportions drawn afresh (wheel size, tyres, wheelbase, frame
geometry, seat and handlebar height, bar shape, mudguards, bodywork).

Each ``draw_*(rng, size)`` returns the drawn parameters and a ``Design`` in the modelling frame of
``recon.objects.shapes`` with the same pieces and part rules as the library's exemplars
(``recon.objects.bicycle`` / ``recon.objects.motorcycle``), so parts, anchors and contacts
carry the same names. Sizes here are nominal; ``recon.data.object_families`` scales the
assembled object to a drawn real-world size.
"""

from __future__ import annotations

import numpy as np

from recon.objects import bicycle as lib_bicycle
from recon.objects import motorcycle as lib_motorcycle
from recon.objects.assembly import Design, Piece
from recon.objects.shapes import box, ellipsoid, hull, hull_of, rod, union
from recon.objects.vehicle_parts import fender, filled_wheel

BAR_STYLES = ("flat", "drop", "swept", "riser")
FRAME_STYLES = ("diamond", "sloping", "step_through")
MOTORCYCLE_STYLES = ("sport", "naked", "cruiser")


def _along(start, angle_deg: float, length: float) -> tuple[float, float, float]:
    """The point ``length`` from ``start`` (x, y, 0) at ``angle_deg`` above +x."""
    a = np.radians(angle_deg)
    return (start[0] + length * np.cos(a), start[1] + length * np.sin(a), 0.0)


def _bicycle_bar(style: str, centre, half_width: float):
    """Handlebar solid and the two grips (keyed -1 / +1 by side) around ``centre``."""
    cx, cy, _ = centre
    if style == "drop":
        bar = union([rod((cx, cy, -half_width), (cx, cy, half_width), 0.012, 8)]
                    + [rod((cx + 0.08, cy - 0.025, s * half_width),
                           (cx + 0.06, cy - 0.115, s * half_width), 0.012, 6)
                       for s in (-1.0, 1.0)])
        grips = {s: rod((cx, cy, s * half_width), (cx + 0.09, cy - 0.025, s * half_width),
                        0.017, 8) for s in (-1.0, 1.0)}
    elif style == "swept":
        inner = 0.55 * half_width
        bar = union([rod((cx, cy, -inner), (cx, cy, inner), 0.012, 6)]
                    + [rod((cx, cy, s * inner), (cx - 0.10, cy + 0.01, s * half_width), 0.012, 6)
                       for s in (-1.0, 1.0)])
        grips = {s: rod((cx - 0.09, cy + 0.01, s * (half_width - 0.01)),
                        (cx - 0.17, cy + 0.015, s * (half_width + 0.05)), 0.018, 6)
                 for s in (-1.0, 1.0)}
    else:
        rise = 0.05 if style == "riser" else 0.0
        inner = 0.3 * half_width
        bar = union([rod((cx, cy, -inner), (cx, cy, inner), 0.013, 6)]
                    + [rod((cx, cy, s * inner), (cx - 0.02, cy + rise, s * half_width), 0.012, 6)
                       for s in (-1.0, 1.0)])
        grips = {s: rod((cx - 0.02, cy + rise, s * (half_width - 0.12)),
                        (cx - 0.025, cy + rise, s * (half_width + 0.005)), 0.017, 6)
                 for s in (-1.0, 1.0)}
    return bar, grips


def draw_bicycle(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A bicycle from 20-inch (BMX, folding) to 29-inch wheels, with diamond, sloping or
    step-through frames, one of four handlebar shapes and optional mudguards; ``size`` is
    left to the final scaling (a small bicycle is small throughout)."""
    p = {
        "radius": rng.uniform(0.25, 0.37), "tyre": rng.uniform(0.024, 0.062),
        "wheelbase": rng.uniform(0.92, 1.16), "chainstay": rng.uniform(0.40, 0.47),
        "bb_drop": rng.uniform(0.03, 0.08), "seat_angle": rng.uniform(70.0, 76.0),
        "seat_tube": rng.uniform(0.40, 0.60), "post": rng.uniform(0.06, 0.26),
        "fork": rng.uniform(0.30, 0.42), "head_angle": rng.uniform(67.0, 74.0),
        "head_tube": rng.uniform(0.10, 0.22), "stem_reach": rng.uniform(0.03, 0.13),
        "stem_rise": rng.uniform(0.0, 0.18), "bar_half": rng.uniform(0.19, 0.36),
        "frame": str(rng.choice(FRAME_STYLES)), "bar": str(rng.choice(BAR_STYLES)),
        "fenders": bool(rng.random() < 0.4), "saddle": rng.uniform(0.7, 1.4),
    }
    r = p["radius"]
    rear, front = (-p["wheelbase"] / 2, r, 0.0), (p["wheelbase"] / 2, r, 0.0)
    bb = (rear[0] + p["chainstay"], max(r - p["bb_drop"], 0.2), 0.0)
    seat_top = _along(bb, 180.0 - p["seat_angle"], p["seat_tube"])
    head_bottom = _along(front, 180.0 - p["head_angle"], p["fork"])
    head_bottom = (head_bottom[0] - 0.04, head_bottom[1], 0.0)  # fork offset
    head_top = _along(head_bottom, 180.0 - p["head_angle"], p["head_tube"])
    post_top = _along(seat_top, 180.0 - p["seat_angle"], p["post"])
    bar_centre = (head_top[0] + p["stem_reach"], head_top[1] + p["stem_rise"], 0.0)
    tubes = [rod(bb, seat_top, 0.017, 6), rod(head_bottom, head_top, 0.021, 8),
             rod(seat_top, post_top, 0.0135, 6), rod(head_top, bar_centre, 0.016, 6),
             lib_bicycle._stays_and_fork(rear, front, bb, seat_top, head_bottom)]
    if p["frame"] == "step_through":
        bend = (bb[0] + 0.15, bb[1] + 0.08, 0.0)
        tubes += [rod(bb, bend, 0.022, 6), rod(bend, head_bottom, 0.022, 6)]
    else:
        drop = 0.0 if p["frame"] == "diamond" else 0.35 * p["seat_tube"]
        joint = _along(bb, 180.0 - p["seat_angle"], p["seat_tube"] - drop)
        tubes += [rod(bb, head_bottom, 0.02, 6), rod(joint, head_top, 0.016, 6)]
    if p["fenders"]:
        tubes += [fender(rear, r + 0.5 * p["tyre"] - 0.02, 0.01, 0.03, 5.0, 165.0),
                  fender(front, r + 0.5 * p["tyre"] - 0.02, 0.01, 0.03, 15.0, 150.0)]
    k = p["saddle"]
    saddle = hull_of([
        ellipsoid((0.07 * k, 0.025 * k, 0.07 * k), (post_top[0] - 0.04, post_top[1] + 0.025, 0),
                  8),
        ellipsoid((0.05, 0.018, 0.022), (post_top[0] + 0.09, post_top[1] + 0.025, 0.0), 8)])
    bar, grips = _bicycle_bar(p["bar"], bar_centre, p["bar_half"])
    pieces = lib_bicycle._pieces(union(tubes), bb, rear, front, r, p["tyre"], saddle, bar,
                                 grips)
    return p, Design("bicycle", "", "procedural bicycle, front wheel at +x, drive side "
                     "toward -z (the camera)", pieces, lib_bicycle._parts())


def _mirrored(rows) -> np.ndarray:
    return lib_motorcycle._mirrored(rows)


def draw_motorcycle(rng: np.random.Generator, size: float) -> tuple[dict, Design]:
    """A motorcycle: faired sport, naked or cruiser bodywork over drawn wheel sizes,
    wheelbase, fork rake, seat, tank, handlebar and footpeg positions; ``size`` is left to
    the final scaling."""
    style = str(rng.choice(MOTORCYCLE_STYLES))
    cruiser = style == "cruiser"
    p = {
        "style": style, "rear_r": rng.uniform(0.28, 0.35), "front_r": rng.uniform(0.28, 0.37),
        "wheelbase": rng.uniform(1.25, 1.45) + (0.22 if cruiser else 0.0),
        "rake": rng.uniform(28.0, 36.0) if cruiser else rng.uniform(22.0, 28.0),
        "seat_h": rng.uniform(0.62, 0.72) if cruiser else rng.uniform(0.76, 0.90),
        "tank_len": rng.uniform(0.38, 0.62), "tank_h": rng.uniform(0.10, 0.20),
        "clamp_rise": rng.uniform(0.20, 0.32) if cruiser else rng.uniform(0.03, 0.15),
        "bar_h": rng.uniform(0.04, 0.20) if cruiser else rng.uniform(-0.02, 0.10),
        "bar_half": rng.uniform(0.30, 0.44),
        "engine": rng.uniform(0.34, 0.55), "tail": rng.uniform(0.2, 0.45),
        "tyre_rear": rng.uniform(0.12, 0.20), "peg_x": rng.uniform(-0.2, 0.35),
    }
    rear = (-p["wheelbase"] / 2, p["rear_r"], 0.0)
    front = (p["wheelbase"] / 2, p["front_r"], 0.0)
    seat_h = p["seat_h"]
    fork_len = (seat_h + p["clamp_rise"] - front[1]) / np.cos(np.radians(p["rake"]))
    clamp = _along(front, 90.0 + p["rake"], fork_len)
    tank_front, tank_back = clamp[0] - 0.08, clamp[0] - 0.08 - p["tank_len"]
    top = seat_h + p["tank_h"]
    tank = hull_of([
        ellipsoid((0.10, 0.5 * p["tank_h"] + 0.04, 0.11), (tank_front - 0.06, top - 0.5 *
                                                            p["tank_h"] - 0.03, 0.0), 10),
        ellipsoid((0.12, 0.5 * p["tank_h"] + 0.06, 0.15), (0.5 * (tank_front + tank_back),
                                                            top - 0.5 * p["tank_h"] - 0.05, 0.0),
                  10),
        ellipsoid((0.08, 0.08, 0.12), (tank_back + 0.06, seat_h - 0.02, 0.0), 10)])
    engine_c = (clamp[0] - 0.42, 0.40, 0.0)
    frame = hull(_mirrored([(clamp[0] - 0.05, seat_h - 0.05, 0.05),
                            (engine_c[0] + 0.5 * p["engine"], 0.52, 0.1),
                            (engine_c[0] - 0.5 * p["engine"], 0.52, 0.1),
                            (tank_back, seat_h - 0.08, 0.08)]))
    body = [tank, frame, box((p["engine"], 0.32, 0.28), engine_c),
            rod((*clamp[:2], 0.10), (*front[:2], 0.10), 0.026, 6),
            rod((*clamp[:2], -0.10), (*front[:2], -0.10), 0.026, 6),
            box((0.10, 0.05, 0.26), clamp),
            rod((engine_c[0] - 0.15, 0.42, 0.13), (rear[0], rear[1], 0.13), 0.03, 6),
            rod((engine_c[0] - 0.15, 0.42, -0.13), (rear[0], rear[1], -0.13), 0.03, 6),
            rod((engine_c[0] - 0.15, 0.45, 0.0), (tank_back, seat_h - 0.05, 0.0), 0.035, 6)]
    seat_back = tank_back - 0.35 - (0.1 if cruiser else 0.0)
    tail_end = seat_back - p["tail"]
    if style == "sport":
        body.append(hull(_mirrored([(front[0] - 0.06, seat_h - 0.05, 0.10),
                                    (clamp[0] + 0.12, seat_h + 0.25, 0.12),
                                    (clamp[0] - 0.05, seat_h + 0.30, 0.08),
                                    (engine_c[0], 0.52, 0.17), (clamp[0], 0.55, 0.17)])))
    if cruiser:
        body += [fender(rear, p["rear_r"], 0.012, 0.12, 10.0, 150.0),
                 fender(front, p["front_r"], 0.01, 0.09, 30.0, 120.0),
                 rod((engine_c[0] + 0.1, 0.34, 0.16), (tail_end, 0.36, 0.18), 0.045, 8)]
    else:
        body.append(rod((engine_c[0] - 0.1, 0.40, 0.17), (tail_end + 0.1, seat_h - 0.2, 0.17),
                        0.05, 8))
    body.append(hull(_mirrored([(seat_back, seat_h - 0.1, 0.11), (tail_end, seat_h + 0.02, 0.05),
                                (tail_end, seat_h - 0.06, 0.04), (tank_back, seat_h - 0.1, 0.12)])))
    seat = hull(_mirrored([(seat_back, seat_h - 0.02, 0.12), (seat_back, seat_h + 0.04, 0.10),
                           (tank_back, seat_h - 0.02, 0.15), (tank_back, seat_h + 0.05, 0.13)]))
    bar_y = clamp[1] + p["bar_h"]
    peg = (p["peg_x"] if cruiser else engine_c[0] - 0.2, 0.40, 0.19)
    body.append(rod((peg[0], peg[1], -0.13), (peg[0], peg[1], 0.13), 0.015, 6))
    half = p["bar_half"]
    controls = lib_motorcycle._controls(clamp, (clamp[0] - 0.04, bar_y, 0.5 * half),
                                        (clamp[0] - 0.10, bar_y, half), peg, 0.06)
    if p["bar_h"] > 0.02:
        body.append(rod(clamp, (clamp[0], bar_y + 0.01, 0.0), 0.016, 6))
    pieces = (
        Piece("body", union(body)),
        Piece("rear_wheel", filled_wheel(rear, p["rear_r"], p["tyre_rear"], 0.018, 0.14, 0.11)),
        Piece("front_wheel", filled_wheel(front, p["front_r"], 0.11, 0.018, 0.12, 0.09)),
        Piece("seat", seat),
        *(Piece(name, solid) for name, solid in controls.items()),
    )
    return p, Design("motorcycle", "", f"procedural {style} motorcycle, front wheel at +x, "
                     "exhaust side toward -z (the camera)", pieces, lib_motorcycle._parts())

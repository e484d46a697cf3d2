"""Hand-held exemplars: baseball bats and tennis rackets.

Modelling frame (see ``shapes``): the long axis is x with the handle at -x. A bat is round,
so it has no front. A racket's string face lies in the x-y plane facing the viewer (+z),
as when it is held up beside the body; its strings are filled as a thin plate, as a
detector's mask fills them.
"""

from __future__ import annotations

from recon.objects.assembly import Design, PartRule, Piece
from recon.objects.shapes import ellipse, prism_xy, revolved_x, rod, union

# Adult wooden bat, 0.84 m (33 in): (distance from the knob end, radius) in metres.
BAT_PROFILE = ((0.0, 0.0), (0.0, 0.020), (0.008, 0.023), (0.016, 0.016), (0.03, 0.0125),
               (0.25, 0.0135), (0.40, 0.018), (0.52, 0.026), (0.62, 0.032), (0.80, 0.033),
               (0.828, 0.031), (0.84, 0.024), (0.84, 0.0))
BAT_HANDLE_END = 0.30  # where a batter's hands end, measured from the knob


def _bat(variant: str, length: float, barrel_radius: float, description: str) -> Design:
    stretch, thicken = length / 0.84, barrel_radius / 0.033
    profile = [(x * stretch, r * thicken) for x, r in BAT_PROFILE]
    bat = revolved_x(profile, 16).translate((-length / 2, 0.0, 0.0))
    handle = ((-length / 2 + 0.01 * stretch, -1.0, -1.0),
              (-length / 2 + BAT_HANDLE_END * stretch, 1.0, 1.0))
    barrel = ((-length / 2 + 0.60 * stretch, -1.0, -1.0), (length / 2, 1.0, 1.0))
    parts = (
        PartRule("handle", ("bat",), region=handle, contacts=("left_palm", "right_palm")),
        PartRule("barrel", ("bat",), region=barrel),
    )
    return Design("bat", variant, description, (Piece("bat", bat),), parts)


def adult_bat() -> Design:
    """Adult wooden baseball bat: 0.84 m (33 in), 66 mm barrel."""
    return _bat("adult", 0.84, 0.033, "adult baseball bat, 0.84 m, horizontal along x, knob "
                "and handle at -x")


def youth_bat() -> Design:
    """Youth baseball bat: 0.71 m (28 in), 57 mm (2 1/4 in) barrel."""
    return _bat("youth", 0.71, 0.0286, "youth baseball bat, 0.71 m, horizontal along x, knob "
                "and handle at -x")


def _racket(variant: str, length: float, head_length: float, head_width: float,
            handle_length: float, description: str) -> Design:
    frame_depth = 0.012  # half the frame's thickness across the string face
    a, b = head_length / 2, head_width / 2
    x0 = -length / 2
    head_centre = (length / 2 - a, 0.0)
    outer = ellipse(a, b, 24, head_centre)
    inner = ellipse(a - 0.013, b - 0.013, 24, head_centre)
    ring = prism_xy(outer, -frame_depth, frame_depth) - prism_xy(inner, -frame_depth - 0.01,
                                                                 frame_depth + 0.01)
    strings = prism_xy(inner, -0.0025, 0.0025)
    throat_end = x0 + handle_length + 0.02
    shoulders = [(head_centre[0] - 0.72 * a, s * 0.69 * b) for s in (-1.0, 1.0)]
    beams = union([rod((throat_end, 0.0, 0.0), (*p, 0.0), 0.011, 6) for p in shoulders])
    bridge = prism_xy([(throat_end, 0.0), shoulders[0], (head_centre[0] - a + 0.005, 0.0),
                       shoulders[1]], -0.004, 0.004)
    handle = union([
        rod((x0 + 0.008, 0.0, 0.0), (throat_end + 0.01, 0.0, 0.0), 0.016, 8),
        rod((x0, 0.0, 0.0), (x0 + 0.012, 0.0, 0.0), 0.018, 8),  # butt cap
    ])
    pieces = (Piece("handle", handle), Piece("throat", beams + bridge), Piece("frame", ring),
              Piece("strings", strings))
    parts = (
        PartRule("handle", ("handle",), contacts=("left_palm", "right_palm")),
        PartRule("head", ("frame", "strings"), "front"),
        PartRule("throat", ("throat",)),
    )
    return Design("tennis_racket", variant, description, pieces, parts)


def adult_racket() -> Design:
    """Adult tennis racket: 0.685 m (27 in), 0.33 x 0.25 m head (about 100 sq in)."""
    return _racket("adult", 0.685, 0.33, 0.25, 0.19, "adult tennis racket, 0.685 m, long "
                   "axis x, handle at -x, string face toward -z (the camera)")


def junior_racket() -> Design:
    """Junior tennis racket: 0.585 m (23 in), 0.29 x 0.23 m head."""
    return _racket("junior", 0.585, 0.29, 0.23, 0.16, "junior tennis racket, 0.585 m, long "
                   "axis x, handle at -x, string face toward -z (the camera)")

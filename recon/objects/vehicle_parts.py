"""Pieces shared by the two-wheelers."""

from __future__ import annotations

from recon.objects.shapes import Point, ring_arc, rod, wheel

WHEEL_SEGMENTS = 24
FENDER_SEGMENTS = 12
FENDER_GAP = 0.003


def filled_wheel(axle: Point, radius: float, tyre_width: float, disc_half: float,
                 hub_half: float, tyre_height: float | None = None):
    """A wheel about the z axis through ``axle``: a tyre ring of section ``tyre_width`` by
    ``tyre_height`` (default: as high as wide) whose inside (rim and spokes) is filled by a
    disc ``2 * disc_half`` thick, as a detector's mask fills it, plus a hub ``2 * hub_half``
    long where forks and stays meet it."""
    r, w = radius, tyre_width
    h = w if tyre_height is None else tyre_height
    lower = [(0.0, -disc_half), (r - h, -disc_half), (r - 0.6 * h, -0.5 * w)]
    profile = lower + [(r, 0.0)] + [(x, -z) for x, z in reversed(lower)]
    ax, ay, az = axle
    hub = rod((ax, ay, az - hub_half), (ax, ay, az + hub_half), 0.09 * r, 8)
    return wheel(axle, profile, WHEEL_SEGMENTS) + hub


def fender(axle: Point, radius: float, thickness: float, half_width: float,
           start_deg: float, span_deg: float):
    """Mudguard over a tyre of outer ``radius``, clear of the tread by ``FENDER_GAP`` (a
    builder joins it to the frame), from ``start_deg`` (0 = forward, 90 = up)."""
    inner = radius + FENDER_GAP
    return ring_arc(axle, inner, inner + thickness, half_width, start_deg, span_deg,
                    FENDER_SEGMENTS)

"""Solid primitives for the exemplar builders, as manifold3d solids.

Builders work in a *modelling frame* that is easier to think in than the camera frame:
x forward (a vehicle's direction of travel, a long object's long axis), y up (the ground is
y = 0), z toward the viewer (the side shown to the camera). It is right-handed, and
``recon.objects.assembly`` turns it into the camera-axis object frame with a half turn about x.
Lengths are metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d as mf
import numpy as np

Point = Sequence[float]


def _affine(rotation: np.ndarray, translation: Point) -> np.ndarray:
    """(3, 4) matrix [R | t] in the layout manifold3d's ``transform`` takes."""
    return np.concatenate([np.asarray(rotation, float), np.asarray(translation, float)[:, None]], 1)


def _rotation_taking_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit vector ``direction``."""
    d = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, d)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(d, u), d], axis=1)


def rotation_about_axis(axis: Point, degrees: float) -> np.ndarray:
    """Right-handed rotation (3, 3) by ``degrees`` about ``axis`` (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(degrees)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * cross + (1 - np.cos(a)) * cross @ cross


def rotated(solid: mf.Manifold, axis: Point, degrees: float, pivot: Point) -> mf.Manifold:
    """``solid`` turned by ``degrees`` about the line through ``pivot`` along ``axis``."""
    r = rotation_about_axis(axis, degrees)
    p = np.asarray(pivot, float)
    return solid.transform(_affine(r, p - r @ p))


def box(size: Point, centre: Point) -> mf.Manifold:
    """Axis-aligned box of edge lengths ``size`` centred at ``centre``."""
    return mf.Manifold.cube(tuple(size), center=True).translate(tuple(centre))


def rod(p0: Point, p1: Point, radius: float, segments: int = 8) -> mf.Manifold:
    """Cylinder (a prism of ``segments`` sides) of ``radius`` from ``p0`` to ``p1``.

    Rods meeting at a shared end point are united without lengthening them: an overshoot
    would add many triangles where the caps cut the other rod, for a notch of a few mm.
    """
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    d = b - a
    cylinder = mf.Manifold.cylinder(float(np.linalg.norm(d)), radius, -1.0, segments)
    return cylinder.transform(_affine(_rotation_taking_z_to(d), a))


def ellipsoid(radii: Point, centre: Point, segments: int = 12) -> mf.Manifold:
    """Ellipsoid with semi-axes ``radii`` (along x, y, z) centred at ``centre``."""
    return mf.Manifold.sphere(1.0, segments).scale(tuple(radii)).translate(tuple(centre))


def hull(points: np.ndarray) -> mf.Manifold:
    """Convex hull of ``points`` (N, 3)."""
    return mf.Manifold.hull_points(np.asarray(points, float))


def hull_of(solids: Sequence[mf.Manifold]) -> mf.Manifold:
    """Convex hull of several solids."""
    return mf.Manifold.batch_hull(list(solids))


def _section(polygon: Sequence[Point]) -> mf.CrossSection:
    pts = np.asarray(polygon, float)
    x, y = pts[:, 0], pts[:, 1]
    signed_area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    if signed_area < 0:  # manifold3d fills counter-clockwise contours
        pts = pts[::-1]
    return mf.CrossSection([pts])


def prism_xy(polygon: Sequence[Point], z0: float, z1: float) -> mf.Manifold:
    """Side-profile ``polygon`` of (x, y) points extruded along z from ``z0`` to ``z1``."""
    return mf.Manifold.extrude(_section(polygon), z1 - z0).translate((0.0, 0.0, z0))


def prism_xz(polygon: Sequence[Point], y0: float, y1: float) -> mf.Manifold:
    """Plan ``polygon`` of (x, z) points extruded along y from ``y0`` to ``y1``."""
    solid = mf.Manifold.extrude(_section(polygon), y1 - y0)
    # A quarter turn about x takes (x, y, z) to (x, -z, y): section y becomes z and the
    # extrusion [0, h] becomes y in [-h, 0].
    quarter_turn = rotation_about_axis((1.0, 0.0, 0.0), 90.0)
    return solid.transform(_affine(quarter_turn, (0.0, y1, 0.0)))


def revolved_x(profile: Sequence[Point], segments: int = 16) -> mf.Manifold:
    """Solid of revolution about the x axis; ``profile`` is (x, radius) points along it."""
    section = _section([(r, x) for x, r in profile])
    solid = mf.Manifold.revolve(section, segments)  # axis z, section y -> z
    z_to_x = rotation_about_axis((0.0, 1.0, 0.0), 90.0)  # (x, y, z) -> (z, y, -x)
    return solid.transform(_affine(z_to_x, (0.0, 0.0, 0.0)))


def wheel(centre: Point, profile: Sequence[Point], segments: int = 24) -> mf.Manifold:
    """Solid of revolution about the z axis through ``centre``; ``profile`` is
    (radius, z offset) points of its half cross-section, radius >= 0."""
    return mf.Manifold.revolve(_section(profile), segments).translate(tuple(centre))


def ellipse(half_x: float, half_y: float, segments: int, centre: Point = (0.0, 0.0)):
    """Closed polygon (segments, 2) on an ellipse, counter-clockwise."""
    t = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    return np.stack([centre[0] + half_x * np.cos(t), centre[1] + half_y * np.sin(t)], axis=1)


def stadium(length: float, width: float, end_segments: int = 8):
    """Plan outline (N, 2) of a rectangle with half-disc ends, long axis x, centred."""
    r = width / 2
    straight = length / 2 - r
    t = np.linspace(-np.pi / 2, np.pi / 2, end_segments + 1)
    right = np.stack([straight + r * np.cos(t), r * np.sin(t)], axis=1)
    left = np.stack([-straight - r * np.cos(t), -r * np.sin(t)], axis=1)
    return np.concatenate([right, left])


def ring_arc(centre: Point, inner: float, outer: float, half_width: float, start_deg: float,
             span_deg: float, segments: int = 24) -> mf.Manifold:
    """Arc of a flat ring about the z axis through ``centre`` (radii ``inner``..``outer``,
    ``2 * half_width`` thick), from ``start_deg`` (0 = +x, 90 = +y) over ``span_deg``."""
    profile = [(inner, -half_width), (outer, -half_width), (outer, half_width),
               (inner, half_width)]
    arc = mf.Manifold.revolve(_section(profile), segments, span_deg)
    return rotated(arc, (0.0, 0.0, 1.0), start_deg, (0.0, 0.0, 0.0)).translate(tuple(centre))


def union(solids: Sequence[mf.Manifold]) -> mf.Manifold:
    """Boolean union of ``solids``."""
    return mf.Manifold.batch_boolean(list(solids), mf.OpType.Add)

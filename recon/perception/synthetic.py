"""Palette-painted test images: shapes in the benchmark's palette with Lambert-like shading
(brightness 0.3–1.0 of the base colour, hue and saturation kept), mild texture noise,
anti-aliased or hard edges, on a low-saturation textured background. Used to check and time
the colour-key segmenter and the inpainting refinement against known amodal silhouettes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from recon.categories import category_rgb, hsv_to_rgb, person_rgb, skin_rgb

SUPERSAMPLE = 4


@dataclass(frozen=True, eq=False)
class Layer:
    """One painted shape of instance ``instance``: its base RGB colour and its (H, W) float
    coverage in [0, 1]."""

    instance: int
    rgb: tuple[int, int, int]
    coverage: np.ndarray  # (H, W) float32


@dataclass(frozen=True, eq=False)
class PaintedImage:
    image: np.ndarray  # (H, W, 3) uint8 RGB
    amodal: dict[int, np.ndarray]  # instance -> (H, W) bool full silhouette
    visible: dict[int, np.ndarray]  # instance -> (H, W) bool visible mask


def polygon_coverage(shape: tuple[int, int], polygon: np.ndarray) -> np.ndarray:
    """Anti-aliased coverage (H, W) float32 of a polygon given as (N, 2) x, y pixel points."""
    h, w = shape
    canvas = np.zeros((h * SUPERSAMPLE, w * SUPERSAMPLE), dtype=np.uint8)
    pts = np.rint((np.asarray(polygon, float) + 0.5) * SUPERSAMPLE - 0.5).astype(np.int32)
    cv2.fillPoly(canvas, [pts], 255)
    return cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0


def bar_coverage(shape: tuple[int, int], center: tuple[float, float], length: float,
                 width: float, angle_deg: float = 0.0) -> np.ndarray:
    """Coverage of a rectangle ``length`` x ``width`` centred at (x, y), rotated."""
    a = np.deg2rad(angle_deg)
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    c = np.asarray(center, float)
    corners = [c + su * length / 2 * u + sv * width / 2 * v
               for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return polygon_coverage(shape, np.array(corners))


def ellipse_coverage(shape: tuple[int, int], center: tuple[float, float], rx: float,
                     ry: float, angle_deg: float = 0.0, points: int = 64) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, points, endpoint=False)
    a = np.deg2rad(angle_deg)
    x, y = rx * np.cos(t), ry * np.sin(t)
    poly = np.stack([center[0] + x * np.cos(a) - y * np.sin(a),
                     center[1] + x * np.sin(a) + y * np.cos(a)], axis=1)
    return polygon_coverage(shape, poly)


def object_layer(instance: int, category: str, coverage: np.ndarray) -> Layer:
    return Layer(instance, category_rgb(category), coverage)


def person_layers(shape: tuple[int, int], instance: int, slot: int, x: float, top: float,
                  height: float, hand_reach: float = 0.0) -> list[Layer]:
    """A standing person: clothed body and arms in slot ``slot``'s hue, skin head and hands.
    ``hand_reach`` moves the right hand (and its sleeve) sideways by that many pixels."""
    u = height / 8.0  # head height
    head = ellipse_coverage(shape, (x, top + 0.5 * u), 0.4 * u, 0.5 * u)
    body = bar_coverage(shape, (x, top + 4.5 * u), 7 * u, 1.4 * u, 90.0)
    left_arm = bar_coverage(shape, (x - 1.0 * u, top + 2.7 * u), 2.6 * u, 0.45 * u, 100.0)
    right_end = (x + 1.0 * u + hand_reach, top + 3.4 * u)
    right_arm = polygon_coverage(shape, np.array([
        (x + 0.5 * u, top + 1.5 * u), (x + 0.9 * u, top + 1.4 * u),
        (right_end[0] + 0.2 * u, right_end[1]), (right_end[0] - 0.2 * u, right_end[1])]))
    hands = np.maximum(ellipse_coverage(shape, (x - 1.2 * u, top + 4.2 * u), 0.3 * u, 0.3 * u),
                       ellipse_coverage(shape, (right_end[0], right_end[1] + 0.3 * u),
                                        0.3 * u, 0.3 * u))
    clothing = np.maximum.reduce([body, left_arm, right_arm])
    return [Layer(instance, person_rgb(slot), clothing),
            Layer(instance, skin_rgb(), np.maximum(head, hands))]


def render_layers(shape: tuple[int, int], layers: list[Layer], seed: int = 0,
                  hard_edges: bool = False, noise: float = 2.5) -> PaintedImage:
    """Paint ``layers`` back to front (later layers occlude earlier ones)."""
    rng = np.random.default_rng(seed)
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    bg_rgb = np.array(hsv_to_rgb(rng.uniform(0, 360), rng.uniform(0.04, 0.14), 1.0), float)
    bg_shade = 0.45 + 0.3 * (yy / h) + 0.05 * np.sin(xx / rng.uniform(7, 15))
    image = bg_rgb * bg_shade[..., None] * (1 + 0.03 * rng.standard_normal((h, w, 1)))
    owner = np.full(shape, -1)
    amodal: dict[int, np.ndarray] = {}
    for layer in layers:
        alpha = (layer.coverage >= 0.5).astype(np.float32) if hard_edges else layer.coverage
        angle, period = rng.uniform(0, 2 * np.pi), rng.uniform(0.6, 1.5) * max(h, w)
        phase = rng.uniform(0, 2 * np.pi)
        lambert = 0.5 + 0.5 * np.sin(2 * np.pi * (np.cos(angle) * xx + np.sin(angle) * yy)
                                     / period + phase)
        brightness = (0.3 + 0.7 * lambert) * (1 + 0.03 * rng.standard_normal((h, w)))
        paint = np.asarray(layer.rgb, float) * np.clip(brightness, 0.3, 1.0)[..., None]
        image = image * (1 - alpha[..., None]) + paint * alpha[..., None]
        inside = layer.coverage >= 0.5
        owner[inside] = layer.instance
        amodal[layer.instance] = amodal.get(layer.instance, np.zeros(shape, bool)) | inside
    image = image + noise * rng.standard_normal(image.shape)
    visible = {i: owner == i for i in amodal}
    return PaintedImage(np.clip(np.rint(image), 0, 255).astype(np.uint8), amodal, visible)

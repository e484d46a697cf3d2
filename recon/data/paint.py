"""Colours and textures of synthetic images: background, per-face paint, texture noise.

People wear one clothing colour per person slot, with skin on the head, neck and hands;
objects carry their category's colour (``recon.categories``), distractors too (a colour the
colour-key segmenter keys to no category). Background and ground stay
below the palette's saturation cap so the colour-key segmenter can tell them apart.
"""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from recon.categories import BACKGROUND_MAX_SATURATION, category_rgb, person_rgb, skin_rgb
from recon.scene import Camera


def skin_faces(rest_vertices: np.ndarray, faces: np.ndarray, hand_ids: np.ndarray,
               keypoints: np.ndarray) -> np.ndarray:
    """(F,) bool: faces painted skin — the head and neck (above the shoulders) and the hands.

    rest_vertices: (V, 3) body-frame vertices at rest; keypoints: (17, 3) at rest (COCO order).
    """
    shoulder_y = 0.5 * (keypoints[5, 1] + keypoints[6, 1])
    neck_y = shoulder_y - 0.04
    is_skin = rest_vertices[:, 1] < neck_y
    is_skin[hand_ids] = True
    return is_skin[faces].all(axis=1)


def face_colours(kind: str, category: str, slot: int, num_faces: int,
                 skin: np.ndarray | None) -> np.ndarray:
    """(F, 3) uint8 base colour of every face of one instance."""
    if kind == "human":
        colours = np.tile(np.array(person_rgb(slot), np.uint8), (num_faces, 1))
        if skin is not None:
            colours[skin] = skin_rgb()
        return colours
    return np.tile(np.array(category_rgb(category), np.uint8), (num_faces, 1))


def _smooth_noise(rng: np.random.Generator, height: int, width: int, scale: int) -> np.ndarray:
    small = rng.standard_normal((max(2, height // scale), max(2, width // scale)))
    return cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)


def background(rng: np.random.Generator, camera: Camera, pitch_rad: float) -> np.ndarray:
    """(H, W, 3) uint8: a wall above the horizon and a textured ground below it."""
    h, w = camera.height, camera.width
    horizon = camera.cy - camera.f * np.tan(pitch_rad)
    rows = np.arange(h)[:, None]
    wall_hsv = (rng.uniform(190, 230), rng.uniform(0.05, 0.12), rng.uniform(0.75, 0.9))
    ground_hsv = (rng.uniform(25, 45), rng.uniform(0.06, 0.14), rng.uniform(0.45, 0.6))
    img = np.zeros((h, w, 3), np.float64)
    for hsv, region in ((wall_hsv, rows < horizon), (ground_hsv, rows >= horizon)):
        rgb = np.array(colorsys.hsv_to_rgb(hsv[0] / 360, min(hsv[1], BACKGROUND_MAX_SATURATION),
                                           hsv[2]))
        img[np.broadcast_to(region, (h, w))] = rgb
    shade = 1.0 + 0.05 * _smooth_noise(rng, h, w, 24) + 0.03 * rng.standard_normal((h, w))
    img *= shade[..., None]
    return np.clip(img * 255, 0, 255).astype(np.uint8)


def texture_noise(rng: np.random.Generator, image: np.ndarray, instance: np.ndarray,
                  amplitude: float = 0.06) -> np.ndarray:
    """Brightness texture on the instances' pixels (keeps hue and saturation)."""
    h, w = instance.shape
    factor = 1.0 + amplitude * _smooth_noise(rng, h, w, 6) + 0.02 * rng.standard_normal((h, w))
    out = image.astype(np.float64)
    on = instance >= 0
    out[on] *= factor[on, None]
    return np.clip(out, 0, 255).astype(np.uint8)

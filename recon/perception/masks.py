"""Mask helpers for the occlusion-aware silhouette loss: the no-occlusion indicator η, mask
unions and dilation. Mask edges and their distance transform for the chamfer term are
``recon.losses.silhouette.edge_map`` / ``edge_distance_transform`` (the band the loss uses)."""

from __future__ import annotations

import cv2
import numpy as np


def no_occlusion_indicator(target_mask: np.ndarray, other_masks: np.ndarray) -> np.ndarray:
    """η: False on pixels that belong to another instance and not to the target (something
    else is visible there, so the target may be hidden behind it), True elsewhere.

    ``target_mask`` (H, W) bool; ``other_masks`` (H, W) bool, the union of every other
    instance's visible mask. With an inpainting-refined target mask, pixels of removed
    occluders that the refined mask claims count as the target's (η = 1, target = 1); removed
    occluder pixels it does not claim stay η = 0, since the inpainted background there is a
    guess. Returns (H, W) bool.
    """
    return ~(other_masks & ~target_mask)


def union_masks(masks: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """OR of (H, W) bool masks; an all-False (H, W) mask for an empty list."""
    out = np.zeros(shape, dtype=bool)
    for mask in masks:
        out |= mask
    return out


def dilate_mask(mask: np.ndarray, pixels: int) -> np.ndarray:
    """Grow an (H, W) bool mask by ``pixels`` with a disc (0 returns a copy)."""
    if pixels <= 0:
        return mask.copy()
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * pixels + 1, 2 * pixels + 1))
    return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)

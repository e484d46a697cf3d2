"""Depth order of a pair against the visible masks (DESIGN.md §4, E_H-depth / E_HO-depth).

For the ordered pair (a, b) the contested pixels are those where the visible mask says a and
not b while both reconstructed meshes cover the pixel; a contested pixel is wrong when b is in
front of a there. A pair is scored in both directions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DepthOrder:
    """Contested and wrong pixel counts of one pair, per direction."""

    contested_ab: int  # mask a, not mask b, both meshes cover the pixel
    wrong_ab: int  # ... and b is in front of a
    contested_ba: int
    wrong_ba: int

    @property
    def contested(self) -> int:
        return self.contested_ab + self.contested_ba

    @property
    def wrong(self) -> int:
        return self.wrong_ab + self.wrong_ba


def ordered_depth_counts(mask_a: np.ndarray, mask_b: np.ndarray, depth_a: np.ndarray,
                         depth_b: np.ndarray) -> tuple[int, int]:
    """(contested, wrong) pixels of the ordered pair (a, b).

    Masks are (H, W) bool visible masks; depths are (H, W) z-buffers with +inf where the
    mesh does not cover the pixel."""
    contested = mask_a & ~mask_b & np.isfinite(depth_a) & np.isfinite(depth_b)  # (H, W)
    wrong = contested & (depth_b < depth_a)
    return int(contested.sum()), int(wrong.sum())


def pair_depth_order(mask_a: np.ndarray, mask_b: np.ndarray, depth_a: np.ndarray,
                     depth_b: np.ndarray) -> DepthOrder:
    """Both directions of the pair (a, b); see :func:`ordered_depth_counts`."""
    c_ab, w_ab = ordered_depth_counts(mask_a, mask_b, depth_a, depth_b)
    c_ba, w_ba = ordered_depth_counts(mask_b, mask_a, depth_b, depth_a)
    return DepthOrder(contested_ab=c_ab, wrong_ab=w_ab, contested_ba=c_ba, wrong_ba=w_ba)

"""Exemplar-based inpainting (Criminisi, Pérez and Toyama, "Region filling and object removal
by exemplar-based image inpainting", IEEE TIP 2004): a structure-aware classical inpainter.

Diffusion inpainters (Telea, Navier–Stokes, biharmonic) blur the hole from its boundary, so a
removed occluder leaves a smooth smear; an object's edge that ran under the occluder fades. The
exemplar method copies whole patches of the known image into the hole, boundary patch by
boundary patch, in the order of a priority that favours patches where strong edges (isophotes)
meet the fill front and whose neighbourhood is reliable (the confidence term), so linear
structures are continued into the hole before flat regions are filled.

Per step: the fill-front pixel p of highest priority P(p) = C(p) · D(p) (C: mean confidence
over p's patch; D: |∇I⊥(p) · n(p)| / α, the isophote strength along the front normal) gets the
known patch of the search window that best matches p's known pixels (sum of squared
differences, OpenCV's masked template matching); the copied pixels take confidence C(p).
Candidate source patches lie entirely in the known region and within ``search`` pixels of p.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from recon.errors import input_error

ALPHA = 255.0  # normalisation of the data term (the image's value range)


class ExemplarInpainter:
    """Criminisi-style exemplar inpainting with ``patch`` x ``patch`` patches (odd) and source
    patches searched within ``search`` pixels of the target."""

    def __init__(self, patch: int = 9, search: int = 48):
        if patch < 3 or patch % 2 == 0:
            raise input_error("inpainter", "patch", patch, "an odd integer >= 3")
        if search < patch:
            raise input_error("inpainter", "search", search, f"an integer >= patch ({patch})")
        self.patch = int(patch)
        self.search = int(search)

    @property
    def name(self) -> str:
        return "exemplar"

    @property
    def params(self) -> dict[str, Any]:
        return {"patch": self.patch, "search": self.search}

    def inpaint(self, image: np.ndarray, mask: np.ndarray) -> np.ndarray:
        from recon.perception.inpaint import _check_pair

        _check_pair(image, mask)
        out = image.copy()
        if not mask.any():
            return out
        if mask.all():
            raise input_error("inpaint", "mask", "every pixel", "some known pixels to copy from")
        return _fill(out, mask.copy(), self.patch // 2, self.search)


def _front(hole: np.ndarray) -> np.ndarray:
    """Hole pixels with a known 4-neighbour: (K, 2) row, col."""
    known = (~hole).astype(np.uint8)
    grown = cv2.dilate(known, np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)) > 0
    return np.argwhere(grown & hole)


def _fill(image: np.ndarray, hole: np.ndarray, half: int, search: int) -> np.ndarray:
    h, w = hole.shape
    pad = half
    img = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REFLECT).astype(np.float32)
    holep = cv2.copyMakeBorder(hole.astype(np.uint8), pad, pad, pad, pad, cv2.BORDER_CONSTANT,
                               value=1).astype(bool)  # beyond the border: never a source
    conf = (~holep).astype(np.float32)
    size = 2 * half + 1
    box = np.ones((size, size), np.float32)
    while True:
        inner = holep[pad:pad + h, pad:pad + w]
        front = _front(inner)
        if len(front) == 0:
            break
        front = front + pad
        # work on the front's bounding box grown by a patch and the gradients' reach
        m = half + 2
        y0, x0 = np.maximum(front.min(0) - m, 0)
        y1, x1 = np.minimum(front.max(0) + m + 1, holep.shape)
        roi = (slice(y0, y1), slice(x0, x1))
        r, q = front[:, 0] - y0, front[:, 1] - x0
        # confidence term: mean confidence over each front pixel's patch
        c_sum = cv2.filter2D(conf[roi], -1, box, borderType=cv2.BORDER_CONSTANT)
        c = c_sum[r, q] / (size * size)
        # data term: isophote (gradient turned 90 degrees) against the front normal
        grey = cv2.cvtColor(img[roi], cv2.COLOR_RGB2GRAY)
        hole_roi = holep[roi]
        grey[hole_roi] = 0.0
        gy, gx = np.gradient(grey)
        known = (~hole_roi).astype(np.float32)
        ny, nx = np.gradient(cv2.GaussianBlur(known, (3, 3), 0))
        valid_grad = cv2.erode(known, np.ones((3, 3), np.uint8)) > 0  # gradients off the hole
        gx_f = np.where(valid_grad[r, q], gx[r, q], 0.0)
        gy_f = np.where(valid_grad[r, q], gy[r, q], 0.0)
        norm = np.hypot(nx[r, q], ny[r, q]) + 1e-9
        d = np.abs(-gy_f * nx[r, q] / norm + gx_f * ny[r, q] / norm) / ALPHA + 1e-3
        k = int(np.argmax(c * d))
        _copy_best_patch(img, holep, conf, int(front[k, 0]), int(front[k, 1]), half, search,
                         float(c[k]))
    return np.clip(np.rint(img[pad:pad + h, pad:pad + w]), 0, 255).astype(np.uint8)


def _copy_best_patch(img: np.ndarray, hole: np.ndarray, conf: np.ndarray, r: int, q: int,
                     half: int, search: int, confidence: float) -> None:
    size = 2 * half + 1
    target = img[r - half:r + half + 1, q - half:q + half + 1]
    t_hole = hole[r - half:r + half + 1, q - half:q + half + 1]
    H, W = hole.shape
    r0, r1 = max(r - search, 0), min(r + search + 1, H)
    q0, q1 = max(q - search, 0), min(q + search + 1, W)
    window = img[r0:r1, q0:q1]
    # a source patch must lie wholly in the known region
    source_ok = cv2.erode((~hole[r0:r1, q0:q1]).astype(np.uint8),
                          np.ones((size, size), np.uint8), borderType=cv2.BORDER_CONSTANT,
                          borderValue=0)
    ok = source_ok[half:half + window.shape[0] - size + 1, half:half + window.shape[1] - size + 1]
    known = np.repeat((~t_hole)[..., None], 3, axis=2).astype(np.float32)
    if not ok.any():
        # no whole known patch nearby: widen to the whole image once
        if (r0, q0, r1, q1) != (0, 0, H, W):
            _copy_best_patch(img, hole, conf, r, q, half, max(H, W), confidence)
            return
        ok = np.ones_like(ok)
    ssd = cv2.matchTemplate(window, target, cv2.TM_SQDIFF, mask=known)
    ssd = np.where(ok > 0, ssd, np.inf)
    sr, sq = np.unravel_index(int(np.argmin(ssd)), ssd.shape)
    src = window[sr:sr + size, sq:sq + size]
    fill = t_hole
    target[fill] = src[fill]
    conf[r - half:r + half + 1, q - half:q + half + 1][fill] = confidence
    t_hole[...] = False

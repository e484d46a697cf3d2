"""A box-prompted segmenter: one mask per given box by GrabCut (OpenCV), no learned weights.

Per box: GrabCut runs on a window around the box (the box grown by ``margin`` of its size on
every side, clipped to the image), resampled so its long side is at most ``work_side``
pixels. Its initial labels: outside the box definite background; inside the box probable
foreground; with a prior mask (e.g. the original detection's, when re-segmenting an
inpainted image), the prior's pixels inside the box probable foreground, its eroded core
definite foreground and the rest of the box probable background. After ``iterations``
rounds the foreground, resampled back, is cut to the box and cleaned: connected components
smaller than ``min_component`` of the largest are dropped.

Overlaps: a pixel that several masks claim goes to the instance with the smallest box (a
smaller box inside or across a larger one is usually in front of it: a racket in a hand, a
person on a bench); ties go to the earlier prompt. An instance that would lose every pixel
keeps its own mask. When GrabCut finds no foreground, the prior mask, else the whole box, is
the mask (logged).

It implements the `Detector` protocol: ``detect(image)`` returns one `Detection` per prompt
whose box lies in the image, in prompt order. Prompts are in the pixels of the image given
to ``detect``; `BoxPromptedSegmenter.for_crop` re-expresses them for a crop.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from recon.errors import input_error
from recon.perception.detection import Box, Detection, check_rgb_image

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class BoxPrompt:
    """category: a project category; bbox: (x0, y0, x1, y1) pixels, x1/y1 exclusive;
    prior: (H, W) bool mask of the same image or None; score: the detection's score."""

    category: str
    bbox: Box
    prior: np.ndarray | None = None
    score: float = 1.0


@dataclass(frozen=True)
class GrabCutSettings:
    margin: float = 0.15  # window around the box, fraction of the box's size per side
    work_side: int = 192  # GrabCut's window is resampled to at most this long side
    iterations: int = 5
    min_component: float = 0.1  # components smaller than this fraction of the largest go
    prior_erosion: int = 3  # pixels (work scale) eroded off a prior for definite foreground


def _window(box: Box, shape: tuple[int, int], margin: float) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = box
    mx, my = margin * (x1 - x0) + 2, margin * (y1 - y0) + 2
    h, w = shape
    return (max(int(np.floor(x0 - mx)), 0), max(int(np.floor(y0 - my)), 0),
            min(int(np.ceil(x1 + mx)), w), min(int(np.ceil(y1 + my)), h))


def _box_pixels(box: Box, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: pixels whose centres lie in the box."""
    h, w = shape
    inside = np.zeros(shape, bool)
    x0, y0 = max(int(np.ceil(box[0] - 0.5)), 0), max(int(np.ceil(box[1] - 0.5)), 0)
    x1, y1 = min(int(np.ceil(box[2] - 0.5)), w), min(int(np.ceil(box[3] - 0.5)), h)
    inside[y0:y1, x0:x1] = True
    return inside


def _clean(mask: np.ndarray, min_component: float) -> np.ndarray:
    import cv2

    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    if n <= 2:
        return mask
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= min_component * areas.max()) + 1
    return np.isin(labels, keep)


def grabcut_mask(image: np.ndarray, prompt: BoxPrompt,
                 settings: GrabCutSettings = GrabCutSettings()) -> np.ndarray:
    """(H, W) bool mask of the object in ``prompt.bbox`` of ``image`` ((H, W, 3) uint8 RGB)."""
    import cv2

    shape = image.shape[:2]
    inside = _box_pixels(prompt.bbox, shape)
    wx0, wy0, wx1, wy1 = _window(prompt.bbox, shape, settings.margin)
    win = (slice(wy0, wy1), slice(wx0, wx1))
    scale = min(1.0, settings.work_side / max(wx1 - wx0, wy1 - wy0))
    size = (max(round((wx1 - wx0) * scale), 1), max(round((wy1 - wy0) * scale), 1))

    def small(a: np.ndarray) -> np.ndarray:
        return cv2.resize(a.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST) > 0

    crop = cv2.resize(np.ascontiguousarray(image[win][..., ::-1]), size,
                      interpolation=cv2.INTER_AREA)
    box_s = small(inside[win])
    labels = np.where(box_s, cv2.GC_PR_FGD, cv2.GC_BGD).astype(np.uint8)
    prior = prompt.prior
    if prior is not None and (prior & inside).any():
        prior_s = small(prior[win]) & box_s
        labels[box_s & ~prior_s] = cv2.GC_PR_BGD
        kernel = np.ones((2 * settings.prior_erosion + 1,) * 2, np.uint8)
        core = cv2.erode(prior_s.astype(np.uint8), kernel) > 0
        labels[prior_s] = cv2.GC_PR_FGD
        labels[core] = cv2.GC_FGD
    if not (labels == cv2.GC_BGD).any():  # the box fills the window: its rim is background
        rim = np.ones(labels.shape, bool)
        rim[1:-1, 1:-1] = False
        labels[rim & (labels != cv2.GC_FGD)] = cv2.GC_PR_BGD
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    try:
        cv2.grabCut(crop, labels, None, bgd, fgd, settings.iterations, cv2.GC_INIT_WITH_MASK)
        fg_small = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    except cv2.error as err:  # e.g. a window of one colour: no model to fit
        log.warning("GrabCut failed on box %s (%s)", prompt.bbox, err.msg.strip())
        fg_small = np.zeros(labels.shape, bool)
    fg = np.zeros(shape, bool)
    fg[win] = cv2.resize(fg_small.astype(np.uint8), (wx1 - wx0, wy1 - wy0),
                         interpolation=cv2.INTER_LINEAR) > 0
    fg &= inside
    if fg.any():
        return _clean(fg, settings.min_component)
    fallback = "its prior mask" if prior is not None and (prior & inside).any() else "the box"
    log.warning("GrabCut found no foreground in box %s (%s); using %s", prompt.bbox,
                prompt.category, fallback)
    return (prior & inside) if fallback != "the box" else inside


def resolve_overlaps(masks: Sequence[np.ndarray], boxes: Sequence[Box]) -> list[np.ndarray]:
    """Masks with each contested pixel given to the smallest box (module docstring)."""
    area = [(b[2] - b[0]) * (b[3] - b[1]) for b in boxes]
    order = sorted(range(len(masks)), key=lambda k: (area[k], k))
    taken = np.zeros(masks[0].shape, bool) if masks else None
    out: list[np.ndarray] = [np.zeros(0)] * len(masks)
    for k in order:
        own = masks[k] & ~taken
        if not own.any():
            log.warning("box %s lies under smaller boxes' masks; it keeps its own", boxes[k])
            own = masks[k].copy()
        out[k] = own
        taken |= masks[k]
    return out


class BoxPromptedSegmenter:
    """A `Detector` that segments the objects in given boxes (see the module docstring)."""

    def __init__(self, prompts: Sequence[BoxPrompt],
                 settings: GrabCutSettings = GrabCutSettings()):
        self.prompts = tuple(prompts)
        self.settings = settings

    @classmethod
    def from_detections(cls, detections: Sequence[Detection],
                        settings: GrabCutSettings = GrabCutSettings()) -> BoxPromptedSegmenter:
        """Prompts from detections: their boxes, categories and scores, their masks as priors."""
        return cls([BoxPrompt(d.category, d.bbox, d.mask, d.score) for d in detections], settings)

    def for_crop(self, x0: int, y0: int, x1: int, y1: int) -> BoxPromptedSegmenter:
        """The same prompts in the pixels of the crop [x0, x1) x [y0, y1)."""
        prompts = []
        for p in self.prompts:
            b = p.bbox
            box = (b[0] - x0, b[1] - y0, b[2] - x0, b[3] - y0)
            prior = None if p.prior is None else p.prior[y0:y1, x0:x1]
            prompts.append(BoxPrompt(p.category, box, prior, p.score))
        return BoxPromptedSegmenter(prompts, self.settings)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """One Detection per prompt overlapping ``image`` ((H, W, 3) uint8 RGB); masks
        (H, W) bool, boxes clipped to the image."""
        check_rgb_image(image, "box-prompted segmenter")
        h, w = image.shape[:2]
        kept: list[BoxPrompt] = []
        for k, p in enumerate(self.prompts):
            if p.prior is not None and p.prior.shape != (h, w):
                raise input_error("box-prompted segmenter", f"prompts[{k}].prior",
                                  p.prior.shape, f"the image's shape {(h, w)}")
            b = (max(p.bbox[0], 0.0), max(p.bbox[1], 0.0), min(p.bbox[2], float(w)),
                 min(p.bbox[3], float(h)))
            if b[2] - b[0] >= 1 and b[3] - b[1] >= 1:
                kept.append(BoxPrompt(p.category, b, p.prior, p.score))
        masks = [grabcut_mask(image, p, self.settings) for p in kept]
        masks = resolve_overlaps(masks, [p.bbox for p in kept])
        return [Detection(p.category, float(p.score), p.bbox, m)
                for p, m in zip(kept, masks, strict=True)]

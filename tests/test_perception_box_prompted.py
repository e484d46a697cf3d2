"""Box-prompted GrabCut: masks of known shapes on a synthetic photo, the overlap rule, a
prior mask, crops, and the Detector protocol."""

from __future__ import annotations

import numpy as np
import pytest

from recon.errors import ReconError
from recon.perception import Detector
from recon.perception.box_prompted import (
    BoxPrompt,
    BoxPromptedSegmenter,
    grabcut_mask,
    resolve_overlaps,
)

H, W = 240, 320


def _iou(a, b) -> float:
    return float((a & b).sum() / (a | b).sum())


@pytest.fixture(scope="module")
def scene():
    """A textured grey background, a blue rectangle and a red disk in front of it."""
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[:H, :W]
    image = rng.normal(128, 18, (H, W, 3))
    image += 20 * np.sin(xx / 9.0)[..., None]  # stripes: not a flat background
    disk = (xx - 120) ** 2 + (yy - 130) ** 2 < 45 ** 2
    rect = (xx >= 150) & (xx < 270) & (yy >= 50) & (yy < 200)
    image[rect] = (40, 60, 200)
    image[disk] = (210, 50, 30)
    image += rng.normal(0, 10, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8), disk, rect


def test_one_mask_per_box_close_to_the_shapes(scene):
    image, disk, rect = scene
    seg = BoxPromptedSegmenter([BoxPrompt("person", (70, 80, 171, 181), score=0.9),
                                BoxPrompt("bench", (148, 48, 272, 202))])
    assert isinstance(seg, Detector)
    found = seg.detect(image)
    assert [(d.category, d.score) for d in found] == [("person", 0.9), ("bench", 1.0)]
    assert _iou(found[0].mask, disk) > 0.9
    assert _iou(found[1].mask, rect & ~disk) > 0.9  # the disk is in front (smaller box)
    assert not (found[0].mask & found[1].mask).any()
    assert found[1].bbox == (148, 48, 272, 202)


def test_overlap_goes_to_the_smallest_box():
    big = np.zeros((10, 10), bool)
    big[2:9, 2:9] = True
    small = np.zeros((10, 10), bool)
    small[5:8, 5:10] = True
    a, b = resolve_overlaps([big, small], [(0, 0, 10, 10), (5, 5, 10, 8)])
    assert np.array_equal(b, small) and np.array_equal(a, big & ~small)
    inner = np.zeros((10, 10), bool)  # a mask wholly under a smaller box's mask keeps it
    inner[4:6, 4:6] = True
    a, b = resolve_overlaps([inner, big], [(0, 0, 10, 10), (2, 2, 9, 9)])
    assert np.array_equal(a, inner) and np.array_equal(b, big)


def test_a_prior_mask_keeps_the_chosen_object(scene):
    """A box around the disk and a blue square: without a prior GrabCut takes both; the
    prior mask of the disk (as from the original detection) keeps it to the disk."""
    image, disk, _ = scene
    image = image.copy()
    square = np.zeros_like(disk)
    square[150:185, 172:200] = True
    image[square] = (30, 200, 60)
    box = (60, 70, 205, 190)
    plain = grabcut_mask(image, BoxPrompt("person", box))
    assert (plain & square).sum() > 0.5 * square.sum()
    prior = np.zeros_like(disk)
    prior[95:165, 85:155] = True  # a coarse square inside the disk
    mask = grabcut_mask(image, BoxPrompt("person", box, prior & disk))
    assert _iou(mask, disk) > 0.85 and (mask & square).sum() < 0.1 * square.sum()


def test_crop_prompts_match_the_full_image(scene):
    image, disk, _ = scene
    full = BoxPromptedSegmenter([BoxPrompt("person", (70, 80, 171, 181), disk)])
    x0, y0, x1, y1 = 40, 50, 220, 230
    crop = full.for_crop(x0, y0, x1, y1).detect(np.ascontiguousarray(image[y0:y1, x0:x1]))
    assert crop[0].bbox == (30, 30, 131, 131)
    assert _iou(crop[0].shifted(x0, y0, (H, W)).mask, disk) > 0.9


def test_box_filling_a_flat_image_falls_back_to_the_box():
    flat = np.full((40, 50, 3), 90, np.uint8)
    found = BoxPromptedSegmenter([BoxPrompt("bench", (0, 0, 50, 40))]).detect(flat)
    assert found[0].mask.shape == (40, 50) and found[0].mask.any()


def test_bad_prior_or_image_is_refused(scene):
    image, disk, _ = scene
    seg = BoxPromptedSegmenter([BoxPrompt("person", (70, 80, 171, 181), disk[:10])])
    with pytest.raises(ReconError, match="prior"):
        seg.detect(image)
    with pytest.raises(ReconError, match="image"):
        seg.detect(image[..., 0])

"""Ours' subset bound on known geometry: the gap between two masks, which box-named
occluders it keeps, and that the occluder subsets it leaves are the unbounded fit's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from recon.errors import ReconError
from recon.perception import Detection, make_inpainter, refine_object_masks
from recon.perception.occluders import mask_gap, near_occluders
from recon.scene import mask_bbox

SHAPE = (120, 160)


def _box(y0, y1, x0, x1) -> np.ndarray:
    m = np.zeros(SHAPE, bool)
    m[y0:y1, x0:x1] = True
    return m


def test_mask_gap_on_known_squares():
    a = _box(10, 30, 10, 30)
    assert mask_gap(_box(10, 30, 30, 50), a) == 1.0  # side by side
    assert mask_gap(_box(10, 30, 35, 50), a) == 6.0  # 5 free columns between
    assert mask_gap(_box(30, 40, 30, 40), a) == pytest.approx(math.sqrt(2))  # corner to corner
    assert mask_gap(_box(20, 40, 20, 40), a) == 0.0  # overlapping
    assert mask_gap(np.zeros(SHAPE, bool), a) == math.inf


def _scene():
    """A bench (index 0) with a person standing in front of it (its mask touches the bench)
    and a second person whose box overlaps the bench's but whose mask, an arm raised far
    above it and a body beside it, stays 13 px away."""
    bench = _box(60, 80, 40, 120)
    near = _box(20, 110, 70, 90) & ~bench  # occludes the bench's middle
    far = _box(10, 48, 100, 106) | _box(10, 20, 100, 150) | _box(10, 110, 132, 150)
    masks = [bench, near, far]
    cats = ["bench", "person", "person"]
    return [Detection(c, 1.0, mask_bbox(m), m) for c, m in zip(cats, masks, strict=True)]


def test_near_occluders_keeps_those_whose_masks_come_near():
    dets = _scene()
    masks = [d.mask for d in dets]
    assert mask_gap(masks[2], masks[0]) == 13.0 and mask_gap(masks[1], masks[0]) == 1.0
    named = [(1, 0.2), (2, 0.1)]
    assert near_occluders(masks, 0, named, 3.0) == [(1, 0.2)]
    assert near_occluders(masks, 0, named, 13.0) == named
    with pytest.raises(ReconError, match="'reach'"):
        near_occluders(masks, 0, named, -1.0)


class _Redetector:
    """A colour-key re-detector: the bench is its painted red."""

    def detect(self, image):
        m = (image[..., 0] > 150) & (image[..., 1] < 100)
        return [Detection("bench", 1.0, mask_bbox(m), m)] if m.any() else []


def test_the_bound_drops_the_far_occluders_subsets_and_keeps_the_others():
    dets = _scene()
    image = np.full((*SHAPE, 3), 128, np.uint8)
    image[dets[0].mask] = (200, 40, 40)
    for d in dets[1:]:
        image[d.mask] = (40, 40, 200)
    args = (image, dets, 0, _Redetector(), make_inpainter("telea"))
    full = refine_object_masks(*args, iou_threshold=0.0, crop_expansion=None)
    bound = refine_object_masks(*args, iou_threshold=0.0, crop_expansion=None, reach=3.0)
    assert set(full.occluders) == {1, 2} and bound.occluders == (1,)
    assert [s.subset for s in bound.subsets] == [(), (1,)]
    by_subset = {s.subset: s for s in full.subsets}
    for s in bound.subsets:
        same = by_subset[s.subset]
        assert np.array_equal(s.refined_mask, same.refined_mask)
        assert np.array_equal(s.eta, same.eta)
    # removing the near person recovers the bench's hidden middle
    assert bound.subsets[1].refined_mask.sum() > dets[0].mask.sum()

"""Box IoU, occluder selection, subset enumeration, crops, η and dilation."""

from __future__ import annotations

import numpy as np
import pytest

from recon.errors import ReconError
from recon.perception import (
    box_iou,
    find_occluders,
    no_occlusion_indicator,
    occluder_subsets,
    square_crop_box,
)
from recon.perception.masks import dilate_mask


def test_box_iou_known_values():
    assert box_iou((0, 0, 10, 10), (0, 0, 10, 10)) == 1.0
    assert box_iou((0, 0, 10, 10), (5, 0, 15, 10)) == pytest.approx(50 / 150)
    assert box_iou((0, 0, 10, 10), (2, 2, 4, 4)) == pytest.approx(4 / 100)
    assert box_iou((0, 0, 10, 10), (10, 0, 20, 10)) == 0.0  # touching edges: no overlap
    assert box_iou((0, 0, 10, 10), (20, 20, 30, 30)) == 0.0
    assert box_iou((3, 3, 3, 3), (3, 3, 3, 3)) == 0.0  # empty boxes
    a, b = (0.0, 0.0, 13.0, 1.0), (7.0, 0.0, 20.0, 1.0)  # intersection 6, union 20
    assert box_iou(a, b) == 0.3 == box_iou(b, a)


def test_iou_exactly_at_threshold_is_not_an_occluder():
    boxes = [(0.0, 0.0, 13.0, 1.0), (7.0, 0.0, 20.0, 1.0), (6.0, 0.0, 19.0, 1.0)]
    # IoU(0, 1) = 6/20 = 0.3 exactly; IoU(0, 2) = 7/19 > 0.3.
    occ = find_occluders(boxes, 0, iou_threshold=0.3)
    assert [j for j, _ in occ] == [2]
    assert occ[0][1] == pytest.approx(7 / 19)
    assert [j for j, _ in find_occluders(boxes, 0, iou_threshold=0.2999)] == [2, 1]


def test_occluders_sorted_by_overlap_and_capped():
    target = (0.0, 0.0, 100.0, 100.0)
    # Box j covers x in [0, 100 - 8j): IoU 1 - 0.08j, decreasing with j.
    others = [(0.0, 0.0, 100.0 - 8 * j, 100.0) for j in range(1, 7)]
    boxes = [others[3], target, others[0], others[5], others[1], others[4], others[2]]
    occ = find_occluders(boxes, 1, iou_threshold=0.3, max_occluders=4)
    assert [j for j, _ in occ] == [2, 4, 6, 0]
    ious = [iou for _, iou in occ]
    assert ious == sorted(ious, reverse=True)
    assert len(find_occluders(boxes, 1, 0.3, max_occluders=10)) == 6
    assert find_occluders(boxes, 1, 0.3, max_occluders=0) == []


def test_occluders_reject_bad_arguments():
    with pytest.raises(ReconError, match="index"):
        find_occluders([(0, 0, 1, 1)], 3)
    with pytest.raises(ReconError, match="iou_threshold"):
        find_occluders([(0, 0, 1, 1)], 0, iou_threshold=1.5)


@pytest.mark.parametrize("m", [0, 1, 2, 3, 4])
def test_subsets_are_all_2_to_the_m_in_fixed_order(m):
    occ = [7, 3, 9, 1][:m]
    subsets = occluder_subsets(occ)
    assert len(subsets) == 2 ** m
    assert len(set(subsets)) == 2 ** m
    assert subsets[0] == ()
    assert subsets[-1] == tuple(occ)
    assert [len(s) for s in subsets] == sorted(len(s) for s in subsets)
    if m >= 2:
        assert subsets[1:3] == [(7,), (3,)]  # most overlapping first
    assert occluder_subsets(occ) == subsets  # deterministic


def test_square_crop_box():
    assert square_crop_box((40, 40, 60, 50), (200, 300), 0.3) == (37, 32, 63, 58)
    assert square_crop_box((0, 0, 100, 10), (50, 120), 0.3) == (0, 0, 115, 50)  # clipped
    assert square_crop_box((10, 10, 20, 20), (50, 60), None) == (0, 0, 60, 50)


def test_no_occlusion_indicator():
    target = np.zeros((4, 6), bool)
    target[1:3, 0:3] = True
    others = np.zeros((4, 6), bool)
    others[0:4, 2:5] = True  # overlaps the target's column 2
    eta = no_occlusion_indicator(target, others)
    expected = np.ones((4, 6), bool)
    expected[:, 2:5] = False
    expected[1:3, 2] = True  # the target's own pixels stay 1
    np.testing.assert_array_equal(eta, expected)
    refined = target.copy()
    refined[1:3, 3] = True  # inpainting recovered the column under the occluder
    eta_refined = no_occlusion_indicator(refined, others)
    assert eta_refined[1:3, 3].all() and not eta_refined[0, 3] and not eta_refined[1:3, 4].any()


def test_dilate_mask_grows_by_the_radius():
    mask = np.zeros((15, 15), bool)
    mask[7, 7] = True
    grown = dilate_mask(mask, 2)
    assert grown[7, 5] and grown[7, 9] and grown[5, 7] and not grown[7, 10]
    assert not grown[5, 5]  # a disc, not a square
    np.testing.assert_array_equal(dilate_mask(mask, 0), mask)

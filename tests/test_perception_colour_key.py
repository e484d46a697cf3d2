"""The colour-key segmenter on palette-painted images with shading, noise and soft edges."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from recon.categories import BACKGROUND_MAX_SATURATION
from recon.errors import ReconError
from recon.perception import ColourKeySegmenter, Detector
from recon.perception import synthetic as syn

SHAPE = (200, 320)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.fixture(scope="module")
def segmenter() -> ColourKeySegmenter:
    return ColourKeySegmenter()


def test_is_a_detector(segmenter):
    assert isinstance(segmenter, Detector)


@pytest.mark.parametrize("hard_edges", [False, True])
@pytest.mark.parametrize("category,angle", [("surfboard", 4.0), ("bench", -12.0),
                                            ("tennis_racket", 20.0)])
def test_object_cut_in_two_by_a_person_stays_one_instance(segmenter, category, angle,
                                                          hard_edges):
    bar = syn.bar_coverage(SHAPE, (160, 140), 220, 22, angle)
    layers = [syn.object_layer(0, category, bar)] + syn.person_layers(SHAPE, 1, 0, 160, 5, 190)
    painted = syn.render_layers(SHAPE, layers, seed=11, hard_edges=hard_edges)
    pieces = ndimage.label(painted.visible[0])[1]
    assert pieces == 2  # the person really cuts the object in two
    found = segmenter.detect(painted.image)
    assert sorted(d.category for d in found) == sorted([category, "person"])
    obj = next(d for d in found if d.category == category)
    person = next(d for d in found if d.category == "person")
    assert iou(obj.mask, painted.visible[0]) > 0.93
    assert iou(person.mask, painted.visible[1]) > 0.93
    assert 0.85 < obj.score <= 1.0 and 0.85 < person.score <= 1.0
    assert obj.mask.dtype == np.bool_ and obj.mask.shape == SHAPE


def test_far_apart_objects_of_one_category_are_two_instances(segmenter):
    layers = [syn.object_layer(0, "skateboard", syn.bar_coverage(SHAPE, (60, 150), 80, 14)),
              syn.object_layer(1, "skateboard", syn.bar_coverage(SHAPE, (260, 150), 80, 14)),
              # close but with background between: still two
              syn.object_layer(2, "laptop", syn.bar_coverage(SHAPE, (120, 50), 60, 30)),
              syn.object_layer(3, "laptop", syn.bar_coverage(SHAPE, (196, 50), 60, 30))]
    painted = syn.render_layers(SHAPE, layers, seed=3)
    found = segmenter.detect(painted.image)
    assert [d.category for d in found] == ["laptop", "laptop", "skateboard", "skateboard"]
    for det, truth in zip(found, [2, 3, 0, 1], strict=True):  # left to right per category
        assert iou(det.mask, painted.visible[truth]) > 0.85  # thin: boundary pixels weigh


def test_skin_goes_to_the_person_it_is_attached_to(segmenter):
    # Person 0's right hand reaches to within a few pixels of person 1's sleeve; some of
    # its pixels are nearer (in straight distance) to person 1's clothing than to its own.
    layers = (syn.person_layers(SHAPE, 0, 1, 120, 10, 180, hand_reach=14)
              + syn.person_layers(SHAPE, 1, 3, 196, 30, 165))
    skin = [(layers[1].coverage >= 0.5), (layers[3].coverage >= 0.5)]
    dist_to = [ndimage.distance_transform_edt(layers[k].coverage < 0.5) for k in (0, 2)]
    assert (skin[0] & (dist_to[1] < dist_to[0])).sum() > 10
    for hard_edges in (False, True):
        painted = syn.render_layers(SHAPE, layers, seed=7, hard_edges=hard_edges)
        found = segmenter.detect(painted.image)
        assert [d.category for d in found] == ["person", "person"]
        found.sort(key=lambda d: d.bbox[0])
        for k in (0, 1):
            own_skin = skin[k] & painted.visible[k]
            assigned = (found[0].mask | found[1].mask) & own_skin
            assert (found[k].mask & own_skin).sum() == assigned.sum()  # none to the other
            assert assigned.sum() > 0.85 * own_skin.sum()
            assert iou(found[k].mask, painted.visible[k]) > 0.93


def test_background_alone_gives_no_detections(segmenter):
    painted = syn.render_layers(SHAPE, [], seed=2)
    assert segmenter.detect(painted.image) == []
    # A strongly shaded, low-saturation ground is still background.
    grey = np.full((*SHAPE, 3), 90, np.uint8)
    grey[..., 0] = int(90 * (1 + BACKGROUND_MAX_SATURATION * 0.9))
    assert segmenter.detect(grey) == []


def test_dark_shading_keeps_the_class(segmenter):
    bar = syn.bar_coverage(SHAPE, (160, 100), 200, 40)
    painted = syn.render_layers(SHAPE, [syn.object_layer(0, "motorcycle", bar)], seed=1)
    # Half the brightness: shading 0.15-0.5 of the base value, below the benchmark's floor.
    darker = np.clip(painted.image.astype(float) * 0.5, 0, 255).astype(np.uint8)
    found = segmenter.detect(darker)
    assert [d.category for d in found] == ["motorcycle"]
    assert iou(found[0].mask, painted.visible[0]) > 0.9


def test_rejects_non_rgb_input(segmenter):
    with pytest.raises(ReconError, match="uint8 RGB"):
        segmenter.detect(np.zeros((10, 10), np.uint8))
    with pytest.raises(ReconError, match="uint8 RGB"):
        segmenter.detect(np.zeros((10, 10, 3), np.float32))

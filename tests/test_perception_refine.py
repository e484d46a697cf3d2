"""Occlusion-aware refinement: inpainting the occluders away recovers the amodal mask."""

from __future__ import annotations

import numpy as np
import pytest

from recon.cache import DiskCache
from recon.errors import ReconError
from recon.perception import (
    ColourKeySegmenter,
    Detection,
    make_inpainter,
    no_occlusion_indicator,
    refine_object_masks,
)
from recon.perception import synthetic as syn
from recon.perception.masks import dilate_mask
from recon.perception.refine import match_redetection

SHAPE = (200, 320)
SEGMENTER = ColourKeySegmenter()


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def bar_and_people(category, center, length, width, angle, people_x, seed, hard=False,
                   top=5):
    layers = [syn.object_layer(0, category, syn.bar_coverage(SHAPE, center, length, width,
                                                             angle))]
    for k, x in enumerate(people_x):
        layers += syn.person_layers(SHAPE, k + 1, k, x, top, 190)
    return syn.render_layers(SHAPE, layers, seed=seed, hard_edges=hard)


CASES = {  # name: (category, centre, length, width, angle, occluder xs, hard edges)
    "middle": ("surfboard", (160, 140), 220, 24, 3.0, [160], False),
    "middle-tilted-hard": ("bench", (160, 120), 200, 30, -15.0, [150], True),
    "off-centre": ("skateboard", (150, 150), 180, 20, 0.0, [110], False),
    "left-end": ("surfboard", (170, 140), 220, 24, 0.0, [62], False),
    "right-end-hard": ("motorcycle", (150, 130), 200, 28, 5.0, [245], True),
}
END_CASES = {"left-end", "right-end-hard"}


def _object_index(found, category):
    idx = [k for k, d in enumerate(found) if d.category == category]
    assert len(idx) == 1, [d.category for d in found]
    return idx[0]


@pytest.mark.parametrize("inpainter_name", ["telea", "ns"])
def test_refined_mask_is_closer_to_the_amodal_silhouette(inpainter_name):
    inpainter = make_inpainter(inpainter_name)
    gains = []
    for seed, (name, (cat, centre, length, width, angle, xs, hard)) in enumerate(CASES.items()):
        painted = bar_and_people(cat, centre, length, width, angle, xs, seed, hard)
        found = SEGMENTER.detect(painted.image)
        i = _object_index(found, cat)
        # A thin bar and an upright person: their boxes overlap by IoU 0.02-0.2 only.
        result = refine_object_masks(painted.image, found, i, SEGMENTER, inpainter,
                                     iou_threshold=0.01)
        assert len(result.occluders) == 1 and found[result.occluders[0]].category == "person"
        assert len(result.subsets) == 2 and result.subsets[1].ok
        plain = iou(result.subsets[0].refined_mask, painted.amodal[0])
        refined = iou(result.subsets[1].refined_mask, painted.amodal[0])
        assert refined > plain + (0.005 if name in END_CASES else 0.08), (name, plain, refined)
        assert result.subsets[1].match_iou > 0.6
        gains.append(refined - plain)
    mean_gain = float(np.mean(gains))
    print(f"{inpainter_name}: mean IoU gain over {len(gains)} cases {mean_gain:.3f}"
          f" (per case {np.round(gains, 3).tolist()})")
    assert mean_gain > 0.08


def test_two_occluders_all_four_subsets_and_eta():
    painted = bar_and_people("surfboard", (160, 140), 260, 24, 2.0, [90, 225], seed=5)
    found = SEGMENTER.detect(painted.image)
    i = _object_index(found, "surfboard")
    result = refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea"),
                                 iou_threshold=0.05)
    occ = result.occluders
    assert len(occ) == 2
    assert [s.subset for s in result.subsets] == [(), (occ[0],), (occ[1],), occ]
    scores = [iou(s.refined_mask, painted.amodal[0]) for s in result.subsets]
    assert scores[3] > max(scores[1], scores[2]) and min(scores[1], scores[2]) > scores[0]
    others = found[occ[0]].mask | found[occ[1]].mask
    plain = result.subsets[0]
    np.testing.assert_array_equal(plain.eta, no_occlusion_indicator(found[i].mask, others))
    full = result.subsets[3]
    claimed = others & full.refined_mask
    assert claimed.sum() > 200  # occluder pixels the refined mask takes back
    assert full.eta[claimed].all() and not full.eta[others & ~full.refined_mask].any()
    assert plain.eta[claimed].sum() == 0
    assert plain.inpainted.shape[:2] == (result.crop_box[3] - result.crop_box[1],
                                         result.crop_box[2] - result.crop_box[0])
    capped = refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea"),
                                 iou_threshold=0.05, max_occluders=1)
    assert capped.occluders == occ[:1] and len(capped.subsets) == 2


def test_block_occluder_passes_the_default_threshold():
    layers = [syn.object_layer(0, "laptop", syn.bar_coverage(SHAPE, (160, 100), 120, 40)),
              syn.Layer(1, syn.person_rgb(2), syn.bar_coverage(SHAPE, (165, 100), 50, 70))]
    painted = syn.render_layers(SHAPE, layers, seed=9)
    found = SEGMENTER.detect(painted.image)
    i = _object_index(found, "laptop")
    result = refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea"))
    assert result.occluder_ious[0] > 0.3 and len(result.subsets) == 2
    gain = iou(result.subsets[1].refined_mask, painted.amodal[0]) - \
        iou(found[i].mask, painted.amodal[0])
    assert gain > 0.15


def test_subset_that_erases_the_object_is_skipped_with_a_reason(caplog):
    painted = bar_and_people("bench", (160, 140), 200, 24, 0.0, [160], seed=2)
    found = SEGMENTER.detect(painted.image)
    i = _object_index(found, "bench")
    j = 1 - i
    # A detector whose person mask swallowed the bench: removing it removes the bench too.
    greedy = Detection("person", found[j].score, found[j].bbox,
                       found[j].mask | dilate_mask(found[i].mask, 3))
    detections = [greedy, found[i]] if j == 0 else [found[i], greedy]
    with caplog.at_level("INFO", logger="recon.perception.refine"):
        result = refine_object_masks(painted.image, detections, i, SEGMENTER,
                                     make_inpainter("telea"), iou_threshold=0.05)
    skipped = result.subsets[1]
    assert not skipped.ok and skipped.refined_mask is None and skipped.eta is None
    assert "no 'bench' instance overlaps" in skipped.skip_reason
    assert "skipped" in caplog.text
    assert result.usable() == [result.subsets[0]]


def test_match_prefers_the_box_closest_to_the_original():
    def det(cat, box):
        mask = np.zeros((50, 60), bool)
        mask[box[1]:box[3], box[0]:box[2]] = True
        return Detection(cat, 0.9, tuple(float(v) for v in box), mask)

    found = [det("bench", (0, 0, 10, 10)), det("bench", (12, 10, 40, 30)),
             det("laptop", (10, 10, 30, 30)), det("bench", (10, 10, 20, 20))]
    best, best_iou = match_redetection(found, "bench", (10.0, 10.0, 30.0, 30.0), (5, 5, 65, 55),
                                       (60, 70))
    assert best.bbox == (17.0, 15.0, 45.0, 35.0)  # shifted by the crop corner (5, 5)
    assert best_iou == pytest.approx(13 * 15 / (400 + 28 * 20 - 13 * 15))  # beats 0.25
    assert best.mask.shape == (60, 70) and best.mask[15:35, 17:45].all()
    assert match_redetection(found, "bat", (10.0, 10.0, 30.0, 30.0), (0, 0, 60, 50),
                             (50, 60)) == (None, 0.0)


def test_cache_is_hit_on_the_second_call(tmp_path):
    painted = bar_and_people("surfboard", (160, 140), 260, 24, 2.0, [90, 225], seed=5)
    found = SEGMENTER.detect(painted.image)
    i = _object_index(found, "surfboard")
    cache = DiskCache(tmp_path / "cache")
    kwargs = dict(iou_threshold=0.05, cache=cache)
    first = refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea"),
                                **kwargs)
    assert (cache.hits, cache.misses) == (0, 3)
    second = refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea"),
                                 **kwargs)
    assert (cache.hits, cache.misses) == (3, 3)
    for a, b in zip(first.subsets, second.subsets, strict=True):
        np.testing.assert_array_equal(a.inpainted, b.inpainted)
        np.testing.assert_array_equal(a.refined_mask, b.refined_mask)
    refine_object_masks(painted.image, found, i, SEGMENTER, make_inpainter("telea", radius=3),
                        **kwargs)
    assert (cache.hits, cache.misses) == (3, 6)  # other params, other keys


def test_bad_inputs_are_named():
    painted = bar_and_people("surfboard", (160, 140), 220, 24, 0.0, [160], seed=1)
    found = SEGMENTER.detect(painted.image)
    inpainter = make_inpainter("telea")
    with pytest.raises(ReconError, match="object_index"):
        refine_object_masks(painted.image, found, 5, SEGMENTER, inpainter)
    small = [Detection(d.category, d.score, d.bbox, d.mask[:100]) for d in found]
    with pytest.raises(ReconError, match=r"detections\[0\]\.mask"):
        refine_object_masks(painted.image, small, 0, SEGMENTER, inpainter)
    with pytest.raises(ReconError, match="dilate"):
        refine_object_masks(painted.image, found, 0, SEGMENTER, inpainter, dilate=-1)


def test_file_only_detections_are_re_segmented_by_the_box_prompted_segmenter():
    """Detections read from a file cannot be re-run on an inpainted crop: the box-prompted
    segmenter re-segments the object there, seeded by its box and mask, and recovers the part
    of a bar that a person hid (the middle cases, where the hidden part lies inside the
    visible box)."""
    from recon.perception.redetect import redetector_for
    from recon.perception.refine import square_crop_box

    inpainter = make_inpainter("telea")
    for seed, name in enumerate(("middle", "middle-tilted-hard")):
        cat, centre, length, width, angle, xs, hard = CASES[name]
        painted = bar_and_people(cat, centre, length, width, angle, xs, seed, hard)
        found = SEGMENTER.detect(painted.image)  # stands in for a detector's results file
        i = _object_index(found, cat)
        crop = square_crop_box(found[i].bbox, SHAPE, 0.3)
        chosen = redetector_for("coco", found[i], crop)
        assert chosen.note and "box-prompted" in chosen.note
        assert redetector_for("colour_key", found[i], crop).note is None
        result = refine_object_masks(painted.image, found, i, chosen.detector, inpainter,
                                     iou_threshold=0.01)
        assert result.subsets[1].ok, result.subsets[1].skip_reason
        plain = iou(result.subsets[0].refined_mask, painted.amodal[0])
        refined = iou(result.subsets[1].refined_mask, painted.amodal[0])
        assert refined > plain + 0.05, (name, plain, refined)


def test_a_note_alike_for_every_object_is_said_once_per_process():
    from recon.pipeline_parts import first_time

    note = "a note no other test uses: every object alike"
    assert first_time(note) is True
    assert first_time(note) is False and first_time(note) is False
    assert first_time(note + " (another)") is True

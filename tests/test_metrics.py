"""Scene-level metrics: candidate pairs, E-metrics, availability, relative form, averaging."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from eval.metrics import (
    E_METRICS,
    METRIC_DESCRIPTIONS,
    METRIC_NAMES,
    average_over_images,
    score_scene,
    score_scene_detailed,
)
from eval.metrics.pairs import boxes_overlap, candidate_pairs, expand_box
from eval.metrics.raycast import RayMesh, depth_map
from eval.metrics.summary import relative
from recon.errors import ReconError
from recon.scene import Camera, Instance, Scene

CAMERA = Camera.default(160, 120)


def box_instance(iid, kind, extents, centre) -> Instance:
    mesh = trimesh.creation.box(extents=extents)
    return Instance(iid, kind, "person" if kind == "human" else "bench",
                    (mesh.vertices + centre).astype(np.float32), mesh.faces.astype(np.int64))


def silhouette(inst: Instance) -> np.ndarray:
    return np.isfinite(depth_map(RayMesh.from_arrays(inst.vertices, inst.faces), CAMERA))


def zbuffer_masks(instances: list[Instance]) -> None:
    """Give each instance its true visible mask (nearest surface wins)."""
    depths = np.stack([depth_map(RayMesh.from_arrays(i.vertices, i.faces), CAMERA)
                       for i in instances])
    nearest, covered = np.argmin(depths, axis=0), np.isfinite(depths.min(axis=0))
    for k, inst in enumerate(instances):
        inst.mask = covered & (nearest == k)


def colliding_then_apart() -> tuple[list[Instance], list[Instance]]:
    """Two people whose boxes interpenetrate (the initialisation, with true visible masks)
    and the same two with a moved 0.5 m nearer, apart (the result, the same detections)."""
    init = [box_instance("a", "human", [0.4, 0.4, 0.4], [0.0, 0.0, 3.0]),
            box_instance("b", "human", [0.6, 0.6, 0.6], [0.45, 0.0, 3.0])]
    zbuffer_masks(init)
    final = [box_instance("a", "human", [0.4, 0.4, 0.4], [0.0, 0.0, 2.5]),
             box_instance("b", "human", [0.6, 0.6, 0.6], [0.45, 0.0, 3.0])]
    for f, i in zip(final, init, strict=True):
        f.mask = i.mask  # the same detections
    return init, final


def front_and_back(kind_b="human") -> list[Instance]:
    """a at z = 3 in front of b at z = 4, their images overlapping, meshes apart."""
    return [box_instance("a", "human", [0.5, 0.8, 0.3], [0.0, 0.0, 3.0]),
            box_instance("b", kind_b, [0.6, 0.8, 0.3], [0.35, 0.0, 4.0])]


def test_every_metric_has_a_description():
    assert set(E_METRICS) <= set(METRIC_NAMES)
    assert all(METRIC_DESCRIPTIONS[k] for k in METRIC_NAMES)


def test_right_depth_order_scores_0_and_swapped_scores_100():
    right = front_and_back()
    zbuffer_masks(right)
    m = score_scene(Scene(CAMERA, right))
    assert m["n_pairs_H"] == 1 and m["n_contested_H"] > 50
    assert m["E_H-depth"] == 0.0 and m["E_H-col"] == 0.0
    # The masks claim b is in front where the two overlap: every contested pixel is wrong.
    swapped = front_and_back()
    sil_a, sil_b = silhouette(swapped[0]), silhouette(swapped[1])
    swapped[0].mask, swapped[1].mask = sil_a & ~sil_b, sil_b
    m = score_scene(Scene(CAMERA, swapped))
    assert m["E_H-depth"] == 100.0
    assert m["n_contested_H"] == (sil_a & sil_b).sum()


def test_human_object_pairs_use_their_own_family():
    instances = front_and_back(kind_b="object")
    zbuffer_masks(instances)
    m = score_scene(Scene(CAMERA, instances))
    assert (m["n_pairs_H"], m["n_pairs_HO"]) == (0, 1)
    assert m["E_HO-depth"] == 0.0 and m["E_HO-col"] == 0.0
    assert m["E_H-col"] is None and m["E_H-depth"] is None


def test_colliding_pair_is_counted_with_its_degree():
    instances = [box_instance("a", "human", [0.4, 0.4, 0.4], [0.0, 0.0, 3.0]),
                 box_instance("b", "human", [0.6, 0.6, 0.6], [0.45, 0.0, 3.0])]
    zbuffer_masks(instances)
    result = score_scene_detailed(Scene(CAMERA, instances))
    m = result.metrics
    assert m["E_H-col"] == 100.0 and m["n_colliding_H"] == 1
    assert m["H-pen_cm"] == pytest.approx(5.0, abs=0.5)
    assert m["H-pen_max_cm"] == pytest.approx(5.0, abs=0.5)
    assert m["H-vol_cm3"] == pytest.approx(5 * 40 * 40, rel=0.05)
    (pair,) = result.pairs
    assert (pair.a, pair.b, pair.family, pair.collides) == ("a", "b", "H", True)


def test_nothing_to_measure_is_none_not_zero():
    far_apart = [box_instance("a", "human", [0.3] * 3, [-1.0, 0.0, 3.0]),
                 box_instance("b", "human", [0.3] * 3, [1.0, 0.0, 3.0]),
                 box_instance("o", "object", [0.3] * 3, [0.0, 0.0, 3.0])]
    zbuffer_masks(far_apart)
    m = score_scene(Scene(CAMERA, far_apart))
    assert m["n_pairs_H"] == 0 and m["n_pairs_HO"] == 0
    for key in E_METRICS + ("H-pen_cm", "HO-vol_cm3", "PCDR", "E_H-col_rel"):
        assert m[key] is None


def test_depth_without_contested_pixels_is_none():
    # Touching images (boxes overlap after growth) but disjoint silhouettes.
    instances = [box_instance("a", "human", [0.3] * 3, [-0.16, 0.0, 3.0]),
                 box_instance("b", "human", [0.3] * 3, [0.16, 0.0, 3.0])]
    zbuffer_masks(instances)
    m = score_scene(Scene(CAMERA, instances))
    assert m["n_pairs_H"] == 1 and m["E_H-col"] == 0.0
    assert m["n_contested_H"] == 0 and m["E_H-depth"] is None


def test_candidate_pairs_come_from_the_grown_mask_boxes():
    assert expand_box((10, 10, 20, 30), 0.1) == pytest.approx((9.5, 9.0, 20.5, 31.0))
    assert boxes_overlap((0, 0, 10, 10), (9, 9, 20, 20))
    assert not boxes_overlap((0, 0, 10, 10), (10, 0, 20, 10))  # touching only
    instances = [box_instance(i, k, [0.2] * 3, [0.0, 0.0, 3.0]) for i, k in
                 [("h1", "human"), ("h2", "human"), ("h3", "human"), ("o", "object")]]
    masks = [(0, 0, 10, 10), (10, 0, 20, 10), (60, 60, 70, 70), (5, 5, 15, 15)]
    for inst, (x0, y0, x1, y1) in zip(instances, masks, strict=True):
        inst.mask = np.zeros((CAMERA.height, CAMERA.width), bool)
        inst.mask[y0:y1, x0:x1] = True
    pairs = candidate_pairs(Scene(CAMERA, instances), box_expansion=0.1)
    assert [(p.a, p.b, p.family) for p in pairs] == [("h1", "h2", "H"), ("h1", "o", "HO"),
                                                     ("h2", "o", "HO")]
    assert len(candidate_pairs(Scene(CAMERA, instances), box_expansion=0.0)) == 2


def test_relative_form_against_the_initial_scene():
    assert relative(25.0, 50.0) == 50.0
    assert relative(10.0, 0.0) is None and relative(None, 5.0) is None
    assert relative(3.0, None) is None
    init, final = colliding_then_apart()
    m = score_scene(Scene(CAMERA, final), init=Scene(CAMERA, init))
    assert m["E_H-col_init"] == 100.0 and m["E_H-col"] == 0.0 and m["E_H-col_rel"] == 0.0
    assert m["H-vol_cm3_rel"] == 0.0
    # The initial scene has no depth error: relative depth error is not available.
    assert m["E_H-depth_init"] == 0.0 and m["E_H-depth_rel"] is None
    assert m["E_HO-col_rel"] is None


def test_cached_scoring_is_scoring_and_a_changed_scene_is_scored_again(tmp_path):
    from eval.metrics.score import score_scene_cached
    from recon.cache import DiskCache

    init, final = colliding_then_apart()
    cache = DiskCache(tmp_path)
    plain = score_scene(Scene(CAMERA, final), gt=Scene(CAMERA, init), init=Scene(CAMERA, init))
    first = score_scene_cached(Scene(CAMERA, final), Scene(CAMERA, init), Scene(CAMERA, init),
                               cache)
    assert (cache.hits, cache.misses) == (0, 2)  # the result with its truth, the init alone
    again = score_scene_cached(Scene(CAMERA, final), Scene(CAMERA, init), Scene(CAMERA, init),
                               cache)
    assert (cache.hits, cache.misses) == (2, 2)
    assert first == plain and again == plain
    assert plain["E_H-col"] == 0.0 and plain["E_H-col_init"] == 100.0
    # one vertex moved, one mask pixel changed: scored again, not served
    final[0].vertices = final[0].vertices + np.float32([0.0, 0.0, 0.45])
    moved = score_scene_cached(Scene(CAMERA, final), init=Scene(CAMERA, init), cache=cache)
    assert cache.misses == 3 and moved["E_H-col"] == 100.0
    final[1].mask = final[1].mask.copy()
    final[1].mask[0, 0] = not final[1].mask[0, 0]
    score_scene_cached(Scene(CAMERA, final), init=Scene(CAMERA, init), cache=cache)
    assert cache.misses == 4


def test_average_over_images_skips_unavailable_values():
    avg = average_over_images([
        {"E_H-col": 50.0, "E_H-depth": None, "n_pairs_H": 2},
        {"E_H-col": 100.0, "E_H-depth": 20.0, "n_pairs_H": 1},
        {"E_H-col": None, "E_H-depth": None, "n_pairs_H": 0},
    ])
    assert avg["E_H-col"] == 75.0 and avg["n_images_E_H-col"] == 2
    assert avg["E_H-depth"] == 20.0 and avg["n_images_E_H-depth"] == 1
    assert avg["n_pairs_H"] == 3 and avg["n_images"] == 3
    assert average_over_images([{"E_HO-col": None}])["E_HO-col"] is None


def test_bad_in_memory_scene_raises_recon_error():
    inst = box_instance("a", "human", [0.3] * 3, [0.0, 0.0, 3.0])
    inst.mask = np.zeros((10, 10), bool)
    with pytest.raises(ReconError, match="mask"):
        score_scene(Scene(CAMERA, [inst]))
    inst = box_instance("a", "human", [0.3] * 3, [0.0, 0.0, 3.0])
    inst.faces = inst.faces + 100
    with pytest.raises(ReconError, match="faces"):
        score_scene(Scene(CAMERA, [inst]))


def test_instances_without_masks_pair_by_bbox_and_skip_depth():
    instances = [box_instance("a", "human", [0.4, 0.4, 0.4], [0.0, 0.0, 3.0]),
                 box_instance("b", "human", [0.6, 0.6, 0.6], [0.45, 0.0, 3.0])]
    instances[0].bbox, instances[1].bbox = (60, 40, 90, 80), (85, 40, 120, 80)
    result = score_scene_detailed(Scene(CAMERA, instances))
    assert result.metrics["n_pairs_H"] == 1 and result.metrics["E_H-col"] == 100.0
    assert result.metrics["E_H-depth"] is None and result.pairs[0].contested is None
    instances[1].bbox = (100, 40, 120, 80)
    assert score_scene(Scene(CAMERA, instances))["n_pairs_H"] == 0

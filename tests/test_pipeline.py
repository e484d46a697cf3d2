"""One scene end to end through the pipeline, and stage results shared through the cache."""

from __future__ import annotations

import numpy as np

from eval import metrics
from recon.cache import DiskCache
from recon.config import compose_config
from recon.pipeline import load_scene_input, reconstruct_scene


def test_a_cached_rerun_gives_the_same_scene_without_optimising(occluded_suite, tmp_path):
    cfg = compose_config(["tracker=none", "method.humans.iterations=5",
                          "method.joint.iterations=5", "method.objects.hypotheses=8",
                          "method.objects.iterations=5"])
    inp = load_scene_input(occluded_suite[0])
    cache = DiskCache(tmp_path)
    first = reconstruct_scene(inp, cfg, cache=cache)
    second = reconstruct_scene(inp, cfg, cache=cache)
    names = [s.name for s in first.stages]
    assert names == ["detect", "place_humans", "objects", "humans", "joint"]
    again = {s.name: s for s in second.stages}
    assert again["joint"].meta.get("cached") and again["humans"].meta.get("cached")
    assert again["joint"].history == {s.name: s for s in first.stages}["joint"].history
    for a, b in zip(first.result.instances, second.result.instances, strict=True):
        assert a.id == b.id and np.array_equal(a.vertices, b.vertices)
    # the result is a scene the metrics score, with the people matched to the ground truth
    scores = metrics.score_scene(second.result, gt=inp.gt, init=second.init)
    assert scores["n_matched"] == len(inp.gt.instances)


def test_changed_settings_miss_the_cache(occluded_suite, tmp_path):
    base = ["tracker=none", "method.humans.iterations=3", "method.joint.iterations=3",
            "method.objects.hypotheses=4", "method.objects.iterations=3"]
    inp = load_scene_input(occluded_suite[0])
    cache = DiskCache(tmp_path)
    reconstruct_scene(inp, compose_config(base), cache=cache)
    other = reconstruct_scene(inp, compose_config([*base, "method.joint.weights.ho_depth=1"]),
                              cache=cache)
    stages = {s.name: s for s in other.stages}
    assert stages["humans"].meta.get("cached")  # the human stage does not see joint weights
    assert not stages["joint"].meta.get("cached")

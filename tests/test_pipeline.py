"""One scene end to end through the pipeline, and stage results shared through the cache."""

from __future__ import annotations

import numpy as np
import pytest

from eval import metrics
from recon.cache import DiskCache
from recon.config import compose_config
from recon.pipeline import load_scene_input, reconstruct_scene


def test_a_cached_rerun_gives_the_same_scene_without_optimising(occluded_suite, tmp_path):
    cfg = compose_config(["tracker=none", "method.humans.iterations=5",
                          "method.joint.iterations=5", "method.objects.search.hypotheses=8",
                          "method.objects.search.iterations=5"])
    inp = load_scene_input(occluded_suite[0])
    cache = DiskCache(tmp_path)
    first = reconstruct_scene(inp, cfg, cache=cache)
    second = reconstruct_scene(inp, cfg, cache=cache)
    names = [s.name for s in first.stages]
    assert names == ["detect", "place_humans", "objects", "ground", "humans", "joint"]
    again = {s.name: s for s in second.stages}
    assert again["joint"].meta.get("cached") and again["humans"].meta.get("cached")
    assert again["joint"].history == {s.name: s for s in first.stages}["joint"].history
    for a, b in zip(first.result.instances, second.result.instances, strict=True):
        assert a.id == b.id and np.array_equal(a.vertices, b.vertices)
    # the result is a scene the metrics score, with the people matched to the ground truth
    scores = metrics.score_scene(second.result, gt=inp.gt, init=second.init)
    assert scores["n_matched"] == len(inp.gt.instances)


def test_each_object_names_the_people_its_chosen_subset_removed(occluded_suite):
    """The people among an object's removed occluders (detection indices) by their ids, as
    the joint stage's occluder order reads them; the result scene records them too."""
    from recon.pipeline_parts import detect, match_people

    cfg = compose_config(["tracker=none", "method.humans.enabled=false",
                          "method.joint.enabled=false", "method.objects.search.hypotheses=8",
                          "method.objects.search.iterations=5"])
    removed_people = 0
    for folder in occluded_suite:
        inp = load_scene_input(folder)
        out = reconstruct_scene(inp, cfg)
        person_of = {k: h for h, k in match_people(inp.humans, detect(inp, cfg)).items()}
        for fit in out.object_fits:
            assert fit.occluders == tuple(person_of[j] for j in fit.subset if j in person_of)
            removed_people += len(fit.occluders)
            meta = next(i.meta for i in out.result.instances if i.id == fit.id)
            assert meta["occluders"] == list(fit.occluders)
    assert removed_people > 0  # the scenes have objects seen through people


def test_changed_settings_miss_the_cache(occluded_suite, tmp_path):
    base = ["tracker=none", "method.humans.iterations=3", "method.joint.iterations=3",
            "method.objects.search.hypotheses=4", "method.objects.search.iterations=3"]
    inp = load_scene_input(occluded_suite[0])
    cache = DiskCache(tmp_path)
    reconstruct_scene(inp, compose_config(base), cache=cache)
    changed = compose_config([*base, "method.extras.pair_depth.ho_depth=1"])
    other = reconstruct_scene(inp, changed, cache=cache)
    stages = {s.name: s for s in other.stages}
    assert stages["humans"].meta.get("cached")  # the human stage does not see joint weights
    assert not stages["joint"].meta.get("cached")


@pytest.mark.parametrize("method", ["ours", "phosa"])
def test_the_method_never_reads_the_ground_truth(occluded_suite, tmp_path, method):
    """One scene with and without its gt/ folder: the same result files, byte for byte, and
    the same loss histories."""
    import shutil

    from recon.scene_io import write_scene

    quick = {"ours": ["method.humans.iterations=4", "method.joint.iterations=4",
                      "method.objects.search.hypotheses=4", "method.objects.search.iterations=3"],
             "phosa": ["method.joint.iterations=4", "method.objects.search.hypotheses=8",
                       "method.objects.search.batch=4", "method.objects.search.iterations=3"]}
    cfg = compose_config([f"method={method}", "tracker=none", *quick[method]])
    blind = tmp_path / "blind" / occluded_suite[0].name
    shutil.copytree(occluded_suite[0], blind)
    shutil.rmtree(blind / "gt")
    runs = {}
    for label, folder in (("with_gt", occluded_suite[0]), ("without_gt", blind)):
        inp = load_scene_input(folder)
        assert (inp.gt is None) == (label == "without_gt")
        out = reconstruct_scene(inp, cfg)
        for which, scene in (("init", out.init), ("result", out.result)):
            write_scene(scene, tmp_path / label / which)
        runs[label] = {s.name: s.history for s in out.stages}
    files = sorted(p.relative_to(tmp_path / "with_gt")
                   for p in (tmp_path / "with_gt").rglob("*") if p.is_file())
    assert any(f.suffix == ".ply" for f in files) and any(f.name == "scene.json" for f in files)
    for f in files:
        assert (tmp_path / "with_gt" / f).read_bytes() == \
            (tmp_path / "without_gt" / f).read_bytes(), f
    assert runs["with_gt"] == runs["without_gt"]

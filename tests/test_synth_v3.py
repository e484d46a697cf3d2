"""synth-v3: synth-v2's scenes with every object at a real adult size, labelled as such."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from synth_support import assert_close, scene_summary

from recon.data.generate import generate_suite
from recon.data.synth import KINDS, SETTINGS, SYNTH_V2, SYNTH_V3
from recon.objects import load_library
from recon.objects.sizes import ADULT_SIZES
from recon.scene_io import read_scene

V2_REFERENCE = Path(__file__).parent / "data" / "synth_v2_reference.json"


@pytest.fixture(scope="module")
def suite(tmp_path_factory, body_model):
    out = tmp_path_factory.mktemp("v3")
    return generate_suite(out, seed=22, count=len(KINDS), kind=None, model=body_model,
                          library=load_library(), version="v3")


def _canonical_size(inst) -> float:
    """The object's longest dimension in its own frame: the written pose undone."""
    rot = np.asarray(inst.meta["rotation"])
    t = np.asarray(inst.meta["translation"])
    canon = (np.asarray(inst.vertices, float) - t) @ rot / inst.meta["scale"]
    return float(inst.meta["scale"] * np.ptp(canon, axis=0).max())


def test_settings_differ_from_synth_v2_only_in_object_sizes():
    from dataclasses import fields

    assert SETTINGS["v3"] is SYNTH_V3
    differ = {f.name for f in fields(SYNTH_V3)
              if getattr(SYNTH_V3, f.name) != getattr(SYNTH_V2, f.name)}
    assert differ == {"version", "object_sizes"}
    assert SYNTH_V3.v2  # synth-v2's scene model


def test_objects_are_adult_sized_shapes(suite):
    sizes = []
    for folder in suite:
        gt = read_scene(folder / "gt")
        assert gt.meta["suite_version"] == "synth-v3"
        for inst in gt.objects():
            d = ADULT_SIZES[inst.category]
            size = _canonical_size(inst)
            assert d.low - 1e-4 <= size <= d.high + 1e-4, (folder.name, inst.category, size)
            assert inst.meta["exemplar"].startswith(f"{inst.category}/v3-")
            sizes.append(size)
    assert sizes


def test_a_scene_without_objects_is_synth_v2s(suite):
    """Only object sizes differ: the first scene (people only, drawn from the same seed as
    synth-v2's) says exactly what synth-v2's says."""
    reference = json.loads(V2_REFERENCE.read_text())
    first = suite[0]
    assert not read_scene(first / "gt").objects()
    assert_close(scene_summary(first), reference[first.name], first.name)

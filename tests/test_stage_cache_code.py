"""A cached stage is keyed by the sources it runs (its import closure), so an edit to one
stage keeps the others' results; arrays in a key are hashed by their bytes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from recon.cache import content_key
from recon.stage_cache import STAGE_MODULES, import_closure, parts_key, stage_code_version


def _names(files) -> set[str]:
    return {str(Path(f)).split("recon/", 1)[1] for f in files}


def test_the_object_fits_do_not_depend_on_the_joint_or_human_stage():
    fits = _names(import_closure(STAGE_MODULES["object_fits"]))
    assert {"optimize/objects.py", "optimize/pose_search.py", "render/raster_warp.py",
            "losses/silhouette.py", "scene.py", "__init__.py"} <= fits
    assert not fits & {"optimize/joint.py", "optimize/joint_loss.py", "optimize/humans.py",
                       "pipeline.py", "pipeline_parts.py", "extras/ground_support.py"}


def test_the_human_stage_does_not_run_the_joint_stage_module():
    humans = _names(import_closure(STAGE_MODULES["humans"]))
    assert {"optimize/humans.py", "optimize/joint_loss.py", "losses/collision.py"} <= humans
    assert "optimize/joint.py" not in humans and "optimize/objects.py" not in humans
    joint = _names(import_closure(STAGE_MODULES["joint"]))
    assert {"optimize/joint.py", "optimize/near_person.py", "extras/ground_support.py"} <= joint


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "toy"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from toy import unrelated\n")
    (pkg / "a.py").write_text("def f():\n    from toy.sub import b\n    return b.g()\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "b.py").write_text("from . import c\nimport numpy\n\ndef g():\n"
                                      "    return c.h()\n")
    (pkg / "sub" / "c.py").write_text("def h():\n    return 1\n")
    (pkg / "unrelated.py").write_text("X = 1\n")
    (pkg / "names.py").write_text("from toy.sub import c as renamed\n")
    return pkg


def test_the_closure_follows_lazy_and_relative_imports_and_nothing_else(tmp_path):
    pkg = _package(tmp_path)
    got = {str(p.relative_to(pkg)) for p in import_closure("toy.a", pkg)}
    # a's lazy import of b, b's relative import of c, the packages' __init__ files on the
    # way; not numpy (another package) and not what toy/__init__.py imports
    assert got == {"a.py", "sub/b.py", "sub/c.py", "__init__.py", "sub/__init__.py"}
    got = {str(p.relative_to(pkg)) for p in import_closure("toy.names", pkg)}
    assert got == {"names.py", "sub/c.py", "__init__.py", "sub/__init__.py"}


def test_every_cached_stage_has_a_code_version_and_they_differ():
    versions = {stage: stage_code_version(stage) for stage in STAGE_MODULES}
    assert len(set(versions.values())) == len(versions)
    assert all(len(v) == 16 for v in versions.values())


def test_part_arrays_are_hashed_by_their_bytes_not_an_elided_repr():
    ids = np.arange(5000)
    changed = ids.copy()
    changed[2500] = -1  # in the middle: str() of the array elides it
    assert str(ids) == str(changed)
    assert content_key(*parts_key({"hand": ids})) != content_key(*parts_key({"hand": changed}))

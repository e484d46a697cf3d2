"""The exemplar library: valid closed meshes at the typical adult size, in the documented
frame."""

import numpy as np
import pytest
import trimesh

from recon.categories import BODY_PARTS, CATEGORIES, OBJECT_CATEGORIES
from recon.errors import ReconError
from recon.objects import build_library, load_library

MAX_FACES = 2000


@pytest.fixture(scope="module")
def lib():
    return load_library()


def test_every_category_has_two_exemplars(lib):
    assert lib.categories == OBJECT_CATEGORIES
    for category in OBJECT_CATEGORIES:
        exemplars = lib.exemplars(category)
        assert len(exemplars) >= 2
        assert all(ex.category == category for ex in exemplars)
        assert all(ex.name.startswith(category + "/") for ex in exemplars)
    assert len(set(lib.names)) == len(lib.names)


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_meshes_are_closed_outward_and_light(lib, category):
    for ex in lib.exemplars(category):
        assert ex.vertices.dtype == np.float32 and ex.vertices.shape[1] == 3
        assert ex.faces.dtype == np.int64 and ex.faces.shape[1] == 3
        assert len(ex.faces) <= MAX_FACES, ex.name
        mesh = ex.to_trimesh()
        assert mesh.is_watertight, ex.name
        assert mesh.is_winding_consistent, ex.name
        assert mesh.volume > 0, ex.name  # outward winding
        assert len(mesh.split(only_watertight=False)) == 1, ex.name  # one piece
        # A point far outside has winding number 0, and the outward normals of the
        # faces seen from +z far away point toward it.
        assert not mesh.contains([[0.0, 0.0, 10.0]])[0]


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_sizes_are_real_and_frame_is_centred(lib, category):
    lo, hi = lib.size_range(category)
    for ex in lib.exemplars(category):
        assert lo <= ex.longest_dimension <= hi, (ex.name, ex.longest_dimension)
        vmin, vmax = ex.vertices.min(axis=0), ex.vertices.max(axis=0)
        np.testing.assert_allclose(vmin + vmax, 0.0, atol=1e-6)
        assert ex.ground_y == pytest.approx(ex.extents[1] / 2, abs=1e-6)


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_parts_anchors_and_contacts_are_consistent(lib, category):
    allowed = set(CATEGORIES[category].body_parts)
    for ex in lib.exemplars(category):
        assert ex.contacts, ex.name
        for part, ids in ex.parts.items():
            assert ids.dtype == np.int64 and len(ids) > 0, (ex.name, part)
            assert np.all(np.diff(ids) > 0) and 0 <= ids[0] and ids[-1] < len(ex.vertices)
            anchor = ex.part_anchors[part]
            assert anchor.shape == (3,)
            points = ex.vertices[ids]
            lo, hi = points.min(axis=0) - 1e-3, points.max(axis=0) + 1e-3
            assert np.all((anchor >= lo) & (anchor <= hi)), (ex.name, part, anchor)
        assert set(ex.part_anchors) == set(ex.parts)
        for part, bodies in ex.contacts.items():
            assert part in ex.parts
            assert bodies and set(bodies) <= set(BODY_PARTS)
            assert set(bodies) <= allowed, (ex.name, part, bodies)


def test_arrays_are_read_only(lib):
    ex = lib.get("bicycle/road")
    with pytest.raises(ValueError):
        ex.vertices[0, 0] = 1.0
    with pytest.raises(ValueError):
        ex.parts["seat"][0] = 0


def test_build_is_deterministic_and_cached(lib):
    again = build_library()
    for name in lib.names:
        a, b = lib.get(name), again.get(name)
        assert np.array_equal(a.vertices, b.vertices), name
        assert np.array_equal(a.faces, b.faces), name
        assert a.parts.keys() == b.parts.keys()
        assert all(np.array_equal(a.parts[k], b.parts[k]) for k in a.parts)
        assert all(np.array_equal(a.part_anchors[k], b.part_anchors[k]) for k in a.parts)
    assert load_library() is lib


def test_unknown_names_list_the_valid_ones(lib):
    with pytest.raises(ReconError, match=r"'category' is 'car'.*bicycle.*tennis_racket"):
        lib.exemplars("car")
    with pytest.raises(ReconError, match=r"'category' is 'tennis'"):
        lib.scale_prior("tennis")
    with pytest.raises(ReconError, match=r"'category' is 'sofa'.*bench"):
        lib.size_range("sofa")
    with pytest.raises(ReconError, match=r"'exemplar' is 'bicycle/tandem'.*bicycle/road"):
        lib.get("bicycle/tandem")


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_scale_priors_are_centred_on_the_typical_size(lib, category):
    """s = 1 is the typical adult size for every exemplar; the spread is the real one
    (figures and sources: recon.objects.sizes; the checks against the benchmark's draws:
    tests/test_object_sizes.py)."""
    prior = lib.scale_prior(category)
    assert prior.mean == 1.0
    assert 0.0 < prior.std < 0.2
    lo, hi = lib.size_range(category)
    typical = lib.size_prior(category).typical
    assert lo < typical < hi
    # no wider than the range allows: a uniform spread over it in log size
    assert prior.std <= np.log(hi / lo) / np.sqrt(12)


def test_to_trimesh_is_a_copy(lib):
    ex = lib.get("bench/park")
    mesh = ex.to_trimesh()
    assert isinstance(mesh, trimesh.Trimesh)
    mesh.vertices[0] += 1.0
    assert not np.allclose(mesh.vertices[0], ex.vertices[0])

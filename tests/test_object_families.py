"""Ground-truth object families: valid meshes with the library's parts, real-world sizes, and
shapes measurably away from every library exemplar."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial import distance_matrix

from recon.categories import OBJECT_CATEGORIES
from recon.data.actors import place_object
from recon.data.object_families import SIZES, draw_object, draw_size
from recon.data.shape_distance import (
    axis_rotations,
    chamfer,
    exemplar_distance,
    surface_samples,
)
from recon.errors import ReconError
from recon.objects import load_library
from recon.objects.exemplar import Exemplar
from recon.objects.shapes import rotation_about_axis

# Smallest distance (fraction of the object's size) over the ten seeded draws of each
# category. The measure gives at most 0.002 for a library exemplar against itself
# (test_identical_shapes_are_at_distance_zero); the library's own two exemplars of a
# category are 0.001-0.03 apart. Bats are round rods millimetres apart: with the library's
# youth bat stretched to the adult length, the closest draw is 0.0012 away.
MIN_DISTANCE = {"bat": 0.001, "bench": 0.01, "bicycle": 0.003, "laptop": 0.004,
                "motorcycle": 0.008, "skateboard": 0.003, "surfboard": 0.0015,
                "tennis_racket": 0.001}
MIN_LOG_SIZE_SPREAD = {c: 0.15 for c in OBJECT_CATEGORIES} | {"tennis_racket": 0.145}


@pytest.fixture(scope="module")
def library():
    return load_library()


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_draws_are_valid_meshes_with_the_library_parts(library, category):
    for seed in range(4):
        ex = draw_object(category, np.random.default_rng(seed))
        mesh = ex.to_trimesh()
        assert mesh.is_watertight and mesh.is_winding_consistent
        assert mesh.volume > 0  # outward-wound
        assert re.fullmatch(rf"{category}/v2-[0-9a-f]{{8}}", ex.name)
        assert ex.category == category
        # The parts of a library exemplar of the category (benches: with or without back).
        same = [r for r in library.exemplars(category) if set(r.parts) == set(ex.parts)]
        assert same, sorted(ex.parts)
        reference = same[0]
        assert ex.contacts == reference.contacts
        assert set(ex.part_anchors) == set(reference.part_anchors)
        lo, hi = ex.vertices.min(0), ex.vertices.max(0)
        assert np.allclose((lo + hi) / 2, 0.0, atol=1e-5)  # origin at the box centre
        for part, ids in ex.parts.items():
            assert len(ids) > 0
            anchor = ex.part_anchors[part]
            assert np.all(anchor >= lo - 1e-4) and np.all(anchor <= hi + 1e-4)
        assert ex.ground_y == pytest.approx(float(hi[1]))


@pytest.mark.parametrize("category", ["bicycle", "bench", "skateboard", "laptop", "bat"])
def test_templates_can_place_a_draw(category):
    ex = draw_object(category, np.random.default_rng(5))
    actor = place_object(ex, "o0", 0.4)
    assert actor.vertices[:, 1].max() == pytest.approx(0.0, abs=1e-6)  # on the ground
    for part in ex.parts:
        assert actor.part_points(part).shape[1] == 3


def test_draws_are_deterministic_and_differ_between_seeds():
    a = draw_object("motorcycle", np.random.default_rng(3))
    b = draw_object("motorcycle", np.random.default_rng(3))
    c = draw_object("motorcycle", np.random.default_rng(4))
    assert a.name == b.name and np.array_equal(a.vertices, b.vertices)
    assert a.name != c.name


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_sizes_spread_within_physical_bounds(category):
    bounds = SIZES[category]
    rng = np.random.default_rng(11)
    sizes = np.array([draw_size(category, rng) for _ in range(2000)])
    assert sizes.min() >= bounds.low and sizes.max() <= bounds.high
    assert np.log(sizes).std() >= MIN_LOG_SIZE_SPREAD[category]
    assert np.median(sizes) == pytest.approx(bounds.typical, rel=0.08)
    # The object is built at the drawn size (the size is the first draw).
    ex = draw_object(category, np.random.default_rng(2))
    assert ex.longest_dimension == pytest.approx(draw_size(category, np.random.default_rng(2)),
                                                 rel=1e-5)


def test_unknown_category_is_a_clear_error():
    with pytest.raises(ReconError, match="category.*'chair'"):
        draw_object("chair", np.random.default_rng(0))


def test_chamfer_matches_a_brute_force_reference():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(60, 3)), rng.normal(size=(80, 3)) + 0.3
    d = distance_matrix(a, b)
    assert chamfer(a, b) == pytest.approx(0.5 * (d.min(1).mean() + d.min(0).mean()))


def test_surface_samples_lie_on_the_mesh():
    box = load_library().get("bench/backless")
    pts = surface_samples(box.vertices, box.faces, 500, np.random.default_rng(1))
    dist = np.abs(box.to_trimesh().nearest.signed_distance(pts))
    assert dist.max() < 1e-5


def test_axis_rotations_are_the_24_proper_ones():
    rots = axis_rotations()
    assert len({tuple(r.ravel()) for r in rots}) == 24
    assert all(np.allclose(r @ r.T, np.eye(3)) and np.isclose(np.linalg.det(r), 1) for r in rots)


def _moved_copy(ex: Exemplar, rotation: np.ndarray, scale: float, name: str) -> Exemplar:
    vertices = (scale * np.asarray(ex.vertices, np.float64) @ rotation.T + [0.3, -0.2, 1.0])
    return Exemplar(name, ex.category, vertices.astype(np.float32), ex.faces, ex.parts,
                    ex.part_anchors, ex.contacts, ex.description)


@pytest.mark.parametrize("name", ["bicycle/road", "laptop/15in", "tennis_racket/adult"])
def test_identical_shapes_are_at_distance_zero(library, name):
    """A library exemplar turned by an arbitrary rotation (off the start grid), scaled and
    moved is found at (almost) zero distance: the fit recovers rotation and scale."""
    ex = library.get(name)
    turn = rotation_about_axis((0.3, 1.0, -0.4), 131.0)
    moved = _moved_copy(ex, turn, 1.37, ex.name)
    assert exemplar_distance(ex, library) < 0.002
    assert exemplar_distance(moved, library) < 0.002


def test_a_stretched_exemplar_is_measurably_away(library):
    """Stretching one axis by 30 % cannot be undone by a similarity: the distance grows."""
    ex = library.get("bench/backless")
    stretched = _moved_copy(ex, np.diag([1.0, 1.3, 1.0]), 1.0, "bench/stretched")
    assert exemplar_distance(stretched, library) > 0.01


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_draws_are_not_library_exemplars(library, category):
    distances = [exemplar_distance(draw_object(category, np.random.default_rng(seed)), library)
                 for seed in range(10)]
    assert min(distances) >= MIN_DISTANCE[category]

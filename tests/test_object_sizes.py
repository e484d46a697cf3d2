"""Real adult sizes: the cited ranges, the benchmark's synth-v3 draws within them, the library's
prior equal to their distribution, exemplars at the typical size."""

from __future__ import annotations

import math

import numpy as np
import pytest

from recon.categories import OBJECT_CATEGORIES
from recon.data.object_families import ADULT_SIZES as DRAWN
from recon.data.object_families import draw_object, draw_size
from recon.errors import ReconError
from recon.objects import load_library
from recon.objects.sizes import ADULT_SIZES, SizeDistribution

INCH = 0.0254
# The adult ranges as the sources state them (longest dimension, metres): ITF Rules of Tennis
# appendix II (29 in at most; adult rackets from 27 in), MLB rule 3.02(a) and bat makers'
# adult sizes (31-35 in), surfboards 5'8" to 10 ft, decks 31-33 in (78-84 cm), adult bicycles
# about 1.7-1.8 m, benches 4-6 ft, laptops 13-17 in (0.29-0.41 m wide), motorcycles about
# 2.0-2.2 m (1.9-2.4 m at the extremes).
CITED = {"tennis_racket": (27 * INCH, 29 * INCH), "bat": (31 * INCH, 35 * INCH),
         "surfboard": (1.70, 10 * 12 * INCH), "skateboard": (0.78, 0.84),
         "bicycle": (1.60, 1.90), "bench": (4 * 12 * INCH, 6 * 12 * INCH),
         "laptop": (0.29, 0.41), "motorcycle": (1.90, 2.40)}
SAMPLES = 4000


@pytest.fixture(scope="module")
def library():
    return load_library()


@pytest.fixture(scope="module")
def drawn() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {c: np.array([draw_size(c, rng, "v3") for _ in range(SAMPLES)])
            for c in OBJECT_CATEGORIES}


def test_the_table_holds_the_cited_ranges():
    assert set(ADULT_SIZES) == set(OBJECT_CATEGORIES) == set(DRAWN)
    for category, (low, high) in CITED.items():
        d = ADULT_SIZES[category]
        assert d.low == pytest.approx(low, abs=2e-3) and d.high == pytest.approx(high, abs=2e-3)
        assert d.low < d.median < d.high, category
        assert (DRAWN[category].low, DRAWN[category].high) == (d.low, d.high)


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_synth_v3_sizes_lie_in_the_adult_range(drawn, category):
    d = ADULT_SIZES[category]
    sizes = drawn[category]
    assert sizes.min() >= d.low and sizes.max() <= d.high
    # the draws spread over the range, not into one corner (rackets longer than 28 in are rare)
    assert np.quantile(sizes, 0.02) < d.low + 0.25 * (d.high - d.low)
    assert np.quantile(sizes, 0.98) > d.low + 0.5 * (d.high - d.low)
    for seed in range(3):
        ex = draw_object(category, np.random.default_rng(seed), "v3")
        assert d.low - 1e-5 <= ex.longest_dimension <= d.high + 1e-5
        assert ex.name.startswith(f"{category}/v3-")


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_the_prior_is_the_drawn_distribution(library, drawn, category):
    logs = np.log(drawn[category])
    size = library.size_prior(category)
    assert size is ADULT_SIZES[category]
    # mean within four standard errors, spread within 5 %
    assert size.log_mean == pytest.approx(logs.mean(), abs=4 * logs.std() / math.sqrt(SAMPLES))
    assert size.log_std == pytest.approx(logs.std(), rel=0.05)
    prior = library.scale_prior(category)
    assert prior.mean == 1.0 and prior.std == size.log_std
    # no wider than the range allows: a uniform spread over it in log size
    assert size.log_std <= math.log(size.high / size.low) / math.sqrt(12)
    assert library.size_range(category) == (size.low, size.high)


def test_truncated_moments_match_a_numerical_integral():
    d = SizeDistribution(1.2, 1.5, 1.83, 0.15)
    x = np.linspace(math.log(d.low), math.log(d.high), 200001)
    w = np.exp(-0.5 * ((x - math.log(d.median)) / d.sigma) ** 2)
    mean = (x * w).sum() / w.sum()
    std = math.sqrt(((x - mean) ** 2 * w).sum() / w.sum())
    assert d.log_mean == pytest.approx(mean, abs=1e-6)
    assert d.log_std == pytest.approx(std, rel=1e-5)
    wide = SizeDistribution(1e-3, 1.0, 1e3, 0.2)  # bounds 35 sigma away: the plain log-normal
    assert wide.log_mean == pytest.approx(0.0, abs=1e-12) and wide.log_std == pytest.approx(0.2)
    assert wide.typical == pytest.approx(1.0)


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_exemplars_are_shapes_at_the_typical_size(library, category):
    typical = library.size_prior(category).typical
    for ex in library.exemplars(category):
        assert ex.longest_dimension == pytest.approx(typical, rel=0.01), ex.name
        assert ex.longest_dimension == pytest.approx(typical, rel=1e-5), ex.name
    # the nominal builds are kept (synth-v1 draws them) and differ only by a scale
    for ex, built in zip(library.exemplars(category), library.built_exemplars(category),
                         strict=True):
        factor = typical / built.longest_dimension
        if category in ("bench", "bat"):  # stretched along the long axis, x
            factor = np.array([factor, 1.0, 1.0])
        assert ex.name == built.name
        np.testing.assert_allclose(ex.vertices, built.vertices * factor, atol=1e-6)
        for part, anchor in ex.part_anchors.items():
            np.testing.assert_allclose(anchor, built.part_anchors[part] * factor, atol=1e-6)


def test_nominal_builds_keep_their_sizes(library):
    built = {ex.name: ex.longest_dimension for c in OBJECT_CATEGORIES
             for ex in library.built_exemplars(c)}
    assert built["bat/adult"] == pytest.approx(0.84, abs=1e-3)
    assert built["tennis_racket/junior"] == pytest.approx(0.585, abs=1e-3)
    assert built["surfboard/longboard"] == pytest.approx(2.74, abs=1e-3)


def test_resized_exemplars_keep_real_proportions(library):
    """A bench's seat stays at 0.45 m and a bat's barrel within the rule (stretched along
    their length); two-wheelers keep real wheels and seat heights (scaled uniformly)."""
    for ex in library.exemplars("bench"):
        assert ex.ground_y - ex.part_anchors["seat"][1] == pytest.approx(0.45, abs=0.01)
    for ex in library.exemplars("bat"):
        assert max(ex.extents[1], ex.extents[2]) <= 2.61 * INCH, ex.name
    for category in ("bicycle", "motorcycle"):
        for ex in library.exemplars(category):
            for wheel in ("front_wheel", "rear_wheel"):
                span = np.ptp(ex.vertices[ex.parts[wheel]], axis=0)
                assert 0.55 < span[1] < 0.75, (ex.name, wheel, span)
            assert 0.6 < ex.ground_y - ex.part_anchors["seat"][1] < 1.0, ex.name


@pytest.mark.parametrize("category", OBJECT_CATEGORIES)
def test_exemplars_carry_no_size_bias_on_synth_v3(library, drawn, category):
    mean_log = np.log(drawn[category]).mean()
    for ex in library.exemplars(category):
        assert abs(mean_log - math.log(ex.longest_dimension)) < 0.01, ex.name


def test_unknown_size_table_is_a_clear_error():
    with pytest.raises(ReconError, match=r"'sizes' is 'v9'.*v2, v3"):
        draw_size("bat", np.random.default_rng(0), "v9")
    with pytest.raises(ReconError, match=r"'category' is 'sofa'"):
        load_library().size_prior("sofa")

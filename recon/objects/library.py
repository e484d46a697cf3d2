"""The exemplar library: every category's exemplars, real adult sizes and scale priors.

Each category's exemplars are different shapes at one size: built at their own nominal sizes
(``recon.objects.bench`` and the other builders), then resized so that their longest
bounding-box dimension is the category's typical adult size (``recon.objects.sizes``), so
that choosing an exemplar chooses a shape, not a size. Most are scaled uniformly (a longer
surfboard is also wider and thicker); benches and bats are stretched along their long axis
only, since a bench's seat height (0.45 m) and a bat's barrel (at most 2.61 in across, MLB rule
3.02(a)) do not grow with their length. An object's intrinsic scale s is a
factor on its exemplar; its prior is the real distribution of adult sizes expressed on that
factor: mean 1 (the typical size), standard deviation the spread of log size. ``size_range``
is the adult range of the longest dimension, in metres.

``built_exemplars`` keeps the exemplars at their nominal sizes (synth-v1, the earlier
benchmark, draws them so).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from recon.categories import OBJECT_CATEGORIES
from recon.errors import input_error
from recon.objects import bench, bicycle, boards, handheld, laptop, motorcycle
from recon.objects.assembly import Design, assemble
from recon.objects.exemplar import Exemplar, ScalePrior, scaled
from recon.objects.sizes import ADULT_SIZES, SizeDistribution

SOURCE = "object library"


@dataclass(frozen=True)
class CategorySpec:
    """How to build a category's exemplars and what real adult objects of it measure."""

    builders: tuple[Callable[[], Design], ...]
    sizes: SizeDistribution  # longest dimension of real adult objects, metres
    stretch: bool = False  # resized along the long axis (x) only, not uniformly

    @property
    def size_range(self) -> tuple[float, float]:
        """(shortest, longest) longest dimension of real adult objects, metres."""
        return (self.sizes.low, self.sizes.high)

    @property
    def scale_prior(self) -> ScalePrior:
        """The intrinsic scale's prior on an exemplar scaled to the typical size."""
        return ScalePrior(1.0, self.sizes.log_std)


CATALOGUE: dict[str, CategorySpec] = {
    "bat": CategorySpec((handheld.adult_bat, handheld.youth_bat), ADULT_SIZES["bat"],
                        stretch=True),
    "bench": CategorySpec((bench.park, bench.backless), ADULT_SIZES["bench"], stretch=True),
    "bicycle": CategorySpec((bicycle.road, bicycle.city), ADULT_SIZES["bicycle"]),
    "laptop": CategorySpec((laptop.thirteen_inch, laptop.fifteen_inch), ADULT_SIZES["laptop"]),
    "motorcycle": CategorySpec((motorcycle.sport, motorcycle.cruiser),
                               ADULT_SIZES["motorcycle"]),
    "skateboard": CategorySpec((boards.street_skateboard, boards.longboard_skateboard),
                               ADULT_SIZES["skateboard"]),
    "surfboard": CategorySpec((boards.shortboard, boards.longboard_surfboard),
                              ADULT_SIZES["surfboard"]),
    "tennis_racket": CategorySpec((handheld.adult_racket, handheld.junior_racket),
                                  ADULT_SIZES["tennis_racket"]),
}


@dataclass(frozen=True, eq=False)
class ObjectLibrary:
    """Exemplars of every object category, looked up by category or by full name."""

    by_category: dict[str, tuple[Exemplar, ...]]  # at the category's typical size
    built: dict[str, tuple[Exemplar, ...]] = field(default_factory=dict)  # nominal sizes

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(self.by_category)

    @property
    def names(self) -> tuple[str, ...]:
        """Every exemplar's ``"<category>/<variant>"`` name."""
        return tuple(ex.name for group in self.by_category.values() for ex in group)

    def exemplars(self, category: str) -> list[Exemplar]:
        """The category's exemplars at its typical size, the most common kind first."""
        return list(self.by_category[self._check(category)])

    def built_exemplars(self, category: str) -> list[Exemplar]:
        """The category's exemplars at the nominal sizes they are built at (synth-v1)."""
        return list(self.built[self._check(category)])

    def get(self, name: str) -> Exemplar:
        """The exemplar called ``name``, e.g. ``"bicycle/road"``."""
        for group in self.by_category.values():
            for ex in group:
                if ex.name == name:
                    return ex
        raise input_error(SOURCE, "exemplar", name, "one of " + ", ".join(self.names))

    def scale_prior(self, category: str) -> ScalePrior:
        """The intrinsic scale's prior: mean 1 (the typical adult size), std the real spread
        of log size."""
        return CATALOGUE[self._check(category)].scale_prior

    def size_prior(self, category: str) -> SizeDistribution:
        """The real adult sizes of ``category`` (longest dimension, metres): ``log_mean``,
        ``log_std``, ``typical``, bounds."""
        return CATALOGUE[self._check(category)].sizes

    def size_range(self, category: str) -> tuple[float, float]:
        """(shortest, longest) longest dimension of real adult objects of ``category``, metres."""
        return CATALOGUE[self._check(category)].size_range

    def _check(self, category: str) -> str:
        if category not in self.by_category:
            raise input_error(SOURCE, "category", category,
                              "one of " + ", ".join(self.categories))
        return category


def build_library() -> ObjectLibrary:
    """Build every exemplar afresh (deterministic); most callers want ``load_library``."""
    built = {category: tuple(assemble(build()) for build in CATALOGUE[category].builders)
             for category in OBJECT_CATEGORIES}
    return ObjectLibrary({category: tuple(_at_typical_size(ex) for ex in group)
                          for category, group in built.items()}, built)


def _at_typical_size(exemplar: Exemplar) -> Exemplar:
    spec = CATALOGUE[exemplar.category]
    typical = spec.sizes.typical
    factor = typical / exemplar.longest_dimension
    if spec.stretch:  # the long axis is x (recon.objects rest orientations)
        assert exemplar.extents.argmax() == 0, exemplar.name
        factor = np.array([factor, 1.0, 1.0])
    out = scaled(exemplar, factor)
    return replace(out, description=f"{exemplar.description}; scaled to {typical:.3f} m, the "
                   "typical adult size")


@lru_cache(maxsize=1)
def load_library() -> ObjectLibrary:
    """The exemplar library, built once per process."""
    return build_library()

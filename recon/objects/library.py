"""The exemplar library: every category's exemplars, size ranges and scale priors.

Exemplars are metric (built at real-world sizes), so each category's intrinsic-scale prior
has mean 1; its standard deviation is the relative spread of real sizes around the nearest
exemplar, chosen so that every size in the category's range lies within three standard
deviations of some exemplar. ``size_range`` bounds the longest bounding-box dimension of
real objects of the category, in metres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

from recon.categories import OBJECT_CATEGORIES
from recon.errors import input_error
from recon.objects import bench, bicycle, boards, handheld, laptop, motorcycle
from recon.objects.assembly import Design, assemble
from recon.objects.exemplar import Exemplar, ScalePrior

SOURCE = "object library"


@dataclass(frozen=True)
class CategorySpec:
    """How to build a category's exemplars and what real objects of it measure."""

    builders: tuple[Callable[[], Design], ...]
    size_range: tuple[float, float]  # longest dimension of real objects, metres
    scale_prior: ScalePrior


CATALOGUE: dict[str, CategorySpec] = {
    # Youth 24 in (0.61 m) to adult 34-38 in (0.86-0.97 m).
    "bat": CategorySpec((handheld.adult_bat, handheld.youth_bat), (0.60, 1.00),
                        ScalePrior(1.0, 0.10)),
    # Two-seat garden benches (0.9 m) to long park and platform benches (2.5 m).
    "bench": CategorySpec((bench.park, bench.backless), (0.90, 2.50), ScalePrior(1.0, 0.25)),
    # Length: 24-inch-wheel bicycles (1.35 m) to long city and touring bicycles (1.95 m).
    "bicycle": CategorySpec((bicycle.road, bicycle.city), (1.30, 2.00), ScalePrior(1.0, 0.08)),
    # Width of an 11-inch netbook (0.25 m) to the depth of a 17-inch laptop opened wide.
    "laptop": CategorySpec((laptop.thirteen_inch, laptop.fifteen_inch), (0.22, 0.45),
                           ScalePrior(1.0, 0.12)),
    # Length: 125 cc commuters (1.75 m) to touring bikes and long cruisers (2.6 m).
    "motorcycle": CategorySpec((motorcycle.sport, motorcycle.cruiser), (1.70, 2.60),
                               ScalePrior(1.0, 0.08)),
    # Mini cruisers (0.56 m) to longboards (1.2 m); each exemplar carries its own kind.
    "skateboard": CategorySpec((boards.street_skateboard, boards.longboard_skateboard),
                               (0.55, 1.30), ScalePrior(1.0, 0.15)),
    # Fish and shortboards (1.5 m) to 10-11 ft longboards (3.3 m).
    "surfboard": CategorySpec((boards.shortboard, boards.longboard_surfboard), (1.50, 3.30),
                              ScalePrior(1.0, 0.20)),
    # Junior 19 in (0.48 m) to extended-length 29 in (0.74 m).
    "tennis_racket": CategorySpec((handheld.adult_racket, handheld.junior_racket),
                                  (0.48, 0.74), ScalePrior(1.0, 0.07)),
}


@dataclass(frozen=True, eq=False)
class ObjectLibrary:
    """Exemplars of every object category, looked up by category or by full name."""

    by_category: dict[str, tuple[Exemplar, ...]]

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(self.by_category)

    @property
    def names(self) -> tuple[str, ...]:
        """Every exemplar's ``"<category>/<variant>"`` name."""
        return tuple(ex.name for group in self.by_category.values() for ex in group)

    def exemplars(self, category: str) -> list[Exemplar]:
        """The category's exemplars, the most common kind first."""
        return list(self.by_category[self._check(category)])

    def get(self, name: str) -> Exemplar:
        """The exemplar called ``name``, e.g. ``"bicycle/road"``."""
        for group in self.by_category.values():
            for ex in group:
                if ex.name == name:
                    return ex
        raise input_error(SOURCE, "exemplar", name, "one of " + ", ".join(self.names))

    def scale_prior(self, category: str) -> ScalePrior:
        return CATALOGUE[self._check(category)].scale_prior

    def size_range(self, category: str) -> tuple[float, float]:
        """(shortest, longest) longest dimension of real objects of ``category``, metres."""
        return CATALOGUE[self._check(category)].size_range

    def _check(self, category: str) -> str:
        if category not in self.by_category:
            raise input_error(SOURCE, "category", category,
                              "one of " + ", ".join(self.categories))
        return category


def build_library() -> ObjectLibrary:
    """Build every exemplar afresh (deterministic); most callers want ``load_library``."""
    return ObjectLibrary({
        category: tuple(assemble(build()) for build in CATALOGUE[category].builders)
        for category in OBJECT_CATEGORIES
    })


@lru_cache(maxsize=1)
def load_library() -> ObjectLibrary:
    """The exemplar library, built once per process."""
    return build_library()

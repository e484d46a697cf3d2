"""Ground-truth objects of the benchmark: a procedural shape per draw, at a real-world size.

``draw_object(category, rng, sizes)`` draws an object's proportions from its category's family
(``recon.data.families_vehicles``, ``recon.data.families_small``), assembles it like a
library exemplar (same part names, anchors and contacts, watertight and outward-wound) and
scales it so that its longest bounding-box dimension is a size drawn from one of two tables
(``SIZE_TABLES``), each log-normal about a typical size with spread ``SizeRange.sigma``,
redrawn until it lies within the bounds:

- ``"v3"`` (synth-v3): real adult sizes, the distribution the library's size prior is
  (``recon.objects.sizes``, with its sources; ``benchmarks/object_sizes.py`` prints both
  tables' spreads and the exemplars' bias against them).
- ``"v2"`` (synth-v2, kept as it was): ranges from children's and youth sizes to the largest
  real objects, 1-sigma in log size 0.22 (0.40 and 0.32 for the narrow ranges of bats and
  rackets), which the bounds narrow to 0.15-0.21 (0.149 for rackets). The method's prior
  does not match these sizes (typical racket 0.56 m, a junior size).

synth-v2's sizes (longest dimension, metres) and where the bounds come from:

- bat 0.61-1.07, typical 0.81: youth and T-ball bats from 24 in; Official Baseball Rules
  (MLB) rule 3.02(a): at most 42 in long and 2.61 in at the thickest part; adult bats are
  mostly 32-34 in.
- tennis_racket 0.43-0.737, typical 0.56: ITF Rules of Tennis, appendix II: the frame at
  most 29 in (73.7 cm) long including the handle; junior rackets 17-26 in, adult 27 in.
  These bounds leave a log-size spread of 0.149 (a uniform spread over them would give
  0.156), the only category below 0.15.
- bicycle 1.00-2.10, typical 1.60: children's bicycles (ISO 8098: saddle heights
  435-635 mm; 16-inch wheels, about 1.05 m long) and, by ISO 5775 wheel sizes, adult
  bicycles from 406 mm (20 in) to 622 mm (700c / 29 in) bead seat, 1.35-1.90 m long, to
  touring and long-tail bicycles of 2.0-2.1 m.
- motorcycle 1.45-2.70, typical 2.00: manufacturers' overall lengths, from minibikes
  (Honda Monkey 125, 1.49 m; Grom, 1.76 m) and 125 cc commuters to touring bikes (Honda
  Gold Wing, 2.57 m; Harley-Davidson touring models, 2.6 m).
- skateboard 0.55-1.30, typical 0.80: plastic cruisers from 22 in (0.56 m), street decks
  28-33 in (0.71-0.84 m), longboards to about 50 in (1.27 m).
- surfboard 1.50-3.30, typical 2.10: fish and shortboards from 5 ft (1.5 m); longboards
  from 9 ft (2.74 m, the ISA and WSL longboard minimum) to about 11 ft (3.3 m).
- laptop 0.22-0.45, typical 0.32: manufacturers' dimensions from 11.6-inch (0.28 m wide)
  to 17.3-inch machines (0.40 m wide, deeper when opened wide).
- bench 0.90-2.50, typical 1.50: two-seat garden benches (0.9-1.2 m), park benches
  (1.5-1.8 m) and long platform benches (2.4 m), as sold by street-furniture makers.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from recon.categories import OBJECT_CATEGORIES
from recon.data import families_small as small
from recon.data import families_vehicles as vehicles
from recon.errors import input_error
from recon.objects.assembly import Design, assemble
from recon.objects.exemplar import Exemplar
from recon.objects.exemplar import scaled as scaled_exemplar
from recon.objects.sizes import ADULT_SIZES as REAL

SOURCE = "object families"
MAX_SIZE_DRAWS = 1000


@dataclass(frozen=True)
class SizeRange:
    """Real-world longest dimension of a category: log-normal about ``typical`` with
    ``sigma`` (log units), restricted to [``low``, ``high``] metres."""

    low: float
    typical: float
    high: float
    sigma: float


SIZES: dict[str, SizeRange] = {  # synth-v2
    "bat": SizeRange(0.61, 0.81, 1.07, 0.40),
    "tennis_racket": SizeRange(0.43, 0.56, 0.737, 0.32),
    "bicycle": SizeRange(1.00, 1.60, 2.10, 0.22),
    "motorcycle": SizeRange(1.45, 2.00, 2.70, 0.22),
    "skateboard": SizeRange(0.55, 0.80, 1.30, 0.20),
    "surfboard": SizeRange(1.50, 2.10, 3.30, 0.22),
    "laptop": SizeRange(0.22, 0.32, 0.45, 0.22),
    "bench": SizeRange(0.90, 1.50, 2.50, 0.22),
}

ADULT_SIZES: dict[str, SizeRange] = {  # synth-v3
    category: SizeRange(d.low, d.median, d.high, d.sigma) for category, d in REAL.items()}
SIZE_TABLES: dict[str, dict[str, SizeRange]] = {"v2": SIZES, "v3": ADULT_SIZES}

FAMILIES: dict[str, Callable[[np.random.Generator, float], tuple[dict, Design]]] = {
    "bat": small.draw_bat,
    "bench": small.draw_bench,
    "bicycle": vehicles.draw_bicycle,
    "laptop": small.draw_laptop,
    "motorcycle": vehicles.draw_motorcycle,
    "skateboard": small.draw_skateboard,
    "surfboard": small.draw_surfboard,
    "tennis_racket": small.draw_racket,
}


def sample_size(r: SizeRange, rng: np.random.Generator) -> float:
    """A size in metres: log-normal about ``r.typical``, redrawn until within the bounds."""
    for _ in range(MAX_SIZE_DRAWS):
        size = float(r.typical * np.exp(r.sigma * rng.standard_normal()))
        if r.low <= size <= r.high:
            return size
    raise AssertionError(f"no size within [{r.low}, {r.high}] in {MAX_SIZE_DRAWS} draws")


def draw_size(category: str, rng: np.random.Generator, sizes: str = "v2") -> float:
    """A longest dimension in metres for an object of ``category`` from the size table
    ``sizes`` (``SIZE_TABLES``: "v2" or "v3")."""
    return sample_size(_table(sizes)[_check(category)], rng)


def parameter_hash(parameters: dict) -> str:
    """Eight hex digits naming a set of drawn parameters (rounded to 0.1 mm / 0.1 degree)."""
    rounded = {k: round(v, 4) if isinstance(v, float) else v for k, v in parameters.items()}
    text = json.dumps(rounded, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def scaled(exemplar: Exemplar, factor: float, name: str) -> Exemplar:
    """``exemplar`` scaled about its bounding-box centre (the origin) by ``factor``."""
    return scaled_exemplar(exemplar, factor, name)


def draw_object(category: str, rng: np.random.Generator, sizes: str = "v2") -> Exemplar:
    """A ground-truth object of ``category``: a drawn shape of the category's family at a
    size drawn from the table ``sizes``, named ``"<category>/<sizes>-<hash of its parameters>"``
    (e.g. ``"bicycle/v3-1a2b3c4d"``).

    Returns an ``Exemplar`` (object frame of ``recon.objects.exemplar``: origin at the
    bounding-box centre, upright with ``ground_y`` its largest y) with the part names,
    anchors and contacts of the category's library exemplars.
    """
    size = draw_size(category, rng, sizes)
    parameters, design = FAMILIES[category](rng, size)
    variant = f"{sizes}-" + parameter_hash({**parameters, "size": size})
    built = assemble(replace(design, variant=variant))
    return scaled(built, size / built.longest_dimension, built.name)


def _table(sizes: str) -> dict[str, SizeRange]:
    if sizes not in SIZE_TABLES:
        raise input_error(SOURCE, "sizes", sizes, "one of " + ", ".join(SIZE_TABLES))
    return SIZE_TABLES[sizes]


def _check(category: str) -> str:
    if category not in SIZES:
        raise input_error(SOURCE, "category", category, "one of " + ", ".join(OBJECT_CATEGORIES))
    return category

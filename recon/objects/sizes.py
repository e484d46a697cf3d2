"""Real-world sizes of adult objects of the eight categories.

A size is an object's longest bounding-box dimension in metres (what ``Exemplar.longest_dimension``
measures). Each category's adult sizes follow a log-normal about ``median`` with spread
``sigma`` (log units), restricted to the adult range [``low``, ``high``]; the benchmark draws
its objects' sizes from that distribution (synth-v3, ``recon.data.object_families``) and the
library's size prior is its mean and spread in log size (``SizeDistribution.log_mean``,
``log_std``), so the two agree by construction. The exemplars are scaled to the typical size
``exp(log_mean)``.

The adult ranges and where they come from:

- tennis_racket 0.685-0.737 m: the ITF Rules of Tennis, appendix II (the racket), limit the
  frame to 29.0 in (73.7 cm) overall, handle included; adult rackets are 27 in (68.6 cm), the
  extended-length ones 27.5-28 in (69.9-71.1 cm); shorter ones (19-26 in) are juniors'.
- bat 0.787-0.889 m (31-35 in): Official Baseball Rules (MLB) rule 3.02(a) allows at most
  42 in and 2.61 in at the thickest part; bat makers' sizing charts put adult players at
  32-34 in (0.81-0.86 m), 31 and 35 in at the extremes.
- surfboard 1.70-3.05 m: shortboards 5'8"-6'8" (1.73-2.03 m), fish and mid-lengths to
  8 ft (2.44 m), longboards from 9 ft (2.74 m, the minimum of the ISA and WSL longboard rules)
  to 10 ft (3.05 m), as surfboard shapers size them for adult surfers.
- skateboard 0.78-0.84 m: street and park decks are 31-33 in long (0.79-0.84 m), the deck
  being the complete board's longest dimension.
- bicycle 1.60-1.90 m: adult bicycles (ISO 4210: maximum saddle height 635 mm or more) on
  ISO 5775 wheels of 559-622 mm bead seat diameter (26 in, 27.5 in, 700c / 29 in) measure
  about 1.7-1.8 m from tyre to tyre, city and 29-inch mountain bicycles up to 1.9 m.
- bench 1.22-1.83 m: park benches are sold as 4, 5 and 6 ft (1.22, 1.52, 1.83 m) long by
  street-furniture makers.
- laptop 0.29-0.41 m: 13-17 in diagonal displays; manufacturers' widths run from about
  0.30 m (13.3 in) to 0.40 m (17.3 in). An open laptop's longest dimension is its width
  (its footprint's depth only when opened far back).
- motorcycle 1.90-2.40 m: manufacturers' overall lengths of road motorcycles: 125 cc
  commuters about 2.0 m, middleweight standards and sports 2.05-2.15 m, large adventure and
  cruiser models to about 2.4 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SizeDistribution:
    """Longest dimension of adult objects of a category: log-normal about ``median`` (metres)
    with ``sigma`` (log units), restricted to [``low``, ``high``] metres."""

    low: float
    median: float
    high: float
    sigma: float

    @property
    def _bounds(self) -> tuple[float, float]:
        """The bounds in standard units of the untruncated log-normal."""
        return (math.log(self.low / self.median) / self.sigma,
                math.log(self.high / self.median) / self.sigma)

    @property
    def log_mean(self) -> float:
        """Mean of log(size / 1 m) over the restricted distribution."""
        a, b = self._bounds
        z = _cdf(b) - _cdf(a)
        return math.log(self.median) + self.sigma * (_pdf(a) - _pdf(b)) / z

    @property
    def log_std(self) -> float:
        """Standard deviation of log size over the restricted distribution."""
        a, b = self._bounds
        z = _cdf(b) - _cdf(a)
        shift = (_pdf(a) - _pdf(b)) / z
        return self.sigma * math.sqrt(1.0 + (a * _pdf(a) - b * _pdf(b)) / z - shift ** 2)

    @property
    def typical(self) -> float:
        """exp(log_mean), metres: the size the library's exemplars are scaled to."""
        return math.exp(self.log_mean)


def _pdf(x: float) -> float:
    return math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


def _cdf(x: float) -> float:
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


ADULT_SIZES: dict[str, SizeDistribution] = {
    "bat": SizeDistribution(0.787, 0.838, 0.889, 0.035),
    "bench": SizeDistribution(1.22, 1.50, 1.83, 0.15),
    "bicycle": SizeDistribution(1.60, 1.75, 1.90, 0.05),
    "laptop": SizeDistribution(0.29, 0.34, 0.41, 0.10),
    "motorcycle": SizeDistribution(1.90, 2.10, 2.40, 0.08),
    "skateboard": SizeDistribution(0.78, 0.81, 0.84, 0.025),
    "surfboard": SizeDistribution(1.70, 2.10, 3.05, 0.30),
    "tennis_racket": SizeDistribution(0.685, 0.690, 0.737, 0.02),
}

"""Time the benchmark's ground-truth object draws per category (and the distractors); with
``--distance`` also print how far the draws are from the library (``exemplar_distance``).

    python benchmarks/object_families.py [--draws 20] [--distance]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from recon.categories import OBJECT_CATEGORIES
from recon.data.distractors import DISTRACTOR_CATEGORIES, draw_distractor
from recon.data.object_families import draw_object
from recon.data.shape_distance import exemplar_distance
from recon.objects import load_library


def _timed(draw, draws: int) -> tuple[list, float, float]:
    """The draws, and wall-clock and CPU milliseconds per draw."""
    start, cpu = time.perf_counter(), time.process_time()
    made = [draw(np.random.default_rng(seed)) for seed in range(draws)]
    return (made, 1000 * (time.perf_counter() - start) / draws,
            1000 * (time.process_time() - cpu) / draws)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--distance", action="store_true")
    args = parser.parse_args()
    library = load_library() if args.distance else None
    print(f"{'category':<14} {'ms/draw':>8} {'cpu ms':>7} {'size min-max (m)':>17} "
          f"{'log-size sd':>11}"
          + ("   distance min / median" if args.distance else ""))
    for category in OBJECT_CATEGORIES:
        made, ms, cpu = _timed(lambda rng, c=category: draw_object(c, rng), args.draws)
        sizes = np.array([ex.longest_dimension for ex in made])
        line = (f"{category:<14} {ms:8.1f} {cpu:7.1f} {sizes.min():8.2f}-{sizes.max():<8.2f} "
                f"{np.log(sizes).std():11.3f}")
        if args.distance:
            d = np.array([exemplar_distance(ex, library) for ex in made])
            line += f"   {d.min():.4f} / {np.median(d):.4f}"
        print(line)
    for category in DISTRACTOR_CATEGORIES:
        _, ms, cpu = _timed(lambda rng, c=category: draw_distractor(rng, c), args.draws)
        print(f"{category:<14} {ms:8.1f} {cpu:7.1f}   (distractor)")


if __name__ == "__main__":
    main()

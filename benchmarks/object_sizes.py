"""Object sizes of the benchmark against the method's size prior, per category: the sizes
synth-v2 and synth-v3 draw (mean, geometric mean, log-size spread, range), the library's prior
(typical size, spread), and each exemplar's size bias E[log true size] - log(exemplar size):
before (the exemplars at their nominal sizes against synth-v2's draws) and after (the library's
exemplars, at the typical size, against synth-v3's). With ``--suite DIR`` (repeatable) also the
sizes of the objects in generated suites' ground truth.

    python benchmarks/object_sizes.py [--draws 20000] [--suite ~/.cache/recon/suites/synth-v3/test]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from recon.categories import OBJECT_CATEGORIES
from recon.data.object_families import draw_size
from recon.objects import load_library


def _stats(sizes: np.ndarray) -> str:
    logs = np.log(sizes)
    return (f"{sizes.mean():6.3f} {np.exp(logs.mean()):6.3f} {logs.std():6.3f} "
            f"{sizes.min():5.2f}-{sizes.max():<5.2f}")


def _bias(mean_log: float, exemplars) -> str:
    return "  ".join(f"{ex.name.split('/')[1]} {mean_log - np.log(ex.longest_dimension):+.3f}"
                     for ex in exemplars)


def suite_sizes(root: Path) -> dict[str, list[float]]:
    """Every ground-truth object's longest dimension in its own frame, by category."""
    from recon.scene_io import read_scene

    out: dict[str, list[float]] = {}
    for gt in sorted(root.glob("*/gt")):
        for inst in read_scene(gt).objects():
            rot, t = np.asarray(inst.meta["rotation"]), np.asarray(inst.meta["translation"])
            canon = (np.asarray(inst.vertices, float) - t) @ rot
            out.setdefault(inst.category, []).append(float(np.ptp(canon, axis=0).max()))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20000)
    parser.add_argument("--suite", type=Path, action="append", default=[])
    args = parser.parse_args()
    library = load_library()
    rng = np.random.default_rng(0)
    print(f"{'':14} {'synth-v2 draws: mean gmean logsd range':>38} | "
          f"{'synth-v3 draws: mean gmean logsd range':>38} | prior typical sd")
    biases = []
    for c in OBJECT_CATEGORIES:
        v2 = np.array([draw_size(c, rng, "v2") for _ in range(args.draws)])
        v3 = np.array([draw_size(c, rng, "v3") for _ in range(args.draws)])
        prior = library.size_prior(c)
        print(f"{c:14} {_stats(v2)} | {_stats(v3)} | {prior.typical:6.3f} "
              f"{library.scale_prior(c).std:5.3f}")
        biases.append((c, _bias(np.log(v2).mean(), library.built_exemplars(c)),
                       _bias(np.log(v3).mean(), library.exemplars(c))))
    print("\nexemplar size bias, E[log true size] - log(exemplar size)")
    print(f"{'':14} {'before (nominal sizes, synth-v2)':<36} after (typical size, synth-v3)")
    for c, before, after in biases:
        print(f"{c:14} {before:<36} {after}")
    for root in args.suite:
        print(f"\nground truth of {root}: n, mean, gmean, log sd, range")
        for c, sizes in sorted(suite_sizes(root.expanduser()).items()):
            print(f"{c:14} {len(sizes):3d} {_stats(np.array(sizes))}")


if __name__ == "__main__":
    main()

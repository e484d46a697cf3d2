"""Generate a built-in suite and measure what its initialisation gets wrong.

    python benchmarks/synth_suite.py [--suite synth-v2|synth-v1] [--splits NAME ...] [--out DIR]

Generates the suite's splits (default every one; synth-v2: tune and test, 48 scenes, plus
tune-occluded and test-occluded, tune-uneven and test-uneven, 24 each), prints the
generation time and peak memory, then, at initialisation — every person placed
from the simulated regressor output (depth f / sigma), objects at their true pose — the
share of candidate human-human and human-object pairs that interpenetrate (deeper than
1 cm) and the share of contested pixels in the wrong depth order. These are the errors the
method must remove (``benchmarks/method_suite.py`` scores the methods themselves).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import torch

from eval import metrics
from recon.bodies import load_body_model
from recon.data.generate import generate_suite
from recon.data.suite import DEFAULT_SUITE, SUITES
from recon.objects import load_library
from recon.pipeline import load_scene_input
from recon.pipeline_parts import build_people, detect
from recon.scene import Instance, Scene


def initial_scene(folder: Path, model) -> Scene:
    """People from the regressor output, objects from the ground truth."""
    from recon.config import compose_config

    inp = load_scene_input(folder)
    detections = detect(inp, compose_config(["tracker=none"]))
    people = build_people(inp, detections, model, "cpu")
    instances = []
    with torch.no_grad():
        for p in people:
            instances.append(Instance(p.id, "human", "person", p.world("full").numpy(),
                                      p.faces.numpy(), mask=inp.gt.get(p.id).mask))
    instances += inp.gt.objects()
    return Scene(inp.camera, instances, image=inp.image)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", choices=tuple(SUITES), default=DEFAULT_SUITE)
    p.add_argument("--splits", nargs="+", default=None,
                   help="the splits to generate (default: every split of the suite)")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    torch.set_num_threads(1)
    out = args.out or Path(tempfile.mkdtemp(prefix="synth-suite-"))
    spec = SUITES[args.suite]
    model = load_body_model("anny")
    library = load_library()
    start = time.perf_counter()
    folders = []
    chosen = args.splits or list(spec.splits)
    unknown = [n for n in chosen if n not in spec.splits]
    if unknown:
        p.error(f"--splits {' '.join(unknown)}: {args.suite} has {', '.join(spec.splits)}")
    for name in chosen:
        split = spec.splits[name]
        folders += generate_suite(out / name, split.seed, split.count, split.kind, model,
                                  library, version=spec.version)
    took = time.perf_counter() - start
    print(f"generated {len(folders)} scenes of {args.suite} ({', '.join(chosen)}) into "
          f"{out} in {took:.1f} s ({took / len(folders):.2f} s per scene, 1 torch thread)")
    print(f"peak RSS after generation "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    rows = [metrics.score_scene(initial_scene(f, model), gt=load_scene_input(f).gt)
            for f in folders]
    for family in ("H", "HO"):
        pairs = sum(r[f"n_pairs_{family}"] or 0 for r in rows)
        hits = sum(r[f"n_colliding_{family}"] or 0 for r in rows)
        avg = metrics.average_over_images(rows)
        col, depth = avg[f"E_{family}-col"], avg[f"E_{family}-depth"]
        print(f"{family:2s}: {pairs} candidate pairs, {hits} interpenetrate "
              f"({100 * hits / max(1, pairs):.1f} %); E_{family}-col {_f(col)} %, "
              f"E_{family}-depth {_f(depth)} % (mean over images)")
    avg = metrics.average_over_images(rows)
    print(f"at initialisation: PCDR {_f(avg['PCDR'])} %, people's centroid error "
          f"{_f(avg.get('trans_err_H_m'), 2)} m")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


def _f(v, digits: int = 1) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


if __name__ == "__main__":
    main()

"""Time the occlusion-aware mask refinement per object.

For M = 1..4 person occluders across a bar-shaped object on a 256 x 256 image (the object's
crop covers the image), all 2^M subsets are inpainted, re-detected with the colour-key
segmenter and matched. Reports median / min / max wall time (and median process CPU
time, steadier on a shared machine) per object for Telea and Navier–Stokes, without cache,
with a cold disk cache and with a warm one, and the peak RSS.

    .venv/bin/python benchmarks/perception.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import tempfile
import time

import numpy as np

from recon.cache import DiskCache
from recon.perception import ColourKeySegmenter, make_inpainter, refine_object_masks
from recon.perception import synthetic as syn

SHAPE = (256, 256)


def scene(m: int) -> np.ndarray:
    layers = [syn.object_layer(0, "surfboard", syn.bar_coverage(SHAPE, (128, 150), 210, 30, 3))]
    for k in range(m):
        layers += syn.person_layers(SHAPE, k + 1, k, 45 + k * 55, 40 + 6 * k, 160)
    return syn.render_layers(SHAPE, layers, seed=m).image


def timed(fn, repeats: int) -> list[tuple[float, float]]:
    """(wall, process CPU) seconds of ``repeats`` calls."""
    out = []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        out.append((time.perf_counter() - t0, time.process_time() - c0))
    return out


def fmt(times: list[tuple[float, float]]) -> str:
    wall = [t for t, _ in times]
    cpu = statistics.median(c for _, c in times)
    return (f"{statistics.median(wall) * 1e3:7.1f} ms (min {min(wall) * 1e3:6.1f}, max "
            f"{max(wall) * 1e3:6.1f}; cpu {cpu * 1e3:6.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    segmenter = ColourKeySegmenter()
    image = scene(4)
    detect_times = timed(lambda: segmenter.detect(image), args.repeats)
    print(f"colour-key detect, 256x256, {len(segmenter.detect(image))} instances: "
          f"{fmt(detect_times)}")
    for m in range(1, 5):
        image = scene(m)
        found = segmenter.detect(image)
        index = next(k for k, d in enumerate(found) if d.category == "surfboard")
        for name in ("telea", "ns"):
            inpainter = make_inpainter(name)

            def run(cache=None, image=image, found=found, index=index, inpainter=inpainter):
                return refine_object_masks(image, found, index, segmenter, inpainter,
                                           iou_threshold=0.01, cache=cache)

            result = run()
            assert len(result.occluders) == m, (m, result.occluders)
            no_cache = timed(run, args.repeats)
            cold, warm = [], []
            for _ in range(args.repeats):
                with tempfile.TemporaryDirectory() as root:
                    cache = DiskCache(root)
                    cold += timed(lambda cache=cache: run(cache), 1)
                    warm += timed(lambda cache=cache: run(cache), 1)
            crop = result.crop_box
            print(f"M={m} ({2 ** m:2d} subsets) {name:5s} crop {crop[2] - crop[0]}x"
                  f"{crop[3] - crop[1]} usable {len(result.usable())}/{2 ** m}\n"
                  f"    no cache {fmt(no_cache)}\n    cold     {fmt(cold)}\n"
                  f"    warm     {fmt(warm)}")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak_mb:.0f} MB")


if __name__ == "__main__":
    main()

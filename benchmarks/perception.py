"""Time the occlusion-aware mask refinement per object.

For M = 1..4 person occluders across a bar-shaped object on a 256 x 256 image (the object's
crop covers the image), all 2^M subsets are inpainted, re-detected with the colour-key
segmenter and matched. Reports median / min / max wall time (and median process CPU
time, steadier on a shared machine) per object for Telea and Navier–Stokes, without cache,
with a cold disk cache and with a warm one, and the peak RSS.

    .venv/bin/python benchmarks/perception.py [--repeats 5]
    .venv/bin/python benchmarks/perception.py --compare [--split tune]

``--compare`` scores the inpainters on synth-v2's occluded kind (tuning split by default):
for every object whose ground-truth silhouette is hidden by other instances, the true
occluders (the instances whose visible masks cover part of its amodal silhouette) are
inpainted away on PHOSA's crop, the colour-key segmenter re-detects, and the re-detected mask
is scored by IoU with the object's amodal mask (its ground-truth mesh rendered alone). The
plain visible mask is the baseline row.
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


def compare_inpainters(split: str) -> None:
    import torch

    from recon.config import compose_config
    from recon.data.suite import ensure_suite
    from recon.perception.masks import dilate_mask, union_masks
    from recon.perception.refine import match_redetection, square_crop_box
    from recon.pipeline import load_scene_input
    from recon.pipeline_parts import detect
    from recon.render import render_meshes

    torch.set_num_threads(1)
    cfg = compose_config(["tracker=none"])
    root = ensure_suite("synth-v2", split)
    names = ("telea", "ns", "biharmonic", "exemplar")
    scores: dict[str, list[float]] = {"visible mask": [], **{n: [] for n in names}}
    kinds: list[str] = []
    seconds: dict[str, list[float]] = {n: [] for n in names}
    segmenter = ColourKeySegmenter()
    for folder in sorted(p for p in root.iterdir() if (p / "gt").is_dir()):
        inp = load_scene_input(folder)
        found = detect(inp, cfg)
        for obj in inp.gt.objects():
            with torch.no_grad():
                amodal = render_meshes([torch.as_tensor(obj.vertices)],
                                       [torch.as_tensor(obj.faces)], inp.camera,
                                       with_depth=False).coverage[0].numpy() > 0.5
            k = max(range(len(found)), key=lambda i: (found[i].mask & obj.mask).sum())
            if found[k].category != obj.category or not (found[k].mask & obj.mask).any():
                continue
            occluders = [j for j, d in enumerate(found)
                         if j != k and (d.mask & amodal).sum() > 20]
            if not occluders:
                continue
            scores["visible mask"].append(_iou(found[k].mask, amodal))
            kinds.append(inp.gt.meta["kind"])
            crop = square_crop_box(found[k].bbox, amodal.shape, 0.3)
            window = (slice(crop[1], crop[3]), slice(crop[0], crop[2]))
            hole = dilate_mask(union_masks([found[j].mask for j in occluders], amodal.shape),
                               2)[window]
            for name in names:
                t0 = time.perf_counter()
                filled = make_inpainter(name).inpaint(inp.image[window], hole)
                seconds[name].append(time.perf_counter() - t0)
                match, _ = match_redetection(segmenter.detect(filled), obj.category,
                                             found[k].bbox, crop, amodal.shape)
                scores[name].append(_iou(match.mask, amodal) if match is not None else 0.0)
    occluded = np.array([k == "occluded" for k in kinds])
    print(f"amodal-mask IoU, synth-v2 {split} split: {len(kinds)} objects with occluders "
          f"({occluded.sum()} in the occluded kind); true occluders removed, colour-key "
          "re-detection; mean over all [occluded kind], paired bootstrap 95 % interval of the "
          "difference from telea")
    rng = np.random.default_rng(0)
    base = np.array(scores["telea"])
    for name, values in scores.items():
        v = np.array(values)
        diffs = [np.mean((v - base)[rng.integers(0, len(v), len(v))]) for _ in range(2000)]
        lo, hi = np.percentile(diffs, [2.5, 97.5])
        took = (f", {1e3 * statistics.median(seconds[name]):.0f} ms median per inpainting"
                if name in seconds else "")
        print(f"  {name:12s} IoU {v.mean():.3f} [{v[occluded].mean():.3f}] "
              f"(diff {lo:+.3f}..{hi:+.3f}){took}")


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compare", action="store_true",
                        help="score the inpainters on synth-v2's occluded kind instead")
    parser.add_argument("--split", default="tune",
                        choices=("tune", "test", "tune-occluded", "test-occluded"))
    args = parser.parse_args()
    if args.compare:
        compare_inpainters(args.split)
        return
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

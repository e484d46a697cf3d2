"""What the occlusion-aware object fit (inpainting, re-detection, subset choice, tau) changes.

    python benchmarks/occlusion.py [--split tune|test|test-occluded] [--variants NAME ...]
                                   [--limit N] [--whole]

For each variant (a set of config overrides on ours' object stage alone — ``method=ours``
with the human and joint stages off: people as the regressor placed them, objects as stage 2
fitted them), on synth-v2's split (``test-occluded``: 24 held-out scenes of the occluded
kind, for more than the test split's six), prints per scene kind (occluded, and all kinds)
the objects' translation error, symmetric rotation error and
surface error (m), the amodal IoU of the chosen target mask (the object's ground-truth mesh
rendered alone), the share of objects whose chosen subset removed an occluder, and E_HO-depth.
``--whole`` runs the whole method instead (human and joint stages too): the figures are
then ours' final ones, the joint stage's depth order and contact acting on the fitted objects.
Noise: each figure comes with a paired bootstrap 95 % interval of its difference from the
first variant (scenes resampled), so a change inside it is noise.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
import torch

from eval import metrics
from recon.config import compose_config
from recon.data.suite import SUITES, ensure_suite
from recon.harness.scenes import find_scenes
from recon.pipeline import load_scene_input, reconstruct_scene
from recon.render import render_meshes

VARIANTS = {
    "full": [],
    "no_inpaint": ["ablation=no_inpaint"],
    "paper_rule": ["ablation=no_iou_subset"],
    "tau=0": ["occlusion.iou_threshold=0.0"],
    "tau=0.05": ["occlusion.iou_threshold=0.05"],
    "tau=0.1": ["occlusion.iou_threshold=0.1"],
    "tau=0.2": ["occlusion.iou_threshold=0.2"],
    "tau=0.3": ["occlusion.iou_threshold=0.3"],
}
KEYS = ("trans_err_O_m", "rot_err_sym_deg", "surf_err_O_m", "amodal_iou", "removed",
        "E_HO-depth")


def amodal_mask(inst, camera) -> np.ndarray:
    with torch.no_grad():
        cov = render_meshes([torch.as_tensor(inst.vertices)], [torch.as_tensor(inst.faces)],
                            camera, with_depth=False).coverage[0].numpy()
    return cov > 0.5


def object_rows(outcome, inp) -> list[dict]:
    """Per fitted object: its chosen target's amodal IoU and whether a subset was removed."""
    rows = []
    gt_objects = inp.gt.objects()
    for fit in outcome.object_fits:
        best = max(gt_objects, key=lambda g: (g.mask & fit.visible_mask).sum(), default=None)
        if best is None or not (best.mask & fit.visible_mask).any():
            continue
        amodal = amodal_mask(best, inp.camera)
        union = (fit.target | amodal).sum()
        rows.append({"amodal_iou": float((fit.target & amodal).sum() / union) if union else 0.0,
                     "removed": 100.0 * bool(fit.subset)})
    return rows


def run_variant(overrides: list[str], folders, whole: bool = False
                ) -> dict[str, dict[str, list[float]]]:
    stages = [] if whole else ["method.humans.enabled=false", "method.joint.enabled=false"]
    cfg = compose_config(["method=ours", *stages, "tracker=none", *overrides])
    per_kind: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for folder in folders:
        inp = load_scene_input(folder)
        out = reconstruct_scene(inp, cfg, device="cpu")
        scores = metrics.score_scene(out.result, gt=inp.gt)
        objs = object_rows(out, inp)
        scene = {k: scores.get(k) for k in ("trans_err_O_m", "rot_err_sym_deg",
                                            "surf_err_O_m", "E_HO-depth")}
        for key in ("amodal_iou", "removed"):
            scene[key] = float(np.mean([o[key] for o in objs])) if objs else None
        for kind in (inp.gt.meta["kind"], "all"):
            for key, value in scene.items():
                per_kind[kind][key].append(value)
    return per_kind


def _paired(a: list, b: list, rng) -> tuple[float, float, float, int]:
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    if not pairs:
        return float("nan"), float("nan"), float("nan"), 0
    x, y = np.array(pairs).T
    diffs = [np.mean((y - x)[rng.integers(0, len(x), len(x))]) for _ in range(2000)]
    return float(np.mean(y)), *np.percentile(diffs, [2.5, 97.5]), len(x)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--split", default="tune", choices=tuple(SUITES["synth-v2"].splits))
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--whole", action="store_true",
                   help="run the whole method (human and joint stages too), not stage 2 alone")
    args = p.parse_args()
    torch.set_num_threads(1)
    root = ensure_suite("synth-v2", args.split)
    folders = find_scenes(compose_config([f"data.root={root}"]))[: args.limit]
    results = {}
    for name in args.variants:
        t0 = time.perf_counter()
        results[name] = run_variant(VARIANTS[name], folders, args.whole)
        print(f"{name}: {time.perf_counter() - t0:.0f} s", flush=True)
    rng = np.random.default_rng(0)
    first = args.variants[0]
    kinds = ("occluded",) if args.split == "test-occluded" else ("occluded", "all")
    for kind in kinds:
        scope = "whole method" if args.whole else "object stage alone"
        print(f"\nsynth-v2 {args.split}, kind {kind}, {scope}; mean [95 % interval of the paired "
              f"difference from {first}] (n scenes)")
        print("| variant | " + " | ".join(KEYS) + " |")
        print("|---" * (len(KEYS) + 1) + "|")
        for name in args.variants:
            cells = []
            for key in KEYS:
                mean, lo, hi, n = _paired(results[first][kind][key],
                                          results[name][kind][key], rng)
                cells.append(f"{mean:.3f}" if name == first else
                             f"{mean:.3f} [{lo:+.3f}, {hi:+.3f}] ({n})")
            print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

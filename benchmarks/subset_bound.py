"""The rule behind ours' subset bound: how far from an object's visible mask an occluder's
mask can lie and still hide part of the object.

    python benchmarks/subset_bound.py [--split tune-occluded] [--limit N] [--photos DIR]

For every object of the synth suite's split (``data.split``) and each instance whose box
overlaps its box (the occluders the paper's rule names at tau = 0), the gap between the
two detected masks (``recon.perception.occluders.mask_gap``, pixels) and how many of the
object's true amodal pixels (its ground-truth mesh rendered alone) that instance's mask
covers outside the object's visible mask: the pixels it hides. Prints the gaps of the
instances that hide some and of those that hide none, and per reach how many box-named
occluders the bound keeps and how many hiding ones it would cut. With ``--photos`` (prepared
COCO photos, no ground truth), the gaps of the box-named occluders there: how many the
bound cuts.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from recon.config import compose_config
from recon.harness.scenes import find_scenes
from recon.perception.occluders import box_iou, mask_gap
from recon.pipeline import load_scene_input
from recon.pipeline_parts import detect
from recon.render import render_meshes

REACHES = (0, 1, 2, 3, 4, 6, 8, 12, 16)


def amodal(inst, camera) -> np.ndarray:
    with torch.no_grad():
        out = render_meshes([torch.as_tensor(inst.vertices)], [torch.as_tensor(inst.faces)],
                            camera, with_depth=False)
    return out.coverage[0].numpy() > 0.5


def pairs(folder, cfg, with_gt: bool) -> list[tuple[float, int]]:
    """(gap, hidden pixels or -1 without ground truth) per object and box-overlapping
    instance."""
    inp = load_scene_input(folder)
    found = detect(inp, cfg)
    out = []
    for k, det in enumerate(found):
        if det.category == "person":
            continue
        full = None
        if with_gt:
            gt = max(inp.gt.objects(), key=lambda g: (g.mask & det.mask).sum(), default=None)
            if gt is None or not (gt.mask & det.mask).any():
                continue
            full = amodal(gt, inp.camera)
        for j, other in enumerate(found):
            if j == k or box_iou(det.bbox, other.bbox) <= 0:
                continue
            hidden = -1 if full is None else int((full & other.mask & ~det.mask).sum())
            out.append((mask_gap(other.mask, det.mask), hidden))
    return out


def report(name: str, rows: list[tuple[float, int]]) -> None:
    gaps = np.array([g for g, _ in rows])
    hidden = np.array([h for _, h in rows])
    print(f"\n{name}: {len(rows)} object / box-overlapping instance pairs")
    if (hidden >= 0).any():
        hides = gaps[hidden > 0]
        print(f"  hiding some of the object ({len(hides)}): gap max {hides.max():.2f} px, "
              f"quantiles 50/90/99 % {np.percentile(hides, [50, 90, 99]).round(2).tolist()}")
        free = gaps[hidden == 0]
        if len(free):
            print(f"  hiding none ({len(free)}): gap median {np.median(free):.1f} px")
    print("  | reach px | occluders kept | hiding ones cut (their hidden px) |")
    print("  |---|---|---|")
    for r in REACHES:
        keep = gaps <= r
        cut = (~keep) & (hidden > 0)
        lost = int(hidden[cut].sum()) if cut.any() else 0
        print(f"  | {r} | {keep.sum()} / {len(gaps)} | "
              + (f"{cut.sum()} ({lost}) |" if (hidden >= 0).any() else "- |"))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--split", default="tune-occluded")
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--photos", help="a folder of prepared COCO photos too")
    args = p.parse_args()
    torch.set_num_threads(1)
    cfg = compose_config(["tracker=none", f"data.split={args.split}", "data.suite_scenes=null"])
    rows = [r for f in find_scenes(cfg)[: args.limit] for r in pairs(f, cfg, True)]
    report(f"synth {args.split}", rows)
    if args.photos:
        pcfg = compose_config(["tracker=none", "data=photos", f"data.root={args.photos}"])
        report(f"photos {args.photos}",
               [r for f in find_scenes(pcfg) for r in pairs(f, pcfg, False)])


if __name__ == "__main__":
    main()

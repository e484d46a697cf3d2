"""The person initialisers of ``recon-prepare`` on real photos: BlazePose (anny fitted to its
landmarks and placed again against the person's mask, the silhouette fit where they are
implausible) against the silhouette fit alone.

    ANNY_CACHE_DIR=~/.cache/anny OMP_NUM_THREADS=1 \\
        /usr/bin/time -v python benchmarks/person_init.py [--data DIR] [--method M]

On every photo of ``DIR`` (default recon/inputs/coco_persons, the built-in suite: COCO-2017
photos with COCO's instance polygons in ``<id>.txt``, YOLO-seg lines with COCO's 1-90
category ids) each person instance is initialised from its polygon's box in two settings:

- ``mask``: the detector gave COCO's mask (the silhouette fit sees the very mask it is
  scored on, so its IoU is an optimistic bound);
- ``box``: the detector gave the box only; GrabCut makes the mask from it, as
  ``recon-prepare`` does (BlazePose's mask replaces it where BlazePose initialised).

Per person: the IoU of the initial anny mesh, drawn under the photo's camera, with COCO's
mask; whether the fitted standing height (the rest pose of the fitted phenotype) is in
1.45-2.0 m — the silhouette fit always uses the average body (1.625 m), so it scores 100 % on
it by construction and the figure tells only whether BlazePose's bodies are adult-sized;
the share of the fitted body's 12 limb joints (COCO's shoulders to ankles) whose projection
lies in COCO's mask (grown by 2 % of the box's height: joints near an edge), which a wrong
pose or placement lowers for either initialiser; the initialiser's time per person
(GrabCut's, the same for both, apart). The table gives means (and the median mesh IoU)
over all people and over the people whose box is at least 100 pixels tall; then, on the
people BlazePose initialised, its fit before and after the placement against the mask
beside the silhouette fit. People whose mask meets the photo's edge (cut by the frame) are
summarised apart; ``--rows FILE`` writes every person's row as CSV. ``--method`` runs one
initialiser alone, so that ``/usr/bin/time -v`` gives its peak memory; the script prints
its own peak RSS too.
"""

from __future__ import annotations

import argparse
import logging
import resource
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

HEIGHT_RANGE = (1.45, 2.0)
TALL_PX = 100
AVERAGE_HEIGHT_M = 1.625  # the average anny body's standing height
JOINT_MARGIN = 0.02  # of the box's height: the mask grown for the joints-in-mask share


def _people(path: Path, shape: tuple[int, int]):
    from recon.inputs.detections_yolo import read_yolo_txt

    found, _ = read_yolo_txt(path, shape, None, coco_ids="90")
    return [d for d in found if d.name == "person" and d.mask is not None and d.mask.any()]


def _grabcut(image: np.ndarray, boxes: list) -> tuple[list[np.ndarray], float]:
    from recon.perception.box_prompted import BoxPrompt, BoxPromptedSegmenter

    start = time.perf_counter()
    made = BoxPromptedSegmenter([BoxPrompt("person", b) for b in boxes]).detect(image)
    return [d.mask for d in made], time.perf_counter() - start


def _cut(mask: np.ndarray) -> bool:
    """Whether the person's mask meets the photo's edge (the person runs on out of it), by
    the rule the silhouette fit uses (``recon.inputs.silhouette_init.cut_edges``)."""
    from recon.inputs.silhouette_init import cut_edges
    from recon.scene import mask_bbox

    return bool(cut_edges(mask_bbox(mask), mask.shape))


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def _joints_in_mask(model, human, camera, mask: np.ndarray, box) -> float:
    """The share of the body's 12 limb joints (COCO-17's 5-16) projected into ``mask`` grown
    by JOINT_MARGIN of the box's height."""
    import cv2

    from recon.inputs.regressors.anny_fit import target_points
    from recon.inputs.silhouette_init import human_params

    with torch.no_grad():
        body = model(human_params(model, human, camera), proxy=False)
        joints = target_points(model)(body)[0, 5:17].double().numpy()
    uv = camera.f * joints[:, :2] / joints[:, 2:] + (camera.cx, camera.cy)
    r = max(round(JOINT_MARGIN * (box[3] - box[1])), 1)
    grown = cv2.dilate(mask.astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8))
    h, w = mask.shape
    px = np.floor(uv).astype(int)
    ok = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    return float(grown[px[ok, 1], px[ok, 0]].sum() / len(px))


def _run(method: str, photo, persons, from_box: bool):
    from recon.inputs.prepare_people import blazepose_people, silhouette_people

    start = time.perf_counter()
    if method == "blazepose":
        humans, _, record, masks = blazepose_people(photo.image, persons,
                                                    [from_box] * len(persons), photo.camera)
    else:
        humans, _, record = silhouette_people(persons, photo.camera)
        masks = [None] * len(persons)
    return humans, record["people"], masks, time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path,
                   default=Path(__file__).parents[1] / "recon" / "inputs" / "coco_persons")
    p.add_argument("--method", choices=("both", "blazepose", "silhouette"), default="both")
    p.add_argument("--limit", type=int, help="the first N photos only")
    p.add_argument("--rows", type=Path, help="also write every person's row to this CSV")
    args = p.parse_args()
    logging.basicConfig(level=logging.ERROR)
    torch.set_num_threads(1)
    from recon.bodies import load_body_model
    from recon.inputs.photo import load_photo
    from recon.inputs.regressors.anny_fit import standing_height
    from recon.inputs.silhouette_init import draw_human

    model = load_body_model("anny", device="cpu")
    methods = ("blazepose", "silhouette") if args.method == "both" else (args.method,)
    rows, times, grabcut_time = [], {}, 0.0
    photos = sorted(args.data.glob("*.jpg"))[: args.limit]
    for path in photos:
        photo = load_photo(path)
        people = _people(path.with_suffix(".txt"), photo.image.shape[:2])
        if not people:
            continue
        boxes = [d.bbox for d in people]
        grabcut, seconds = _grabcut(photo.image, boxes)
        grabcut_time += seconds
        for setting, masks in (("mask", [d.mask for d in people]), ("box", grabcut)):
            persons = [(m, b, 1.0) for m, b in zip(masks, boxes, strict=True)]
            for method in methods:
                humans, said, refined, seconds = _run(method, photo, persons,
                                                         setting == "box")
                times[(method, setting)] = times.get((method, setting), 0.0) + seconds
                phen = torch.tensor([[h.phenotype.get(n, 0.5) for n in model.phenotype_names]
                                     for h in humans], dtype=model.dtype)
                heights = standing_height(model, phen).cpu().numpy()
                for k, (d, h) in enumerate(zip(people, humans, strict=True)):
                    mask = refined[k] if refined[k] is not None else masks[k]
                    rows.append({"photo": path.stem, "person": k, "setting": setting,
                                 "method": method,
                                 "source": said[k].get("source", "silhouette"),
                                 "fallback": said[k].get("fallback"),
                                 "tall": d.bbox[3] - d.bbox[1] >= TALL_PX,
                                 "cut": _cut(d.mask),
                                 "iou": _iou(draw_human(model, h, photo.camera), d.mask),
                                 "height": float(heights[k]),
                                 "joints": _joints_in_mask(model, h, photo.camera, d.mask,
                                                           d.bbox),
                                 "roi_scale": said[k].get("roi_scale"),
                                 "refit": said[k].get("mask_refit"),
                                 "mask_iou": _iou(mask, d.mask)})
        print(f"{path.stem}: {len(people)} people", file=sys.stderr, flush=True)
    _table(rows, times, grabcut_time, len(photos))
    if args.rows is not None:
        import csv

        with args.rows.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["photo"])
            writer.writeheader()
            writer.writerows(rows)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"\npeak RSS of this process: {peak:.0f} MB (methods: {', '.join(methods)})")


def _kind(reason: str) -> str:
    """The fallback's sign without its figures."""
    if "body landmarks visible" in reason:
        return "too few landmarks visible"
    if " m (expected" in reason:
        return "a limb out of range"
    if "visible landmarks on the person" in reason:
        return "landmarks off the person's mask or box"
    return reason.split(" (")[0].split(" 0.")[0].split(" -")[0]


def _table(rows: list[dict], times: dict, grabcut_time: float, photos: int) -> None:
    n_people = len({(r["photo"], r["person"]) for r in rows})
    print(f"{photos} photos, {n_people} people; GrabCut {grabcut_time / max(n_people, 1):.2f}"
          " s per person (the box setting's masks)\n")
    print("| setting | initialiser | people | from BlazePose | mesh IoU (all) | median | mesh IoU "
          f"(box >= {TALL_PX} px) | joints in mask | height in {HEIGHT_RANGE[0]}-"
          f"{HEIGHT_RANGE[1]} m* | person mask IoU | s per person |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for setting in ("mask", "box"):
        for method in ("blazepose", "silhouette"):
            sel = [r for r in rows if r["setting"] == setting and r["method"] == method]
            if not sel:
                continue
            tall = [r["iou"] for r in sel if r["tall"]]
            bp = sum(r["source"] == "blazepose" for r in sel)
            ok = np.mean([HEIGHT_RANGE[0] <= r["height"] <= HEIGHT_RANGE[1] for r in sel])
            print(f"| {setting} | {method} | {len(sel)} | {bp} | "
                  f"{np.mean([r['iou'] for r in sel]):.3f} | "
                  f"{np.median([r['iou'] for r in sel]):.3f} | "
                  f"{np.mean(tall) if tall else float('nan'):.3f} ({len(tall)}) | "
                  f"{100 * np.mean([r['joints'] for r in sel]):.0f} % | "
                  f"{100 * ok:.0f} % | {np.mean([r['mask_iou'] for r in sel]):.3f} | "
                  f"{times[(method, setting)] / len(sel):.2f} |")
    print(f"\n* the silhouette fit always uses the average body ({AVERAGE_HEIGHT_M} m): 100 % by "
          "construction; the figure says only whether BlazePose's bodies are adult-sized. "
          "Joints in mask: the share of the fitted body's 12 limb joints projected into COCO's "
          f"mask (grown by {100 * JOINT_MARGIN:.0f} % of the box's height).")
    for setting in ("mask", "box"):
        cut = [r for r in rows if r["setting"] == setting and r["cut"]]
        if cut:
            print(f"\n{setting}: people whose mask meets the photo's edge: " + "; ".join(
                f"{method} {len(sel)}, mesh IoU {np.mean([r['iou'] for r in sel]):.3f} (median "
                f"{np.median([r['iou'] for r in sel]):.3f}, from BlazePose "
                f"{sum(r['source'] == 'blazepose' for r in sel)})"
                for method in ("blazepose", "silhouette")
                if (sel := [r for r in cut if r["method"] == method])))
    for setting in ("mask", "box"):
        bp = [r for r in rows if r["setting"] == setting and r["source"] == "blazepose"]
        retried = [r for r in bp if r["roi_scale"] not in (None, 1.1)]
        if retried:
            print(f"\n{setting}: {len(retried)} people found only by a larger square ("
                  + ", ".join(f"{c} at {s} x" for s, c in sorted(Counter(
                      r["roi_scale"] for r in retried).items()))
                  + f"): mesh IoU {np.mean([r['iou'] for r in retried]):.3f}, joints in mask "
                  f"{100 * np.mean([r['joints'] for r in retried]):.0f} %")
    for setting in ("mask", "box"):
        why = Counter(_kind(r["fallback"]) for r in rows
                      if r["setting"] == setting and r["fallback"])
        print(f"\n{setting}: fallbacks to the silhouette: " + "; ".join(
            f"{c} x {w}" for w, c in why.most_common()))
    pairs = {}
    for r in rows:
        pairs.setdefault((r["setting"], r["photo"], r["person"]), {})[r["method"]] = r
    for setting in ("mask", "box"):
        both = [v for (s, *_), v in pairs.items() if s == setting and len(v) == 2
                and v["blazepose"]["source"] == "blazepose"]
        if both:
            gain = [v["blazepose"]["iou"] - v["silhouette"]["iou"] for v in both]
            heights = [v["blazepose"]["height"] for v in both]
            refits = [v["blazepose"]["refit"] for v in both if v["blazepose"]["refit"]]
            print(f"\n{setting}: the {len(both)} people BlazePose initialised: mesh IoU "
                  f"{np.mean([v['blazepose']['iou'] for v in both]):.3f} vs silhouette "
                  f"{np.mean([v['silhouette']['iou'] for v in both]):.3f} (better for "
                  f"{sum(g > 0 for g in gain)}); joints in mask "
                  f"{100 * np.mean([v['blazepose']['joints'] for v in both]):.0f} % vs "
                  f"{100 * np.mean([v['silhouette']['joints'] for v in both]):.0f} %; fitted "
                  f"height {np.min(heights):.2f}-{np.max(heights):.2f} m, median "
                  f"{np.median(heights):.2f} m")
            if refits:
                print(f"{setting}: placed again against the "
                      f"{'detection' if setting == 'mask' else 'BlazePose'} mask: kept for "
                      f"{sum(f['kept'] for f in refits)} of {len(refits)}; IoU with that mask "
                      f"{np.mean([f['iou_before'] for f in refits]):.3f} before, "
                      f"{np.mean([max(f['iou_before'], f['iou_after']) for f in refits]):.3f}"
                      " after")


if __name__ == "__main__":
    main()

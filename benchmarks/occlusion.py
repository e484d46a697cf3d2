"""What the occlusion-aware object fit (inpainting, re-detection, subset choice, tau) changes.

    python benchmarks/occlusion.py [--suite synth-v3|synth-v2]
                                   [--split tune|test|tune-occluded|test-occluded|... | --root DIR]
                                   [--variants NAME|KEY=VALUE[,KEY=VALUE] ...]
                                   [--limit N] [--method ours|paper|phosa] [--whole]
                                   [--per-scene]

For each variant (a set of config overrides on ours' object stage alone — ``method=ours``,
or ``--method paper`` for the paper's own, with the human and joint stages off: people as
the regressor placed them, objects as stage 2 fitted them), on the suite's split
(``test-occluded``: 24 held-out scenes of the occluded kind, for more than the test split's
six), prints per scene kind (occluded, and all kinds)
the objects' translation error, symmetric rotation error and
surface error (m), the amodal IoU of the chosen target mask (the object's ground-truth mesh
rendered alone), the share of objects whose chosen subset removed an occluder, E_HO-depth
(depth order judged on the detected masks) and PCDR_HO (human-object depth order judged
against the ground truth: the verdict where the two disagree).
``--oracle`` measures instead what bounds the objects' translation error: each object fitted
(ours' stage 2, one exemplar at a time) to its visible mask with η (what ``no_inpaint``
fits), to its true amodal mask (what a perfect inpainter and re-detector would give), and to
each of them at the object's true size (ground truth the method never has) — the objects'
centroid error and signed depth error per target.

``--whole`` runs the whole method instead (human and joint stages too): the figures are
then ours' final ones, the joint stage's depth order and contact acting on the fitted objects.
Noise: each figure comes with a paired bootstrap 95 % interval of its difference from the
first variant (scenes resampled), so a change inside it is noise. Below the table: per
variant the medians, the scenes where it is better / tied / worse than the first variant
(centroid error, 1 cm ties; rotation, 5 degree ties) and its flips: scenes whose symmetric
rotation error exceeds 150 degrees where ``no_inpaint`` (when among the variants) is under 30.
``--per-scene`` also prints every scene's centroid and rotation error per variant. ``--root``
takes a folder of generated scenes instead of a built-in split (a further held-out set:
``recon-synth --out DIR --seed 31 --count 24 --kind occluded``).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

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
    "no_visible_rotation": ["ablation=no_visible_rotation"],
    "no_occluder_order": ["ablation=no_occluder_order"],
    "tau=0": ["occlusion.iou_threshold=0.0"],
    "tau=0.05": ["occlusion.iou_threshold=0.05"],
    "tau=0.1": ["occlusion.iou_threshold=0.1"],
    "tau=0.2": ["occlusion.iou_threshold=0.2"],
    "tau=0.3": ["occlusion.iou_threshold=0.3"],
}
KEYS = ("trans_err_O_m", "rot_err_sym_deg", "surf_err_O_m", "amodal_iou", "removed",
        "E_HO-depth", "PCDR_HO")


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


def run_variant(overrides: list[str], folders, whole: bool = False, method: str = "ours"
                ) -> dict[str, dict[str, list]]:
    stages = [] if whole else ["method.humans.enabled=false", "method.joint.enabled=false"]
    cfg = compose_config([f"method={method}", *stages, "tracker=none", *overrides])
    per_kind: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for folder in folders:
        inp = load_scene_input(folder)
        out = reconstruct_scene(inp, cfg, device="cpu")
        scores = metrics.score_scene(out.result, gt=inp.gt)
        objs = object_rows(out, inp)
        scene = {k: scores.get(k) for k in ("trans_err_O_m", "rot_err_sym_deg",
                                            "surf_err_O_m", "E_HO-depth", "PCDR_HO")}
        for key in ("amodal_iou", "removed"):
            scene[key] = float(np.mean([o[key] for o in objs])) if objs else None
        scene["scene"] = folder.name
        for kind in (inp.gt.meta["kind"], "all"):
            for key, value in scene.items():
                per_kind[kind][key].append(value)
    return per_kind


ORACLE_TARGETS = ("visible + eta", "true amodal", "visible + eta, true size",
                  "true amodal, true size")


def oracle_rows(folders) -> dict[str, list[dict]]:
    """Per target of ORACLE_TARGETS, per object: centroid error (m), signed relative depth
    error and the fitted silhouette's IoU with the amodal mask."""
    from eval.metrics.ground_truth import surface_centroid
    from recon.objects import load_library
    from recon.optimize.common import StageRecord
    from recon.optimize.objects import Candidate, choose_fit, fit_candidates, object_fit
    from recon.perception.masks import no_occlusion_indicator
    from recon.pipeline_parts import detect
    from recon.stage_settings import stage_settings

    cfg = compose_config(["method=ours", "tracker=none"])
    settings = stage_settings(cfg).objects
    library = load_library()
    out: dict[str, list[dict]] = {t: [] for t in ORACLE_TARGETS}
    for folder in folders:
        inp = load_scene_input(folder)
        found = detect(inp, cfg)
        for k, det in enumerate(found):
            if det.category == "person" or det.category not in library.categories:
                continue
            gt = max(inp.gt.objects(), key=lambda g: (g.mask & det.mask).sum(), default=None)
            if gt is None or not (gt.mask & det.mask).any():
                continue
            amodal = amodal_mask(gt, inp.camera)
            others = np.zeros_like(det.mask)
            for j, d in enumerate(found):
                if j != k:
                    others |= d.mask
            visible = Candidate((), det.mask, no_occlusion_indicator(det.mask, others))
            full = Candidate((), amodal, None)
            gt_extent = _longest_dimension(gt)
            gt_centre = surface_centroid(gt.vertices, gt.faces)
            exemplars = library.exemplars(det.category)[: settings.exemplars]
            for name in ORACLE_TARGETS:
                cand = full if "amodal" in name else visible
                fits = []
                for ex in exemplars:
                    extent = float(np.ptp(np.asarray(ex.vertices), axis=0).max())
                    scale = (gt_extent / extent if "true size" in name
                             else float(library.scale_prior(det.category).mean))
                    fits += fit_candidates(det.category, [ex], [cand], det.mask, inp.camera,
                                           scale, settings, StageRecord("oracle"), "cpu")
                best = choose_fit(fits, settings.subset_rule)
                fit = object_fit("o", det.category, library.get(best.exemplar), best,
                                 det.mask, inp.camera, float(np.exp(best.log_s)), 1.0, "cpu")
                with torch.no_grad():
                    verts = fit.world().numpy()
                centre = surface_centroid(verts, fit.faces.numpy())
                sil = amodal_mask(type(gt)("o", "object", det.category, verts,
                                           fit.faces.numpy()), inp.camera)
                union = (sil | amodal).sum()
                out[name].append({
                    "trans": float(np.linalg.norm(centre - gt_centre)),
                    "depth": float((centre[2] - gt_centre[2]) / gt_centre[2]),
                    "sil_iou": float((sil & amodal).sum() / union) if union else 0.0})
    return out


def _longest_dimension(inst) -> float:
    """The longest bounding-box dimension of a ground-truth object in its own frame (its
    meta rotation and translation undone), as the library measures its exemplars."""
    v = np.asarray(inst.vertices, np.float64)
    if "rotation" in inst.meta and "translation" in inst.meta:
        v = (v - np.asarray(inst.meta["translation"])) @ np.asarray(inst.meta["rotation"])
    return float(np.ptp(v, axis=0).max())


def print_oracle(split: str, rows: dict[str, list[dict]]) -> None:
    n = len(rows[ORACLE_TARGETS[0]])
    print(f"\n{split}: what bounds the objects' translation ({n} objects; stage 2 "
          "fitted to each target)")
    print("| target | centroid m | signed depth error % | abs depth error % | "
          "fitted silhouette amodal IoU |")
    print("|---|---|---|---|---|")
    for name in ORACLE_TARGETS:
        r = rows[name]
        depth = np.array([x["depth"] for x in r])
        print(f"| {name} | {np.mean([x['trans'] for x in r]):.3f} | {100 * depth.mean():+.1f} | "
              f"{100 * np.abs(depth).mean():.1f} | {np.mean([x['sil_iou'] for x in r]):.3f} |")


def _paired(a: list, b: list, rng) -> tuple[float, float, float, int]:
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]
    if not pairs:
        return float("nan"), float("nan"), float("nan"), 0
    x, y = np.array(pairs).T
    diffs = [np.mean((y - x)[rng.integers(0, len(x), len(x))]) for _ in range(2000)]
    return float(np.mean(y)), *np.percentile(diffs, [2.5, 97.5]), len(x)


def _overrides(variant: str) -> list[str]:
    if variant in VARIANTS:
        return VARIANTS[variant]
    if "=" not in variant:
        raise SystemExit(f"--variants: '{variant}' is neither one of {', '.join(VARIANTS)} "
                         "nor config overrides (key=value[,key=value])")
    return variant.split(",")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="synth-v3", choices=("synth-v3", "synth-v2"))
    p.add_argument("--split", default="tune", choices=tuple(SUITES["synth-v3"].splits))
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), metavar="VARIANT",
                   help=f"named ({', '.join(VARIANTS)}) or config overrides joined by "
                        "commas (e.g. method.extras.occluder_order.margin=0.1)")
    p.add_argument("--root", default=None,
                   help="a folder of scenes (recon-synth --kind occluded) instead of --split")
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--method", default="ours", choices=("ours", "paper", "phosa"),
                   help="the method whose object stage the variants change (default ours; "
                        "paper: the paper's own search per occluder subset)")
    p.add_argument("--oracle", action="store_true",
                   help="fit each object to its visible and its true amodal mask, at the "
                        "prior's and at the true size, instead of the variants")
    p.add_argument("--whole", action="store_true",
                   help="run the whole method (human and joint stages too), not stage 2 alone")
    p.add_argument("--per-scene", action="store_true",
                   help="print each scene's centroid and rotation error per variant")
    args = p.parse_args()
    torch.set_num_threads(1)
    if args.root is not None and not Path(args.root).is_dir():
        raise SystemExit(f"--root {args.root}: not a folder; expected a folder of scene folders "
                         "(recon-synth --out DIR --kind occluded)")
    root = ensure_suite(args.suite, args.split) if args.root is None else args.root
    if args.root is not None:
        args.split = f"{args.root} (folder)"
    folders = find_scenes(compose_config([f"data.root={root}"]))[: args.limit]
    if args.oracle:
        print_oracle(f"{args.suite} {args.split}", oracle_rows(folders))
        return
    overrides = {name: _overrides(name) for name in args.variants}  # a bad one fails first
    results = {}
    for name in args.variants:
        t0 = time.perf_counter()
        results[name] = run_variant(overrides[name], folders, args.whole, args.method)
        print(f"{name}: {time.perf_counter() - t0:.0f} s", flush=True)
    rng = np.random.default_rng(0)
    first = args.variants[0]
    split = SUITES[args.suite].splits.get(args.split)
    if split is None:
        kinds: tuple[str, ...] = ("occluded",)
    else:
        kinds = (split.kind,) if split.kind else ("occluded", "all")
    for kind in kinds:
        scope = "whole method" if args.whole else "object stage alone"
        print(f"\n{args.suite} {args.split}, kind {kind}, {scope}; mean [95 % interval of "
              f"the paired difference from {first}] (n scenes)")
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
        print_robust(results, args.variants, kind)
        if args.per_scene:
            print_per_scene(results, args.variants, kind)


def _pairs(a: list, b: list) -> list[tuple[float, float]]:
    return [(x, y) for x, y in zip(a, b, strict=True) if x is not None and y is not None]


def print_robust(results, variants: list[str], kind: str) -> None:
    """Medians, per-scene wins against the first variant and flips, per variant."""
    first = variants[0]
    ref = results["no_inpaint"][kind]["rot_err_sym_deg"] if "no_inpaint" in results else None
    print(f"\n| variant | median centroid m | median rotation deg | centroid better / tied / "
          f"worse than {first} | rotation better / tied / worse | flips |")
    print("|---|---|---|---|---|---|")
    for name in variants:
        row = results[name][kind]
        cells = []
        for key in ("trans_err_O_m", "rot_err_sym_deg"):
            vals = [v for v in row[key] if v is not None]
            cells.append(f"{np.median(vals):.3f}" if vals else "-")
        for key, tie in (("trans_err_O_m", 0.01), ("rot_err_sym_deg", 5.0)):
            d = [y - x for x, y in _pairs(results[first][kind][key], row[key])]
            cells.append(f"{sum(v < -tie for v in d)} / {sum(abs(v) <= tie for v in d)} / "
                         f"{sum(v > tie for v in d)}")
        flips = "-" if ref is None else str(sum(
            r < 30.0 and v > 150.0 for r, v in _pairs(ref, row["rot_err_sym_deg"])))
        print(f"| {name} | " + " | ".join([*cells, flips]) + " |")


def print_per_scene(results, variants: list[str], kind: str) -> None:
    print("\n| scene | " + " | ".join(f"{v} centroid m / rotation deg" for v in variants)
          + " |")
    print("|---" * (len(variants) + 1) + "|")
    scenes = results[variants[0]][kind]["scene"]
    for i, scene in enumerate(scenes):
        cells = []
        for name in variants:
            t, r = (results[name][kind][k][i] for k in ("trans_err_O_m", "rot_err_sym_deg"))
            cells.append("-" if t is None else f"{t:.3f} / {r:.0f}")
        print(f"| {scene} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

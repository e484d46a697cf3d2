"""What ours' pruned pose search changes against PHOSA's full search, on the object stage
alone (people as the regressor placed them, objects as stage 2 fitted them).

    python benchmarks/pruned_search.py [--split tune] [--scenes N] [--survivors 16,32,64]
        [--variant NAME=OVERRIDE[,OVERRIDE] ...] [--save DIR] [--merge DIR]

On the first N scenes with objects of the synth suite's split (``data.split``; tune
settings on ``tune`` only), each variant (``full``: ``ablation=no_pruned_search``; ``K=k``:
ours with ``survivors`` k; extra ``--variant``s) fits every object cold (no disk cache, one
torch thread). Prints per variant: the objects' centroid error (median and mean over
objects, m), the catastrophe rate (``eval.metrics.catastrophes``), the symmetric rotation
error (median, mean, deg), the share of objects whose fit is the full search's (the same
search loss within 1e-5), the pose searches and the object stage's CPU seconds per scene
(median and mean). ``--save DIR`` writes each variant's rows to DIR/<variant>.json as it
finishes; ``--merge DIR`` prints the table of every variant saved there (e.g. the full search
and the pruned ones measured by two processes).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from eval.metrics.catastrophes import is_catastrophe
from eval.metrics.ground_truth import match_instances, object_rotation_error, surface_centroid
from recon.bodies import load_body_model
from recon.config import compose_config
from recon.harness.scenes import find_scenes
from recon.objects import load_library
from recon.pipeline import load_scene_input
from recon.pipeline_parts import build_people, detect, fit_objects, to_scene
from recon.stage_settings import stage_settings


def object_stage(folder, cfg, model, library) -> dict:
    """One scene's object stage, cold: CPU seconds, searches and per-object errors."""
    inp = load_scene_input(folder)
    detections = detect(inp, cfg)
    people = build_people(inp, detections, model, "cpu")
    cpu = time.process_time()
    fits, record = fit_objects(inp, detections, library, stage_settings(cfg), None, "cpu",
                               None, people)
    cpu = time.process_time() - cpu
    scene = to_scene(inp, people, fits, model, "objects", False)
    loss = {o.id: o.loss for o in fits}
    objects = []
    for m in match_instances(scene, inp.gt):
        if m.pred.kind != "object":
            continue
        pred = surface_centroid(m.pred.vertices, m.pred.faces)
        true = surface_centroid(m.gt.vertices, m.gt.faces)
        dist = float(np.linalg.norm(pred - true))
        objects.append({"id": m.pred.id, "loss": loss[m.pred.id], "centroid": dist,
                        "catastrophe": is_catastrophe("object", dist, float(true[2])),
                        "rotation": object_rotation_error(m.pred, m.gt, symmetric=True)})
    return {"cpu": cpu, "searches": record.meta.get("searches", 0), "objects": objects}


def summarise(name: str, rows: list[dict], reference: list[dict] | None) -> str:
    objects = [o for r in rows for o in r["objects"]]
    cen = np.array([o["centroid"] for o in objects])
    rot = np.array([o["rotation"] for o in objects if o["rotation"] is not None])
    cat = 100.0 * np.mean([o["catastrophe"] for o in objects])
    same = "-"
    if reference is not None:
        ref = {(i, o["id"]): o["loss"] for i, r in enumerate(reference) for o in r["objects"]}
        hits = [abs(o["loss"] - ref[(i, o["id"])]) <= 1e-5 * abs(ref[(i, o["id"])])
                for i, r in enumerate(rows) for o in r["objects"] if (i, o["id"]) in ref]
        same = f"{100.0 * np.mean(hits):.0f} %"
    cpu = np.array([r["cpu"] for r in rows])
    searches = np.mean([r["searches"] for r in rows])
    return (f"| {name} | {np.median(cen):.3f} | {cen.mean():.3f} | {cat:.1f} | "
            f"{np.median(rot):.1f} | {rot.mean():.1f} | {same} | {searches:.1f} | "
            f"{np.median(cpu):.1f} | {cpu.mean():.1f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--split", default="tune")
    p.add_argument("--scenes", type=int, default=9, help="the first N scenes with objects")
    p.add_argument("--survivors", default="16,32,64")
    p.add_argument("--variant", nargs="*", default=[], metavar="NAME=OVERRIDES",
                   help="extra variants: a name, '=', config overrides joined by commas")
    p.add_argument("--no-full", action="store_true", help="leave out the full search")
    p.add_argument("--save", type=Path, help="write each variant's rows here")
    p.add_argument("--merge", type=Path, help="print the table of the variants saved here")
    args = p.parse_args()
    if args.merge is not None:
        saved = {f.stem: json.loads(f.read_text()) for f in sorted(args.merge.glob("*.json"))}
        if "full" in saved:
            saved = {"full": saved.pop("full"), **saved}
        print_table(args.split, saved)
        return
    torch.set_num_threads(1)
    base = ["method=ours", "tracker=none", "cache.enabled=false", f"data.split={args.split}",
            "data.suite_scenes=null"]
    variants = {} if args.no_full else {"full": ["ablation=no_pruned_search"]}
    for k in (int(x) for x in args.survivors.split(",") if x):
        variants[f"K={k}"] = [f"method.extras.pruned_search.survivors={k}"]
    for item in args.variant:
        name, _, overrides = item.partition("=")
        variants[name] = overrides.split(",")
    folders = [f for f in find_scenes(compose_config(base))
               if load_scene_input(f).gt.objects()][: args.scenes]
    model, library = load_body_model("anny", device="cpu"), load_library()
    results = {}
    for name, overrides in variants.items():
        cfg = compose_config([*base, *overrides])
        results[name] = [object_stage(f, cfg, model, library) for f in folders]
        print(f"{name}: {sum(r['cpu'] for r in results[name]):.0f} CPU s", flush=True)
        if args.save is not None:
            args.save.mkdir(parents=True, exist_ok=True)
            (args.save / f"{name}.json").write_text(json.dumps(results[name], default=float))
    print_table(args.split, results)


def print_table(split: str, results: dict[str, list[dict]]) -> None:
    rows = next(iter(results.values()))
    n = sum(len(r["objects"]) for r in rows)
    print(f"\nsynth {split}: {len(rows)} scenes, {n} objects, object stage alone")
    print("| variant | centroid median m | centroid mean m | catastrophes % | rot median deg "
          "| rot mean deg | fit = full search's | searches / scene | CPU s / scene median "
          "| mean |")
    print("|---" * 10 + "|")
    reference = results.get("full")
    for name, rows in results.items():
        print(summarise(name, rows, None if name == "full" else reference))


if __name__ == "__main__":
    main()

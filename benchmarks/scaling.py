"""Time and peak memory per stage against the number of people and objects.

    python benchmarks/scaling.py [--photos DIR] [--base SCENE] [--people 1,2,4,8,14]
        [--objects 0,2,6] [--synth N] [--profile] [--out DIR] [OVERRIDES ...]

Scenes, each reconstructed once by the pipeline's entry point (``recon.pipeline.
reconstruct_scene``, cold: no disk cache, ``optim.threads`` torch threads: 1 unless an
override says otherwise; the pose search runs its batches on that many) with the job config
that ``recon-run OVERRIDES`` would get:

- ``--photos DIR``: every prepared photo (recon-prepare scene folders, ``data.detector=coco``)
  under DIR as it is;
- ``--base SCENE`` (default: the photo under ``--photos`` with the most people): sub-scenes of
  that photo with its first n people and first m objects (detection file order), for every n
  of ``--people`` and m of ``--objects`` it has, written under ``--out``; a person kept keeps
  the regressor output matched to its box;
- ``--synth N``: the first N scenes of the built-in synthetic suite (``data.split``).

Prints one row per scene (people, objects, close pairs, seconds per stage, CPU seconds, the object
stage's pose searches (one per distinct target, all its exemplars together), the peak memory
of the stage that peaked, and the stage that dominates; the first scene runs once before,
uncounted, so that one-off start-up is in no row), then, per objects count, how the
total grows with people (seconds per added person and per added close pair, a pair of
instances whose image boxes overlap, between sizes). With ``--profile`` each
scene also runs under cProfile and the row names the dominant term among the renderer, the
loss terms, SDF grids, re-detection and inpainting (largest cumulative time; nested calls of
one group are counted once). Writes ``scaling.csv`` and ``scaling.png`` (total and stage
seconds against people) under ``--out``.

This machine's speed varies by about 2x over an hour (other tenants of its host): a
yardstick, the median of 30 single-thread 384x384 float32 matrix products, is timed before
and after the scenes and printed with them, so that two runs can be told apart by it.
"""

from __future__ import annotations

import argparse
import cProfile
import csv
import json
import os
import pstats
import shutil
import sys
import tempfile
import time
from pathlib import Path

import torch

from recon.config import compose_config
from recon.harness.scenes import find_scenes
from recon.perception.occluders import box_iou
from recon.pipeline import load_scene_input, reconstruct_scene

STAGES = ("detect", "place_humans", "objects", "ground", "humans", "joint")
COCO_PERSON = 1

# Profile groups: (label, file suffix, function names or None for every function there).
TERMS = (
    ("renderer", "recon/render/differentiable.py", ("render_meshes",)),
    ("silhouette loss", "recon/losses/silhouette.py", None),
    ("depth order", "recon/losses/depth_order.py", None),
    ("collision (SDF sampling)", "recon/losses/collision.py", None),
    ("interaction", "recon/losses/interaction.py", None),
    ("SDF grids", "recon/losses/sdf.py", ("sdf_grid",)),
    ("re-detection (GrabCut)", "recon/perception/box_prompted.py", ("grabcut_mask",)),
    ("re-detection (colour key)", "recon/perception/colour_key.py", ("detect",)),
    ("inpainting", "recon/perception/inpaint.py", ("inpaint",)),
    ("backward pass", "~", ("<method 'run_backward' of 'torch._C._EngineBase' objects>",)),
)


def _entries(path: Path) -> list:
    return json.loads(path.read_text())


def _xyxy(box) -> tuple[float, float, float, float]:
    x, y, w, h = box
    return (x, y, x + w, y + h)


def write_sub_scene(base: Path, out: Path, people: int, objects: int) -> tuple[int, int]:
    """A copy of the prepared photo ``base`` with its first ``people`` person detections and
    first ``objects`` other detections (file order), and the regressor outputs matched to the
    kept people by box IoU; returns the (people, objects) it has."""
    entries = _entries(base / "detections.json")
    persons = [e for e in entries if e["category_id"] == COCO_PERSON][:people]
    others = [e for e in entries if e["category_id"] != COCO_PERSON][:objects]
    humans_doc = json.loads((base / "init" / "humans.json").read_text())
    kept, used = [], set()
    for det in persons:
        box = _xyxy(det["bbox"])
        scored = [(box_iou(box, tuple(h["bbox"])), k) for k, h in enumerate(humans_doc["humans"])
                  if k not in used]
        if scored:
            iou, k = max(scored)
            if iou > 0.1:
                used.add(k)
                kept.append(humans_doc["humans"][k])
    if out.exists():
        shutil.rmtree(out)
    (out / "init").mkdir(parents=True)
    for name in ("image.png", "camera.json", "prepare.json"):
        if (base / name).is_file():
            shutil.copy(base / name, out / name)
    (out / "detections.json").write_text(json.dumps(persons + others))
    (out / "init" / "humans.json").write_text(json.dumps({**humans_doc, "humans": kept}))
    return len(kept), len(others)


def dominant_term(stats: pstats.Stats) -> tuple[str, float]:
    """The TERMS group with the largest cumulative time, and its share of the run."""
    best, best_time = "", 0.0
    total = max(stats.total_tt, 1e-9)
    groups = {label: 0.0 for label, _, _ in TERMS}
    for (filename, _, function), (_, _, _, cumulative, _) in stats.stats.items():
        for label, suffix, names in TERMS:
            if filename.endswith(suffix) and (names is None or function in names):
                groups[label] = max(groups[label], cumulative)
    for label, seconds in groups.items():
        if seconds > best_time:
            best, best_time = label, seconds
    return best, best_time / total


def run_scene(folder: Path, cfg, profile: bool) -> dict:
    """One cold reconstruction: seconds and peak MiB per stage, CPU seconds, counts."""
    inp = load_scene_input(folder, bool(cfg.data.get("assume_default_focal", False)))
    profiler = cProfile.Profile() if profile else None
    wall, cpu = time.perf_counter(), time.process_time()
    if profiler is not None:
        profiler.enable()
    outcome = reconstruct_scene(inp, cfg, cache=None, device=cfg.optim.device)
    if profiler is not None:
        profiler.disable()
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    kinds = [i.kind for i in outcome.init.instances]
    row = {"scene": folder.name, "people": kinds.count("human"),
           "objects": len(kinds) - kinds.count("human"),
           "pairs": close_pairs([i.bbox for i in outcome.init.instances]),
           "total_s": wall, "cpu_s": cpu}
    peaks = {}
    for record in outcome.stages:
        row[f"{record.name}_s"] = record.seconds
        if record.name == "objects":
            row["searches"] = record.meta.get("searches", 0)
        if record.peak_mb is not None:
            peaks[record.name] = record.peak_mb
    row["peak_mb"] = max(peaks.values()) if peaks else float("nan")
    row["peak_stage"] = max(peaks, key=peaks.get) if peaks else ""
    timed = {s: row.get(f"{s}_s", 0.0) for s in STAGES}
    row["dominant_stage"] = max(timed, key=timed.get)
    if profiler is not None:
        row["dominant_term"], row["term_share"] = dominant_term(pstats.Stats(profiler))
    return row


def close_pairs(boxes: list) -> int:
    """Unordered instance pairs whose image boxes overlap (the pairs a pairwise term can
    touch, as the growth line counts them); instances without a box are left out."""
    known = [b for b in boxes if b is not None]
    return sum(box_iou(a, b) > 0.0 for k, a in enumerate(known) for b in known[k + 1:])


def _sizes(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.3g}" if value == value else "-"
    return str(value)


def yardstick() -> float:
    """Milliseconds for one 384x384 float32 matrix product on one thread (median of 30):
    the machine's speed at the time, printed beside the scenes' figures."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    a = torch.rand(384, 384, generator=torch.Generator().manual_seed(0))
    times = []
    for _ in range(33):
        start = time.perf_counter()
        a @ a
        times.append(time.perf_counter() - start)
    torch.set_num_threads(threads)
    return 1e3 * sorted(times[3:])[len(times[3:]) // 2]


def print_table(rows: list[dict], profile: bool) -> None:
    cols = (["source", "scene", "people", "objects", "pairs"] + [f"{s}_s" for s in STAGES]
            + ["total_s", "cpu_s", "searches", "peak_mb", "peak_stage", "dominant_stage"]
            + (["dominant_term", "term_share"] if profile else []))
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for row in rows:
        print("| " + " | ".join(_fmt(row.get(c, "")) for c in cols) + " |")


def print_growth(rows: list[dict]) -> None:
    """Per objects count, seconds per added person between consecutive sizes."""
    series: dict[int, list[dict]] = {}
    for row in rows:
        if row["source"] == "sub-scene":
            series.setdefault(row["objects"], []).append(row)
    for objects, items in sorted(series.items()):
        items.sort(key=lambda r: r["people"])
        steps = []
        for a, b in zip(items, items[1:], strict=False):
            if b["people"] > a["people"]:
                added = b["total_s"] - a["total_s"]
                per = added / (b["people"] - a["people"])
                pairs = b["pairs"] - a["pairs"]
                per_pair = f", {added / pairs:+.2f} s per added close pair" if pairs > 0 else ""
                steps.append(f"{a['people']}->{b['people']}: {per:+.2f} s/person "
                             f"({pairs:+d} close pairs{per_pair})")
        print(f"objects={objects}: " + ("; ".join(steps) if steps else "one size only"))


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series: dict[int, list[dict]] = {}
    for row in rows:
        if row["source"] == "sub-scene":
            series.setdefault(row["objects"], []).append(row)
    if not series:
        return
    fig, axes = plt.subplots(1, len(series), figsize=(5 * len(series), 4), squeeze=False)
    for ax, (objects, items) in zip(axes[0], sorted(series.items()), strict=True):
        items.sort(key=lambda r: r["people"])
        people = [r["people"] for r in items]
        ax.plot(people, [r["total_s"] for r in items], "k-o", label="total")
        for stage in STAGES:
            ax.plot(people, [r.get(f"{stage}_s", 0.0) for r in items], "--.", label=stage)
        ax.set_xlabel("people")
        ax.set_ylabel("seconds")
        ax.set_title(f"{objects} object" + ("" if objects == 1 else "s"))
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--photos", type=Path, help="folder of recon-prepare scene folders")
    parser.add_argument("--base", type=Path, help="the prepared photo to take sub-scenes of")
    parser.add_argument("--people", default="1,2,4,8,14")
    parser.add_argument("--objects", default="0,6")
    parser.add_argument("--synth", type=int, default=0, help="also the first N synth scenes")
    parser.add_argument("--profile", action="store_true", help="name the dominant term")
    parser.add_argument("--out", type=Path, help="folder for sub-scenes, csv and plot")
    parser.add_argument("overrides", nargs="*", help="recon-run overrides (e.g. method=phosa)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="recon-scaling-"))
    out.mkdir(parents=True, exist_ok=True)
    base_cfg = ["tracker=none", "cache.enabled=false", *args.overrides]
    torch.set_num_threads(int(compose_config(base_cfg).optim.threads))  # as a job would
    jobs: list[tuple[str, Path, list[str]]] = []
    photos = []
    if args.photos is not None:
        photo_cfg = compose_config([*base_cfg, "data=photos", f"data.root={args.photos}"])
        photos = find_scenes(photo_cfg)
        jobs += [("photo", folder, ["data=photos", f"data.root={args.photos}"])
                 for folder in photos]
    base = args.base
    if base is None and photos:
        def count(folder: Path) -> int:
            return sum(e["category_id"] == COCO_PERSON
                       for e in _entries(folder / "detections.json"))
        base = max(photos, key=count)
    if base is not None:
        made = set()
        for m in _sizes(args.objects):
            for n in _sizes(args.people):
                folder = out / "sub" / f"{base.name}_p{n:02d}_o{m:02d}"
                have = write_sub_scene(base, folder, n, m)
                if have in made or have[0] < min(n, 1):
                    shutil.rmtree(folder)
                    continue
                made.add(have)
                jobs.append(("sub-scene", folder, ["data=photos", f"data.root={folder.parent}"]))
    if args.synth:
        cfg = compose_config([*base_cfg, f"data.limit={args.synth}"])
        jobs += [("synth", folder, []) for folder in find_scenes(cfg)]
    if not jobs:
        parser.error("nothing to run: give --photos, --base or --synth")
    # warm-up (not counted): warp's kernels, the body model and the library load once
    run_scene(jobs[0][1], compose_config([*base_cfg, *jobs[0][2]]), False)
    before = yardstick()
    rows = []
    for source, folder, data in jobs:
        cfg = compose_config([*base_cfg, *data])
        row = {"source": source, **run_scene(folder, cfg, args.profile)}
        rows.append(row)
        print(f"  {source:9s} {row['scene']:28s} people {row['people']:2d} objects "
              f"{row['objects']:2d}  {row['total_s']:6.1f} s  peak {row['peak_mb']:.0f} MiB",
              flush=True)
    print(f"\nrecon-run {' '.join(args.overrides) or '(defaults)'}, cold, "
          f"{torch.get_num_threads()} torch thread(s), {os.cpu_count()} CPUs, device "
          f"{compose_config(base_cfg).optim.device}")
    print(f"machine yardstick (384x384 matmul, 1 thread): {before:.3f} ms before the scenes, "
          f"{yardstick():.3f} ms after")
    print_table(rows, args.profile)
    print_growth(rows)
    keys = sorted({k for row in rows for k in row})
    with open(out / "scaling.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, out / "scaling.png")
    print(f"wrote {out / 'scaling.csv'} and {out / 'scaling.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

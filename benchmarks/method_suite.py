"""Score methods on a benchmark suite: the four E-metrics, ground-truth errors and timings.

    python benchmarks/method_suite.py --suite DIR [--limit N] [--methods independent phosa ours]
        [--override key=value ...] [--csv FILE]

Prints, per method, the metrics averaged over images (eval.metrics.average_over_images), the
share of interpenetrating candidate pairs relative to ``independent``, per-stage times and
peak resident memory. Without --suite it uses the built-in default suite. --csv writes every
scene's metrics (one row per method and scene) for a closer look.
"""

from __future__ import annotations

import argparse
import resource
import time
from collections import defaultdict

import torch

from eval import metrics
from recon.config import compose_config
from recon.data.suite import ensure_default_suite
from recon.harness.scenes import find_scenes
from recon.pipeline import load_scene_input, reconstruct_scene

KEYS = ("E_H-col", "E_H-depth", "E_HO-col", "E_HO-depth", "H-pen_cm", "HO-pen_cm", "PCDR",
        "trans_err_m", "v2v_err_m", "rot_err_deg", "rot_err_sym_deg")


def _pooled_collisions(rows: list[dict]) -> float | None:
    pairs = sum((r.get("n_pairs_H") or 0) + (r.get("n_pairs_HO") or 0) for r in rows)
    hits = sum((r.get("n_colliding_H") or 0) + (r.get("n_colliding_HO") or 0) for r in rows)
    return 100.0 * hits / pairs if pairs else None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default=None)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--methods", nargs="+", default=["independent", "phosa", "ours"])
    p.add_argument("--override", nargs="*", default=[])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--csv", default=None, help="write per-scene metrics to this CSV file")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    root = args.suite or str(ensure_default_suite())
    limit = [f"data.limit={args.limit}"] if args.limit else []
    folders = find_scenes(compose_config([f"data.root={root}", *limit]))
    summary, per_scene = {}, []
    for method in args.methods:
        cfg = compose_config([f"method={method}", "tracker=none", *args.override])
        rows, init_rows, times = [], [], defaultdict(list)
        start = time.perf_counter()
        for folder in folders:
            inp = load_scene_input(folder)
            t0 = time.perf_counter()
            out = reconstruct_scene(inp, cfg, device="cpu")
            times["scene"].append(time.perf_counter() - t0)
            for stage in out.stages:
                times[stage.name].append(stage.seconds)
            rows.append(metrics.score_scene(out.result, gt=inp.gt, init=out.init))
            init_rows.append(metrics.score_scene(out.init, gt=inp.gt))
            per_scene.append({"method": method, "scene": folder.name,
                              "seconds": times["scene"][-1], **rows[-1]})
            print(f"  {method:12s} {folder.name:16s} {times['scene'][-1]:6.1f} s  "
                  + " ".join(f"{k}={_fmt(rows[-1].get(k))}" for k in KEYS[:4]), flush=True)
        avg = metrics.average_over_images(rows)
        avg["collide_pct"] = _pooled_collisions(rows)
        avg["collide_pct_init"] = _pooled_collisions(init_rows)
        summary[method] = (avg, times, time.perf_counter() - start)
    if args.csv:
        import pandas as pd

        pd.DataFrame(per_scene).to_csv(args.csv, index=False)
    base = summary.get("independent", (None,))[0]
    print(f"\n{len(folders)} scenes from {root}; torch threads {args.threads}")
    print("| method | " + " | ".join(KEYS) + " | colliding pairs % | vs independent |")
    print("|---" * (len(KEYS) + 3) + "|")
    for method, (avg, _, _) in summary.items():
        rel = None
        if base and base["collide_pct"]:
            rel = 100.0 * (1 - avg["collide_pct"] / base["collide_pct"])
        print(f"| {method} | " + " | ".join(_fmt(avg.get(k)) for k in KEYS)
              + f" | {_fmt(avg['collide_pct'])} | {_fmt(rel)}% lower |")
    print("\nseconds per scene (median): " + "; ".join(
        f"{m}: " + ", ".join(f"{k} {sorted(v)[len(v) // 2]:.1f}" for k, v in t.items())
        for m, (_, t, _) in summary.items()))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MB")


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.2f}"


if __name__ == "__main__":
    main()

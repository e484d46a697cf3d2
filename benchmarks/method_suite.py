"""Score methods on a benchmark suite: the four E-metrics, ground-truth errors, collisions and
seconds per scene, in one table.

    python benchmarks/method_suite.py --suite DIR [--limit N]
        [--methods independent,phosa,paper,ours] [--ablations [no_depth_search,...]]
        [--override key=value ...] [--csv FILE] [--cache DIR]

Each column is the mean over the scenes where every row has that metric (paired over
scenes; its n is shown in the last row). ``colliding`` is the number of interpenetrating
candidate pairs per scene, ``s/scene`` the wall time of the method on one scene (one torch
thread). ``--ablations`` runs ``method=ours`` in full and with each extra ablated
(all of ``recon.config.EXTRA_ABLATIONS`` when no list is given) instead of the methods.
Without --suite it uses the built-in default suite. --csv writes every scene's metrics;
``--merge A.csv B.csv ...`` prints the paired table of rows measured by separate runs (e.g.
one process per method on a 2-core machine).

A second table gives what a few catastrophes cannot carry: per-scene medians beside the means
of the people's and objects' centroid errors, the catastrophe rates pooled over the paired
scenes (people more than 0.5 m off; objects more than 1 m or 25 % of their true depth off;
catastrophes / instances) and the depth errors relative to the true depth; a third, the
objects per category (median centroid error and catastrophes). Rows measured on different
scene sets are said to be, with the scenes left out of the paired tables.
"""

from __future__ import annotations

import argparse
import math
import resource
import time

import torch

from eval import metrics
from eval.metrics.catastrophes import per_category
from eval.report.stats import pooled_rate, summarise_median
from recon.categories import OBJECT_CATEGORIES
from recon.config import EXTRA_ABLATIONS, compose_config
from recon.data.suite import ensure_default_suite
from recon.harness.scenes import find_scenes
from recon.pipeline import load_scene_input, reconstruct_scene

COLUMNS = (("E_H-col", "E_H-col"), ("E_H-depth", "E_H-depth"), ("E_HO-col", "E_HO-col"),
           ("E_HO-depth", "E_HO-depth"), ("PCDR", "PCDR"), ("trans_err_m", "centroid m"),
           ("trans_err_H_m", "people m"), ("trans_err_O_m", "objects m"),
           ("rot_err_sym_deg", "rot sym deg"), ("v2v_err_m", "per-vertex m"),
           ("colliding", "colliding"), ("seconds", "s/scene"))


def run_rows(folders, runs: list[tuple[str, list[str]]], cache=None
             ) -> dict[str, dict[str, dict]]:
    """{row label: {scene: metrics + colliding + seconds}} for (label, overrides) runs."""
    out: dict[str, dict[str, dict]] = {}
    for label, overrides in runs:
        cfg = compose_config(["tracker=none", *overrides])
        out[label] = {}
        for folder in folders:
            inp = load_scene_input(folder)
            t0 = time.perf_counter()
            result = reconstruct_scene(inp, cfg, cache=cache, device="cpu")
            seconds = time.perf_counter() - t0
            row = metrics.score_scene(result.result, gt=inp.gt, init=result.init)
            row["colliding"] = (row.get("n_colliding_H") or 0) + (row.get("n_colliding_HO") or 0)
            row["seconds"] = seconds
            out[label][folder.name] = row
            print(f"  {label:28s} {folder.name:16s} {seconds:6.1f} s  " + " ".join(
                f"{k}={_fmt(row.get(k))}" for k in ("E_HO-depth", "PCDR", "trans_err_m")),
                flush=True)
    return out


def paired_means(rows: dict[str, dict[str, dict]]) -> tuple[dict[str, dict], dict[str, int]]:
    """Per row label and column key, the mean over the scenes where every label has a finite
    value for that key; and the number of such scenes per key."""
    labels = list(rows)
    scenes = sorted(set.intersection(*(set(r) for r in rows.values()))) if rows else []
    means: dict[str, dict] = {label: {} for label in labels}
    counts: dict[str, int] = {}
    for key, _ in COLUMNS:
        common = [s for s in scenes if all(_finite(rows[lb][s].get(key)) for lb in labels)]
        counts[key] = len(common)
        for label in labels:
            vals = [float(rows[label][s][key]) for s in common]
            means[label][key] = sum(vals) / len(vals) if vals else None
    return means, counts


# (heading, per-scene key, statistic, instances key for a pooled rate)
ROBUST_COLUMNS = (("people m", "trans_err_H_m", "mean", None),
                  ("people med m", "trans_err_H_m", "median", None),
                  ("people cat. %", "n_catastrophes_H", "rate", "n_matched_H"),
                  ("people depth %", "depth_rel_err_H", "mean", None),
                  ("objects m", "trans_err_O_m", "mean", None),
                  ("objects med m", "trans_err_O_m", "median", None),
                  ("objects cat. %", "n_catastrophes_O", "rate", "n_matched_O"),
                  ("objects depth %", "depth_rel_err_O", "mean", None),
                  ("objects med depth %", "depth_rel_err_O", "median", None))


def _common(rows: dict[str, dict[str, dict]], keys: tuple[str, ...]) -> list[str]:
    """Scenes every row ran with a finite value of every key (a positive instance count)."""
    scenes = sorted(set.intersection(*(set(r) for r in rows.values()))) if rows else []
    return [s for s in scenes if all(_finite(rows[lb][s].get(k)) for lb in rows for k in keys)]


def robust_values(rows: dict[str, dict[str, dict]], columns=ROBUST_COLUMNS
                  ) -> tuple[dict[str, dict], dict[str, int]]:
    """Per row label and column heading the mean, median or pooled rate (%) over the scenes
    where every label has the column's values; and the number of such scenes per heading."""
    out: dict[str, dict] = {label: {} for label in rows}
    counts: dict[str, int] = {}
    for head, key, statistic, total in columns:
        common = _common(rows, (key,) if total is None else (key, total))
        if total is not None:
            common = [s for s in common if all(rows[lb][s][total] > 0 for lb in rows)]
        counts[head] = len(common)
        for label in rows:
            vals = [float(rows[label][s][key]) for s in common]
            if not vals:
                out[label][head] = None
            elif statistic == "mean":
                out[label][head] = sum(vals) / len(vals)
            elif statistic == "median":
                out[label][head] = summarise_median(vals).value
            else:
                tot = [float(rows[label][s][total]) for s in common]
                out[label][head] = pooled_rate(vals, tot).value
    return out, counts


def category_columns(rows: dict[str, dict[str, dict]]) -> tuple:
    """Per object category some scene holds: its median centroid error and pooled
    catastrophe rate."""
    present = [c for c in OBJECT_CATEGORIES
               if any(_finite(v.get(per_category("trans_err_O_m", c)))
                      for per in rows.values() for v in per.values())]
    return tuple(col for c in present for col in (
        (f"{c} med m", per_category("trans_err_O_m", c), "median", None),
        (f"{c} cat. %", per_category("n_catastrophes_O", c), "rate",
         per_category("n_matched_O", c))))


def format_named(values: dict[str, dict], counts: dict[str, int]) -> str:
    heads = list(counts)
    lines = ["| row | " + " | ".join(heads) + " |", "|---" * (len(heads) + 1) + "|"]
    for label, row in values.items():
        lines.append(f"| {label} | " + " | ".join(_fmt(row[h]) for h in heads) + " |")
    lines.append("| n scenes | " + " | ".join(str(counts[h]) for h in heads) + " |")
    return "\n".join(lines)


def scene_set_note(rows: dict[str, dict[str, dict]]) -> str | None:
    """None when every row ran the same scenes, else which ran what and what is left out."""
    sets = {label: set(per) for label, per in rows.items()}
    if len({frozenset(v) for v in sets.values()}) <= 1:
        return None
    common = set.intersection(*sets.values())
    left = sorted(set.union(*sets.values()) - common)
    ran = ", ".join(f"{label} {len(v)}" for label, v in sets.items())
    return (f"rows ran on different scene sets ({ran} scenes): the tables are paired over the "
            f"{len(common)} scenes all rows ran; left out: {', '.join(left)}")


def print_tables(rows: dict[str, dict[str, dict]]) -> None:
    note = scene_set_note(rows)
    if note:
        print(note)
    print(format_table(*paired_means(rows)))
    print("\nMedians over scenes, pooled catastrophe rates (people > 0.5 m off; objects > 1 m "
          "or > 25 % of their true depth off) and depth errors relative to the true depth:")
    print(format_named(*robust_values(rows)))
    columns = category_columns(rows)
    if columns:
        print("\nObjects per category (median centroid error, pooled catastrophe rate):")
        print(format_named(*robust_values(rows, columns)))


def format_table(means: dict[str, dict], counts: dict[str, int]) -> str:
    head = "| row | " + " | ".join(name for _, name in COLUMNS) + " |"
    lines = [head, "|---" * (len(COLUMNS) + 1) + "|"]
    for label, row in means.items():
        lines.append(f"| {label} | " + " | ".join(_fmt(row[k]) for k, _ in COLUMNS) + " |")
    lines.append("| n scenes | " + " | ".join(str(counts[k]) for k, _ in COLUMNS) + " |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default=None)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--methods", default="independent,phosa,paper,ours")
    p.add_argument("--ablations", nargs="?", const=",".join(EXTRA_ABLATIONS), default=None,
                   help="ours in full and with each of these ablations (default: every extra)")
    p.add_argument("--override", nargs="*", default=[])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--csv", default=None, help="write per-scene metrics to this CSV file")
    p.add_argument("--cache", default=None,
                   help="share stage results (object fits, SDF grids) through this folder; "
                        "s/scene then counts cached stages as read, not computed")
    p.add_argument("--merge", nargs="+", default=None, metavar="CSV",
                   help="print the paired table of these --csv files instead of running")
    args = p.parse_args()
    if args.merge:
        print_tables(read_rows(args.merge))
        return
    torch.set_num_threads(args.threads)
    root = args.suite or str(ensure_default_suite())
    limit = [f"data.limit={args.limit}"] if args.limit else []
    folders = find_scenes(compose_config([f"data.root={root}", *limit]))
    if args.ablations is not None:
        names = ["full", *[a for a in args.ablations.split(",") if a]]
        runs = [(f"ours/{a}", ["method=ours", f"ablation={a}", *args.override]) for a in names]
    else:
        runs = [(m, [f"method={m}", *args.override]) for m in args.methods.split(",") if m]
    cache = None
    if args.cache:
        from recon.cache import DiskCache

        cache = DiskCache(args.cache)
    rows = run_rows(folders, runs, cache)
    if args.csv:
        import pandas as pd

        pd.DataFrame([{"row": label, "scene": scene, **vals} for label, per in rows.items()
                      for scene, vals in per.items()]).to_csv(args.csv, index=False)
    print(f"\n{len(folders)} scenes from {root}; torch threads {args.threads}; columns are "
          "over the scenes every row can be scored on")
    print_tables(rows)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {peak:.0f} MB")


def read_rows(paths: list[str]) -> dict[str, dict[str, dict]]:
    """The rows of --csv files, as run_rows returns them (empty cells -> None)."""
    import pandas as pd

    rows: dict[str, dict[str, dict]] = {}
    for path in paths:
        frame = pd.read_csv(path)
        for record in frame.to_dict("records"):
            label, scene = record.pop("row"), record.pop("scene")
            rows.setdefault(label, {})[scene] = {
                k: (None if isinstance(v, float) and math.isnan(v) else v)
                for k, v in record.items()}
    return rows


def _finite(v) -> bool:
    return v is not None and math.isfinite(float(v))


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


if __name__ == "__main__":
    main()

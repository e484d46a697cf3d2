"""`recon-eval`: score a `recon-scene/1` folder with the metrics of DESIGN.md §4.

    recon-eval SCENE [--gt GT] [--init INIT] [--json] [--pairs] [--col-tol 0.01]

Prints a table (or, with ``--json``, one JSON object; ``null`` where a metric is not
available). A malformed scene, or a ``--gt`` of another scene (`eval.same_scene`: image size,
image content, instance counts), prints the problem and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap

from eval.metrics import METRIC_DESCRIPTIONS, format_table, score_scene_detailed
from eval.metrics.collision import DEFAULT_COL_TOL_M, DEFAULT_VOXEL_M
from eval.metrics.ground_truth import SAME_LAYER_M
from eval.metrics.pairs import DEFAULT_BOX_EXPANSION
from eval.metrics.summary import GROUND_TRUTH_METRICS
from eval.same_scene import check_same_scene
from recon.errors import ReconError
from recon.scene_io import read_scene

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recon-eval",
        description=textwrap.fill(
            "Score a reconstructed scene (recon-scene/1 folder): collision and depth-order "
            "errors over candidate pairs of overlapping detection boxes, ground-truth errors "
            "with --gt, and the relative form with --init.", width=78),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_metrics_epilog())
    parser.add_argument("scene", help="scene folder (or its scene.json) to score")
    parser.add_argument("--gt", help="ground-truth scene folder: adds PCDR, translation, "
                                     "rotation and per-vertex errors; refused when it is "
                                     "of another scene (image size or content differs, or "
                                     "without images the instance counts)")
    parser.add_argument("--init", help="the same image's initial scene (before "
                                       "optimisation): adds <metric>_init and <metric>_rel")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--pairs", action="store_true",
                        help="also list each candidate pair's raw values (JSON key 'pairs')")
    parser.add_argument("--col-tol", type=float, default=DEFAULT_COL_TOL_M, metavar="M",
                        help="penetration depth in metres above which a pair collides "
                             f"(default {DEFAULT_COL_TOL_M})")
    parser.add_argument("--box-expansion", type=float, default=DEFAULT_BOX_EXPANSION,
                        metavar="F", help="growth of each detection box, as a fraction of "
                        f"its size, before testing overlap (default {DEFAULT_BOX_EXPANSION})")
    parser.add_argument("--voxel", type=float, default=DEFAULT_VOXEL_M, metavar="M",
                        help=f"cell size of the intersection-volume grid (default "
                             f"{DEFAULT_VOXEL_M})")
    parser.add_argument("--same-layer", type=float, default=SAME_LAYER_M, metavar="M",
                        help=f"PCDR same-layer depth threshold (default {SAME_LAYER_M})")
    return parser


def _metrics_epilog() -> str:
    names = [k for k in METRIC_DESCRIPTIONS if not k.endswith(("_init", "_rel"))]
    width = max(len(k) for k in names)
    lines = [textwrap.fill(METRIC_DESCRIPTIONS[k], width=96, initial_indent=f"  {k:<{width}}  ",
                           subsequent_indent=" " * (width + 4)) for k in names]
    return ("metrics:\n" + "\n".join(lines) + "\n\nWith --init every E-metric and pen/vol "
            "degree also has <name>_init and <name>_rel (% of init).\nA metric with nothing to "
            "measure is n/a in the table and null in JSON; the JSON object always holds\n"
            "every metric name.")


def _check_positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ReconError(f"option {name} is {value!r}; expected a "
                         f"{'non-negative' if allow_zero else 'positive'} finite number")


def run(args: argparse.Namespace) -> str:
    """Score as the arguments say; returns the text to print."""
    _check_positive("--col-tol", args.col_tol, allow_zero=True)
    _check_positive("--box-expansion", args.box_expansion, allow_zero=True)
    _check_positive("--voxel", args.voxel)
    _check_positive("--same-layer", args.same_layer, allow_zero=True)
    scene = read_scene(args.scene, load_image=args.gt is not None)
    gt = read_scene(args.gt) if args.gt else None
    if gt is not None:
        check_same_scene(scene, gt, args.scene, args.gt)
    init = read_scene(args.init, load_image=False) if args.init else None
    result = score_scene_detailed(scene, gt=gt, init=init, col_tol=args.col_tol,
                                  box_expansion=args.box_expansion, voxel=args.voxel,
                                  same_layer_m=args.same_layer)
    if args.json:
        doc: dict = dict(result.metrics)
        if args.pairs:
            doc["pairs"] = [p.as_dict() for p in result.pairs]
        return json.dumps(doc, indent=1)
    shown = {k: v for k, v in result.metrics.items()
             if (gt is not None or k not in GROUND_TRUTH_METRICS)
             and (init is not None or not k.endswith(("_init", "_rel")))}
    text = format_table(shown)
    if args.pairs:
        lines = [f"{p.a} - {p.b} ({p.family}): collides {p.collides}, inside {p.n_inside}, "
                 f"pen {p.mean_pen_cm:.2f}/{p.max_pen_cm:.2f} cm, volume {p.volume_cm3:.1f} "
                 f"cm3, contested {p.contested}, wrong {p.wrong}" for p in result.pairs]
        text += "\n\npairs:\n" + ("\n".join(lines) if lines else "(none)")
    return text


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        text = run(args)
    except ReconError as err:
        print(f"recon-eval: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
